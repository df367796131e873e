//! GPU path tracer: white furnace, determinism, agreement with the CPU reference tracer,
//! and a stored low-resolution reference image.

use bubble_render::gpu::GpuContext;
use bubble_render::tracer::cpu::{render_reference, GreyFilm, UniformEnv};
use bubble_render::tracer::{
    BubbleMesh, Camera, EnvBinding, FilmBinding, FilmModel, GroundPlane, HdrImage, Material,
    PropMesh, RenderSettings, Renderer, SceneGeometry,
};
use glam::Vec3;

fn sphere(subdiv: u32, centre: Vec3, radius: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let s = bubble_render::bubble_sim::shapes::icosphere(subdiv);
    (
        s.positions
            .iter()
            .map(|p| centre + p.as_vec3() * radius)
            .collect(),
        s.triangles,
    )
}

fn bubble_scene() -> SceneGeometry {
    let (positions, triangles) = sphere(3, Vec3::ZERO, 1.0);
    SceneGeometry {
        bubbles: vec![BubbleMesh {
            positions,
            triangles,
            thickness_nm: vec![400.0],
            ..Default::default()
        }],
        ..Default::default()
    }
}

/// A bubble, a diffuse ball, a glossy ground: exercises every code path.
fn mixed_scene() -> SceneGeometry {
    let mut s = bubble_scene();
    let (positions, triangles) = sphere(2, Vec3::new(1.4, -0.4, -0.8), 0.6);
    s.props.push(PropMesh {
        positions,
        triangles,
        material: Material::Diffuse {
            albedo: Vec3::new(0.7, 0.3, 0.2),
        },
    });
    s.ground = Some(GroundPlane {
        height: -1.0,
        material: Material::Ggx {
            albedo: Vec3::new(0.5, 0.5, 0.6),
            roughness: 0.4,
            metallic: 0.0,
        },
    });
    s
}

fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.3, 3.2),
        target: Vec3::new(0.0, -0.1, 0.0),
        fov_y_deg: 50.0,
        ..Default::default()
    }
}

fn settings(w: u32, h: u32, spp: u32) -> RenderSettings {
    RenderSettings {
        width: w,
        height: h,
        spp,
        max_depth: 8,
        film_model: FilmModel::Lut,
        seed: 1,
        split_bounces: 0,
    }
}

const SKY: Vec3 = Vec3::new(0.8, 0.9, 1.0);

fn renderer(ctx: &GpuContext, scene: &SceneGeometry) -> Renderer {
    let mut r = Renderer::new(ctx, EnvBinding::uniform(ctx, SKY), FilmBinding::grey(ctx)).unwrap();
    r.set_geometry(scene).unwrap();
    r
}

/// Channel-wise mean and standard error of the mean over all pixels, relative to `SKY`.
fn furnace_stats(img: &HdrImage) -> ([f64; 3], [f64; 3]) {
    let n = img.pixels.len() as f64;
    let mut mean = [0.0; 3];
    let mut se = [0.0; 3];
    for c in 0..3 {
        let v: Vec<f64> = img.pixels.iter().map(|p| (p[c] / SKY[c]) as f64).collect();
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
        mean[c] = m;
        se[c] = (var / n).sqrt();
    }
    (mean, se)
}

#[test]
fn white_furnace_bubble_renders_the_environment_within_one_percent() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let mut r = renderer(&ctx, &bubble_scene());
    for split in [0, 2] {
        let s = RenderSettings {
            split_bounces: split,
            ..settings(32, 24, 8)
        };
        let (img, stats) = r.render(&camera(), &s).unwrap();
        assert!(stats.rays >= 32 * 24 * 8, "{stats:?}");
        let (mean, _) = furnace_stats(&img);
        for m in mean {
            assert!((m - 1.0).abs() < 0.01, "split {split}: mean {mean:?}");
        }
        let off = img
            .pixels
            .iter()
            .filter(|p| (0..3).any(|c| (p[c] / SKY[c] - 1.0).abs() > 0.01))
            .count();
        // only Russian roulette (compensated, so unbiased) moves single pixels
        assert!(
            off * 20 <= img.pixels.len(),
            "split {split}: {off} pixels off by >1%"
        );
    }
}

