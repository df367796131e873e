//! Discrete differential geometry on compact arrays (positions + triangles).
//!
//! The simulation's hot loop never touches the halfedge mesh: it works on flat
//! `positions` / `triangles` arrays plus a [`Topology`] (vertex → incident corner
//! CSR) built once per topology change. Gathering over incident corners lets every
//! per-vertex quantity be computed in parallel without atomics, and recomputing the
//! cotangent weights on the fly (matrix-free) keeps memory per vertex small.

mod corner;
mod operators;
mod paths;
pub mod quality;
mod reorder;
mod topology;

pub use corner::{corner_terms, CornerTerms};
pub use operators::{
    apply_laplacian, component_volumes, cotan_laplacian, face_volume, for_each_corner, lumped_mass,
    mean_curvature, mean_curvature_normal, total_area, vertex_normals, VertexGeometry,
};
pub use paths::edge_path_distances;
pub use reorder::{morton_order, reorder_for_locality};
pub use topology::{Topology, TopologyError, NEXT};
