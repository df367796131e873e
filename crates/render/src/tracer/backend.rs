//! Which tracer runs, chosen once for every caller (`bubble render --backend`, the
//! window): the WGSL tracer on a GPU, or the CPU tracer where the only Vulkan device is a
//! software rasteriser (lavapipe, llvmpipe), which runs the WGSL tracer several times
//! slower than the same cores run the CPU tracer.

use super::bindings::{EnvBinding, FilmBinding};
use super::progressive::{Progressive, SampleBackend};
use super::{CpuSamples, GpuSamples, TracerError};
use crate::env::Environment;
use crate::film::FilmLuts;
use crate::gpu::GpuContext;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Whether the context's adapter is a CPU pretending to be a GPU (wgpu's `DeviceType::Cpu`).
pub fn is_software_adapter(ctx: &GpuContext) -> bool {
    ctx.adapter.get_info().device_type == wgpu::DeviceType::Cpu
}

/// The tracer asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The GPU tracer on a real GPU, the CPU tracer where the only adapter is a software
    /// rasteriser (lavapipe runs the WGSL tracer several times slower than the same cores
    /// run the CPU tracer).
    #[default]
    Auto,
    Gpu,
    Cpu,
}

impl Backend {
    /// "auto", "gpu" or "cpu", as `--backend` and `--stats` spell it.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Auto => "auto",
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
        }
    }
}

/// The progressive tracer over whichever backend [`open_tracer`] chose.
pub type Tracer = Progressive<Box<dyn SampleBackend + Send>>;

/// Opens the tracer `backend` asks for. `Gpu` and `Auto` need an adapter: `ctx` is opened
/// here if it is `None` (without an adapter the error says how to install Mesa's Vulkan
/// driver) and kept for the caller's next tracer; `Auto` takes the CPU tracer when the
/// adapter is a software one ([`is_software_adapter`]). `Cpu` touches no device. Without
/// `env` the sky is a uniform grey of radiance 0.5. `films` holds one table per
/// distinct film ([`FilmLuts`]), owned or shared (`Arc`: the CPU tracer reads it in
/// place, so a caller that also draws a raster preview builds the tables once); each
/// bubble gets the film nearest its `ior`. [`Progressive::kind`] and
/// [`Progressive::adapter`] say what was chosen.
pub fn open_tracer(
    backend: Backend,
    ctx: &mut Option<GpuContext>,
    env: Option<&Environment>,
    films: impl Into<Arc<FilmLuts>>,
) -> Result<Tracer, TracerError> {
    let films: Arc<FilmLuts> = films.into();
    let grey = 0.5;
    if backend != Backend::Cpu && ctx.is_none() {
        *ctx = Some(GpuContext::new()?);
    }
    let samples: Box<dyn SampleBackend + Send> = match ctx.as_ref() {
        Some(ctx)
            if backend == Backend::Gpu
                || (backend == Backend::Auto && !is_software_adapter(ctx)) =>
        {
            let env = match env {
                Some(env) => EnvBinding::from_environment(ctx, env),
                None => EnvBinding::uniform(ctx, glam::Vec3::splat(grey)),
            };
            let film = FilmBinding::from_luts(ctx, &films);
            Box::new(GpuSamples::new(ctx, env, film)?)
        }
        _ => {
            let env = env
                .cloned()
                .unwrap_or_else(|| Environment::uniform(glam::Vec3::splat(grey)));
            Box::new(CpuSamples::new(env, films))
        }
    };
    Ok(Progressive::from_backend(samples))
}
