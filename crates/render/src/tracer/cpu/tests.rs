//! The CPU tracer against itself (threads, batches, refits), against a white furnace, and
//! its fast environment and film reads against the modules they port.

use super::env::{atan2_fast, floor_fast};
use super::film::lut_rgb;
use super::*;
use crate::tracer::rng::Rng;
use crate::tracer::HdrImage;
use crate::tracer::{BubbleMesh, GroundPlane, Material, PropMesh};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

fn sphere(subdiv: u32, centre: Vec3, radius: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let s = crate::bubble_sim::shapes::icosphere(subdiv);
    (
        s.positions
            .iter()
            .map(|p| centre + p.as_vec3() * radius)
            .collect(),
        s.triangles,
    )
}

/// A bubble, a diffuse ball and a glossy ground: every shading path.
fn mixed() -> SceneGeometry {
    let (positions, triangles) = sphere(2, Vec3::ZERO, 1.0);
    let (bp, bt) = sphere(1, Vec3::new(1.4, -0.4, -0.8), 0.6);
    SceneGeometry {
        bubbles: vec![BubbleMesh {
            thickness_nm: positions.iter().map(|p| 500.0 - 300.0 * p.y).collect(),
            positions,
            triangles,
        }],
        props: vec![PropMesh {
            positions: bp,
            triangles: bt,
            material: Material::Diffuse {
                albedo: Vec3::new(0.7, 0.3, 0.2),
            },
        }],
        ground: Some(GroundPlane {
            height: -1.0,
            material: Material::Ggx {
                albedo: Vec3::splat(0.5),
                roughness: 0.4,
                metallic: 0.0,
            },
        }),
    }
}

fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.3, 3.2),
        target: Vec3::new(0.0, -0.1, 0.0),
        fov_y_deg: 50.0,
        ..Default::default()
    }
}

fn settings(spp: u32) -> RenderSettings {
    RenderSettings {
        width: 24,
        height: 16,
        spp,
        max_depth: 8,
        seed: 3,
        ..Default::default()
    }
}

fn bits(img: &HdrImage) -> Vec<u32> {
    img.pixels
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect()
}

fn renderer() -> CpuRenderer<UniformEnv, GreyFilm> {
    let mut r = CpuRenderer::new(UniformEnv(Vec3::new(0.8, 0.9, 1.0)), GreyFilm);
    r.set_geometry(&mixed()).unwrap();
    r
}

#[test]
fn same_seed_same_bytes_on_any_number_of_threads() {
    let s = settings(4);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| renderer().render(&camera(), &s).unwrap().0)
    };
    let one = on(1);
    assert_eq!(bits(&one), bits(&on(3)));
    assert_eq!(
        bits(&one),
        bits(&renderer().render(&camera(), &s).unwrap().0)
    );
    let other = renderer()
        .render(&camera(), &RenderSettings { seed: 4, ..s })
        .unwrap()
        .0;
    assert_ne!(bits(&one), bits(&other));
    // the reference entry point is the same tracer
    let reference = render_reference(
        &mixed(),
        &camera(),
        &s,
        &UniformEnv(Vec3::new(0.8, 0.9, 1.0)),
        &GreyFilm,
    )
    .unwrap();
    assert_eq!(bits(&one), bits(&reference));
}

#[test]
fn progressive_accumulation_draws_the_same_samples_and_counts_rays() {
    let s = settings(4);
    let mut r = renderer();
    let (whole, st) = r.render(&camera(), &s).unwrap();
    assert_eq!(st.spp, 4);
    // at least the camera ray of every sample, and a shadow ray or bounce for many
    assert!(st.rays > 24 * 16 * 4, "{st:?}");
    assert!(st.adapter.starts_with("cpu (rayon, "), "{}", st.adapter);
    r.reset();
    r.accumulate(&camera(), &s, 1).unwrap();
    assert_eq!(r.accumulate(&camera(), &s, 3).unwrap(), 4);
    let steps = r.read_image().unwrap();
    let worst = whole
        .pixels
        .iter()
        .zip(&steps.pixels)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "progressive differs by {worst}");
    // another camera restarts the accumulation
    let moved = Camera {
        position: Vec3::new(0.1, 0.3, 3.2),
        ..camera()
    };
    assert_eq!(r.accumulate(&moved, &s, 2).unwrap(), 2);
}

