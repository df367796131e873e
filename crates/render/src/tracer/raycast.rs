//! Closest-hit queries on the GPU for a batch of rays: checks `shaders/bvh.wgsl` against
//! obvhs's CPU traversal and measures raw traversal speed (Mrays/s) without shading.

use super::shaders::{self, stack_size_for_depth};
use super::TracerError;
use crate::bvh::{BvhHit, GpuBvhNode, GpuTriangle, SceneBvh};
use crate::gpu::bind::storage_entry;
use crate::gpu::{read_buffer, GpuContext};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use std::time::{Duration, Instant};
use wgpu::util::DeviceExt;

/// One query ray; `tmax` may be `f32::INFINITY`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QueryRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuRay {
    origin: [f32; 3],
    tmin: f32,
    dir: [f32; 3],
    tmax: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuHit {
    t: f32,
    slot: u32,
    u: f32,
    v: f32,
}

/// A BVH uploaded with the ray-query pipeline.
pub struct GpuRaycaster {
    device: wgpu::Device,
    queue: wgpu::Queue,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    nodes: wgpu::Buffer,
    tris: wgpu::Buffer,
    order: Vec<u32>,
}

impl GpuRaycaster {
    pub fn new(ctx: &GpuContext, bvh: &SceneBvh) -> Result<Self, TracerError> {
        let device = ctx.device.clone();
        let src = shaders::raycast_source(stack_size_for_depth(bvh.depth));
        shaders::validate("raycast", &src)?;
        let module = shaders::create_module(&device, "raycast", src);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raycast"),
            entries: &[
                storage_entry(1, true, wgpu::ShaderStages::COMPUTE),
                storage_entry(2, true, wgpu::ShaderStages::COMPUTE),
                storage_entry(3, true, wgpu::ShaderStages::COMPUTE),
                storage_entry(4, false, wgpu::ShaderStages::COMPUTE),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raycast"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("raycast"),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("raycast_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let nodes: Vec<GpuBvhNode> = if bvh.nodes.is_empty() {
            vec![GpuBvhNode::zeroed_leaves()]
        } else {
            bvh.nodes.clone()
        };
        let tris: Vec<GpuTriangle> = if bvh.triangles.is_empty() {
            vec![GpuTriangle::zeroed()]
        } else {
            bvh.triangles.clone()
        };
        let init = |label, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let nodes = init("raycast nodes", bytemuck::cast_slice(&nodes));
        let tris = init("raycast tris", bytemuck::cast_slice(&tris));
        Ok(GpuRaycaster {
            queue: ctx.queue.clone(),
            layout,
            pipeline,
            nodes,
            tris,
            order: bvh.order.clone(),
            device,
        })
    }

    /// Closest hits (triangle = index in the original list) and the GPU time, upload and
    /// readback excluded.
    pub fn trace(&self, rays: &[QueryRay]) -> Result<(Vec<Option<BvhHit>>, Duration), TracerError> {
        if rays.is_empty() {
            return Ok((Vec::new(), Duration::ZERO));
        }
        let gpu_rays: Vec<GpuRay> = rays
            .iter()
            .map(|r| GpuRay {
                origin: r.origin.into(),
                tmin: r.tmin,
                dir: r.dir.into(),
                // the shader's "no hit" distance is finite
                tmax: r.tmax.min(3.0e38),
            })
            .collect();
        let ray_buf = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("raycast rays"),
                contents: bytemuck::cast_slice(&gpu_rays),
                usage: wgpu::BufferUsages::STORAGE,
            });
        let size = (rays.len() * std::mem::size_of::<GpuHit>()) as u64;
        let hit_buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("raycast hits"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raycast"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.nodes.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.tris.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: ray_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: hit_buf.as_entire_binding(),
                },
            ],
        });
        let groups = (rays.len() as u32).div_ceil(64);
        let (gx, gy) = (groups.min(65535), groups.div_ceil(65535));
        // settle uploads before timing
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| TracerError::Readback(e.to_string()))?;
        let start = Instant::now();
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("raycast"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        self.queue.submit([enc.finish()]);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| TracerError::Readback(e.to_string()))?;
        let elapsed = start.elapsed();
        let bytes = read_buffer(&self.device, &self.queue, &hit_buf, size)?;
        let hits: Vec<GpuHit> = bytemuck::pod_collect_to_vec(&bytes);
        let out = hits
            .into_iter()
            .map(|h| {
                (h.slot != u32::MAX).then(|| BvhHit {
                    t: h.t,
                    triangle: self.order[h.slot as usize],
                    u: h.u,
                    v: h.v,
                })
            })
            .collect();
        Ok((out, elapsed))
    }
}
