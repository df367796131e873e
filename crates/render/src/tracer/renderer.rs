//! The GPU path tracer: owns the scene buffers, the BVH and the accumulation buffer.

use super::scene::{CameraFrame, FlatScene, Material};
use super::shaders::{self, stack_size_for_depth};
use super::{Camera, RenderSettings, SceneGeometry, TracerError};
use crate::bvh::{GpuBvhNode, GpuTriangle, SceneBvh};
use crate::env::{Environment, EnvironmentGpu, ENVIRONMENT_WGSL};
use crate::film::FilmLut;
use crate::gpu::GpuContext;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use std::time::{Duration, Instant};
use wgpu::util::DeviceExt;

pub use super::image::HdrImage;

/// The WGSL and bind group that provide `env_radiance`, `env_sample` and `env_pdf` at
/// `@group(1)`.
pub struct EnvBinding {
    pub wgsl: String,
    pub layout: wgpu::BindGroupLayout,
    pub group: wgpu::BindGroup,
}

impl EnvBinding {
    /// The environment module's GPU form of `env` (importance-sampled equirect).
    pub fn from_environment(ctx: &GpuContext, env: &Environment) -> Self {
        let g = EnvironmentGpu::upload(ctx, env);
        EnvBinding {
            wgsl: ENVIRONMENT_WGSL.to_string(),
            layout: g.bind_group_layout.clone(),
            group: g.bind_group.clone(),
        }
    }
}

/// The WGSL and bind group that provide `film_rt_lut`, `film_rt_rgb3` and
/// `film_rt_spectral` at `@group(2)`, and the film's (outer, film, inner) refractive
/// indices that the exact models take as an argument.
pub struct FilmBinding {
    pub wgsl: String,
    pub layout: wgpu::BindGroupLayout,
    pub group: wgpu::BindGroup,
    pub ior: [f32; 3],
}

fn empty_group(ctx: &GpuContext) -> (wgpu::BindGroupLayout, wgpu::BindGroup) {
    let layout = ctx
        .device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tracer empty"),
            entries: &[],
        });
    let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("tracer empty"),
        layout: &layout,
        entries: &[],
    });
    (layout, group)
}

impl FilmBinding {
    /// The film module's table (`lut`) and exact optics (`rgb3`, `spectral`) for `lut`'s
    /// refractive indices.
    pub fn from_lut(ctx: &GpuContext, lut: &FilmLut) -> Self {
        let g = lut.upload_to(ctx);
        let st = lut.stack();
        FilmBinding {
            wgsl: shaders::film_lut_wgsl(),
            layout: g.bind_group_layout.clone(),
            group: g.bind_group.clone(),
            ior: [st.outer_ior as f32, st.film_ior as f32, st.inner_ior as f32],
        }
    }

    /// A grey `lut` model (R = 0.04, T = 0.96 everywhere, so R + T = 1) and the exact
    /// `rgb3`/`spectral` optics of a film of index 1.33 in air: for tests and furnaces.
    pub fn grey(ctx: &GpuContext) -> Self {
        let (layout, group) = empty_group(ctx);
        FilmBinding {
            wgsl: shaders::grey_film_wgsl(),
            layout,
            group,
            ior: [1.0, 1.33, 1.0],
        }
    }
}

