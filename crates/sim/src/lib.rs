//! Soap-film simulation on triangle meshes, in f64 on the CPU.
//!
//! Data flows soup → halfedge mesh (validation, orientation, components) →
//! simulation state (compact arrays for the hot loop) → remeshing (halfedge again).

pub mod dynamics;
pub mod foam;
pub mod geometry;
pub mod io;
pub mod mesh;
pub mod pinch;
pub mod remesh;
pub mod renumber;
pub mod run;
pub mod shapes;
pub mod soup;
pub mod thickness;
pub mod wire;
pub mod wire_tube;

pub use soup::TriangleSoup;

pub fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}
