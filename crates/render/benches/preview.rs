//! Raster preview speed on whatever adapter `GpuContext::new` finds (lavapipe here): the
//! issue-6 case, a 20,480-triangle bubble (icosphere:5) at 1280×720, drawn and finished
//! on the GPU (submit + wait), with and without the wireframe, plus the per-step
//! position upload the window makes while the simulation runs, and with a scene's ground
//! and an opaque prop (cached with the background; the film is depth-tested against them),
//! and with the camera orbiting (the background redrawn every frame), at full and at half
//! size (640×360, README's "at half size").
//!
//! `cargo bench -p bubble-render --bench preview`; to compare variants set
//! `PREVIEW_LEVEL=N` (icosphere level, default 5), `PREVIEW_SHADING=pixel|vertex` (default
//! the renderer's automatic choice) and `PREVIEW_FORMAT=unorm|f16` (default the window's
//! `Rgba8UnormSrgb`).

use bubble_render::env::Environment;
use bubble_render::film::FilmLut;
use bubble_render::gpu::GpuContext;
use bubble_render::preview::{create_target, PreviewRenderer, PreviewSettings, Shading};
use bubble_render::tracer::{Camera, GroundPlane, Material, PropMesh};
use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;

const W: u32 = 1280;
const H: u32 = 720;

fn bench(c: &mut Criterion) {
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("preview bench: no GPU adapter ({e}); nothing measured");
            return;
        }
    };
    eprintln!("adapter: {}", ctx.adapter_name());
    let format = match std::env::var("PREVIEW_FORMAT").as_deref() {
        Ok("unorm") => wgpu::TextureFormat::Rgba8Unorm,
        Ok("f16") => wgpu::TextureFormat::Rgba16Float,
        _ => wgpu::TextureFormat::Rgba8UnormSrgb,
    };
    let mut r = PreviewRenderer::new(&ctx.device, &ctx.queue, format).expect("pipelines");
    let mut sky_only = PreviewRenderer::new(&ctx.device, &ctx.queue, format).expect("pipelines");
    let studio = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri/studio.exr");
    if let Ok(env) = Environment::load_equirect(studio) {
        r.set_environment(&env);
        sky_only.set_environment(&env);
    }
    r.set_film(&FilmLut::build(1.33, 1.0).expect("film table"));
    let level = std::env::var("PREVIEW_LEVEL")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let s = bubble_render::bubble_sim::shapes::icosphere(level);
    let mut positions: Vec<Vec3> = s.positions.iter().map(|p| p.as_vec3()).collect();
    let thickness: Vec<f32> = positions.iter().map(|p| 550.0 - 250.0 * p.y).collect();
    r.set_mesh(&positions, &s.triangles, &thickness)
        .expect("mesh");
    match std::env::var("PREVIEW_SHADING").as_deref() {
        Ok("pixel") => r.set_shading(Shading::PerPixel),
        Ok("vertex") => r.set_shading(Shading::PerVertex),
        _ => {}
    }
    let mut with_props = PreviewRenderer::new(&ctx.device, &ctx.queue, format).expect("pipelines");
    if let Ok(env) = Environment::load_equirect(studio) {
        with_props.set_environment(&env);
    }
    with_props.set_film(&FilmLut::build(1.33, 1.0).expect("film table"));
    with_props
        .set_mesh(&positions, &s.triangles, &thickness)
        .expect("mesh");
    let ball = bubble_render::bubble_sim::shapes::icosphere(4);
    let prop = PropMesh {
        positions: ball
            .positions
            .iter()
            .map(|p| p.as_vec3() * 0.5 + Vec3::new(0.6, -0.5, -1.0))
            .collect(),
        triangles: ball.triangles.clone(),
        material: Material::Ggx {
            albedo: Vec3::new(0.8, 0.3, 0.2),
            roughness: 0.4,
            metallic: 0.0,
        },
    };
    let ground = GroundPlane {
        height: -1.0,
        material: Material::Diffuse {
            albedo: Vec3::splat(0.6),
        },
    };
    with_props.set_props(&[prop], Some(ground)).expect("props");
    let target = create_target(&ctx.device, format, W, H);
    let view = target.create_view(&Default::default());
    let camera = Camera {
        position: Vec3::new(0.0, 0.0, 3.2),
        ..Default::default()
    };
    let frame = |r: &PreviewRenderer, settings: &PreviewSettings| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        r.render(&mut enc, &view, (W, H), &camera, settings)
            .expect("render");
        ctx.queue.submit([enc.finish()]);
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
    };
    let mut group = c.benchmark_group("preview");
    group.sample_size(20);
    group.bench_function("environment_only_1280x720", |b| {
        b.iter(|| frame(&sky_only, &PreviewSettings::default()))
    });
    group.bench_function("icosphere5_1280x720", |b| {
        b.iter(|| frame(&r, &PreviewSettings::default()))
    });
    let wire = PreviewSettings {
        wireframe: true,
        ..Default::default()
    };
    group.bench_function("icosphere5_1280x720_wireframe", |b| {
        b.iter(|| frame(&r, &wire))
    });
    group.bench_function("icosphere5_1280x720_props_ground", |b| {
        b.iter(|| frame(&with_props, &PreviewSettings::default()))
    });
    let rest = positions.clone();
    let mut t = 0.0f32;
    group.bench_function("icosphere5_1280x720_moving", |b| {
        b.iter(|| {
            t += 0.01;
            // Breathing about the rest shape (not compounding, which drifts the bubble
            // out of the view and times a different picture).
            let k = 1.0 + 0.01 * t.sin();
            for (p, p0) in positions.iter_mut().zip(&rest) {
                *p = *p0 * k;
            }
            r.update_positions(&positions).expect("upload");
            frame(&r, &PreviewSettings::default())
        })
    });
    // The camera turning every frame, as under the mouse: the background cache is
    // redrawn each time (the environment looked up per pixel).
    // README's "at half size" figure: the window's viewport when the panel and a
    // smaller window leave it 640×360.
    let half_target = create_target(&ctx.device, format, W / 2, H / 2);
    let half_view = half_target.create_view(&Default::default());
    let mut angle = 0.0f32;
    let mut orbiting = |r: &PreviewRenderer, view: &wgpu::TextureView, size: (u32, u32)| {
        angle += 0.01;
        let cam = Camera {
            position: Vec3::new(3.2 * angle.sin(), 0.0, 3.2 * angle.cos()),
            ..Default::default()
        };
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        r.render(&mut enc, view, size, &cam, &PreviewSettings::default())
            .expect("render");
        ctx.queue.submit([enc.finish()]);
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
    };
    group.bench_function("environment_only_1280x720_orbiting", |b| {
        b.iter(|| orbiting(&sky_only, &view, (W, H)))
    });
    group.bench_function("icosphere5_1280x720_orbiting", |b| {
        b.iter(|| orbiting(&r, &view, (W, H)))
    });
    group.bench_function("icosphere5_640x360", |b| {
        b.iter(|| {
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            r.render(
                &mut enc,
                &half_view,
                (W / 2, H / 2),
                &camera,
                &PreviewSettings::default(),
            )
            .expect("render");
            ctx.queue.submit([enc.finish()]);
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .expect("poll");
        })
    });
    group.bench_function("icosphere5_640x360_orbiting", |b| {
        b.iter(|| orbiting(&r, &half_view, (W / 2, H / 2)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