impl EnvBinding {
    /// A uniform sky of the given radiance (white furnace tests).
    pub fn uniform(ctx: &GpuContext, radiance: Vec3) -> Self {
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("tracer env stub"),
                entries: &[uniform_entry(0)],
            });
        let buf = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("tracer env stub"),
                contents: bytemuck::cast_slice(&[radiance.x, radiance.y, radiance.z, 0.0]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tracer env stub"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buf.as_entire_binding(),
            }],
        });
        EnvBinding {
            wgsl: shaders::ENV_STUB_WGSL.to_string(),
            layout,
            group,
        }
    }
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(crate) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Throughput of one `render`/`accumulate` call.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderStats {
    /// Rays traced (camera, bounce and shadow rays), counted by the tracer that ran.
    pub rays: u64,
    pub seconds: f64,
    pub mrays_per_s: f64,
    pub spp: u32,
    pub adapter: String,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    cam_pos: [f32; 3],
    lens_radius: f32,
    cam_right: [f32; 3],
    focus_dist: f32,
    cam_up: [f32; 3],
    ground_height: f32,
    cam_fwd: [f32; 3],
    ground_material: u32,
    width: u32,
    height: u32,
    sample_base: u32,
    sample_count: u32,
    max_depth: u32,
    seed: u32,
    split_bounces: u32,
    film_model: u32,
    film_ior: [f32; 3],
    _pad0: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct GpuMaterial {
    albedo: [f32; 3],
    kind: u32,
    roughness: f32,
    metallic: f32,
    _pad: [f32; 2],
}

impl From<&Material> for GpuMaterial {
    fn from(m: &Material) -> Self {
        match *m {
            Material::Diffuse { albedo } => GpuMaterial {
                albedo: albedo.into(),
                kind: 0,
                roughness: 1.0,
                metallic: 0.0,
                _pad: [0.0; 2],
            },
            Material::Ggx {
                albedo,
                roughness,
                metallic,
            } => GpuMaterial {
                albedo: albedo.into(),
                kind: 1,
                roughness,
                metallic,
                _pad: [0.0; 2],
            },
        }
    }
}

/// GPU buffers for one topology; reallocated only by `set_geometry`.
struct SceneBuffers {
    nodes: wgpu::Buffer,
    tris: wgpu::Buffer,
    shading: wgpu::Buffer,
    materials: wgpu::Buffer,
}

const NO_GROUND: u32 = 0xffff_ffff;

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: String,
    env: EnvBinding,
    film: FilmBinding,
    layout0: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipeline: Option<(u32, wgpu::ComputePipeline)>,
    params: wgpu::Buffer,
    counter: wgpu::Buffer,
    bvh: Option<SceneBvh>,
    /// Slot-ordered shading data of the current topology (kept to detect what changed).
    ground: Option<(f32, u32)>,
    scene: Option<SceneBuffers>,
    accum: Option<(u32, u32, wgpu::Buffer)>,
    group0: Option<wgpu::BindGroup>,
    spp_so_far: u32,
    last_key: Option<(Camera, RenderSettings)>,
}

