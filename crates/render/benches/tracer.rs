//! Path tracer speed on whatever adapter `GpuContext::new` finds (lavapipe here):
//! 1. the frame: icosphere:5 bubble in studio.exr, 480×360, 32 spp, max depth 12;
//! 2. seed choice vs split bounces: RMSE against a high-spp reference at equal time;
//! 3. raw traversal: GPU ray queries vs obvhs CPU traversal of the same rays (Mrays/s).
//!
//! `cargo bench -p bubble-render --bench tracer` (set `BUBBLE_BENCH_QUICK=1` for a short run).
//! Without a GPU: `BUBBLE_BENCH_ONLY=cpu` renders the frame on the CPU tracer (in the
//! default `lut` colour model and in the issue's `spectral` one), and
//! `BUBBLE_BENCH_ONLY=cpu-traversal` compares CPU BVH layouts on the traversal rays.

use bubble_render::bvh::SceneBvh;
use bubble_render::env::Environment;
use bubble_render::film::FilmLut;
use bubble_render::gpu::GpuContext;
use bubble_render::tracer::raycast::{GpuRaycaster, QueryRay};
use bubble_render::tracer::{
    BubbleMesh, Camera, CpuRenderer, EnvBinding, FilmBinding, FilmModel, HdrImage, RenderSettings,
    Renderer, SceneGeometry,
};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

fn scene() -> SceneGeometry {
    let s = bubble_render::bubble_sim::shapes::icosphere(5);
    let positions: Vec<Vec3> = s.positions.iter().map(|p| p.as_vec3()).collect();
    // drainage-like field: thin at the top, thick at the bottom
    let thickness_nm = positions.iter().map(|p| 550.0 - 250.0 * p.y).collect();
    SceneGeometry {
        bubbles: vec![BubbleMesh {
            positions,
            triangles: s.triangles,
            thickness_nm,
            ..Default::default()
        }],
        ..Default::default()
    }
}

fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.0, 3.2),
        target: Vec3::ZERO,
        fov_y_deg: 40.0,
        ..Default::default()
    }
}

fn rmse(a: &HdrImage, b: &HdrImage) -> f64 {
    let se: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..3).map(move |k| ((p[k] - q[k]) as f64).powi(2)))
        .sum();
    (se / (3 * a.pixels.len()) as f64).sqrt()
}

fn main() {
    let quick = std::env::var_os("BUBBLE_BENCH_QUICK").is_some();
    let only_cpu = std::env::var("BUBBLE_BENCH_ONLY").unwrap_or_default();
    if only_cpu == "cpu" {
        cpu_frame();
        return;
    }
    if only_cpu == "cpu-traversal" {
        let bvh = SceneBvh::build(&flat_tris(&scene())).expect("bvh");
        cpu_traversal(&bvh, &camera());
        return;
    }
    let ctx = match GpuContext::new() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("tracer bench skipped: {e}");
            return;
        }
    };
    let studio = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri/studio.exr");
    let env = Environment::load_equirect(studio).expect("assets/hdri/studio.exr");
    let lut = FilmLut::build(1.33, 1.0).expect("film LUT");
    let mut r = Renderer::new(
        &ctx,
        EnvBinding::from_environment(&ctx, &env),
        FilmBinding::from_lut(&ctx, &lut),
    )
    .expect("renderer");
    let scene = scene();
    r.set_geometry(&scene).expect("geometry");
    let cam = camera();
    println!("adapter: {}", r.adapter());

    let only = std::env::var("BUBBLE_BENCH_ONLY").unwrap_or_default();
    let run = |name: &str| only.is_empty() || only == name;
    if run("traversal") {
        traversal(&ctx, r.bvh().unwrap(), &cam);
    }
    if !run("frame") && !run("rmse") {
        return;
    }

    // 1. the frame
    let frame = RenderSettings {
        width: 480,
        height: 360,
        spp: 32,
        max_depth: 12,
        ..Default::default()
    };
    r.render(&cam, &RenderSettings { spp: 1, ..frame }).unwrap();
    let splits: &[u32] = if run("frame") { &[0, 1, 2] } else { &[] };
    for &split in splits {
        let s = RenderSettings {
            split_bounces: split,
            ..frame
        };
        let (_, st) = r.render(&cam, &s).unwrap();
        println!(
            "frame 480x360 32spp depth 12 split {split}: {:.2} s, {:.1} Mrays ({:.2} Mrays/s)",
            st.seconds,
            st.rays as f64 / 1e6,
            st.mrays_per_s
        );
    }

    if !run("rmse") {
        return;
    }
    // 2. equal-time RMSE, choice (split 0) vs split 1 and 2
    let small = RenderSettings {
        width: 160,
        height: 120,
        spp: if quick { 256 } else { 2048 },
        max_depth: 12,
        seed: 12345,
        split_bounces: 2,
        ..Default::default()
    };
    let (reference, st) = r.render(&cam, &small).unwrap();
    println!(
        "reference 160x120 {} spp (split 2, other seed): {:.1} s",
        small.spp, st.seconds
    );
    let base_spp = 16;
    let per_spp = |r: &mut Renderer, split: u32| {
        let s = RenderSettings {
            spp: 8,
            seed: 1,
            split_bounces: split,
            ..small
        };
        r.render(&cam, &s).unwrap().1.seconds / 8.0
    };
    let t_choice = per_spp(&mut r, 0);
    for split in [0, 1, 2] {
        let t = per_spp(&mut r, split);
        let spp = ((base_spp as f64 * t_choice / t).round() as u32).max(1);
        let mut errs = Vec::new();
        let mut secs = 0.0;
        for seed in 1..=4 {
            let s = RenderSettings {
                spp,
                seed,
                split_bounces: split,
                ..small
            };
            let (img, st) = r.render(&cam, &s).unwrap();
            secs += st.seconds / 4.0;
            errs.push(rmse(&img, &reference));
        }
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        println!("equal time 160x120 split {split}: {spp} spp in {secs:.3} s, RMSE {mean:.5}");
    }
}