#[test]
fn white_furnace_holds_for_the_spectral_model_within_noise() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let mut r = renderer(&ctx, &bubble_scene());
    let s = RenderSettings {
        film_model: FilmModel::Spectral,
        ..settings(32, 24, 32)
    };
    let (img, _) = r.render(&camera(), &s).unwrap();
    let (mean, se) = furnace_stats(&img);
    for c in 0..3 {
        assert!(
            (mean[c] - 1.0).abs() < 4.0 * se[c] + 0.005,
            "channel {c}: mean {} ± {}",
            mean[c],
            se[c]
        );
    }
}

/// A white diffuse ball inside the grey bubble: lit through the film by shadow rays and
/// BSDF samples both, it shows the sky exactly when their MIS weights sum to one (the
/// CPU twin is `white_furnace_holds_for_light_samples_through_a_film`).
#[test]
fn white_furnace_holds_for_light_samples_through_a_film() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let mut scene = bubble_scene();
    let (positions, triangles) = sphere(3, Vec3::ZERO, 0.7);
    scene.props.push(PropMesh {
        positions,
        triangles,
        material: Material::Diffuse { albedo: Vec3::ONE },
    });
    let mut r = renderer(&ctx, &scene);
    let s = RenderSettings {
        max_depth: 24,
        ..settings(32, 32, 32)
    };
    let (img, _) = r.render(&camera(), &s).unwrap();
    let cpu = render_reference(&scene, &camera(), &s, &UniformEnv(SKY), &GreyFilm).unwrap();
    for (name, img) in [("gpu", &img), ("cpu", &cpu)] {
        let mut sum = [0.0f64; 3];
        for y in 12..20 {
            for x in 12..20 {
                for (c, v) in sum.iter_mut().enumerate() {
                    *v += (img.pixels[y * 32 + x][c] / SKY[c]) as f64 / 64.0;
                }
            }
        }
        for m in sum {
            assert!((m - 1.0).abs() < 0.01, "{name}: ball {sum:?} of the sky");
        }
    }
    let worst = worst_block_difference(&img, &cpu);
    assert!(worst < 0.01, "worst block differs by {worst}");
}

#[test]
fn same_seed_gives_identical_bytes_and_a_new_seed_changes_them() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let scene = mixed_scene();
    let mut r = renderer(&ctx, &scene);
    let s = settings(24, 16, 4);
    let (a, _) = r.render(&camera(), &s).unwrap();
    let (b, _) = r.render(&camera(), &s).unwrap();
    assert_eq!(
        bytemuck_bytes(&a.pixels),
        bytemuck_bytes(&b.pixels),
        "same seed, different image"
    );
    // progressive accumulation in two steps draws the same samples as one render
    r.reset();
    r.accumulate(&camera(), &s, 1).unwrap();
    assert_eq!(r.accumulate(&camera(), &s, 3).unwrap(), 4);
    let c = r.read_image().unwrap();
    let max_diff = a
        .pixels
        .iter()
        .zip(&c.pixels)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(max_diff < 1e-5, "progressive differs by {max_diff}");
    let (d, _) = r
        .render(&camera(), &RenderSettings { seed: 2, ..s })
        .unwrap();
    assert_ne!(bytemuck_bytes(&a.pixels), bytemuck_bytes(&d.pixels));
}

fn bytemuck_bytes(p: &[[f32; 4]]) -> Vec<u32> {
    p.iter().flat_map(|q| q.map(f32::to_bits)).collect()
}

/// Mean over blocks of `b`×`b` pixels, channel-summed: compares images at a scale where
/// per-pixel path divergence (last-bit float differences) averages out.
fn blocks(img: &HdrImage, b: u32) -> Vec<f32> {
    let (bw, bh) = (img.width as u32 / b, img.height as u32 / b);
    let mut out = vec![0.0; (bw * bh) as usize];
    for y in 0..bh * b {
        for x in 0..bw * b {
            let p = img.pixels[(y * img.width as u32 + x) as usize];
            out[((y / b) * bw + x / b) as usize] += (p[0] + p[1] + p[2]) / (3 * b * b) as f32;
        }
    }
    out
}

/// Largest relative difference between 4×4 block means of two renders (relative to
/// the reference, floored at 0.05 so dark blocks do not dominate).
fn worst_block_difference(gpu: &HdrImage, cpu: &HdrImage) -> f32 {
    blocks(gpu, 4)
        .iter()
        .zip(&blocks(cpu, 4))
        .map(|(a, b)| (a - b).abs() / b.max(0.05))
        .fold(0.0f32, f32::max)
}

