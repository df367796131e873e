//! The raster preview on the GPU: pipelines for the environment, the scene's opaque props
//! and ground, the film and its wireframe, drawing into any colour target the caller owns,
//! so the window can show it and the tests can read it back.

use super::mesh::{interleave, unique_edges, vertex_normals};
use super::PreviewError;
use crate::colour::spaces::ap1_to_rec709_vec3;
use crate::env::Environment;
use crate::film::{FilmLut, FilmLuts, LUT_MAX_THICKNESS_NM, LUT_MIN_COS};
use crate::gpu::bind::{bind_group, uniform_entry};
use crate::gpu::buffers::empty_buffer;
use crate::tracer::{nearest_film, Camera, GroundPlane, Material, PropMesh};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use wgpu::util::DeviceExt;

/// The WGSL source of the three pipelines.
pub const PREVIEW_WGSL: &str = include_str!("../../../../shaders/preview.wgsl");

/// What the preview draws besides the film itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreviewSettings {
    /// Draw every mesh edge over the film (the window's `m` key).
    pub wireframe: bool,
    /// Exposure in photographic stops: colours are scaled by 2^exposure.
    pub exposure: f32,
}

/// Where the film's Fresnel/LUT reflection is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shading {
    /// Per vertex for meshes of at least [`PER_VERTEX_MIN_VERTICES`] vertices (a
    /// simulated bubble: a few pixels per triangle, where the two look alike), per
    /// pixel for coarse meshes whose triangles would show.
    #[default]
    Auto,
    PerPixel,
    PerVertex,
}

/// Vertex count from which [`Shading::Auto`] shades per vertex (icosphere:4 and finer).
/// On a software rasteriser small triangles are shaded in whole pixel blocks, so per-pixel
/// shading of icosphere:5 at 1280×720 took 157 ms a frame on lavapipe and per-vertex 29 ms
/// (`cargo bench -p bubble-render --bench preview`, loaded 2-core machine); with ≥ 2,000
/// vertices a bubble filling the view has only a few dozen pixels per triangle, where
/// the two look alike.
pub const PER_VERTEX_MIN_VERTICES: usize = 2000;

impl Default for PreviewSettings {
    fn default() -> Self {
        Self {
            wireframe: false,
            exposure: 0.0,
        }
    }
}

/// Matches `struct Globals` in preview.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct Globals {
    pub(crate) view_proj: [[f32; 4]; 4],
    pub(crate) sky_inv_view_proj: [[f32; 4]; 4],
    pub(crate) cam_pos: [f32; 4],
    pub(crate) env: [f32; 4],
    pub(crate) wire: [f32; 4],
    pub(crate) lut: [f32; 4],
    pub(crate) env_up: [f32; 4],
    pub(crate) env_down: [f32; 4],
    pub(crate) ground: [f32; 4],
    pub(crate) ground_albedo: [f32; 4],
}

