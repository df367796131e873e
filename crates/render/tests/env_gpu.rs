//! environment.wgsl against the CPU environment: a compute shader that includes it evaluates
//! env_radiance / env_pdf / env_sample and must agree with `Environment`.

use bubble_render::env::coords::dir_to_uv;
use bubble_render::env::{Environment, EnvironmentGpu, SkyParams, ENVIRONMENT_WGSL};
use bubble_render::gpu::GpuContext;
use glam::{Vec2, Vec3};
use wgpu::util::DeviceExt;

const STUDIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri/studio.exr");

const KERNEL: &str = r#"
@group(0) @binding(0) var<storage, read> probe: array<vec4f>;
@group(0) @binding(1) var<storage, read_write> result: array<vec4f>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let k = id.x;
    if (k >= arrayLength(&probe) / 2u) { return; }
    let dir = probe[2u * k].xyz;
    let u = probe[2u * k + 1u].xy;
    result[4u * k] = vec4f(env_radiance(dir), env_pdf(dir));
    let s = env_sample(u);
    result[4u * k + 1u] = vec4f(s.dir, s.pdf);
    result[4u * k + 2u] = vec4f(s.radiance, 0.0);
    result[4u * k + 3u] = vec4f(0.0);
}
"#;

#[test]
fn environment_wgsl_validates_with_naga() {
    let module = naga::front::wgsl::parse_str(ENVIRONMENT_WGSL).expect("environment.wgsl parses");
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .expect("environment.wgsl validates");
    for f in ["env_radiance", "env_pdf", "env_sample"] {
        assert!(
            module
                .functions
                .iter()
                .any(|(_, x)| x.name.as_deref() == Some(f)),
            "{f}"
        );
    }
    // With a caller, as the tracer uses it.
    let full = format!("{ENVIRONMENT_WGSL}\n{KERNEL}");
    let module = naga::front::wgsl::parse_str(&full).expect("kernel parses");
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .expect("kernel validates");
}

struct Rng(u64);
impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}

fn run_kernel(ctx: &GpuContext, env: &Environment, probe: &[[f32; 4]]) -> Vec<[f32; 4]> {
    let device = &ctx.device;
    let gpu_env = EnvironmentGpu::upload(ctx, env);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("env test"),
        source: wgpu::ShaderSource::Wgsl(format!("{ENVIRONMENT_WGSL}\n{KERNEL}").into()),
    });
    let bgl0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: None,
        entries: &[0, 1].map(|b| wgpu::BindGroupLayoutEntry {
            binding: b,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: b == 0 },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }),
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &[Some(&bgl0), Some(&gpu_env.bind_group_layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: Some(&layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let probe_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(probe),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (probe.len() * 2 * 16) as u64;
    let out = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let bg0 = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &bgl0,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: probe_buf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: out.as_entire_binding(),
            },
        ],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bg0, &[]);
        pass.set_bind_group(1, &gpu_env.bind_group, &[]);
        pass.dispatch_workgroups((probe.len() as u32 / 2).div_ceil(64), 1, 1);
    }
    ctx.queue.submit([enc.finish()]);
    let data = bubble_render::gpu::read_buffer(device, &ctx.queue, &out, size).expect("read back");
    bytemuck::pod_collect_to_vec(&data)
}

/// Range of the texels (per channel, worst channel) that a bilinear lookup toward `d` blends.
fn footprint_range(env: &Environment, d: Vec3) -> f32 {
    let (s, c) = env.rotation_deg().to_radians().sin_cos();
    let local = Vec3::new(d.x * c - d.z * s, d.y, d.x * s + d.z * c);
    let uv = dir_to_uv(local);
    let (w, h) = (env.width() as i64, env.height() as i64);
    let x0 = (uv.x * w as f32 - 0.5).floor() as i64;
    let y0 = (uv.y * h as f32 - 0.5).floor() as i64;
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let t = env.texels()[((y0 + dy).clamp(0, h - 1) * w + (x0 + dx).rem_euclid(w)) as usize];
        lo = lo.min(t);
        hi = hi.max(t);
    }
    (hi - lo).max_element() * env.intensity()
}

/// GPU and CPU lookups agree to 1e-4 relative, plus what a shift of 2e-3 texel (the WGSL
/// atan2 is allowed to differ from libm's by a few ulps) can change across a sharp edge.
fn same_lookup(env: &Environment, d: Vec3, gpu: Vec3, cpu: Vec3) -> bool {
    (gpu - cpu).abs().max_element()
        <= 1e-4 * cpu.max_element() + 2e-3 * footprint_range(env, d) + 1e-9
}

#[test]
fn gpu_environment_matches_cpu() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let envs = [
        (
            "studio rotated, scaled",
            Environment::load_equirect(STUDIO)
                .unwrap()
                .with_rotation_deg(-63.0)
                .with_intensity(1.7),
        ),
        ("sky", Environment::sky(SkyParams::default()).unwrap()),
        ("uniform", Environment::uniform(Vec3::new(0.3, 0.6, 0.9))),
    ];
    for (name, env) in envs {
        let mut rng = Rng(1);
        let n = 4096;
        let mut probe = Vec::with_capacity(2 * n);
        let mut dirs = Vec::with_capacity(n);
        let mut us = Vec::with_capacity(n);
        for _ in 0..n {
            let z = 1.0 - 2.0 * rng.next_f32();
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = std::f32::consts::TAU * rng.next_f32();
            let d = Vec3::new(r * phi.cos(), z, r * phi.sin());
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            probe.push([d.x, d.y, d.z, 0.0]);
            probe.push([u.x, u.y, 0.0, 0.0]);
            dirs.push(d);
            us.push(u);
        }
        let out = run_kernel(&ctx, &env, &probe);
        let mut pdf_flips = 0;
        for k in 0..n {
            let d = dirs[k];
            let r_gpu = Vec3::from_slice(&out[4 * k][..3]);
            let r_cpu = env.radiance(d);
            assert!(
                same_lookup(&env, d, r_gpu, r_cpu),
                "{name}: radiance {d}: gpu {r_gpu} cpu {r_cpu}"
            );
            let (p_gpu, p_cpu) = (out[4 * k][3], env.pdf(d));
            if (p_gpu - p_cpu).abs() > 1e-4 * p_cpu {
                pdf_flips += 1;
            }

            let s = env.sample(us[k]);
            let s_dir = Vec3::from_slice(&out[4 * k + 1][..3]);
            let s_pdf = out[4 * k + 1][3];
            let s_rad = Vec3::from_slice(&out[4 * k + 2][..3]);
            assert!(
                (s_dir - s.dir).length() < 1e-5,
                "{name}: sample {}: {s_dir} vs {}",
                us[k],
                s.dir
            );
            assert!(
                (s_pdf - s.pdf).abs() <= 1e-4 * s.pdf,
                "{name}: sample pdf {s_pdf} vs {}",
                s.pdf
            );
            let r_at = env.radiance(s_dir);
            assert!(
                same_lookup(&env, s_dir, s_rad, r_at),
                "{name}: sample radiance {s_rad} vs {r_at}"
            );
        }
        // Only directions within rounding of a texel border may pick different pdf texels.
        assert!(
            pdf_flips * 500 <= n,
            "{name}: {pdf_flips} pdf mismatches of {n}"
        );
    }
}