/// The frame on the CPU tracer (rayon over all cores):
/// `BUBBLE_BENCH_ONLY=cpu cargo bench -p bubble-render --bench tracer`.
fn cpu_frame() {
    let studio = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri/studio.exr");
    let env = Environment::load_equirect(studio).expect("assets/hdri/studio.exr");
    let lut = FilmLut::build(1.33, 1.0).expect("film LUT");
    let frame = RenderSettings {
        width: 480,
        height: 360,
        spp: 32,
        max_depth: 12,
        ..Default::default()
    };
    let mut r = CpuRenderer::new(env, lut);
    let t = Instant::now();
    r.set_geometry(&scene()).expect("geometry");
    println!(
        "cpu BVH build (20,480 triangles): {:.1} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let cam = camera();
    let runs = if std::env::var_os("BUBBLE_BENCH_QUICK").is_some() {
        1
    } else {
        3
    };
    // the default colour model, and the (`--film-model spectral`)
    for model in [FilmModel::Lut, FilmModel::Spectral] {
        let frame = RenderSettings {
            film_model: model,
            ..frame
        };
        for _ in 0..runs {
            let cpu0 = process_cpu_seconds();
            let (_, st) = r.render(&cam, &frame).unwrap();
            println!(
                "cpu frame 480x360 32spp depth 12 {model:?} ({}): {:.2} s, {:.1} Mrays ({:.2} Mrays/s), {:.2} CPU-s",
                r.adapter(),
                st.seconds,
                st.rays as f64 / 1e6,
                st.mrays_per_s,
                process_cpu_seconds() - cpu0
            );
        }
    }
}

/// User + system time of this process so far (Linux; 0 elsewhere): on a shared machine
/// the CPU time per frame moves less with other people's load than the wall time.
fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // fields after the parenthesised command name; utime and stime are the 12th and 13th
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|v| v.parse().ok())
        .collect();
    // clock ticks; USER_HZ is 100 on every mainstream Linux configuration
    f.iter().sum::<f64>() / 100.0
}

fn flat_tris(s: &SceneGeometry) -> Vec<[Vec3; 3]> {
    s.bubbles
        .iter()
        .flat_map(|b| {
            b.triangles
                .iter()
                .map(|t| t.map(|i| b.positions[i as usize]))
        })
        .collect()
}

