//! The real-time raster preview the window shows while the simulation runs: the environment
//! behind with the scene's opaque props and ground (simply lit, depth-tested), the film shaded with the thin-film colour table (Fresnel-weighted reflection of
//! the environment plus straight-through transmission), and an optional wireframe.
//!
//! Independent of egui: it draws into any texture the caller owns, on any device, so the
//! window displays it as an egui texture and the tests read it back headless. The mesh
//! follows two update flags (topology / vertices changed): [`PreviewRenderer::set_mesh`] rebuilds every buffer
//! (topology changed), [`PreviewRenderer::update_positions`] rewrites vertices in place.

pub mod mesh;
pub(crate) mod renderer;
mod target;

pub use renderer::{
    hemisphere_means, view_matrices, PreviewRenderer, PreviewSettings, Shading, UploadCounters,
    PER_VERTEX_MIN_VERTICES, PREVIEW_WGSL,
};
pub use target::{create_target, raw_view, read_rgba8, TARGET_USAGE};

use thiserror::Error;

#[derive(Debug, Error)]
pub enum PreviewError {
    #[error(
        "preview: triangle {triangle} uses vertex {index} but the mesh has {vertices} vertices"
    )]
    BadIndex {
        triangle: usize,
        index: u32,
        vertices: usize,
    },
    #[error("preview: vertex {vertex} is not finite")]
    NonFinite { vertex: usize },
    #[error(
        "preview: {got} vertices given for a mesh of {expected}; a topology change needs set_mesh"
    )]
    VertexCount { expected: usize, got: usize },
    #[error(
        "preview: {got} thickness values for {expected} vertices (give one per vertex, or one)"
    )]
    ThicknessCount { expected: usize, got: usize },
    #[error("preview: {got} film indices for {expected} vertices (give one per vertex, or none)")]
    FilmCount { expected: usize, got: usize },
    #[error("preview: prop {prop}: {problem}")]
    Prop { prop: usize, problem: String },
    #[error("preview: no mesh yet (call set_mesh first)")]
    NoMesh,
    #[error("preview: bad camera: {0}")]
    BadCamera(String),
    #[error("preview: the target has zero width or height")]
    EmptyTarget,
    #[error("preview: shader failed to validate: {0}")]
    Shader(String),
    #[error("preview: GPU readback failed: {0}")]
    Readback(String),
    #[error("preview: cannot read back {0:?} as 8-bit RGBA")]
    Format(wgpu::TextureFormat),
}

#[cfg(test)]
mod tests;
