//! One interface over both tracers, so `bubble render` (or any caller) can pick the backend
//! at run time: the WGSL tracer on a GPU, or the CPU tracer where the only Vulkan device
//! is a software rasteriser (lavapipe, llvmpipe), which runs the WGSL tracer several
//! times slower than the same cores run the CPU tracer.

use super::cpu::CpuRenderer;
use super::{Camera, HdrImage, RenderSettings, RenderStats, Renderer, SceneGeometry, TracerError};
use crate::gpu::GpuContext;
use std::time::Duration;

/// Whether the context's adapter is a CPU pretending to be a GPU (wgpu's `DeviceType::Cpu`).
pub fn is_software_adapter(ctx: &GpuContext) -> bool {
    ctx.adapter.get_info().device_type == wgpu::DeviceType::Cpu
}

/// The GPU or the CPU tracer behind the same methods (see [`Renderer`]).
pub enum TracerBackend {
    Gpu(Box<Renderer>),
    Cpu(Box<CpuRenderer>),
}

impl TracerBackend {
    /// "gpu" or "cpu".
    pub fn kind(&self) -> &'static str {
        match self {
            TracerBackend::Gpu(_) => "gpu",
            TracerBackend::Cpu(_) => "cpu",
        }
    }

    pub fn adapter(&self) -> &str {
        match self {
            TracerBackend::Gpu(r) => r.adapter(),
            TracerBackend::Cpu(r) => r.adapter(),
        }
    }

    pub fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        match self {
            TracerBackend::Gpu(r) => r.set_geometry(scene),
            TracerBackend::Cpu(r) => r.set_geometry(scene),
        }
    }

    pub fn update_positions(&mut self, scene: &SceneGeometry) -> Result<Duration, TracerError> {
        match self {
            TracerBackend::Gpu(r) => r.update_positions(scene),
            TracerBackend::Cpu(r) => r.update_positions(scene),
        }
    }

    /// Samples accumulated since the last reset.
    pub fn spp_so_far(&self) -> u32 {
        match self {
            TracerBackend::Gpu(r) => r.spp_so_far(),
            TracerBackend::Cpu(r) => r.spp_so_far(),
        }
    }

    pub fn reset(&mut self) {
        match self {
            TracerBackend::Gpu(r) => r.reset(),
            TracerBackend::Cpu(r) => r.reset(),
        }
    }

    pub fn accumulate_stats(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<RenderStats, TracerError> {
        match self {
            TracerBackend::Gpu(r) => r.accumulate_stats(camera, settings, samples),
            TracerBackend::Cpu(r) => r.accumulate_stats(camera, settings, samples),
        }
    }

    pub fn read_image(&self) -> Result<HdrImage, TracerError> {
        match self {
            TracerBackend::Gpu(r) => r.read_image(),
            TracerBackend::Cpu(r) => r.read_image(),
        }
    }
}
