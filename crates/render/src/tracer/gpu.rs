//! The GPU [`SampleBackend`]: the WGSL tracer (`shaders/pathtrace.wgsl`) with its scene
//! buffers, BVH, accumulation buffer and ray counter on the device.

use super::bindings::{EnvBinding, FilmBinding};
use super::progressive::{Progressive, SampleBackend};
use super::scene::{CameraFrame, FlatScene, Material};
use super::shaders::{self, stack_size_for_depth};
use super::{Backend, Camera, RenderSettings, SceneGeometry, TracerError};
use crate::bvh::{GpuBvhNode, GpuTriangle, SceneBvh};
use crate::colour::spaces::rec709_to_ap1_vec3;
use crate::gpu::bind::{bind_group, layout, storage_entry, uniform_entry};
use crate::gpu::buffers::{empty_buffer, storage_buffer};
use crate::gpu::{read_buffer, GpuContext};
use bytemuck::{Pod, Zeroable};
use std::borrow::Cow;

/// The GPU path tracer: progressive accumulation over [`GpuSamples`].
pub type Renderer = Progressive<GpuSamples>;

/// Samples one shader invocation adds to its pixel (see `add_samples`): 4 leaves each sample
/// about 16,000 loop iterations of lavapipe's per-invocation budget.
const SAMPLES_PER_INVOCATION: u64 = 4;

/// `Params` of shaders/pathtrace.wgsl (its layout is checked by tests/gpu_layouts.rs).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct Params {
    pub(crate) cam_pos: [f32; 3],
    pub(crate) lens_radius: f32,
    pub(crate) cam_right: [f32; 3],
    pub(crate) focus_dist: f32,
    pub(crate) cam_up: [f32; 3],
    pub(crate) ground_height: f32,
    pub(crate) cam_fwd: [f32; 3],
    pub(crate) ground_material: u32,
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) sample_base: u32,
    pub(crate) sample_count: u32,
    pub(crate) max_depth: u32,
    pub(crate) seed: u32,
    pub(crate) split_bounces: u32,
    pub(crate) film_model: u32,
}

