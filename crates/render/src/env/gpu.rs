//! The environment on the GPU: one storage buffer of texels (radiance + pdf) and the two CDF
//! buffers, bound at `@group(1)` for `shaders/environment.wgsl`.
//!
//! Storage buffers rather than a float texture: lavapipe and many GPUs lack filterable
//! 32-bit float textures, and the shader needs exact texel values for the CDF search anyway,
//! so bilinear filtering is done by hand, identically to the CPU.

use super::Environment;
use crate::gpu::GpuContext;
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// WGSL source defining `env_radiance`, `env_sample`, `env_pdf` and the `@group(1)` bindings;
/// concatenate it with the shader that calls them.
pub const ENVIRONMENT_WGSL: &str = include_str!("../../../../shaders/environment.wgsl");

/// The bind group index environment.wgsl uses.
pub const ENV_BIND_GROUP: u32 = 1;

/// Matches `struct EnvParams` in environment.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct EnvParams {
    width: u32,
    height: u32,
    cos_rot: f32,
    sin_rot: f32,
    intensity: f32,
    _pad: [f32; 3],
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
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let storage = wgpu::BufferBindingType::Storage { read_only: true };
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("environment"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, storage),
                entry(2, storage),
                entry(3, storage),
            ],
        })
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
        let make = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let buffers = [
            make(
                "env params",
                bytemuck::bytes_of(&params),
                wgpu::BufferUsages::UNIFORM,
            ),
            make("env texels", bytemuck::cast_slice(&texels), storage),
            make(
                "env marginal",
                bytemuck::cast_slice(&dist.marginal),
                storage,
            ),
            make(
                "env conditional",
                bytemuck::cast_slice(&dist.conditional),
                storage,
            ),
        ];
        let bind_group_layout = Self::create_bind_group_layout(device);
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("environment"),
            layout: &bind_group_layout,
            entries: &entries,
        });
        Self {
            bind_group_layout,
            bind_group,
            _buffers: buffers,
        }
    }
}
