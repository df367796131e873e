//! The environment and film as the WGSL tracer binds them: each a piece of WGSL that
//! provides the functions `shaders/pathtrace.wgsl` calls, and the bind group it reads.

use super::shaders;
use crate::env::{Environment, EnvironmentGpu, ENVIRONMENT_WGSL};
use crate::film::{FilmLut, FilmLuts};
use crate::gpu::bind::{bind_group, layout, uniform_entry};
use crate::gpu::buffers::uniform_buffer;
use crate::gpu::GpuContext;
use glam::Vec3;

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

    /// A uniform sky of the given radiance (white furnace tests).
    pub fn uniform(ctx: &GpuContext, radiance: Vec3) -> Self {
        let d = &ctx.device;
        let layout = layout(
            d,
            "tracer env stub",
            &[uniform_entry(0, wgpu::ShaderStages::COMPUTE)],
        );
        let buf = uniform_buffer(
            d,
            "tracer env stub",
            bytemuck::cast_slice(&[radiance.x, radiance.y, radiance.z, 0.0]),
        );
        let group = bind_group(d, "tracer env stub", &layout, &[buf.as_entire_binding()]);
        EnvBinding {
            wgsl: shaders::ENV_STUB_WGSL.to_string(),
            layout,
            group,
        }
    }
}

/// The WGSL and bind group that provide `film_rt_lut_layer`, `film_rt_rgb3` and
/// `film_rt_spectral` at `@group(2)`, and each film's (outer, film, inner) refractive
/// indices, which the exact models take as an argument; a film's index in `iors` is its
/// layer of the stacked tables.
pub struct FilmBinding {
    pub wgsl: String,
    pub layout: wgpu::BindGroupLayout,
    pub group: wgpu::BindGroup,
    pub iors: Vec<[f32; 3]>,
}

impl FilmBinding {
    /// The film module's table (`lut`) and exact optics (`rgb3`, `spectral`) for `lut`'s
    /// refractive indices: one film for every bubble.
    pub fn from_lut(ctx: &GpuContext, lut: &FilmLut) -> Self {
        Self::from_luts(ctx, &FilmLuts::from(lut.clone()))
    }

    /// One film per table of `luts`: each bubble gets the film nearest its `ior`.
    pub fn from_luts(ctx: &GpuContext, luts: &FilmLuts) -> Self {
        let g = luts.upload_to(ctx);
        FilmBinding {
            wgsl: shaders::film_lut_wgsl(),
            layout: g.bind_group_layout.clone(),
            group: g.bind_group.clone(),
            iors: luts
                .luts()
                .iter()
                .map(|l| {
                    let st = l.stack();
                    [st.outer_ior as f32, st.film_ior as f32, st.inner_ior as f32]
                })
                .collect(),
        }
    }

    /// The film refractive index of each film.
    pub fn film_iors(&self) -> Vec<f32> {
        self.iors.iter().map(|i| i[1]).collect()
    }

    /// A grey `lut` model (R = 0.04, T = 0.96 everywhere, so R + T = 1) and the exact
    /// `rgb3`/`spectral` optics of a film of index 1.33 in air: for tests and furnaces.
    pub fn grey(ctx: &GpuContext) -> Self {
        let layout = layout(&ctx.device, "tracer empty", &[]);
        let group = bind_group(&ctx.device, "tracer empty", &layout, &[]);
        FilmBinding {
            wgsl: shaders::grey_film_wgsl(),
            layout,
            group,
            iors: vec![[1.0, 1.33, 1.0]],
        }
    }
}