#[test]
fn gpu_image_agrees_with_the_cpu_reference_tracer() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let scene = mixed_scene();
    let mut r = renderer(&ctx, &scene);
    for (film_model, split) in [(FilmModel::Lut, 0), (FilmModel::Spectral, 2)] {
        let s = RenderSettings {
            film_model,
            split_bounces: split,
            ..settings(32, 24, 16)
        };
        let (gpu, _) = r.render(&camera(), &s).unwrap();
        let cpu = render_reference(&scene, &camera(), &s, &UniformEnv(SKY), &GreyFilm).unwrap();
        let worst = worst_block_difference(&gpu, &cpu);
        eprintln!("{film_model:?} split {split}: worst block {worst}");
        assert!(
            worst < 0.01,
            "{film_model:?}: worst block differs by {worst}"
        );
    }
}

#[test]
fn gpu_dielectric_agrees_with_the_cpu_reference_tracer() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    // A water ball (the Plateau borders' material) in front of the bubble and the ground.
    let mut scene = mixed_scene();
    let (positions, triangles) = sphere(3, Vec3::new(-0.9, -0.3, 0.9), 0.45);
    scene.props.push(PropMesh {
        positions,
        triangles,
        material: Material::Dielectric {
            ior: 1.33,
            tint: Vec3::new(0.9, 0.95, 1.0),
        },
    });
    let mut r = renderer(&ctx, &scene);
    let s = RenderSettings {
        max_depth: 12,
        ..settings(32, 24, 32)
    };
    let (gpu, _) = r.render(&camera(), &s).unwrap();
    let cpu = render_reference(&scene, &camera(), &s, &UniformEnv(SKY), &GreyFilm).unwrap();
    let worst = worst_block_difference(&gpu, &cpu);
    eprintln!("dielectric: worst block {worst}");
    assert!(worst < 0.01, "worst block differs by {worst}");
}

const REF_W: u32 = 32;
const REF_H: u32 = 24;
const REF_PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/tracer_mixed_32x24.f32"
);

fn reference_settings() -> RenderSettings {
    settings(REF_W, REF_H, 64)
}

/// Rewrites the stored reference from the CPU tracer:
/// `cargo test -p bubble-render --test tracer_gpu -- --ignored regenerate`.
#[test]
#[ignore]
fn regenerate_reference_image() {
    let img = render_reference(
        &mixed_scene(),
        &camera(),
        &reference_settings(),
        &UniformEnv(SKY),
        &GreyFilm,
    )
    .unwrap();
    let bytes: Vec<u8> = img
        .pixels
        .iter()
        .flat_map(|p| p[..3].iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    std::fs::write(REF_PATH, bytes).unwrap();
}

#[test]
fn low_resolution_image_matches_the_stored_cpu_reference() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let bytes = std::fs::read(REF_PATH).expect("reference image (see regenerate_reference_image)");
    let reference: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(reference.len(), (REF_W * REF_H * 3) as usize);
    let mut r = renderer(&ctx, &mixed_scene());
    let (img, _) = r.render(&camera(), &reference_settings()).unwrap();
    let mut se = 0.0f64;
    let mut norm = 0.0f64;
    for (p, q) in img.pixels.iter().zip(reference.chunks_exact(3)) {
        for k in 0..3 {
            se += ((p[k] - q[k]) as f64).powi(2);
            norm += (q[k] as f64).powi(2);
        }
    }
    let rel_rmse = (se / norm).sqrt();
    eprintln!("relative RMSE {rel_rmse}");
    // Same random streams on both sides: only float round-off separates them (measured
    // 4e-7). A sample the GPU drops shows here: with 64 samples per shader invocation,
    // lavapipe's shared loop budget (see `SAMPLES_PER_INVOCATION` in tracer/gpu.rs) ended
    // busy pixels' invocations after about 53 samples, which made this 1.7%.
    assert!(
        rel_rmse < 1e-3,
        "relative RMSE {rel_rmse} against the stored reference"
    );
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let mut r = renderer(&ctx, &bubble_scene());
    let mut bad = bubble_scene();
    bad.bubbles[0].triangles.push([0, 1, 999_999]);
    let e = r.set_geometry(&bad).unwrap_err().to_string();
    assert!(e.contains("bubble 0") && !e.contains('\n'), "{e}");
    let mut fewer = bubble_scene();
    fewer.bubbles[0].triangles.pop();
    assert!(r.update_positions(&fewer).is_err());
    let cam = Camera {
        target: camera().position,
        ..camera()
    };
    assert!(r.render(&cam, &settings(8, 8, 1)).is_err());
    assert!(r.render(&camera(), &settings(0, 8, 1)).is_err());
}