/// Depth of the opaque props and ground, which the film is tested against (read-only).
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A prop vertex: position, normal, albedo + GGX flag, roughness + metallic (48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct PropVertex {
    position: [f32; 3],
    normal: [f32; 3],
    albedo: [f32; 4],
    params: [f32; 2],
}

/// All props in one vertex and one index buffer, the material in every vertex: one draw.
struct GpuProps {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Albedo + GGX flag, and roughness + metallic, as the shader takes them.
fn material_params(m: &Material) -> ([f32; 4], [f32; 2]) {
    match *m {
        Material::Diffuse { albedo } => (albedo.extend(0.0).into(), [1.0, 0.0]),
        Material::Ggx {
            albedo,
            roughness,
            metallic,
        } => (albedo.extend(1.0).into(), [roughness, metallic]),
        // The raster view has no refraction: a dark, mirror-like glossy surface reads
        // as clear liquid next to the films.
        Material::Dielectric { tint, .. } => ((tint * 0.04).extend(1.0).into(), [0.05, 0.0]),
    }
}

/// A film-table texel (AP1 colour, Y) as the Rec.709 preview reads it.
fn texel_to_rec709(t: [f32; 4]) -> [f32; 4] {
    let c = ap1_to_rec709_vec3(Vec3::new(t[0], t[1], t[2]));
    [c.x, c.y, c.z, t[3]]
}

/// Cosine-weighted mean radiance of `env` about +Y and about −Y (its rotation is about Y,
/// so it does not matter), intensity applied: the irradiance / π of a surface facing up
/// or down. A hemisphere with no weight (a 1×1 image) takes the plain mean.
pub fn hemisphere_means(env: &Environment) -> (Vec3, Vec3) {
    let (w, h) = (env.width(), env.height());
    let texels: Vec<Vec3> = env
        .texels()
        .iter()
        .map(|&t| ap1_to_rec709_vec3(t))
        .collect();
    let (mut up, mut down, mut all) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
    let (mut wu, mut wd) = (0.0f64, 0.0f64);
    for y in 0..h {
        // Row y covers polar angles around θ, measured from +Y.
        let theta = (y as f64 + 0.5) / h as f64 * std::f64::consts::PI;
        let (sin, cos) = theta.sin_cos();
        let weight = sin * cos.abs();
        let row = texels[y * w..(y + 1) * w]
            .iter()
            .fold(Vec3::ZERO, |a, &t| a + t)
            / w as f32;
        all += row * sin as f32;
        if cos > 0.0 {
            up += row * weight as f32;
            wu += weight;
        } else {
            down += row * weight as f32;
            wd += weight;
        }
    }
    let total: f64 = (0..h)
        .map(|y| ((y as f64 + 0.5) / h as f64 * std::f64::consts::PI).sin())
        .sum();
    let mean = if total > 0.0 {
        all / total as f32
    } else {
        Vec3::ZERO
    };
    let pick = |v: Vec3, wt: f64| {
        if wt > 1e-9 {
            v / wt as f32
        } else {
            mean
        }
    };
    let k = env.intensity();
    (pick(up, wu) * k, pick(down, wd) * k)
}

/// The background (environment, props, ground) drawn once into an offscreen texture of the
/// target's format and copied into every frame until the view, the target size, the
/// environment, the props or the exposure change: a plain texture copy when the target
/// allows it (`COPY_DST`, as [`super::create_target`] makes them), else a texel-for-texel
/// blit. With props or a ground it keeps their depth, which the film is tested against.
struct SkyCache {
    key: SkyKey,
    view: wgpu::TextureView,
    group: wgpu::BindGroup,
    depth: Option<wgpu::TextureView>,
}

#[derive(Clone, Copy, PartialEq)]
struct SkyKey {
    size: (u32, u32),
    sky_inv_view_proj: [[f32; 4]; 4],
    /// The full view-projection when there are props or a ground (they move with the
    /// camera, unlike the environment); zero otherwise, so panning keeps the cache.
    solid_view_proj: [[f32; 4]; 4],
    exposure: f32,
}

/// Buffers for one topology. `vertices` (position + normal) is rewritten in place when only
/// the vertices move; everything is reallocated when the topology changes.
struct GpuMesh {
    vertices: wgpu::Buffer,
    thickness: wgpu::Buffer,
    /// Per vertex: its film's table in the stacked LUT and that film's outer/film IOR.
    film: wgpu::Buffer,
    indices: wgpu::Buffer,
    edges: wgpu::Buffer,
    index_count: u32,
    edge_index_count: u32,
    triangles: Vec<[u32; 3]>,
    vertex_count: usize,
}

pub struct PreviewRenderer {
    target_format: wgpu::TextureFormat,
    device: wgpu::Device,
    queue: wgpu::Queue,
    globals: wgpu::Buffer,
    layout: wgpu::BindGroupLayout,
    group: wgpu::BindGroup,
    env_view: wgpu::TextureView,
    lut_r_view: wgpu::TextureView,
    lut_t_view: wgpu::TextureView,
    env_sampler: wgpu::Sampler,
    lut_sampler: wgpu::Sampler,
    /// cos, sin of the rotation and the intensity.
    env_params: [f32; 3],
    /// Columns and rows of each table of the stacked LUT, and how many tables it holds.
    lut_params: [f32; 3],
    /// The film refractive index of each table, and the medium's around the films.
    film_iors: Vec<f32>,
    film_outer: f32,
    /// Each vertex's film index (empty: every vertex takes the first table), which
    /// picks its table: each bubble shows its own film, as the path tracer shades it.
    vertex_ior: Vec<f32>,
    /// Cosine-weighted hemisphere means of the environment, about +Y and −Y.
    env_up: Vec3,
    env_down: Vec3,
    ground: Option<GroundPlane>,
    props: Option<GpuProps>,
    /// Environment into the cache, and the cache into the target.
    sky: wgpu::RenderPipeline,
    sky_blit: wgpu::RenderPipeline,
    cache_layout: wgpu::BindGroupLayout,
    /// Behind a mutex because `render` takes `&self` (the window shares the renderer
    /// with egui's paint code); only the render thread ever locks it.
    sky_cache: std::sync::Mutex<Option<SkyCache>>,
    film: wgpu::RenderPipeline,
    film_lit: wgpu::RenderPipeline,
    wire: wgpu::RenderPipeline,
    /// With props or a ground: the background with depth, the props, and the film and
    /// wireframe tested against that depth.
    sky_ground: wgpu::RenderPipeline,
    prop: wgpu::RenderPipeline,
    film_depth: wgpu::RenderPipeline,
    film_lit_depth: wgpu::RenderPipeline,
    wire_depth: wgpu::RenderPipeline,
    shading: Shading,
    mesh: Option<GpuMesh>,
    /// How many full rebuilds and in-place position updates happened (for tests and stats).
    counters: UploadCounters,
}

/// How the mesh reached the GPU so far: the topology/vertex update flags, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UploadCounters {
    pub rebuilds: u64,
    pub position_updates: u64,
}

fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// An `Rgba16Float` texture from linear RGBA texels, row-major.
fn hdr_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    width: usize,
    height: usize,
    texels: impl Iterator<Item = [f32; 4]>,
) -> wgpu::TextureView {
    // Round to nearest even, as the GPU converts (IEEE 754 binary16).
    let data: Vec<u16> = texels
        .flat_map(|t| t.map(|v| half::f16::from_f32(v).to_bits()))
        .collect();
    let tex = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: width as u32,
                height: height as u32,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&data),
    );
    tex.create_view(&Default::default())
}

