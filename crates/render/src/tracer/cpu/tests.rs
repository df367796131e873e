//! The CPU tracer against itself (threads, batches, refits), against a white furnace, and
//! its fast environment and film reads against the modules they port.

use super::env::{atan2_fast, floor_fast};
use super::film::lut_rgb;
use super::*;
use crate::tracer::rng::Rng;
use crate::tracer::{BubbleMesh, GroundPlane, Material, PropMesh};
use crate::tracer::{FilmModel, HdrImage};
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
            ..Default::default()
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
            ..Default::default()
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
fn spectral_film_at_three_wavelengths_reads_like_one_at_a_time() {
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    let lambda = Vec3::new(391.5, 524.8, 658.2);
    for i in 0..=40 {
        let c = i as f32 / 40.0;
        for d in [0.0, 3.0, 250.0, 1400.0] {
            let (r, t) = lut.spectral3(0, c, d, lambda);
            for k in 0..3 {
                let (rk, tk) = lut.spectral(0, c, d, lambda[k]);
                assert!(
                    (r[k] - rk).abs() < 1e-6 && (t[k] - tk).abs() < 1e-6,
                    "cos {c} d {d}"
                );
            }
        }
    }
}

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

/// A white diffuse ball inside a grey bubble (R + T = 1) in a uniform sky: every path
/// ends in the sky with weight 1, so the ball shows the sky exactly. Its light arrives
/// by shadow rays through the film and by BSDF samples that cross it: were both
/// counted in full (MIS weights not summing to one) the ball would be brighter than
/// the sky, were the film an occluder to one and not the other, darker.
#[test]
fn white_furnace_holds_for_light_samples_through_a_film() {
    let (bp, bt) = sphere(3, Vec3::ZERO, 1.0);
    let (dp, dt) = sphere(3, Vec3::ZERO, 0.7);
    let scene = SceneGeometry {
        bubbles: vec![BubbleMesh {
            positions: bp,
            triangles: bt,
            thickness_nm: vec![400.0],
            ..Default::default()
        }],
        props: vec![PropMesh {
            positions: dp,
            triangles: dt,
            material: Material::Diffuse { albedo: Vec3::ONE },
        }],
        ground: None,
    };
    let sky = Vec3::new(0.8, 0.9, 1.0);
    let mut r = CpuRenderer::new(UniformEnv(sky), GreyFilm);
    r.set_geometry(&scene).unwrap();
    for split in [0, 2] {
        let s = RenderSettings {
            width: 32,
            height: 32,
            max_depth: 24,
            split_bounces: split,
            ..settings(32)
        };
        let img = r.render(&camera(), &s).unwrap().0;
        // the central 8×8 pixels all see the ball through the film
        let mut sum = Vec3::ZERO.as_dvec3();
        for y in 12..20 {
            for x in 12..20 {
                let p = img.pixels[y * 32 + x];
                sum += Vec3::new(p[0], p[1], p[2]).as_dvec3();
            }
        }
        let mean = sum / 64.0 / sky.as_dvec3();
        for c in 0..3 {
            assert!(
                (mean[c] - 1.0).abs() < 0.01,
                "split {split} channel {c}: {mean}"
            );
        }
    }
}

