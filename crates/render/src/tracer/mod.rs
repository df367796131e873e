//! The path tracer: a WGSL compute shader that accumulates samples progressively on the
//! GPU ([`Renderer`]), and a CPU tracer with the same estimator and random streams
//! ([`CpuRenderer`], [`cpu::render_reference`]) that the GPU images are tested against and
//! that replaces the GPU on machines with only a software Vulkan driver ([`TracerBackend`]).

mod backend;
pub mod cpu;
pub mod cpu_bvh;
mod image;
pub mod raycast;
mod renderer;
mod rng;
mod scene;
mod shaders;

pub use backend::{is_software_adapter, TracerBackend};
pub use cpu::CpuRenderer;
pub use renderer::{EnvBinding, FilmBinding, HdrImage, RenderStats, Renderer};
pub use scene::{
    BubbleMesh, Camera, FilmModel, GroundPlane, Material, PropMesh, RenderSettings, SceneGeometry,
    MAX_SPLIT_BOUNCES,
};
pub use shaders::{film_lut_wgsl, grey_film_wgsl, pathtrace_source, raycast_source};

use thiserror::Error;

#[derive(Debug, Error)]
pub enum TracerError {
    #[error("tracer: bad scene mesh: {0}")]
    BadMesh(String),
    #[error("tracer: bad camera: {0}")]
    BadCamera(String),
    #[error("tracer: bad render settings: {0}")]
    BadSettings(String),
    #[error("tracer: {0}")]
    Bvh(#[from] crate::bvh::BvhError),
    #[error("tracer: update_positions needs the same meshes and triangles as set_geometry ({0})")]
    TopologyChanged(String),
    #[error("tracer: shader {name} failed to validate: {message}")]
    Shader { name: String, message: String },
    #[error("tracer: GPU readback failed: {0}")]
    Readback(String),
}