/// `Material` of shaders/pathtrace.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct GpuMaterial {
    pub(crate) albedo: [f32; 3],
    pub(crate) kind: u32,
    pub(crate) roughness: f32,
    pub(crate) metallic: f32,
    /// The dielectric's refractive index (kind 2); unused otherwise.
    pub(crate) ior: f32,
    pub(crate) _pad: f32,
}
/// Albedos and tints are linear Rec.709 in a `Material`; the tracer works in AP1.
impl From<&Material> for GpuMaterial {
    fn from(m: &Material) -> Self {
        match *m {
            Material::Diffuse { albedo } => GpuMaterial {
                albedo: rec709_to_ap1_vec3(albedo).into(),
                kind: 0,
                roughness: 1.0,
                metallic: 0.0,
                ior: 1.0,
                _pad: 0.0,
            },
            Material::Ggx {
                albedo,
                roughness,
                metallic,
            } => GpuMaterial {
                albedo: rec709_to_ap1_vec3(albedo).into(),
                kind: 1,
                roughness,
                metallic,
                ior: 1.0,
                _pad: 0.0,
            },
            Material::Dielectric { ior, tint } => GpuMaterial {
                albedo: rec709_to_ap1_vec3(tint).into(),
                kind: 2,
                roughness: 0.0,
                metallic: 0.0,
                ior,
                _pad: 0.0,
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

/// The WGSL tracer's device state: pipeline, scene buffers, accumulation buffer.
pub struct GpuSamples {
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
    /// `pt_films`: the refractive indices of each of `film`'s films.
    films: wgpu::Buffer,
    bvh: Option<SceneBvh>,
    /// Slot-ordered shading data of the current topology (kept to detect what changed).
    ground: Option<(f32, u32)>,
    scene: Option<SceneBuffers>,
    accum: Option<(u32, u32, wgpu::Buffer)>,
    group0: Option<wgpu::BindGroup>,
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

impl Progressive<GpuSamples> {
    pub fn new(ctx: &GpuContext, env: EnvBinding, film: FilmBinding) -> Result<Self, TracerError> {
        Ok(Progressive::from_backend(GpuSamples::new(ctx, env, film)?))
    }
}

impl GpuSamples {
    /// The tracer's pipeline for `env` and `film`, with an empty scene.
    pub fn new(ctx: &GpuContext, env: EnvBinding, film: FilmBinding) -> Result<Self, TracerError> {
        let device = ctx.device.clone();
        let compute = wgpu::ShaderStages::COMPUTE;
        let layout0 = layout(
            &device,
            "tracer scene",
            &[
                uniform_entry(0, compute),
                storage_entry(1, true, compute),
                storage_entry(2, true, compute),
                storage_entry(3, true, compute),
                storage_entry(4, true, compute),
                storage_entry(5, false, compute),
                storage_entry(6, false, compute),
                storage_entry(7, true, compute),
            ],
        );
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tracer"),
            bind_group_layouts: &[Some(&layout0), Some(&env.layout), Some(&film.layout)],
            immediate_size: 0,
        });
        let params = empty_buffer(
            &device,
            "tracer params",
            std::mem::size_of::<Params>() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let counter = empty_buffer(
            &device,
            "tracer ray counter",
            8,
            wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        );
        let films: Vec<[f32; 4]> = film.iors.iter().map(|i| [i[0], i[1], i[2], 0.0]).collect();
        let films = storage_buffer(&device, "tracer films", bytemuck::cast_slice(&films));
        let mut r = GpuSamples {
            films,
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
        };
        r.set_geometry(&SceneGeometry::default())?;
        Ok(r)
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

    fn group0(&mut self) -> &wgpu::BindGroup {
        if self.group0.is_none() {
            let sb = self.scene.as_ref().expect("scene set in new()");
            let (_, _, accum) = self.accum.as_ref().expect("accum allocated before use");
            self.group0 = Some(bind_group(
                &self.device,
                "tracer scene",
                &self.layout0,
                &[
                    self.params.as_entire_binding(),
                    sb.nodes.as_entire_binding(),
                    sb.tris.as_entire_binding(),
                    sb.shading.as_entire_binding(),
                    sb.materials.as_entire_binding(),
                    accum.as_entire_binding(),
                    self.counter.as_entire_binding(),
                    self.films.as_entire_binding(),
                ],
            ));
        }
        self.group0.as_ref().expect("just created")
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
        }
    }
}

impl SampleBackend for GpuSamples {
    fn kind(&self) -> Backend {
        Backend::Gpu
    }

    fn adapter(&self) -> &str {
        &self.adapter
    }

    fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        let flat = FlatScene::new(scene, &self.film.film_iors())?;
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
        Ok(())
    }

    /// Refits the BVH and uploads the nodes, triangles and shading normals only.
    fn refit(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        let flat = FlatScene::new(scene, &self.film.film_iors())?;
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
        Ok(())
    }

    fn clear_sums(&mut self, width: u32, height: u32) {
        if !matches!(&self.accum, Some((w, h, _)) if *w == width && *h == height) {
            let buf = empty_buffer(
                &self.device,
                "tracer accumulation",
                width as u64 * height as u64 * 16,
                wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            );
            self.accum = Some((width, height, buf));
            self.group0 = None;
        }
        let (_, _, accum) = self.accum.as_ref().expect("allocated");
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.clear_buffer(accum, 0, None);
        self.queue.submit([enc.finish()]);
    }

    /// Work is split into dispatches of a few samples so that no single dispatch runs long
    /// enough to trip a driver watchdog.
    fn add_samples(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        base: u32,
        samples: u32,
    ) -> Result<u64, TracerError> {
        let frame = camera.frame(settings.width, settings.height)?;
        let counter = self.counter.clone();
        {
            let mut enc = self.device.create_command_encoder(&Default::default());
            enc.clear_buffer(&counter, 0, None);
            self.queue.submit([enc.finish()]);
        }
        let pixels = settings.width as u64 * settings.height as u64;
        // About a million samples per dispatch (well under a second on lavapipe), and at most
        // SAMPLES_PER_INVOCATION per pixel invocation: lavapipe's shader compiler (Mesa's
        // gallivm) ends every loop of an invocation once all its loops together have run
        // LP_MAX_TGSI_LOOP_ITERATIONS = 65,535 times, which silently dropped the later
        // samples of busy pixels (BVH traversal and shadow rays through films are loops).
        let per_dispatch = ((1u64 << 20) / pixels).clamp(1, SAMPLES_PER_INVOCATION) as u32;
        let (wx, wy) = (settings.width.div_ceil(8), settings.height.div_ceil(8));
        let mut done = 0;
        while done < samples {
            let n = per_dispatch.min(samples - done);
            let params = self.params_for(&frame, settings, base + done, n);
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
        Ok(c[0] as u64 + ((c[1] as u64) << 32))
    }

    fn read_sums(&self) -> Result<Cow<'_, [[f32; 4]]>, TracerError> {
        let Some((w, h, accum)) = &self.accum else {
            return Ok(Cow::Owned(Vec::new()));
        };
        let bytes = read_buffer(&self.device, &self.queue, accum, *w as u64 * *h as u64 * 16)?;
        Ok(Cow::Owned(bytemuck::pod_collect_to_vec(&bytes)))
    }

    /// The current hierarchy (for CPU cross-checks).
    fn bvh(&self) -> Option<&SceneBvh> {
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
