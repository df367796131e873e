//! Importance sampling of environments checked against plain uniform-sphere Monte Carlo
//! and against direct quadrature of the pdf.

use bubble_render::colour::spaces::rec709_to_ap1_vec3;
use bubble_render::env::{EnvSpec, Environment, SkyParams};
use glam::{Vec2, Vec3};
use std::f64::consts::PI;

const STUDIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri/studio.exr");

/// Small deterministic generator (SplitMix64) so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
    fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (std::f32::consts::TAU * u.y).sin_cos();
    Vec3::new(r * c, z, r * s)
}

fn test_envs() -> Vec<(&'static str, Environment)> {
    let studio = Environment::load_equirect(STUDIO).expect("shipped studio.exr loads");
    vec![
        ("studio rotated", studio.with_rotation_deg(37.0)),
        (
            "sky",
            Environment::sky(SkyParams {
                sun_elevation_deg: 20.0,
                sun_azimuth_deg: -70.0,
            })
            .unwrap(),
        ),
        ("uniform", Environment::uniform(Vec3::new(0.2, 0.4, 0.8))),
    ]
}

/// Mean and standard error of luminance samples.
fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

fn lum(c: Vec3) -> f64 {
    (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z) as f64
}

#[test]
fn importance_sampled_integral_matches_uniform_sphere_sampling() {
    for (name, env) in test_envs() {
        let mut rng = Rng(7);
        let n = 200_000;
        let is: Vec<f64> = (0..n)
            .map(|_| {
                let s = env.sample(rng.vec2());
                assert!(s.pdf > 0.0, "{name}: zero pdf for a drawn direction");
                lum(s.radiance) / s.pdf as f64
            })
            .collect();
        let uni: Vec<f64> = (0..4 * n)
            .map(|_| lum(env.radiance(uniform_sphere(rng.vec2()))) * 4.0 * PI)
            .collect();
        let (m_is, se_is) = mean_se(&is);
        let (m_u, se_u) = mean_se(&uni);
        // (+ f32 rounding, for the noiseless uniform environment)
        let tol = 4.0 * (se_is * se_is + se_u * se_u).sqrt() + 1e-6 * m_u;
        assert!(
            (m_is - m_u).abs() <= tol,
            "{name}: importance {m_is} ± {se_is} vs uniform {m_u} ± {se_u}"
        );
        // The point of importance sampling: it must not be noisier than uniform sampling.
        assert!(
            se_is * (n as f64).sqrt() <= 1.01 * se_u * ((4 * n) as f64).sqrt(),
            "{name}: importance sampling variance is larger than uniform sampling's"
        );
    }
}

#[test]
fn pdf_integrates_to_one_over_the_sphere() {
    for (name, env) in test_envs() {
        // Midpoint rule in φ, exact band solid angles in θ: dω = dφ · (cos θa − cos θb).
        // The θ step is an eighth of a texel row so the sun's few rows are resolved.
        let (nphi, ntheta) = (1024usize, 4096usize);
        let mut total = 0.0f64;
        for a in 0..ntheta {
            let (ta, tb) = (
                PI * a as f64 / ntheta as f64,
                PI * (a + 1) as f64 / ntheta as f64,
            );
            let band = ta.cos() - tb.cos();
            let t = 0.5 * (ta + tb);
            let mut row = 0.0f64;
            for b in 0..nphi {
                let phi = 2.0 * PI * (b as f64 + 0.5) / nphi as f64;
                let d = Vec3::new(
                    (t.sin() * phi.cos()) as f32,
                    t.cos() as f32,
                    (t.sin() * phi.sin()) as f32,
                );
                row += env.pdf(d) as f64;
            }
            total += row * band;
        }
        total *= 2.0 * PI / nphi as f64;
        assert!((total - 1.0).abs() < 2e-3, "{name}: ∫ pdf dω = {total}");
    }
}

#[test]
fn sample_pdf_equals_pdf_of_the_sampled_direction() {
    for (name, env) in test_envs() {
        let mut rng = Rng(11);
        let n = 50_000;
        let mut mismatches = 0;
        for _ in 0..n {
            let s = env.sample(rng.vec2());
            assert!(
                (s.dir.length() - 1.0).abs() < 1e-5,
                "{name}: |dir| = {}",
                s.dir.length()
            );
            let p = env.pdf(s.dir);
            if (p - s.pdf).abs() > 1e-5 * s.pdf {
                mismatches += 1;
            }
            let r = env.radiance(s.dir);
            assert!((r - s.radiance).abs().max_element() <= 1e-6 * r.max_element().max(1.0));
        }
        // Only directions landing exactly on a texel border (rounding) may disagree.
        assert!(
            mismatches * 1000 <= n,
            "{name}: {mismatches} of {n} pdfs disagree"
        );
    }
}

