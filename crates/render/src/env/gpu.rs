//! The environment on the GPU: one storage buffer of texels (radiance + pdf) and the two CDF
//! buffers, bound at `@group(1)` for `shaders/environment.wgsl`.
//!
//! Storage buffers rather than a float texture: lavapipe and many GPUs lack filterable
//! 32-bit float textures, and the shader needs exact texel values for the CDF search anyway,
//! so bilinear filtering is done by hand, identically to the CPU.

use super::Environment;
use crate::gpu::bind::{bind_group, layout, storage_entry, uniform_entry};
use crate::gpu::buffers::{storage_buffer, uniform_buffer};
use crate::gpu::GpuContext;
use bytemuck::{Pod, Zeroable};

/// WGSL source defining `env_radiance`, `env_sample`, `env_pdf` and the `@group(1)` bindings;
/// concatenate it with the shader that calls them.
pub const ENVIRONMENT_WGSL: &str = include_str!("../../../../shaders/environment.wgsl");

/// The bind group index environment.wgsl uses.
pub const ENV_BIND_GROUP: u32 = 1;

/// Matches `struct EnvParams` in environment.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct EnvParams {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) cos_rot: f32,
    pub(crate) sin_rot: f32,
    pub(crate) intensity: f32,
    pub(crate) _pad: [f32; 3],
}

pub struct EnvironmentGpu {
    pub bind_group_layout: wgpu::BindGroupLayout,
    pub bind_group: wgpu::BindGroup,
    /// Kept so the bind group's buffers outlive it; not for direct use.
    _buffers: [wgpu::Buffer; 4],
}

impl EnvironmentGpu {
    /// The layout of `@group(1)`, for building a pipeline layout before any environment exists.
    /// Visible to compute and fragment stages.
    pub fn create_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
        let vis = wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT;
        layout(
            device,
            "environment",
            &[
                uniform_entry(0, vis),
                storage_entry(1, true, vis),
                storage_entry(2, true, vis),
                storage_entry(3, true, vis),
            ],
        )
    }

    pub fn upload(ctx: &GpuContext, env: &Environment) -> Self {
        let device = &ctx.device;
        let dist = env.distribution();
        let (cos_rot, sin_rot) = env.rotation_cos_sin();
        let params = EnvParams {
            width: env.width() as u32,
            height: env.height() as u32,
            cos_rot,
            sin_rot,
            intensity: env.intensity(),
            _pad: [0.0; 3],
        };
        let texels: Vec<[f32; 4]> = env
            .texels()
            .iter()
            .zip(&dist.pdf)
            .map(|(t, &p)| [t.x, t.y, t.z, p])
            .collect();
        let buffers = [
            uniform_buffer(device, "env params", bytemuck::bytes_of(&params)),
            storage_buffer(device, "env texels", bytemuck::cast_slice(&texels)),
            storage_buffer(device, "env marginal", bytemuck::cast_slice(&dist.marginal)),
            storage_buffer(
                device,
                "env conditional",
                bytemuck::cast_slice(&dist.conditional),
            ),
        ];
        let bind_group_layout = Self::create_bind_group_layout(device);
        let resources = buffers.each_ref().map(|b| b.as_entire_binding());
        let bind_group = bind_group(device, "environment", &bind_group_layout, &resources);
        Self {
            bind_group_layout,
            bind_group,
            _buffers: buffers,
        }
    }
}