/// White furnace: a film with R + T = 1 and nothing else in a uniform sky shows the sky
/// everywhere (Russian roulette only adds noise).
#[test]
fn white_furnace_bubble_shows_the_sky() {
    let (positions, triangles) = sphere(3, Vec3::ZERO, 1.0);
    let scene = SceneGeometry {
        bubbles: vec![BubbleMesh {
            positions,
            triangles,
            thickness_nm: vec![400.0],
        }],
        ..Default::default()
    };
    let sky = Vec3::new(0.8, 0.9, 1.0);
    let mut r = CpuRenderer::new(UniformEnv(sky), GreyFilm);
    r.set_geometry(&scene).unwrap();
    for split in [0, 2] {
        let s = RenderSettings {
            split_bounces: split,
            ..settings(8)
        };
        let img = r.render(&camera(), &s).unwrap().0;
        for c in 0..3 {
            let mean = img.pixels.iter().map(|p| p[c] as f64).sum::<f64>()
                / img.pixels.len() as f64
                / sky[c] as f64;
            assert!(
                (mean - 1.0).abs() < 0.01,
                "split {split} channel {c}: {mean}"
            );
        }
    }
}

/// A ball of water (IOR 1.33) alone in a uniform sky.
fn water_ball(tint: Vec3) -> SceneGeometry {
    let (positions, triangles) = sphere(4, Vec3::ZERO, 1.0);
    SceneGeometry {
        props: vec![PropMesh {
            positions,
            triangles,
            material: Material::Dielectric { ior: 1.33, tint },
        }],
        ..Default::default()
    }
}

#[test]
fn white_furnace_clear_dielectric_shows_the_sky() {
    // Nothing absorbs and Fresnel splits energy exactly, so every path ends in the sky
    // with weight 1 (Russian roulette is compensated): the image is the sky.
    let sky = Vec3::new(0.8, 0.9, 1.0);
    let mut r = CpuRenderer::new(UniformEnv(sky), GreyFilm);
    r.set_geometry(&water_ball(Vec3::ONE)).unwrap();
    let s = RenderSettings {
        max_depth: 24,
        ..settings(16)
    };
    let img = r.render(&camera(), &s).unwrap().0;
    for c in 0..3 {
        let mean = img.pixels.iter().map(|p| p[c] as f64).sum::<f64>()
            / img.pixels.len() as f64
            / sky[c] as f64;
        assert!((mean - 1.0).abs() < 0.01, "channel {c}: {mean}");
    }
}

#[test]
fn tinted_dielectric_transmits_by_fresnel_and_its_tint_per_crossing() {
    // Near normal incidence (the centre of the view, ~6° off): R = ((n−1)/(n+1))², and
    // a ray through the ball crosses two surfaces with tint t each, plus one inner
    // bounce: L/L_sky ≈ R + (1−R)² t² + (1−R)² R² t² + …
    let t = 0.5f64;
    let r0 = ((1.33f64 - 1.0) / 2.33).powi(2);
    let expected = r0 + (1.0 - r0).powi(2) * t * t * (1.0 + r0 * r0);
    let mut r = CpuRenderer::new(UniformEnv(Vec3::ONE), GreyFilm);
    r.set_geometry(&water_ball(Vec3::splat(t as f32))).unwrap();
    let s = RenderSettings {
        max_depth: 24,
        ..settings(256)
    };
    let img = r.render(&camera(), &s).unwrap().0;
    let (w, h) = (s.width as usize, s.height as usize);
    let mut sum = 0.0;
    for y in h / 2 - 1..=h / 2 {
        for x in w / 2 - 1..=w / 2 {
            sum += img.pixels[y * w + x][1] as f64;
        }
    }
    let centre = sum / 4.0;
    assert!(
        (centre - expected).abs() < 0.02,
        "centre {centre}, expected {expected}"
    );
}

#[test]
fn refit_renders_what_a_rebuild_renders() {
    let s = settings(2);
    let mut moved = mixed();
    for p in moved.bubbles[0].positions.iter_mut() {
        *p += Vec3::new(0.3, 0.05, 0.0);
    }
    let mut a = renderer();
    a.update_positions(&moved).unwrap();
    let mut b = renderer();
    b.set_geometry(&moved).unwrap();
    let (ia, ib) = (
        a.render(&camera(), &s).unwrap().0,
        b.render(&camera(), &s).unwrap().0,
    );
    // the refitted tree has other boxes but the same triangles: the same hits (up to
    // which of two triangles sharing an edge a ray through it takes)
    let worst = ia
        .pixels
        .iter()
        .zip(&ib.pixels)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "refit and rebuild differ by {worst}");
    let still = renderer().render(&camera(), &s).unwrap().0;
    assert_ne!(
        bits(&ia),
        bits(&still),
        "update_positions did not move anything"
    );
    let mut fewer = moved.clone();
    fewer.bubbles[0].triangles.pop();
    assert!(matches!(
        a.update_positions(&fewer),
        Err(TracerError::TopologyChanged(_))
    ));
}