impl PreviewRenderer {
    /// Pipelines for colour targets of `target_format`. Starts with a uniform grey
    /// environment and a grey film (R = 0.04, T = 0.96) until `set_environment` / `set_film`.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Result<Self, PreviewError> {
        validate_shader()?;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("preview"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::VERTEX_FRAGMENT),
                texture_entry(1),
                sampler_entry(2),
                texture_entry(3),
                texture_entry(4),
                sampler_entry(5),
            ],
        });
        let globals = empty_buffer(
            device,
            "preview globals",
            std::mem::size_of::<Globals>() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        // Equirect: wraps around in longitude, clamps at the poles (as Environment::radiance).
        let env_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("preview env"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let lut_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("preview film lut"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let grey = |v: f32| std::iter::repeat_n([v, v, v, v], 4);
        let env_view = hdr_texture(device, queue, "preview env", 2, 2, grey(0.5));
        let lut_r_view = hdr_texture(device, queue, "preview lut r", 2, 2, grey(0.04));
        let lut_t_view = hdr_texture(device, queue, "preview lut t", 2, 2, grey(0.96));
        let group = Self::make_group(
            device,
            &layout,
            &globals,
            [&env_view, &lut_r_view, &lut_t_view],
            &env_sampler,
            &lut_sampler,
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("preview.wgsl"),
            source: wgpu::ShaderSource::Wgsl(PREVIEW_WGSL.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("preview"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let cache_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("preview sky cache"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let blit_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("preview sky blit"),
            bind_group_layouts: &[Some(&layout), Some(&cache_layout)],
            immediate_size: 0,
        });
        let pos_normal = wgpu::VertexBufferLayout {
            array_stride: 24,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
        };
        let pos_only = wgpu::VertexBufferLayout {
            array_stride: 24,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        };
        let thickness = wgpu::VertexBufferLayout {
            array_stride: 4,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![2 => Float32],
        };
        let film_of_vertex = wgpu::VertexBufferLayout {
            array_stride: 8,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![3 => Float32x2],
        };
        let make_for = |layout: &wgpu::PipelineLayout,
                        format: wgpu::TextureFormat,
                        label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology: wgpu::PrimitiveTopology,
                        blend: Option<wgpu::BlendState>,
                        depth: Option<(bool, wgpu::CompareFunction)>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: depth.map(|(write, compare)| wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(write),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let make = |label: &str,
                    vs: &str,
                    fs: &str,
                    buffers: &[Option<wgpu::VertexBufferLayout>],
                    topology: wgpu::PrimitiveTopology,
                    blend: Option<wgpu::BlendState>,
                    depth: Option<(bool, wgpu::CompareFunction)>| {
            make_for(
                &pipeline_layout,
                target_format,
                label,
                vs,
                fs,
                buffers,
                topology,
                blend,
                depth,
            )
        };
        // Alpha is left at the background's 1 so the image stays opaque.
        let keep_alpha = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::Zero,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let film_blend = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::SrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: keep_alpha,
        };
        let wire_blend = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::SrcAlpha,
                dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: keep_alpha,
        };
        let sky = make_for(
            &pipeline_layout,
            target_format,
            "preview sky",
            "vs_sky",
            "fs_sky",
            &[],
            wgpu::PrimitiveTopology::TriangleList,
            None,
            None,
        );
        let sky_blit = make_for(
            &blit_layout,
            target_format,
            "preview sky blit",
            "vs_sky",
            "fs_sky_cached",
            &[],
            wgpu::PrimitiveTopology::TriangleList,
            None,
            None,
        );
        // The film and wireframe only test against the props' depth, never write it.
        let test = Some((false, wgpu::CompareFunction::LessEqual));
        let film_buffers = [
            Some(pos_normal.clone()),
            Some(thickness.clone()),
            Some(film_of_vertex.clone()),
        ];
        let film_lit = make(
            "preview film (per vertex)",
            "vs_film_lit",
            "fs_film_lit",
            &film_buffers,
            wgpu::PrimitiveTopology::TriangleList,
            Some(film_blend),
            None,
        );
        let film_lit_depth = make(
            "preview film (per vertex, depth-tested)",
            "vs_film_lit",
            "fs_film_lit",
            &film_buffers,
            wgpu::PrimitiveTopology::TriangleList,
            Some(film_blend),
            test,
        );
        let film = make(
            "preview film",
            "vs_film",
            "fs_film",
            &film_buffers,
            wgpu::PrimitiveTopology::TriangleList,
            Some(film_blend),
            None,
        );
        let film_depth = make(
            "preview film (depth-tested)",
            "vs_film",
            "fs_film",
            &film_buffers,
            wgpu::PrimitiveTopology::TriangleList,
            Some(film_blend),
            test,
        );
        let wire = make(
            "preview wire",
            "vs_wire",
            "fs_wire",
            &[Some(pos_only.clone())],
            wgpu::PrimitiveTopology::LineList,
            Some(wire_blend),
            None,
        );
        let wire_depth = make(
            "preview wire (depth-tested)",
            "vs_wire",
            "fs_wire",
            &[Some(pos_only)],
            wgpu::PrimitiveTopology::LineList,
            Some(wire_blend),
            test,
        );
        let sky_ground = make(
            "preview sky and ground",
            "vs_sky",
            "fs_sky_ground",
            &[],
            wgpu::PrimitiveTopology::TriangleList,
            None,
            Some((true, wgpu::CompareFunction::Always)),
        );
        let prop_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<PropVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![
                0 => Float32x3, 1 => Float32x3, 3 => Float32x4, 4 => Float32x2
            ],
        };
        let prop = make(
            "preview props",
            "vs_prop",
            "fs_prop",
            &[Some(prop_layout)],
            wgpu::PrimitiveTopology::TriangleList,
            None,
            Some((true, wgpu::CompareFunction::Less)),
        );
        Ok(Self {
            target_format,
            device: device.clone(),
            queue: queue.clone(),
            globals,
            layout,
            group,
            env_view,
            lut_r_view,
            lut_t_view,
            env_sampler,
            lut_sampler,
            env_params: [1.0, 0.0, 1.0],
            lut_params: [2.0, 2.0, 1.0],
            film_iors: vec![1.33],
            film_outer: 1.0,
            vertex_ior: Vec::new(),
            env_up: Vec3::splat(0.5),
            env_down: Vec3::splat(0.5),
            ground: None,
            props: None,
            sky,
            sky_blit,
            cache_layout,
            sky_cache: std::sync::Mutex::new(None),
            film,
            film_lit,
            wire,
            sky_ground,
            prop,
            film_depth,
            film_lit_depth,
            wire_depth,
            shading: Shading::Auto,
            mesh: None,
            counters: UploadCounters::default(),
        })
    }

    fn make_group(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        globals: &wgpu::Buffer,
        views: [&wgpu::TextureView; 3],
        env_sampler: &wgpu::Sampler,
        lut_sampler: &wgpu::Sampler,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "preview",
            layout,
            &[
                globals.as_entire_binding(),
                wgpu::BindingResource::TextureView(views[0]),
                wgpu::BindingResource::Sampler(env_sampler),
                wgpu::BindingResource::TextureView(views[1]),
                wgpu::BindingResource::TextureView(views[2]),
                wgpu::BindingResource::Sampler(lut_sampler),
            ],
        )
    }

    fn rebuild_group(&mut self) {
        self.group = Self::make_group(
            &self.device,
            &self.layout,
            &self.globals,
            [&self.env_view, &self.lut_r_view, &self.lut_t_view],
            &self.env_sampler,
            &self.lut_sampler,
        );
    }

    /// Uploads the environment's equirect image (background and reflections).
    pub fn set_environment(&mut self, env: &Environment) {
        self.env_view = hdr_texture(
            &self.device,
            &self.queue,
            "preview env",
            env.width(),
            env.height(),
            // The preview draws in linear Rec.709; the environment is stored in AP1.
            env.texels().iter().map(|&t| {
                let t = ap1_to_rec709_vec3(t);
                [t.x, t.y, t.z, 1.0]
            }),
        );
        let (s, c) = env.rotation_deg().to_radians().sin_cos();
        self.env_params = [c, s, env.intensity()];
        (self.env_up, self.env_down) = hemisphere_means(env);
        self.rebuild_group();
        self.invalidate_sky();
    }

    /// The scene's opaque props (positions already placed in the scene) and its ground
    /// plane, drawn behind and in front of the film with depth; empty and `None` for none.
    /// They are part of the cached background, so they cost a frame only when the view
    /// changes.
    pub fn set_props(
        &mut self,
        props: &[PropMesh],
        ground: Option<GroundPlane>,
    ) -> Result<(), PreviewError> {
        let mut vertices: Vec<PropVertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        for (k, p) in props.iter().enumerate() {
            let bad = |problem: String| PreviewError::Prop { prop: k, problem };
            if let Some(i) = p.positions.iter().position(|v| !v.is_finite()) {
                return Err(bad(format!("vertex {i} is not finite")));
            }
            let n = p.positions.len();
            if let Some((t, tri)) = p
                .triangles
                .iter()
                .enumerate()
                .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
            {
                return Err(bad(format!(
                    "triangle {t} uses vertex {} but the mesh has {n} vertices",
                    tri.iter().copied().max().unwrap_or(0)
                )));
            }
            let base = u32::try_from(vertices.len())
                .ok()
                .filter(|b| b.checked_add(n as u32).is_some())
                .ok_or_else(|| bad("too many vertices".into()))?;
            let (albedo, params) = material_params(&p.material);
            let normals = vertex_normals(&p.positions, &p.triangles);
            vertices.extend(p.positions.iter().zip(&normals).map(|(q, nn)| PropVertex {
                position: q.to_array(),
                normal: nn.to_array(),
                albedo,
                params,
            }));
            indices.extend(p.triangles.iter().flatten().map(|&i| base + i));
        }
        if let Some(gp) = &ground {
            if !gp.height.is_finite() {
                return Err(PreviewError::Prop {
                    prop: props.len(),
                    problem: format!("the ground height {} is not finite", gp.height),
                });
            }
        }
        self.props = (!indices.is_empty()).then(|| {
            let make = |label, bytes: &[u8], usage| {
                self.device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents: bytes,
                        usage,
                    })
            };
            GpuProps {
                vertices: make(
                    "preview prop vertices",
                    bytemuck::cast_slice(&vertices),
                    wgpu::BufferUsages::VERTEX,
                ),
                indices: make(
                    "preview prop indices",
                    bytemuck::cast_slice(&indices),
                    wgpu::BufferUsages::INDEX,
                ),
                index_count: indices.len() as u32,
            }
        });
        self.ground = ground;
        self.invalidate_sky();
        Ok(())
    }

    /// Whether anything opaque (props, a ground) is drawn, and the film depth-tested.
    fn has_solids(&self) -> bool {
        self.props.is_some() || self.ground.is_some()
    }

    /// Uploads the film colour table (reflected and transmitted colour per cos θ and path
    /// thickness) that every film shows.
    pub fn set_film(&mut self, lut: &FilmLut) {
        self.set_films(&FilmLuts::from(lut.clone()));
    }

    /// Uploads one colour table per film, stacked by rows as the path tracer stacks
    /// them; each vertex shows the table nearest its film index
    /// ([`Self::set_vertex_film_ior`]), so a scene of several liquids previews each
    /// bubble in its own colours.
    pub fn set_films(&mut self, luts: &FilmLuts) {
        let tables = luts.luts();
        let (w, h) = tables[0].dims();
        let stacked = |texels: fn(&FilmLut) -> &[[f32; 4]]| {
            tables
                .iter()
                .flat_map(move |l| texels(l).iter().map(|&t| texel_to_rec709(t)))
        };
        let rows = h * tables.len();
        self.lut_r_view = hdr_texture(
            &self.device,
            &self.queue,
            "preview lut r",
            w,
            rows,
            stacked(FilmLut::reflect_texels),
        );
        self.lut_t_view = hdr_texture(
            &self.device,
            &self.queue,
            "preview lut t",
            w,
            rows,
            stacked(FilmLut::transmit_texels),
        );
        self.lut_params = [w as f32, h as f32, tables.len() as f32];
        self.film_iors = luts.film_iors();
        self.film_outer = tables[0].stack().outer_ior as f32;
        self.rebuild_group();
        self.write_films();
    }

    /// Each vertex's film refractive index, which picks its colour table: one per
    /// vertex, or none for the first table everywhere. Kept across position updates;
    /// a new mesh of another vertex count drops it.
    pub fn set_vertex_film_ior(&mut self, ior: &[f32]) -> Result<(), PreviewError> {
        let n = self.mesh.as_ref().map_or(ior.len(), |m| m.vertex_count);
        if !(ior.is_empty() || ior.len() == n) {
            return Err(PreviewError::FilmCount {
                expected: n,
                got: ior.len(),
            });
        }
        self.vertex_ior = ior.to_vec();
        self.write_films();
        Ok(())
    }

    /// Per vertex: its table in the stack and that film's outer/film IOR (for the angle
    /// inside the film), as the film shaders read them.
    fn film_attributes(&self, n: usize) -> Vec<[f32; 2]> {
        (0..n)
            .map(|v| {
                let layer = self
                    .vertex_ior
                    .get(v)
                    .map_or(0, |&ior| nearest_film(&self.film_iors, ior) as usize);
                [layer as f32, self.film_outer / self.film_iors[layer]]
            })
            .collect()
    }

    fn write_films(&mut self) {
        if let Some(m) = &self.mesh {
            let a = self.film_attributes(m.vertex_count);
            if !a.is_empty() {
                self.queue
                    .write_buffer(&m.film, 0, bytemuck::cast_slice(&a));
            }
        }
    }

    /// A new topology: all buffers are rebuilt. `thickness_nm` has one value per vertex, or
    /// a single value for the whole film.
    pub fn set_mesh(
        &mut self,
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        thickness_nm: &[f32],
    ) -> Result<(), PreviewError> {
        check_positions(positions)?;
        let n = positions.len();
        if let Some((k, t)) = triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(PreviewError::BadIndex {
                triangle: k,
                index: t.iter().copied().max().unwrap_or(0),
                vertices: n,
            });
        }
        let thickness = expand_thickness(thickness_nm, n)?;
        if self.vertex_ior.len() != n {
            self.vertex_ior.clear();
        }
        let films = self.film_attributes(n);
        let normals = vertex_normals(positions, triangles);
        let verts = interleave(positions, &normals);
        let edges = unique_edges(triangles);
        // wgpu rejects zero-sized vertex/index buffers; an empty mesh draws nothing anyway.
        let dummy_v = [[0f32; 6]];
        let dummy_i = [0u32; 3];
        let make = |label, bytes: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytes,
                    usage,
                })
        };
        let vb = wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST;
        let ib = wgpu::BufferUsages::INDEX;
        let vertices = if verts.is_empty() {
            make("preview vertices", bytemuck::cast_slice(&dummy_v), vb)
        } else {
            make("preview vertices", bytemuck::cast_slice(&verts), vb)
        };
        let thickness = if thickness.is_empty() {
            make("preview thickness", bytemuck::cast_slice(&[0f32]), vb)
        } else {
            make("preview thickness", bytemuck::cast_slice(&thickness), vb)
        };
        let film = if films.is_empty() {
            make("preview films", bytemuck::cast_slice(&[[0f32; 2]]), vb)
        } else {
            make("preview films", bytemuck::cast_slice(&films), vb)
        };
        let indices = if triangles.is_empty() {
            make("preview indices", bytemuck::cast_slice(&dummy_i), ib)
        } else {
            make("preview indices", bytemuck::cast_slice(triangles), ib)
        };
        let edge_buf = if edges.is_empty() {
            make("preview edges", bytemuck::cast_slice(&dummy_i[..2]), ib)
        } else {
            make("preview edges", bytemuck::cast_slice(&edges), ib)
        };
        self.mesh = Some(GpuMesh {
            vertices,
            thickness,
            film,
            indices,
            edges: edge_buf,
            index_count: (triangles.len() * 3) as u32,
            edge_index_count: (edges.len() * 2) as u32,
            triangles: triangles.to_vec(),
            vertex_count: n,
        });
        self.counters.rebuilds += 1;
        Ok(())
    }

    /// Same topology, moved vertices: rewrites positions and normals in place.
    pub fn update_positions(&mut self, positions: &[Vec3]) -> Result<(), PreviewError> {
        check_positions(positions)?;
        let mesh = self.mesh.as_ref().ok_or(PreviewError::NoMesh)?;
        if positions.len() != mesh.vertex_count {
            return Err(PreviewError::VertexCount {
                expected: mesh.vertex_count,
                got: positions.len(),
            });
        }
        if positions.is_empty() {
            return Ok(());
        }
        let normals = vertex_normals(positions, &mesh.triangles);
        let verts = interleave(positions, &normals);
        self.queue
            .write_buffer(&mesh.vertices, 0, bytemuck::cast_slice(&verts));
        self.counters.position_updates += 1;
        Ok(())
    }

    /// New film thickness (per vertex, or one value) on the current topology.
    pub fn update_thickness(&mut self, thickness_nm: &[f32]) -> Result<(), PreviewError> {
        let mesh = self.mesh.as_ref().ok_or(PreviewError::NoMesh)?;
        let t = expand_thickness(thickness_nm, mesh.vertex_count)?;
        if !t.is_empty() {
            self.queue
                .write_buffer(&mesh.thickness, 0, bytemuck::cast_slice(&t));
        }
        Ok(())
    }

    /// Chooses per-pixel or per-vertex film shading (default [`Shading::Auto`]).
    pub fn set_shading(&mut self, shading: Shading) {
        self.shading = shading;
    }

    /// Whether the current mesh is shaded per vertex.
    pub fn shades_per_vertex(&self) -> bool {
        match self.shading {
            Shading::PerPixel => false,
            Shading::PerVertex => true,
            Shading::Auto => self
                .mesh
                .as_ref()
                .is_some_and(|m| m.vertex_count >= PER_VERTEX_MIN_VERTICES),
        }
    }

    fn invalidate_sky(&mut self) {
        *self.sky_cache.get_mut().unwrap_or_else(|e| e.into_inner()) = None;
    }

    /// Redraws the background into the cache when the view behind it changed.
    fn refresh_sky(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        cache: &mut Option<SkyCache>,
        key: SkyKey,
    ) {
        let solids = self.has_solids();
        if cache
            .as_ref()
            .is_some_and(|c| c.key == key && c.depth.is_some() == solids)
        {
            return;
        }
        let extent = wgpu::Extent3d {
            width: key.size.0,
            height: key.size.1,
            depth_or_array_layers: 1,
        };
        let c = match cache.take() {
            Some(c) if c.key.size == key.size && c.depth.is_some() == solids => {
                SkyCache { key, ..c }
            }
            _ => {
                let tex = self.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("preview sky cache"),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: self.target_format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING
                        | wgpu::TextureUsages::COPY_SRC,
                    view_formats: &[],
                });
                let view = tex.create_view(&Default::default());
                let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("preview sky cache"),
                    layout: &self.cache_layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&view),
                    }],
                });
                let depth = solids.then(|| {
                    self.device
                        .create_texture(&wgpu::TextureDescriptor {
                            label: Some("preview depth"),
                            size: extent,
                            mip_level_count: 1,
                            sample_count: 1,
                            dimension: wgpu::TextureDimension::D2,
                            format: DEPTH_FORMAT,
                            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                            view_formats: &[],
                        })
                        .create_view(&Default::default())
                });
                SkyCache {
                    key,
                    view,
                    group,
                    depth,
                }
            }
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("preview sky"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &c.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: c.depth.as_ref().map(|view| {
                wgpu::RenderPassDepthStencilAttachment {
                    view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.group, &[]);
        if solids {
            pass.set_pipeline(&self.sky_ground);
            pass.draw(0..3, 0..1);
            if let Some(p) = &self.props {
                pass.set_pipeline(&self.prop);
                pass.set_vertex_buffer(0, p.vertices.slice(..));
                pass.set_index_buffer(p.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..p.index_count, 0, 0..1);
            }
        } else {
            pass.set_pipeline(&self.sky);
            pass.draw(0..3, 0..1);
        }
        drop(pass);
        *cache = Some(c);
    }

    /// Vertices and triangles currently on the GPU.
    pub fn mesh_size(&self) -> (usize, usize) {
        self.mesh
            .as_ref()
            .map_or((0, 0), |m| (m.vertex_count, m.triangles.len()))
    }

    pub fn counters(&self) -> UploadCounters {
        self.counters
    }

    /// Records the frame into `encoder`: the environment with the props and ground, then
    /// the film, then the optional wireframe, into `target` (of the format given to `new`,
    /// `width`×`height`).
    pub fn render(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        (width, height): (u32, u32),
        camera: &Camera,
        settings: &PreviewSettings,
    ) -> Result<(), PreviewError> {
        let globals = self.globals_for(camera, (width, height), settings)?;
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let mut cache = self.sky_cache.lock().unwrap_or_else(|e| e.into_inner());
        let key = SkyKey {
            size: (width, height),
            sky_inv_view_proj: globals.sky_inv_view_proj,
            solid_view_proj: if self.has_solids() {
                globals.view_proj
            } else {
                [[0.0; 4]; 4]
            },
            exposure: globals.cam_pos[3],
        };
        self.refresh_sky(encoder, &mut cache, key);
        let sky = cache.as_ref().expect("refresh_sky fills the cache");
        let tex = target.texture();
        // A memcpy on a software rasteriser, where the blit costs ~8 ms at 1280×720.
        let copy = tex.usage().contains(wgpu::TextureUsages::COPY_DST)
            && tex.format() == self.target_format
            && (tex.width(), tex.height()) == (width, height)
            && tex.mip_level_count() == 1
            && tex.depth_or_array_layers() == 1;
        let colour = |load| {
            [Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load,
                    store: wgpu::StoreOp::Store,
                },
            })]
        };
        if copy {
            encoder.copy_texture_to_texture(
                sky.view.texture().as_image_copy(),
                tex.as_image_copy(),
                tex.size(),
            );
        } else {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("preview sky blit"),
                color_attachments: &colour(wgpu::LoadOp::Clear(wgpu::Color::BLACK)),
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.group, &[]);
            pass.set_bind_group(1, &sky.group, &[]);
            pass.set_pipeline(&self.sky_blit);
            pass.draw(0..3, 0..1);
        }
        let Some(m) = &self.mesh else {
            return Ok(());
        };
        // The props' depth, read-only: the film behind a prop is hidden, in front blends over.
        let depth = sky
            .depth
            .as_ref()
            .map(|view| wgpu::RenderPassDepthStencilAttachment {
                view,
                depth_ops: None,
                stencil_ops: None,
            });
        let tested = depth.is_some();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("preview film"),
            color_attachments: &colour(wgpu::LoadOp::Load),
            depth_stencil_attachment: depth,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.group, &[]);
        if m.index_count > 0 {
            pass.set_pipeline(match (self.shades_per_vertex(), tested) {
                (true, false) => &self.film_lit,
                (true, true) => &self.film_lit_depth,
                (false, false) => &self.film,
                (false, true) => &self.film_depth,
            });
            pass.set_vertex_buffer(0, m.vertices.slice(..));
            pass.set_vertex_buffer(1, m.thickness.slice(..));
            pass.set_vertex_buffer(2, m.film.slice(..));
            pass.set_index_buffer(m.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..m.index_count, 0, 0..1);
        }
        if settings.wireframe && m.edge_index_count > 0 {
            pass.set_pipeline(if tested { &self.wire_depth } else { &self.wire });
            pass.set_vertex_buffer(0, m.vertices.slice(..));
            pass.set_index_buffer(m.edges.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..m.edge_index_count, 0, 0..1);
        }
        Ok(())
    }

    fn globals_for(
        &self,
        camera: &Camera,
        (width, height): (u32, u32),
        settings: &PreviewSettings,
    ) -> Result<Globals, PreviewError> {
        if width == 0 || height == 0 {
            return Err(PreviewError::EmptyTarget);
        }
        camera
            .frame(width, height)
            .map_err(|e| PreviewError::BadCamera(e.to_string()))?;
        let (view_proj, sky_inv) = view_matrices(camera, width as f32 / height as f32);
        let scale = 2f32.powf(settings.exposure);
        Ok(Globals {
            view_proj: view_proj.to_cols_array_2d(),
            sky_inv_view_proj: sky_inv.to_cols_array_2d(),
            cam_pos: camera.position.extend(scale).into(),
            env: [
                self.env_params[0],
                self.env_params[1],
                self.env_params[2],
                LUT_MIN_COS.ln() as f32,
            ],
            wire: Vec4::new(0.85, 0.9, 1.0, 0.55).into(),
            lut: [
                self.lut_params[0],
                self.lut_params[1],
                LUT_MAX_THICKNESS_NM as f32,
                self.lut_params[2],
            ],
            env_up: self.env_up.extend(0.0).into(),
            env_down: self.env_down.extend(0.0).into(),
            ground: match &self.ground {
                Some(gp) => {
                    let (_, [rough, metal]) = material_params(&gp.material);
                    [gp.height, 1.0, rough, metal]
                }
                None => [0.0; 4],
            },
            ground_albedo: self
                .ground
                .as_ref()
                .map_or([0.0; 4], |gp| material_params(&gp.material).0),
        })
    }
}