fn storage_buffer(device: &wgpu::Device, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

/// wgpu rejects zero-sized bindings: an empty scene gets one inert node and triangle.
fn nodes_or_dummy(bvh: &SceneBvh) -> Vec<GpuBvhNode> {
    if bvh.nodes.is_empty() {
        vec![GpuBvhNode::zeroed_leaves()]
    } else {
        bvh.nodes.clone()
    }
}

fn tris_or_dummy(bvh: &SceneBvh) -> Vec<GpuTriangle> {
    if bvh.triangles.is_empty() {
        vec![GpuTriangle::zeroed()]
    } else {
        bvh.triangles.clone()
    }
}

impl Renderer {
    pub fn new(ctx: &GpuContext, env: EnvBinding, film: FilmBinding) -> Result<Self, TracerError> {
        let device = ctx.device.clone();
        let layout0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tracer scene"),
            entries: &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, true),
                storage_entry(5, false),
                storage_entry(6, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tracer"),
            bind_group_layouts: &[Some(&layout0), Some(&env.layout), Some(&film.layout)],
            immediate_size: 0,
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tracer params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let counter = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tracer ray counter"),
            size: 8,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut r = Renderer {
            device,
            queue: ctx.queue.clone(),
            adapter: ctx.adapter_name(),
            env,
            film,
            layout0,
            pipeline_layout,
            pipeline: None,
            params,
            counter,
            bvh: None,
            ground: None,
            scene: None,
            accum: None,
            group0: None,
            spp_so_far: 0,
            last_key: None,
        };
        r.set_geometry(&SceneGeometry::default())?;
        Ok(r)
    }

    /// Full rebuild: new BVH, new buffers. Needed when meshes or triangles changed.
    pub fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        let flat = FlatScene::new(scene)?;
        let mut bvh = SceneBvh::build(&flat.tris)?;
        for (slot, &o) in bvh.order.iter().enumerate() {
            bvh.triangles[slot].meta = flat.meta[o as usize];
        }
        let shading = slot_shading(&bvh, &flat.shading);
        let mats: Vec<GpuMaterial> = if flat.materials.is_empty() {
            vec![GpuMaterial::zeroed()]
        } else {
            flat.materials.iter().map(GpuMaterial::from).collect()
        };
        let d = &self.device;
        self.scene = Some(SceneBuffers {
            nodes: storage_buffer(d, "bvh nodes", bytemuck::cast_slice(&nodes_or_dummy(&bvh))),
            tris: storage_buffer(
                d,
                "bvh triangles",
                bytemuck::cast_slice(&tris_or_dummy(&bvh)),
            ),
            shading: storage_buffer(d, "tracer shading", bytemuck::cast_slice(&shading)),
            materials: storage_buffer(d, "tracer materials", bytemuck::cast_slice(&mats)),
        });
        self.ground = flat.ground;
        self.ensure_pipeline(bvh.depth)?;
        self.bvh = Some(bvh);
        self.group0 = None;
        self.reset();
        Ok(())
    }

    /// Vertices moved, topology unchanged: refits the BVH (O(n), no rebuild) and uploads
    /// the nodes, triangles and shading normals only. Returns the CPU time spent.
    pub fn update_positions(&mut self, scene: &SceneGeometry) -> Result<Duration, TracerError> {
        let start = Instant::now();
        let flat = FlatScene::new(scene)?;
        let bvh = self
            .bvh
            .as_mut()
            .ok_or_else(|| TracerError::TopologyChanged("no geometry set".into()))?;
        if flat.tris.len() != bvh.triangle_count() {
            return Err(TracerError::TopologyChanged(format!(
                "{} triangles, expected {}",
                flat.tris.len(),
                bvh.triangle_count()
            )));
        }
        bvh.refit(&flat.tris)?;
        let shading = slot_shading(bvh, &flat.shading);
        let sb = self.scene.as_ref().expect("scene buffers exist with a bvh");
        if !bvh.nodes.is_empty() {
            self.queue
                .write_buffer(&sb.nodes, 0, bytemuck::cast_slice(&bvh.nodes));
            self.queue
                .write_buffer(&sb.tris, 0, bytemuck::cast_slice(&bvh.triangles));
            self.queue
                .write_buffer(&sb.shading, 0, bytemuck::cast_slice(&shading));
        }
        self.ground = flat.ground;
        self.reset();
        Ok(start.elapsed())
    }

    fn ensure_pipeline(&mut self, depth: u32) -> Result<(), TracerError> {
        let stack = stack_size_for_depth(depth);
        if matches!(&self.pipeline, Some((s, _)) if *s == stack) {
            return Ok(());
        }
        let src = shaders::pathtrace_source(&self.env.wgsl, &self.film.wgsl, stack);
        shaders::validate("pathtrace", &src)?;
        let module = shaders::create_module(&self.device, "pathtrace", src);
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("pathtrace"),
                layout: Some(&self.pipeline_layout),
                module: &module,
                entry_point: Some("pathtrace_main"),
                compilation_options: Default::default(),
                cache: None,
            });
        self.pipeline = Some((stack, pipeline));
        Ok(())
    }

    /// Forgets the accumulated samples.
    pub fn reset(&mut self) {
        self.spp_so_far = 0;
        self.last_key = None;
    }

    /// Samples accumulated since the last reset.
    pub fn spp_so_far(&self) -> u32 {
        self.spp_so_far
    }

    fn ensure_accum(&mut self, width: u32, height: u32) {
        if !matches!(&self.accum, Some((w, h, _)) if *w == width && *h == height) {
            let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("tracer accumulation"),
                size: width as u64 * height as u64 * 16,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.accum = Some((width, height, buf));
            self.group0 = None;
            self.spp_so_far = 0;
        }
    }

    fn group0(&mut self) -> &wgpu::BindGroup {
        if self.group0.is_none() {
            let sb = self.scene.as_ref().expect("scene set in new()");
            let (_, _, accum) = self.accum.as_ref().expect("accum allocated before use");
            let entries = [
                self.params.as_entire_binding(),
                sb.nodes.as_entire_binding(),
                sb.tris.as_entire_binding(),
                sb.shading.as_entire_binding(),
                sb.materials.as_entire_binding(),
                accum.as_entire_binding(),
                self.counter.as_entire_binding(),
            ];
            let entries: Vec<_> = entries
                .into_iter()
                .enumerate()
                .map(|(i, resource)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource,
                })
                .collect();
            self.group0 = Some(self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("tracer scene"),
                layout: &self.layout0,
                entries: &entries,
            }));
        }
        self.group0.as_ref().expect("just created")
    }

    /// Adds `samples` samples per pixel to the running image and returns the total so far.
    /// A different camera or settings (other than `spp`) than the previous call restarts
    /// the accumulation. Work is split into dispatches of a few samples so that no single
    /// dispatch runs long enough to trip a driver watchdog.
    pub fn accumulate(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<u32, TracerError> {
        Ok(self.accumulate_stats(camera, settings, samples)?.spp)
    }

    pub fn accumulate_stats(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<RenderStats, TracerError> {
        settings.validate()?;
        let frame = camera.frame(settings.width, settings.height)?;
        let key = (
            *camera,
            RenderSettings {
                spp: 0,
                ..*settings
            },
        );
        if self.last_key.as_ref() != Some(&key) {
            self.spp_so_far = 0;
            self.last_key = Some(key);
        }
        self.ensure_accum(settings.width, settings.height);
        let start = Instant::now();
        let (_, _, accum) = self.accum.as_ref().expect("allocated");
        if self.spp_so_far == 0 {
            let mut enc = self.device.create_command_encoder(&Default::default());
            enc.clear_buffer(accum, 0, None);
            self.queue.submit([enc.finish()]);
        }
        let counter = self.counter.clone();
        {
            let mut enc = self.device.create_command_encoder(&Default::default());
            enc.clear_buffer(&counter, 0, None);
            self.queue.submit([enc.finish()]);
        }
        let pixels = settings.width as u64 * settings.height as u64;
        // About a million samples per dispatch: well under a second on lavapipe.
        let per_dispatch = ((1u64 << 20) / pixels).clamp(1, 64) as u32;
        let (wx, wy) = (settings.width.div_ceil(8), settings.height.div_ceil(8));
        let mut done = 0;
        while done < samples {
            let n = per_dispatch.min(samples - done);
            let params = self.params_for(&frame, settings, self.spp_so_far + done, n);
            self.queue
                .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
            let group0 = self.group0().clone();
            let (_, pipeline) = self
                .pipeline
                .as_ref()
                .expect("pipeline built with geometry");
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("pathtrace"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &group0, &[]);
                pass.set_bind_group(1, &self.env.group, &[]);
                pass.set_bind_group(2, &self.film.group, &[]);
                pass.dispatch_workgroups(wx, wy, 1);
            }
            self.queue.submit([enc.finish()]);
            done += n;
        }
        let counts = read_buffer(&self.device, &self.queue, &counter, 8)?;
        let c: [u32; 2] = bytemuck::pod_read_unaligned(&counts);
        let rays = c[0] as u64 + ((c[1] as u64) << 32);
        self.spp_so_far += samples;
        let seconds = start.elapsed().as_secs_f64();
        Ok(RenderStats {
            rays,
            seconds,
            mrays_per_s: rays as f64 / seconds.max(1e-9) / 1e6,
            spp: self.spp_so_far,
            adapter: self.adapter.clone(),
        })
    }

    fn params_for(
        &self,
        f: &CameraFrame,
        s: &RenderSettings,
        sample_base: u32,
        sample_count: u32,
    ) -> Params {
        let (gh, gm) = self.ground.unwrap_or((0.0, NO_GROUND));
        Params {
            cam_pos: f.origin.into(),
            lens_radius: f.lens_radius,
            cam_right: f.right.into(),
            focus_dist: f.focus_distance,
            cam_up: f.up.into(),
            ground_height: gh,
            cam_fwd: f.forward.into(),
            ground_material: gm,
            width: s.width,
            height: s.height,
            sample_base,
            sample_count,
            max_depth: s.max_depth,
            seed: s.seed,
            split_bounces: s.split_bounces,
            film_model: s.film_model.code(),
            film_ior: self.film.ior,
            _pad0: 0.0,
        }
    }

    /// The mean of the samples accumulated so far (black before any).
    pub fn read_image(&self) -> Result<HdrImage, TracerError> {
        let Some((w, h, accum)) = &self.accum else {
            return Ok(HdrImage {
                width: 0,
                height: 0,
                pixels: Vec::new(),
            });
        };
        let bytes = read_buffer(&self.device, &self.queue, accum, *w as u64 * *h as u64 * 16)?;
        let sums: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes);
        let pixels = sums
            .into_iter()
            .map(|s| {
                let n = s[3].max(1.0);
                [s[0] / n, s[1] / n, s[2] / n, 1.0]
            })
            .collect();
        Ok(HdrImage {
            width: *w as usize,
            height: *h as usize,
            pixels,
        })
    }

    /// A complete frame of `settings.spp` samples, from scratch.
    pub fn render(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<(HdrImage, RenderStats), TracerError> {
        self.reset();
        let stats = self.accumulate_stats(camera, settings, settings.spp)?;
        let img = self.read_image()?;
        Ok((img, stats))
    }

    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// The current hierarchy (for CPU cross-checks).
    pub fn bvh(&self) -> Option<&SceneBvh> {
        self.bvh.as_ref()
    }
}

/// Shading data (3 corners per triangle) reordered into BVH slot order.
fn slot_shading(bvh: &SceneBvh, shading: &[[[f32; 4]; 3]]) -> Vec<[f32; 4]> {
    let mut out: Vec<[f32; 4]> = bvh
        .order
        .iter()
        .flat_map(|&o| shading[o as usize])
        .collect();
    if out.is_empty() {
        out = vec![[0.0; 4]; 3];
    }
    out
}

/// Copies a GPU buffer back to the CPU (blocking).
pub(crate) fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    src: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<u8>, TracerError> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("tracer readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
    queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| TracerError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| TracerError::Readback(e.to_string()))?
        .map_err(|e| TracerError::Readback(e.to_string()))?;
    let data = staging
        .get_mapped_range(..)
        .map_err(|e| TracerError::Readback(e.to_string()))?
        .to_vec();
    staging.unmap();
    Ok(data)
}