/// The traversal rays of [`traversal`]: camera rays, then rays from inside the bubble.
fn traversal_rays(cam: &Camera) -> Vec<QueryRay> {
    let mut rays = Vec::new();
    let f = (20f32.to_radians()).tan();
    for y in 0..360 {
        for x in 0..480 {
            let sx = (2.0 * (x as f32 + 0.5) / 480.0 - 1.0) * f * 480.0 / 360.0;
            let sy = (1.0 - 2.0 * (y as f32 + 0.5) / 360.0) * f;
            rays.push(QueryRay {
                origin: cam.position,
                dir: Vec3::new(sx, sy, -1.0).normalize(),
                tmin: 0.0,
                tmax: f32::INFINITY,
            });
        }
    }
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    for _ in 0..rays.len() {
        let o = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::X) * 0.999;
        let d = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Y);
        rays.push(QueryRay {
            origin: o,
            dir: d,
            tmin: 1e-4,
            tmax: f32::INFINITY,
        });
    }
    rays
}

/// CPU traversal only, the same rays through three layouts of the same scene: obvhs's
/// BVH2 and CWBVH (its own build, leaves of at most 3) traversals and the CPU tracer's
/// four-wide BVH. Single-threaded, so the
/// figures do not depend on what else the machine runs as much.
fn cpu_traversal(bvh: &SceneBvh, cam: &Camera) {
    use obvhs::ray::{Ray, RayHit};
    let rays = traversal_rays(cam);
    let n = rays.len() as f64 / 1e6;
    let time = |name: &str, f: &dyn Fn(&QueryRay) -> bool| {
        let mut best = f64::INFINITY;
        let mut hits = 0;
        for _ in 0..3 {
            let t = Instant::now();
            hits = rays.iter().filter(|q| f(q)).count();
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("{name}: {:.2} Mrays/s ({hits} hits, 1 thread)", n / best);
    };
    time("obvhs BVH2", &|q| {
        bvh.intersect(q.origin, q.dir, q.tmin, q.tmax).is_some()
    });
    let tris = flat_tris(&scene());
    let otris: Vec<obvhs::triangle::Triangle> = tris
        .iter()
        .map(|t| obvhs::triangle::Triangle {
            v0: t[0].into(),
            v1: t[1].into(),
            v2: t[2].into(),
        })
        .collect();
    let mut params = obvhs::BvhBuildParams::medium_build();
    params.pre_split = false;
    params.max_prims_per_leaf = 3;
    let cw = obvhs::cwbvh::builder::build_cwbvh_from_tris(
        &otris,
        params,
        &mut std::time::Duration::default(),
    );
    let cw_tris: Vec<bubble_render::bvh::GpuTriangle> = cw
        .primitive_indices
        .iter()
        .map(|&i| bubble_render::bvh::GpuTriangle::new(&tris[i as usize]))
        .collect();
    time("obvhs CWBVH", &|q| {
        let ray = Ray::new(q.origin.into(), q.dir.into(), q.tmin, q.tmax);
        let mut hit = RayHit::none();
        cw.ray_traverse(ray, &mut hit, |r, i| {
            cw_tris[i].intersect(r.origin.into(), r.direction.into(), r.tmin, r.tmax)
        })
    });
    let b4 = bubble_render::tracer::cpu_bvh::CpuBvh::from_scene_bvh(bvh);
    time("bubble BVH4", &|q| {
        b4.intersect(q.origin, q.dir, q.tmin, q.tmax).is_some()
    });
    time("bubble BVH4 occlusion", &|q| {
        b4.occluded(q.origin, q.dir, q.tmin, q.tmax)
    });
}

/// 3. traversal only: camera rays and rays from inside the bubble in random directions.
fn traversal(ctx: &GpuContext, bvh: &SceneBvh, cam: &Camera) {
    let rays = traversal_rays(cam);
    let gpu = GpuRaycaster::new(ctx, bvh).unwrap();
    gpu.trace(&rays).unwrap();
    let (_, t_gpu) = gpu.trace(&rays).unwrap();
    let t = Instant::now();
    let hits: usize = rays
        .par_iter()
        .map(|q| bvh.intersect(q.origin, q.dir, q.tmin, q.tmax).is_some() as usize)
        .sum();
    let t_cpu = t.elapsed();
    let n = rays.len() as f64 / 1e6;
    println!(
        "traversal {:.2} M rays ({hits} hits): GPU {:.2} Mrays/s, obvhs CPU ({} threads) {:.2} Mrays/s",
        n,
        n / t_gpu.as_secs_f64(),
        rayon::current_num_threads(),
        n / t_cpu.as_secs_f64()
    );
}
