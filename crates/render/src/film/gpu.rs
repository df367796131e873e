//! The LUT on the GPU (bind group 2) and small compute harnesses that run the WGSL twin,
//! used by the tests that hold it to the f64 reference and by the benchmarks.

use std::time::{Duration, Instant};

use wgpu::util::DeviceExt;

use super::lut::{FilmLut, LUT_MAX_THICKNESS_NM, LUT_MIN_COS};
use super::lut_set::FilmLuts;
use super::shaders::{film_wgsl, THIN_FILM_WGSL};
use super::FilmError;
use crate::gpu::bind::{bind_group, layout, storage_entry, uniform_entry};
use crate::gpu::buffers::uniform_buffer;
use crate::gpu::{read_buffer, GpuContext};

/// The film's bind group index; the tracer uses 0 and the environment 1.
pub const FILM_BIND_GROUP: u32 = 2;

/// Uniform at `@group(2) @binding(2)`, mirrored by `FilmLutParams` in shaders/film_lut.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FilmLutParams {
    pub outer_ior: f32,
    pub film_ior: f32,
    pub inner_ior: f32,
    /// Path thickness of the last column, nm.
    pub max_path_nm: f32,
    /// cos θ of the first row; below it the shader integrates directly.
    pub min_cos: f32,
    /// ln(min_cos): rows are geometric in cos θ.
    pub ln_min_cos: f32,
    /// Rows of one film's table: the texture stacks one table per film ([`FilmLuts`]).
    pub film_rows: u32,
    pub _pad: f32,
}

/// The uploaded table: bind `bind_group` at group 2 of any pipeline whose layout has
/// `bind_group_layout` there.
pub struct FilmLutGpu {
    pub bind_group_layout: wgpu::BindGroupLayout,
    pub bind_group: wgpu::BindGroup,
    pub reflect: wgpu::Texture,
    pub transmit: wgpu::Texture,
    pub params: wgpu::Buffer,
}

/// Group 2's layout: two rgba32float textures (read with textureLoad, so not filterable and
/// no sampler) and the uniform, visible to compute and fragment stages.
pub fn film_lut_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let tex = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("film lut (group 2)"),
        entries: &[
            tex(0),
            tex(1),
            uniform_entry(
                2,
                wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT,
            ),
        ],
    })
}

impl FilmLut {
    /// The uniform that goes with this table.
    pub fn gpu_params(&self) -> FilmLutParams {
        let s = self.stack();
        FilmLutParams {
            outer_ior: s.outer_ior as f32,
            film_ior: s.film_ior as f32,
            inner_ior: s.inner_ior as f32,
            max_path_nm: LUT_MAX_THICKNESS_NM as f32,
            min_cos: LUT_MIN_COS as f32,
            ln_min_cos: LUT_MIN_COS.ln() as f32,
            film_rows: self.dims().1 as u32,
            _pad: 0.0,
        }
    }

    /// Uploads the table as two rgba32float textures plus the uniform, bound at group 2.
    pub fn upload(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> FilmLutGpu {
        let (w, h) = self.dims();
        upload_tables(
            device,
            queue,
            (w, h),
            self.reflect_texels(),
            self.transmit_texels(),
            &self.gpu_params(),
        )
    }

    /// [`FilmLut::upload`] on a [`GpuContext`].
    pub fn upload_to(&self, ctx: &GpuContext) -> FilmLutGpu {
        self.upload(&ctx.device, &ctx.queue)
    }
}

impl FilmLuts {
    /// Uploads every film's table, stacked by rows into one pair of textures (film `i`'s
    /// rows start at `i · film_rows`), with the first film's uniform.
    pub fn upload_to(&self, ctx: &GpuContext) -> FilmLutGpu {
        let luts = self.luts();
        let (w, h) = luts[0].dims();
        let cat = |f: fn(&FilmLut) -> &[[f32; 4]]| -> Vec<[f32; 4]> {
            luts.iter().flat_map(|l| f(l).iter().copied()).collect()
        };
        upload_tables(
            &ctx.device,
            &ctx.queue,
            (w, h * luts.len()),
            &cat(FilmLut::reflect_texels),
            &cat(FilmLut::transmit_texels),
            &luts[0].gpu_params(),
        )
    }
}

/// Two rgba32float textures of `(w, h)` texels plus the uniform, bound at group 2.
fn upload_tables(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    (w, h): (usize, usize),
    reflect_texels: &[[f32; 4]],
    transmit_texels: &[[f32; 4]],
    params: &FilmLutParams,
) -> FilmLutGpu {
    let make = |label, texels: &[[f32; 4]]| {
        let size = wgpu::Extent3d {
            width: w as u32,
            height: h as u32,
            depth_or_array_layers: 1,
        };
        let tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(16 * w as u32),
                rows_per_image: Some(h as u32),
            },
            size,
        );
        tex
    };
    let reflect = make("film lut reflect", reflect_texels);
    let transmit = make("film lut transmit", transmit_texels);
    let params = uniform_buffer(device, "film lut params", bytemuck::bytes_of(params));
    let bind_group_layout = film_lut_bind_group_layout(device);
    let rv = reflect.create_view(&Default::default());
    let tv = transmit.create_view(&Default::default());
    let bind_group = bind_group(
        device,
        "film lut",
        &bind_group_layout,
        &[
            wgpu::BindingResource::TextureView(&rv),
            wgpu::BindingResource::TextureView(&tv),
            params.as_entire_binding(),
        ],
    );
    FilmLutGpu {
        bind_group_layout,
        bind_group,
        reflect,
        transmit,
        params,
    }
}