/// Projection × view for the film, and the inverse of projection × (view without its
/// translation) for the background: with `v(0..3, 3) = 0` the environment stays put as the
/// camera moves (the usual skybox trick).
pub fn view_matrices(camera: &Camera, aspect: f32) -> (Mat4, Mat4) {
    let view = glam::camera::rh::view::look_at_mat4(camera.position, camera.target, camera.up);
    let dist = (camera.target - camera.position).length().max(1e-6);
    // wgpu's clip space is DirectX's: z in [0, 1], y up.
    let proj = glam::camera::rh::proj::directx::perspective(
        camera.fov_y_deg.to_radians(),
        aspect,
        dist * 1e-3,
        dist * 1e3,
    );
    let mut rot = view;
    rot.w_axis = Vec4::W;
    (proj * view, (proj * rot).inverse())
}

fn check_positions(positions: &[Vec3]) -> Result<(), PreviewError> {
    match positions.iter().position(|p| !p.is_finite()) {
        Some(i) => Err(PreviewError::NonFinite { vertex: i }),
        None => Ok(()),
    }
}

fn expand_thickness(t: &[f32], n: usize) -> Result<Vec<f32>, PreviewError> {
    match t.len() {
        1 => Ok(vec![t[0]; n]),
        len if len == n => Ok(t.to_vec()),
        len => Err(PreviewError::ThicknessCount {
            expected: n,
            got: len,
        }),
    }
}

fn validate_shader() -> Result<(), PreviewError> {
    let err = |m: String| PreviewError::Shader(m.replace('\n', " "));
    let module = naga::front::wgsl::parse_str(PREVIEW_WGSL)
        .map_err(|e| err(e.emit_to_string(PREVIEW_WGSL)))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| err(e.emit_to_string(PREVIEW_WGSL)))?;
    Ok(())
}