/// A diffuse ground (albedo a) under an unbounded horizontal grey film (R, T) in a
/// uniform sky L. By symmetry the ground's radiance is uniform: L_g = a (T L + R L_g),
/// so L_g = a T L / (1 − a R), and a camera above the film sees R L + T L_g. The ground
/// is lit only through the film, by shadow rays and BSDF samples both.
#[test]
fn ground_under_a_grey_film_matches_the_closed_form() {
    let big = 1000.0;
    let film = BubbleMesh {
        positions: vec![
            Vec3::new(-big, 1.0, -big),
            Vec3::new(big, 1.0, -big),
            Vec3::new(big, 1.0, big),
            Vec3::new(-big, 1.0, big),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        thickness_nm: vec![400.0],
        ..Default::default()
    };
    let a = 0.5f64;
    let scene = SceneGeometry {
        bubbles: vec![film],
        props: Vec::new(),
        ground: Some(GroundPlane {
            height: 0.0,
            material: Material::Diffuse {
                albedo: Vec3::splat(a as f32),
            },
        }),
    };
    let (rf, tf) = (0.04f64, 0.96f64);
    let ground = a * tf / (1.0 - a * rf);
    let expected = rf + tf * ground;
    let cam = Camera {
        position: Vec3::new(0.0, 3.0, 1.0),
        target: Vec3::ZERO,
        fov_y_deg: 30.0,
        ..Default::default()
    };
    let mut r = CpuRenderer::new(UniformEnv(Vec3::ONE), GreyFilm);
    r.set_geometry(&scene).unwrap();
    let s = RenderSettings {
        width: 16,
        height: 16,
        max_depth: 24,
        ..settings(256)
    };
    let img = r.render(&cam, &s).unwrap().0;
    let v: Vec<f64> = img.pixels.iter().map(|p| p[1] as f64).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let se = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    assert!(
        (mean - expected).abs() < 4.0 * se + 1e-3,
        "mean {mean} ± {se}, expected {expected}"
    );
}

/// Two flat 400 nm films facing the camera: film index 1.33 on the left, 1.50 on the
/// right.
fn two_films() -> SceneGeometry {
    let quad = |x0: f32, ior: f32| BubbleMesh {
        positions: vec![
            Vec3::new(x0, -0.5, 0.0),
            Vec3::new(x0 + 1.0, -0.5, 0.0),
            Vec3::new(x0 + 1.0, 0.5, 0.0),
            Vec3::new(x0, 0.5, 0.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        thickness_nm: vec![400.0],
        ior,
    };
    SceneGeometry {
        bubbles: vec![quad(-1.1, 1.33), quad(0.1, 1.5)],
        ..Default::default()
    }
}

/// Light of radiance 1 from the camera's half of the sky (z > 0) only: a film facing the
/// camera shows its reflectance R, since what it transmits comes from the dark half.
fn front_light() -> Environment {
    let (w, h) = (64, 32);
    let texels = (0..w * h)
        .map(|i| {
            let u = ((i % w) as f32 + 0.5) / w as f32;
            Vec3::splat(((u - 0.5).abs() > 0.25) as u8 as f32)
        })
        .collect();
    Environment::from_equirect(w, h, texels).unwrap()
}

/// A distant camera: the films are seen within 1.6° of normal incidence.
fn far_camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.0, 40.0),
        target: Vec3::ZERO,
        fov_y_deg: 3.0,
        ..Default::default()
    }
}

/// Mean colour of the 3×4 pixels at the centre of the left and the right film (32×16).
fn film_means(img: &HdrImage) -> [Vec3; 2] {
    [10..13, 19..22].map(|xs| {
        let mut sum = Vec3::ZERO;
        for y in 6..10 {
            for x in xs.clone() {
                let p = img.pixels[y * 32 + x];
                sum += Vec3::new(p[0], p[1], p[2]);
            }
        }
        sum / 12.0
    })
}

/// Each bubble's film table is built for its own IOR: two films of 1.33 and 1.50 show
/// each its own normal-incidence reflectance, the film module's spectral integral
/// (`film_rgb_integrated`, which tests/film_colour.rs holds to tmm) for that index,
/// in the `lut` model and in the `spectral` one.
#[test]
fn each_bubble_is_shaded_with_its_own_film_ior() {
    use crate::film::{film_rgb_integrated, FilmLuts, FilmStack};
    let luts = FilmLuts::build(&[1.33, 1.5, 1.33], 1.0).unwrap();
    assert_eq!(
        luts.film_iors(),
        vec![1.33, 1.5],
        "equal IORs share a table"
    );
    let want = [1.33, 1.5].map(|n| {
        Vec3::from(
            film_rgb_integrated(&FilmStack::in_air(n), 400.0, 1.0)
                .r
                .map(|v| v as f32),
        )
    });
    assert!(
        (want[0] - want[1]).abs().max_element() > 0.03,
        "the two films must look different: {want:?}"
    );
    let mut r = CpuRenderer::new(front_light(), luts);
    r.set_geometry(&two_films()).unwrap();
    for (model, spp, tol) in [(FilmModel::Lut, 4, 0.003), (FilmModel::Spectral, 256, 0.02)] {
        let s = RenderSettings {
            width: 32,
            height: 16,
            spp,
            max_depth: 4,
            film_model: model,
            seed: 1,
            split_bounces: 1,
        };
        let got = film_means(&r.render(&far_camera(), &s).unwrap().0);
        for b in 0..2 {
            assert!(
                (got[b] - want[b]).abs().max_element() < tol,
                "{model:?} film {b}: {} against {}",
                got[b],
                want[b]
            );
        }
    }
    // with one table (the first bubble's, as before) both films look the same
    let mut one = CpuRenderer::new(front_light(), FilmLut::build(1.33, 1.0).unwrap());
    one.set_geometry(&two_films()).unwrap();
    let s = RenderSettings {
        width: 32,
        height: 16,
        spp: 4,
        max_depth: 4,
        split_bounces: 1,
        ..Default::default()
    };
    let got = film_means(&one.render(&far_camera(), &s).unwrap().0);
    assert!((got[1] - want[0]).abs().max_element() < 0.003);
}
