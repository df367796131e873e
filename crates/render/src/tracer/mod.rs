//! The path tracer: one progressive driver ([`Progressive`]: accumulation, reset rules,
//! stats, read-back) over two sample backends ([`SampleBackend`]): a WGSL compute shader
//! on the GPU ([`GpuSamples`], driven as [`Renderer`]) and a CPU tracer with the same
//! estimator and random streams ([`CpuSamples`], driven as [`CpuRenderer`];
//! [`cpu::render_reference`]) that the GPU images are tested against and that replaces
//! the GPU on machines with only a software Vulkan driver. [`open_tracer`] makes the
//! `auto | gpu | cpu` choice for every caller.

mod backend;
mod bindings;
pub mod cpu;
pub mod cpu_bvh;
pub(crate) mod gpu;
mod image;
mod progressive;
pub mod raycast;
mod rng;
mod scene;
mod shaders;

pub use backend::{is_software_adapter, open_tracer, Backend, Tracer};
pub use bindings::{EnvBinding, FilmBinding};
pub use cpu::{CpuRenderer, CpuSamples};
pub use gpu::{GpuSamples, Renderer};
pub use image::HdrImage;
pub use progressive::{Progressive, RenderStats, SampleBackend};
pub(crate) use scene::nearest_film;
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
    /// No adapter or no device: the message is the GPU module's own (it names the driver
    /// to install).
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
}

impl From<crate::gpu::ReadbackError> for TracerError {
    fn from(e: crate::gpu::ReadbackError) -> Self {
        TracerError::Readback(e.0)
    }
}
