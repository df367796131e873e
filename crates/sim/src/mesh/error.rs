//! Why a triangle soup could not become a halfedge mesh (or why a mesh is broken).
//!
//! Vertex and face numbers refer to the *input* soup, so a user can find the
//! culprit in their modelling tool. Messages are one line; file readers prefix
//! the file name.

/// Errors from building or validating a [`super::HalfedgeMesh`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("mesh has no usable triangles")]
    Empty,
    #[error("triangle {triangle} refers to vertex {index}, but there are only {len} vertices")]
    IndexOutOfRange {
        triangle: usize,
        index: u32,
        len: usize,
    },
    #[error("vertex {vertex} has a non-finite position")]
    NonFinitePosition { vertex: usize },
    #[error("non-manifold edge between vertices {a} and {b} ({faces} faces)")]
    NonManifoldEdge { a: u32, b: u32, faces: usize },
    #[error("non-manifold vertex {vertex} ({fans} separate fans of faces meet there)")]
    NonManifoldVertex { vertex: u32, fans: usize },
    #[error("surface is not orientable (like a Möbius strip): triangle {triangle} cannot be oriented consistently with its neighbours")]
    NonOrientable { triangle: usize },
    #[error("mesh is not closed: component {component} has {boundary_edges} boundary edges")]
    NotClosed {
        component: usize,
        boundary_edges: usize,
    },
    #[error("attribute '{name}' has {len} values for {expected} vertices")]
    AttributeLength {
        name: String,
        len: usize,
        expected: usize,
    },
    #[error("invalid halfedge mesh: {0}")]
    Invalid(String),
}