#[test]
fn update_positions_moves_the_bubble() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let scene = mixed_scene();
    let mut r = renderer(&ctx, &scene);
    let s = settings(24, 16, 4);
    let (still, _) = r.render(&camera(), &s).unwrap();
    let mut moved = scene.clone();
    for p in moved.bubbles[0].positions.iter_mut() {
        *p += Vec3::new(0.3, 0.0, 0.0);
    }
    r.update_positions(&moved).unwrap();
    let (a, _) = r.render(&camera(), &s).unwrap();
    r.set_geometry(&moved).unwrap();
    let (b, _) = r.render(&camera(), &s).unwrap();
    let (ga, gb) = (blocks(&a, 4), blocks(&b, 4));
    let worst = ga
        .iter()
        .zip(&gb)
        .map(|(x, y)| (x - y).abs() / y.max(0.05))
        .fold(0.0f32, f32::max);
    assert!(worst < 0.05, "refit and rebuild images differ by {worst}");
    // The check above catches a refit that does nothing only if moving the bubble changes
    // the picture by more than its tolerance: the still and the refitted image (same
    // random streams, so only the geometry separates them) must differ, and by more
    // than that tolerance.
    assert_ne!(
        bytemuck_bytes(&a.pixels),
        bytemuck_bytes(&still.pixels),
        "update_positions did not move anything"
    );
    let moved_by = blocks(&still, 4)
        .iter()
        .zip(&ga)
        .map(|(x, y)| (x - y).abs() / y.max(0.05))
        .fold(0.0f32, f32::max);
    eprintln!("still vs refitted: worst block {moved_by}");
    // (0.10 on lavapipe: the film is faint against a uniform sky; what shows is the
    // ball and the ground seen through it.)
    assert!(
        moved_by > 0.05,
        "the refitted image differs from the still one by {moved_by}, within the \
         refit/rebuild tolerance"
    );
}

/// A small sky with a bright warm patch, so importance sampling and MIS matter.
fn patchy_env() -> bubble_render::env::Environment {
    let (w, h) = (32, 16);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let sky = Vec3::new(0.3, 0.4, 0.6) * (1.0 - y as f32 / h as f32) + Vec3::splat(0.05);
            if (10..13).contains(&x) && (3..5).contains(&y) {
                Vec3::new(40.0, 30.0, 20.0)
            } else {
                sky
            }
        })
        .collect();
    bubble_render::env::Environment::from_equirect(w, h, texels).unwrap()
}

#[test]
fn gpu_matches_cpu_with_the_environment_and_film_modules() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let env = patchy_env();
    let lut = bubble_render::film::FilmLut::build(1.33, 1.0).unwrap();
    let mut scene = mixed_scene();
    // a thickness field: thin at the top, thick at the bottom
    let b = &mut scene.bubbles[0];
    b.thickness_nm = b.positions.iter().map(|p| 500.0 - 300.0 * p.y).collect();
    let mut r = Renderer::new(
        &ctx,
        EnvBinding::from_environment(&ctx, &env),
        FilmBinding::from_lut(&ctx, &lut),
    )
    .unwrap();
    r.set_geometry(&scene).unwrap();
    for film_model in [FilmModel::Lut, FilmModel::Rgb3] {
        let s = RenderSettings {
            film_model,
            ..settings(32, 24, 16)
        };
        let (gpu, _) = r.render(&camera(), &s).unwrap();
        let cpu = render_reference(&scene, &camera(), &s, &env, &lut).unwrap();
        let worst = worst_block_difference(&gpu, &cpu);
        eprintln!("{film_model:?} with modules: worst block {worst}");
        assert!(
            worst < 0.02,
            "{film_model:?}: worst block differs by {worst}"
        );
    }
}