#[test]
fn bad_input_is_an_error() {
    let mut r = renderer();
    let mut bad = mixed();
    bad.bubbles[0].triangles.push([0, 1, 999_999]);
    let e = r.set_geometry(&bad).unwrap_err().to_string();
    assert!(e.contains("bubble 0") && !e.contains('\n'), "{e}");
    let cam = Camera {
        target: camera().position,
        ..camera()
    };
    assert!(r.render(&cam, &settings(1)).is_err());
    let zero = RenderSettings {
        width: 0,
        ..settings(1)
    };
    assert!(r.render(&camera(), &zero).is_err());
}

/// The f32 table read against the film module's own f64 `lookup` (an independent
/// implementation of the same interpolation), and the rim sum against it exactly.
#[test]
fn film_table_reads_like_the_film_module() {
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    let mut worst = 0.0f32;
    for i in 0..=60 {
        let c = 0.1 + 0.9 * i as f32 / 60.0;
        for j in 0..=97 {
            let d = 25.0 * j as f32;
            let (r, t) = lut_rgb(&lut, c, d);
            let f = lut.lookup(c as f64, d as f64);
            for ch in 0..3 {
                worst = worst
                    .max((r[ch] - f.r[ch] as f32).abs())
                    .max((t[ch] - f.t[ch] as f32).abs());
            }
        }
    }
    assert!(worst < 2e-4, "f32 table read differs by {worst}");
    // the rim: the real-amplitude Airy sum against the film module's complex one
    for c in [0.0, 0.003, 0.05, 0.0999] {
        for d in [0.0, 7.0, 350.0, 1900.0] {
            let (r, t) = lut_rgb(&lut, c, d);
            let f = lut.lookup(c as f64, d as f64);
            for ch in 0..3 {
                assert!(
                    (r[ch] - f.r[ch] as f32).abs() < 1e-6,
                    "R at cos {c}, {d} nm"
                );
                assert!(
                    (t[ch] - f.t[ch] as f32).abs() < 1e-6,
                    "T at cos {c}, {d} nm"
                );
            }
        }
    }
    // a film thinner than air (n < 1: total internal reflection) takes the complex path
    let thin = FilmLut::build(0.8, 1.0).unwrap();
    let (r, _) = lut_rgb(&thin, 0.05, 300.0);
    let f = thin.lookup(0.05, 300.0);
    assert!((r[1] - f.r[1] as f32).abs() < 1e-6);
}

#[test]
fn fast_environment_reads_match_the_environment_module() {
    let (w, h) = (64, 32);
    let texels = (0..w * h)
        .map(|i| Vec3::new((i % 7) as f32, (i % 13) as f32 * 0.5, 1.0 + (i / w) as f32))
        .collect();
    let env = Environment::from_equirect(w, h, texels)
        .unwrap()
        .with_rotation_deg(30.0)
        .with_intensity(1.5);
    let mut rng = Rng::for_sample(1, 2, 3);
    let (mut same_pdf, n) = (0, 20_000);
    for i in 0..n {
        let d = if i < 8 {
            // axes and the seam behind the camera
            [
                Vec3::X,
                -Vec3::X,
                Vec3::Y,
                -Vec3::Y,
                Vec3::Z,
                -Vec3::Z,
                Vec3::new(0.0, 0.5, 1.0),
                Vec3::new(-0.0, -0.5, 1.0),
            ][i]
                .normalize()
        } else {
            let z = 1.0 - 2.0 * rng.next();
            let phi = 2.0 * PI * rng.next();
            let r = (1.0 - z * z).max(0.0).sqrt();
            Vec3::new(r * phi.cos(), z, r * phi.sin())
        };
        let want = env.radiance(d);
        let got = EnvLight::radiance(&env, d);
        assert!(
            (got - want).abs().max_element() <= 1e-4 * want.abs().max_element().max(1.0),
            "{d}: {got} vs {want}"
        );
        same_pdf += (EnvLight::pdf(&env, d) == env.pdf(d)) as usize;
        let (a, b) = (atan2_fast(d.x, -d.z), d.x.atan2(-d.z));
        assert!(
            (a - b).abs() < 1e-6 || ((a - b).abs() - std::f32::consts::TAU).abs() < 1e-5,
            "atan2 {a} vs {b}"
        );
    }
    // a texel's pdf differs only where the direction lies on a texel border
    assert!(same_pdf as f64 > 0.999 * n as f64, "{same_pdf} of {n}");
    let u = Vec2::new(0.3, 0.7);
    let (dir, rad, pdf) = EnvLight::sample(&env, u);
    let s = env.sample(u);
    assert_eq!((dir, pdf), (s.dir, s.pdf));
    assert!((rad - s.radiance).abs().max_element() < 1e-4 * s.radiance.max_element());
    assert_eq!(atan2_fast(0.0, -0.0), 0.0f32.atan2(-0.0));
    assert_eq!(floor_fast(-0.5), -1.0);
    assert_eq!(floor_fast(2.0), 2.0);
}