/// One evaluation of `film_optics` on the GPU.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OpticsQuery {
    pub outer_ior: f32,
    pub film_ior: f32,
    pub inner_ior: f32,
    pub cos_theta: f32,
    pub thickness_nm: f32,
    pub lambda_nm: f32,
    pub _pad: [f32; 2],
}

/// Results and the wall time of the dispatch (submit to completion, excluding upload and
/// read-back), for the per-sample cost.
pub struct GpuRun<T> {
    pub values: Vec<T>,
    pub dispatch_time: Duration,
}

const OPTICS_KERNEL: &str = r#"
struct Query { outer_ior: f32, film_ior: f32, inner_ior: f32, cos_theta: f32,
               thickness_nm: f32, lambda_nm: f32, pad0: f32, pad1: f32 }
@group(0) @binding(0) var<storage, read> queries: array<Query>;
@group(0) @binding(1) var<storage, read_write> results: array<vec4f>;
@compute @workgroup_size(64)
fn film_test_optics(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x + id.y * 65535u * 64u;
    if i >= arrayLength(&queries) { return; }
    let q = queries[i];
    results[i] = film_optics(FilmIor(q.outer_ior, q.film_ior, q.inner_ior), q.cos_theta, q.thickness_nm, q.lambda_nm);
}
"#;

const LUT_KERNEL: &str = r#"
@group(0) @binding(0) var<storage, read> queries: array<vec2f>;
@group(0) @binding(1) var<storage, read_write> results: array<vec4f>;
@compute @workgroup_size(64)
fn film_test_lut(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x + id.y * 65535u * 64u;
    if i >= arrayLength(&queries) { return; }
    let f = film_rt_lut(queries[i].x, queries[i].y);
    results[2u * i] = vec4f(f.r, 0.0);
    results[2u * i + 1u] = vec4f(f.t, 0.0);
}
"#;

/// `film_optics` (shaders/thin_film.wgsl) for each query: (Rs, Rp, Ts, Tp).
pub fn gpu_film_optics(
    ctx: &GpuContext,
    queries: &[OpticsQuery],
) -> Result<GpuRun<[f32; 4]>, FilmError> {
    let src = format!("{THIN_FILM_WGSL}\n{OPTICS_KERNEL}");
    let (values, dispatch_time) = run_kernel(
        ctx,
        &src,
        "film_test_optics",
        bytemuck::cast_slice(queries),
        queries.len(),
        queries.len(),
        None,
    )?;
    Ok(GpuRun {
        values,
        dispatch_time,
    })
}

/// `film_rt_lut` (shaders/film_lut.wgsl) for each (cos θ, thickness nm): [r, t] as RGB.
pub fn gpu_film_lut(
    ctx: &GpuContext,
    lut: &FilmLutGpu,
    queries: &[[f32; 2]],
) -> Result<GpuRun<[[f32; 3]; 2]>, FilmError> {
    let src = format!("{}\n{LUT_KERNEL}", film_wgsl());
    let (raw, dispatch_time) = run_kernel(
        ctx,
        &src,
        "film_test_lut",
        bytemuck::cast_slice(queries),
        queries.len(),
        2 * queries.len(),
        Some(lut),
    )?;
    let values = raw
        .chunks_exact(2)
        .map(|p: &[[f32; 4]]| [[p[0][0], p[0][1], p[0][2]], [p[1][0], p[1][1], p[1][2]]])
        .collect();
    Ok(GpuRun {
        values,
        dispatch_time,
    })
}

fn run_kernel(
    ctx: &GpuContext,
    src: &str,
    entry: &str,
    input: &[u8],
    count: usize,
    out_vec4s: usize,
    lut: Option<&FilmLutGpu>,
) -> Result<(Vec<[f32; 4]>, Duration), FilmError> {
    let device = &ctx.device;
    if count == 0 {
        return Ok((Vec::new(), Duration::ZERO));
    }
    let gpu_err = |what: &str, e: &dyn std::fmt::Display| FilmError::Gpu(format!("{what}: {e}"));
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(entry),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let io_layout = layout(
        device,
        "film test io",
        &[0u32, 1].map(|b| storage_entry(b, b == 0, wgpu::ShaderStages::COMPUTE)),
    );
    let layouts: Vec<Option<&wgpu::BindGroupLayout>> = match lut {
        Some(l) => vec![Some(&io_layout), None, Some(&l.bind_group_layout)],
        None => vec![Some(&io_layout)],
    };
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("film test"),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    let inbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("film test in"),
        contents: input,
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_size = (out_vec4s * 16) as u64;
    let outbuf = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("film test out"),
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let io = bind_group(
        device,
        "film test io",
        &io_layout,
        &[inbuf.as_entire_binding(), outbuf.as_entire_binding()],
    );
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(gpu_err("shader or pipeline rejected", &e));
    }
    // Wait for uploads so the timing covers only the kernel.
    ctx.queue.submit(std::iter::empty());
    let _ = device.poll(wgpu::PollType::wait_indefinitely());

    let groups = count.div_ceil(64) as u32;
    let (gx, gy) = (groups.min(65535), groups.div_ceil(65535));
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &io, &[]);
        if let Some(l) = lut {
            pass.set_bind_group(FILM_BIND_GROUP, &l.bind_group, &[]);
        }
        pass.dispatch_workgroups(gx, gy, 1);
    }
    let t0 = Instant::now();
    ctx.queue.submit([enc.finish()]);
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| gpu_err("dispatch", &e))?;
    let dispatch_time = t0.elapsed();

    let bytes =
        read_buffer(device, &ctx.queue, &outbuf, out_size).map_err(|e| gpu_err("read-back", &e))?;
    let values: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes);
    Ok((values, dispatch_time))
}