/// Two bubbles of film index 1.33 and 1.50: the GPU shades each with its own layer of the
/// stacked tables and its own exact optics, as the CPU twin does
/// (`each_bubble_is_shaded_with_its_own_film_ior`, which holds them to the spectral
/// reference), and the two bubbles differ.
#[test]
fn gpu_shades_each_bubble_with_its_own_film_ior() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let env = patchy_env();
    let luts = bubble_render::film::FilmLuts::build(&[1.33, 1.5], 1.0).unwrap();
    let mut scene = mixed_scene();
    let b = &mut scene.bubbles[0];
    b.thickness_nm = b.positions.iter().map(|p| 500.0 - 300.0 * p.y).collect();
    let mut other = scene.bubbles[0].clone();
    for p in other.positions.iter_mut() {
        *p = *p * 0.5 + Vec3::new(-1.2, 0.6, -0.5);
    }
    other.ior = 1.5;
    scene.bubbles.push(other);
    let mut r = Renderer::new(
        &ctx,
        EnvBinding::from_environment(&ctx, &env),
        FilmBinding::from_luts(&ctx, &luts),
    )
    .unwrap();
    r.set_geometry(&scene).unwrap();
    for film_model in [FilmModel::Lut, FilmModel::Rgb3, FilmModel::Spectral] {
        let s = RenderSettings {
            film_model,
            ..settings(32, 24, 16)
        };
        let (gpu, _) = r.render(&camera(), &s).unwrap();
        let cpu = render_reference(&scene, &camera(), &s, &env, &luts).unwrap();
        let worst = worst_block_difference(&gpu, &cpu);
        eprintln!("{film_model:?} two films: worst block {worst}");
        assert!(
            worst < 0.02,
            "{film_model:?}: worst block differs by {worst}"
        );
        // the same scene with every film at 1.33 renders differently
        let one = bubble_render::film::FilmLuts::build(&[1.33], 1.0).unwrap();
        let same = render_reference(&scene, &camera(), &s, &env, &one).unwrap();
        let moved = worst_block_difference(&same, &cpu);
        assert!(
            moved > 0.05,
            "{film_model:?}: the 1.50 film changed nothing ({moved})"
        );
    }
}

/// A small version of issue 16's frame: a bubble with a thickness field from black film
/// to 1 µm under the studio map, every film model, both tracers. The tracer's image (the
/// working space, AP1) has no negative or non-finite pixel, nor has either output space;
/// before the working space was AP1, `lut` and `spectral` had 2–6% negative pixels here.
#[test]
fn no_pixel_is_negative_for_any_film_model_or_backend() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri/studio.exr");
    let env = bubble_render::env::Environment::load_equirect(path).unwrap();
    let lut = bubble_render::film::FilmLut::build(1.33, 1.0).unwrap();
    let mut scene = bubble_scene();
    let b = &mut scene.bubbles[0];
    b.thickness_nm = b
        .positions
        .iter()
        .map(|p| 220.0 + 400.0 * (1.0 + p.y) + 200.0 * (3.0 * p.x).sin())
        .collect();
    let cam = Camera {
        position: Vec3::new(0.0, 0.0, 2.6),
        target: Vec3::ZERO,
        fov_y_deg: 50.0,
        ..Default::default()
    };
    let ctx = GpuContext::for_tests();
    let mut gpu = ctx.as_ref().map(|ctx| {
        let mut r = Renderer::new(
            ctx,
            EnvBinding::from_environment(ctx, &env),
            FilmBinding::from_lut(ctx, &lut),
        )
        .unwrap();
        r.set_geometry(&scene).unwrap();
        r
    });
    let check = |what: &str, img: &HdrImage| {
        use bubble_render::image_out::{to_output, OutputSpace};
        let bad = |img: &HdrImage| {
            img.pixels
                .iter()
                .filter(|p| p[..3].iter().any(|v| !v.is_finite() || *v < 0.0))
                .count()
        };
        assert_eq!(bad(img), 0, "{what}: negative pixels in the working space");
        for space in OutputSpace::ALL {
            assert_eq!(bad(&to_output(img, space)), 0, "{what}: {space}");
        }
        // The bubble is there and coloured (the test cannot pass on a black image).
        let max = img
            .pixels
            .iter()
            .map(|p| p[0].max(p[1]).max(p[2]))
            .fold(0.0, f32::max);
        assert!(max > 0.05, "{what}: max {max}");
    };
    for film_model in FilmModel::ALL {
        let s = RenderSettings {
            film_model,
            max_depth: 12,
            split_bounces: 2,
            ..settings(48, 36, 8)
        };
        let cpu = render_reference(&scene, &cam, &s, &env, &lut).unwrap();
        check(&format!("{film_model:?} cpu"), &cpu);
        if let Some(r) = gpu.as_mut() {
            let (g, _) = r.render(&cam, &s).unwrap();
            check(&format!("{film_model:?} gpu"), &g);
            let worst = worst_block_difference(&g, &cpu);
            eprintln!("{film_model:?}: GPU vs CPU worst block {worst}");
            assert!(
                worst < 0.02,
                "{film_model:?}: GPU and CPU differ by {worst}"
            );
        }
    }
}
