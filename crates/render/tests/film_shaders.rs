//! The WGSL twin: every film shader validates with naga, the generated tables match the CPU,
//! and on a GPU (lavapipe in CI) the f32 shader agrees with the f64 reference.
// Channel loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use bubble_render::film::gpu::{gpu_film_lut, gpu_film_optics, OpticsQuery};
use bubble_render::film::shaders::{
    film_cie_wgsl, film_math_wgsl, film_wgsl, FILM_CIE_WGSL, THIN_FILM_WGSL,
};
use bubble_render::film::{film_rgb_integrated, FilmLut, FilmStack, LUT_MAX_THICKNESS_NM};
use bubble_render::gpu::GpuContext;

fn validate(name: &str, src: &str) {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
}

#[test]
fn film_shaders_validate_with_naga() {
    validate("thin_film.wgsl", THIN_FILM_WGSL);
    validate("thin_film + film_cie + film_spectral", &film_math_wgsl());
    validate("all film shaders", &film_wgsl());
}

#[test]
fn film_shader_validation_can_fail() {
    let broken = THIN_FILM_WGSL.replace("return vec4f(s.x, p.x", "return vec3f(s.x, p.x");
    assert!(std::panic::catch_unwind(|| validate("broken", &broken)).is_err());
}

#[test]
fn film_cie_wgsl_is_generated_from_the_tables() {
    let want = film_cie_wgsl();
    if std::env::var_os("BUBBLE_REGEN_SHADERS").is_some() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shaders/film_cie.wgsl");
        std::fs::write(path, &want).unwrap();
        return;
    }
    assert!(
        FILM_CIE_WGSL == want,
        "shaders/film_cie.wgsl is stale: run BUBBLE_REGEN_SHADERS=1 cargo test -p bubble-render --test film_shaders"
    );
}

#[test]
fn film_wgsl_matches_cpu_optics() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let stacks = [
        (1.0, 1.2, 1.0),
        (1.0, 1.33, 1.0),
        (1.0, 1.5, 1.0),
        (1.0, 2.0, 1.0),
        (1.0, 1.45, 1.33),
        (1.5, 1.33, 1.0),
        (1.5, 1.0, 1.5),
    ];
    let mut queries = Vec::new();
    for &(n0, nf, n3) in &stacks {
        for d in [0.0, 1.0, 10.0, 100.0, 275.0, 500.0, 1000.0, 1500.0, 2000.0] {
            for deg in [0.0f64, 15.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 90.0] {
                for lambda in [380.0, 420.0, 480.0, 550.0, 610.0, 700.0, 780.0] {
                    queries.push(OpticsQuery {
                        outer_ior: n0,
                        film_ior: nf,
                        inner_ior: n3,
                        cos_theta: deg.to_radians().cos() as f32,
                        thickness_nm: d,
                        lambda_nm: lambda,
                        _pad: [0.0; 2],
                    });
                }
            }
        }
    }
    let run = gpu_film_optics(&ctx, &queries).unwrap();
    let mut worst = 0.0f64;
    for (q, g) in queries.iter().zip(&run.values) {
        let s = FilmStack::new(q.outer_ior as f64, q.film_ior as f64, q.inner_ior as f64).unwrap();
        // Evaluate the reference at exactly the f32 inputs the GPU saw.
        let c = s.evaluate(
            q.thickness_nm as f64,
            q.cos_theta as f64,
            q.lambda_nm as f64,
        );
        let want = [c.rs, c.rp, c.ts, c.tp];
        let r_err = (0.5 * (g[0] + g[1]) as f64 - c.r()).abs();
        let t_err = (0.5 * (g[2] + g[3]) as f64 - c.t()).abs();
        for k in 0..4 {
            let e = (g[k] as f64 - want[k]).abs();
            worst = worst.max(e);
            assert!(e < 1e-4, "{q:?}: gpu {g:?} cpu {want:?}");
        }
        assert!(r_err < 1e-4 && t_err < 1e-4, "{q:?}");
    }
    eprintln!(
        "WGSL vs f64 over {} samples: max |Δ| = {worst:e}; dispatch {:?} ({:.1} ns/sample) on {}",
        queries.len(),
        run.dispatch_time,
        run.dispatch_time.as_nanos() as f64 / queries.len() as f64,
        ctx.adapter_name()
    );
}

#[test]
fn film_lut_gpu_matches_direct_integration() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    for (nf, n0) in [(1.33, 1.0), (1.45, 1.0)] {
        let lut = FilmLut::build(nf, n0).unwrap();
        let gpu = lut.upload_to(&ctx);
        let stack = lut.stack();
        let mut queries = Vec::new();
        for i in 0..1500u32 {
            let c = ((i as f64 + 0.5) * 0.618_033_988_75).fract();
            let d = ((i as f64 + 0.5) * 0.754_877_666_25).fract() * LUT_MAX_THICKNESS_NM;
            queries.push([c as f32, d as f32]);
        }
        queries.extend([
            [1.0, 0.0],
            [0.0, 0.0],
            [0.05, 300.0],
            [0.1, 2000.0],
            [1.0, 2000.0],
        ]);
        let run = gpu_film_lut(&ctx, &gpu, &queries).unwrap();
        let mut worst = 0.0f64;
        for (q, g) in queries.iter().zip(&run.values) {
            let want = film_rgb_integrated(&stack, q[1] as f64, q[0] as f64);
            for ch in 0..3 {
                let e = (g[0][ch] as f64 - want.r[ch])
                    .abs()
                    .max((g[1][ch] as f64 - want.t[ch]).abs());
                worst = worst.max(e);
                assert!(e < 1e-3, "n_f={nf} {q:?}: gpu {g:?} direct {want:?}");
            }
        }
        eprintln!("GPU LUT n_f={nf}: worst |Δ| vs direct integration = {worst:e}");
    }
}