#[test]
fn uniform_environment_is_exact() {
    let env = Environment::uniform(Vec3::new(0.25, 0.5, 1.5));
    // Held (and returned) in the working space, AP1.
    let c = rec709_to_ap1_vec3(Vec3::new(0.25, 0.5, 1.5));
    let mut rng = Rng(3);
    for _ in 0..1000 {
        let d = uniform_sphere(rng.vec2());
        assert!((env.radiance(d) - c).abs().max_element() < 1e-6);
        let p = env.pdf(d);
        assert!((p as f64 - 1.0 / (4.0 * PI)).abs() < 1e-7, "pdf {p}");
        let s = env.sample(rng.vec2());
        assert!((s.radiance - c).abs().max_element() < 1e-6);
    }
    let white = Environment::from_spec(&EnvSpec::parse("uniform:1,1,1").unwrap()).unwrap();
    assert_eq!(white.radiance(Vec3::Y), Vec3::ONE);
}

#[test]
fn rotation_turns_the_map_about_y_and_intensity_scales_radiance() {
    let base = Environment::load_equirect(STUDIO).unwrap();
    let rot = base.clone().with_rotation_deg(90.0).with_intensity(2.5);
    let mut rng = Rng(5);
    for _ in 0..500 {
        let d = uniform_sphere(rng.vec2());
        // Rotating the map by +90° about +Y carries what was seen along d to R·d.
        let rd = Vec3::new(d.z, d.y, -d.x);
        let a = base.radiance(d) * 2.5;
        let b = rot.radiance(rd);
        assert!(
            (a - b).abs().max_element() <= 1e-4 * a.max_element().max(1e-3),
            "{a} vs {b}"
        );
        let (pa, pb) = (base.pdf(d), rot.pdf(rd));
        assert!(
            (pa - pb).abs() <= 1e-5 * pa || is_border(d, base.width()),
            "{pa} vs {pb}"
        );
    }
}

fn is_border(d: Vec3, w: usize) -> bool {
    let uv = bubble_render::env::coords::dir_to_uv(d);
    let x = uv.x * w as f32;
    (x - x.round()).abs() < 1e-3
}

#[test]
fn equirect_mapping_follows_the_documented_convention() {
    use bubble_render::env::coords::{dir_to_uv, uv_to_dir};
    let cases = [
        (Vec3::NEG_Z, Vec2::new(0.5, 0.5)),
        (Vec3::X, Vec2::new(0.75, 0.5)),
        (Vec3::NEG_X, Vec2::new(0.25, 0.5)),
        (Vec3::Y, Vec2::new(0.5, 0.0)),
        (Vec3::NEG_Y, Vec2::new(0.5, 1.0)),
    ];
    for (d, uv) in cases {
        let got = dir_to_uv(d);
        // At the poles u is arbitrary.
        let du = if d.y.abs() == 1.0 { 0.0 } else { got.x - uv.x };
        assert!(
            du.abs() < 1e-6 && (got.y - uv.y).abs() < 1e-6,
            "{d} → {got}"
        );
        assert!(
            (uv_to_dir(uv) - d).length() < 1e-6,
            "{uv} → {}",
            uv_to_dir(uv)
        );
    }
    let u = dir_to_uv(Vec3::Z).x;
    assert!(
        u.abs() < 1e-6 || (u - 1.0).abs() < 1e-6,
        "+Z sits on the seam, u = {u}"
    );
}

#[test]
fn sky_is_brightest_toward_the_sun() {
    let p = SkyParams {
        sun_elevation_deg: 40.0,
        sun_azimuth_deg: 120.0,
    };
    let env = Environment::sky(p).unwrap();
    let sun = p.sun_dir();
    assert!(lum(env.radiance(sun)) > 100.0 * lum(env.radiance(Vec3::Y)));
    assert!(lum(env.radiance(Vec3::Y)) > lum(env.radiance(Vec3::NEG_Y)));
    // Importance sampling sends a large share of samples at the sun disc.
    let mut rng = Rng(9);
    let near = (0..10_000)
        .filter(|_| env.sample(rng.vec2()).dir.dot(sun) > 0.999)
        .count();
    assert!(near > 4000, "only {near} of 10000 samples near the sun");
}
