//! The f64 optics against tmm's transfer-matrix values, closed forms and conservation laws.
// Channel loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use bubble_render::film::{FilmResponse, FilmStack};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/reference/");

fn read_csv(name: &str) -> Vec<Vec<f64>> {
    let path = format!("{SHARED}{name}");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect()
}

#[test]
fn film_matches_tmm_every_row() {
    let rows = read_csv("thin_film_shared.csv");
    assert!(
        rows.len() > 400,
        "expected the whole table, got {} rows",
        rows.len()
    );
    let mut worst = 0.0f64;
    for row in &rows {
        let [nf, d, angle, lambda, rs, rp, ts, tp, r, t] = row[..] else {
            panic!("bad row {row:?}")
        };
        let got = FilmStack::in_air(nf).evaluate_deg(d, angle, lambda);
        let pairs = [
            (got.rs, rs),
            (got.rp, rp),
            (got.ts, ts),
            (got.tp, tp),
            (got.r(), r),
            (got.t(), t),
        ];
        for (g, want) in pairs {
            let err = (g - want).abs();
            worst = worst.max(err);
            assert!(err < 1e-6, "row {row:?}: got {got:?}, error {err:e}");
        }
    }
    eprintln!(
        "worst |error| against tmm over {} rows: {worst:e}",
        rows.len()
    );
}

fn lossless_sum(res: &FilmResponse) -> [f64; 2] {
    [res.rs + res.ts, res.rp + res.tp]
}

#[test]
fn film_lossless_conserves_energy() {
    let stacks = [
        FilmStack::in_air(1.33),
        FilmStack::in_air(2.4),
        FilmStack::new(1.0, 1.45, 1.33).unwrap(),
        FilmStack::new(1.5, 1.33, 1.0).unwrap(),
        FilmStack::new(1.7, 1.2, 1.7).unwrap(),
    ];
    for s in stacks {
        for d in [0.0, 1.0, 37.0, 250.0, 999.0, 2000.0] {
            for deg in [0.0, 10.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 89.99] {
                for lambda in [380.0, 455.5, 550.0, 700.0, 780.0] {
                    let res = s.evaluate_deg(d, deg, lambda);
                    for sum in lossless_sum(&res) {
                        assert!(
                            (sum - 1.0).abs() < 1e-12,
                            "{s:?} d={d} θ={deg} λ={lambda}: {res:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn film_zero_thickness_vanishes() {
    let s = FilmStack::in_air(1.33);
    for deg in [0.0, 30.0, 60.0, 89.0, 90.0] {
        let res = s.evaluate_deg(0.0, deg, 550.0);
        assert_eq!(res.r(), 0.0, "θ={deg}: {res:?}");
        assert!(
            (res.t() - 1.0).abs() < 1e-12 || deg == 90.0,
            "θ={deg}: {res:?}"
        );
    }
    // A vanishing film on water leaves the bare air|water interface: (0.33/2.33)² at normal.
    let w = FilmStack::new(1.0, 1.45, 1.33)
        .unwrap()
        .evaluate(0.0, 1.0, 500.0);
    assert!((w.r() - (0.33f64 / 2.33).powi(2)).abs() < 1e-14, "{w:?}");
    // Continuity: a very thin film is nearly gone.
    let thin = s.evaluate(1e-6, 1.0, 500.0);
    assert!(thin.r() < 1e-15, "{thin:?}");
}

#[test]
fn film_quarter_wave_closed_form() {
    // At normal incidence with n_f d = λ/4, the reflections add in phase:
    // r = (r01 + r13 e^{iπ}) / (1 + r01 r13 e^{iπ}) with r13 = −r01 → R = (2ρ/(1+ρ²))².
    for nf in [1.2, 1.33, 1.5, 2.0, 3.5] {
        for lambda in [400.0, 550.0, 700.0] {
            let d = lambda / (4.0 * nf);
            let rho: f64 = (1.0 - nf) / (1.0 + nf);
            let want = (2.0 * rho / (1.0 + rho * rho)).powi(2);
            let res = FilmStack::in_air(nf).evaluate(d, 1.0, lambda);
            assert!(
                (res.r() - want).abs() < 1e-12,
                "nf={nf} λ={lambda}: {res:?} want {want}"
            );
            assert!((res.rs - res.rp).abs() < 1e-14);
            // Half-wave: the film is absent again.
            let half = FilmStack::in_air(nf).evaluate(2.0 * d, 1.0, lambda);
            assert!(half.r() < 1e-20, "half wave nf={nf}: {half:?}");
        }
    }
    // Quarter-wave anti-reflection coating on glass: n_f = sqrt(n0 n3) reflects nothing.
    let ar = FilmStack::new(1.0, 1.5f64.sqrt(), 1.5).unwrap();
    let res = ar.evaluate(550.0 / (4.0 * 1.5f64.sqrt()), 1.0, 550.0);
    assert!(res.r() < 1e-20, "{res:?}");
}

#[test]
fn film_grazing_incidence_reflects_everything() {
    for nf in [1.33, 1.5] {
        let res = FilmStack::in_air(nf).evaluate(300.0, 0.0, 550.0);
        assert!((res.r() - 1.0).abs() < 1e-12, "{res:?}");
        assert_eq!(res.t(), 0.0);
        // Just off grazing: continuous.
        let near = FilmStack::in_air(nf).evaluate(300.0, 1e-6, 550.0);
        assert!((near.r() - 1.0).abs() < 1e-4, "{near:?}");
    }
}

#[test]
fn film_total_internal_reflection() {
    // Glass | film | air beyond the critical angle of glass→air (41.8°): the wave cannot
    // leave, so everything is reflected whatever the film does.
    let s = FilmStack::new(1.5, 1.33, 1.0).unwrap();
    for deg in [45.0, 60.0, 80.0] {
        for d in [0.0, 50.0, 500.0] {
            let res = s.evaluate_deg(d, deg, 550.0);
            assert!(
                (res.rs - 1.0).abs() < 1e-12 && (res.rp - 1.0).abs() < 1e-12,
                "{res:?}"
            );
            assert_eq!(res.t(), 0.0);
        }
    }
    // Frustrated TIR: glass | air gap | glass past the critical angle. The gap is
    // evanescent, yet light tunnels through a thin one: compare with the characteristic
    // (Abelès) matrix, an independent formulation.
    let s = FilmStack::new(1.5, 1.0, 1.5).unwrap();
    for d in [10.0, 100.0, 300.0] {
        for deg in [50.0, 70.0] {
            let res = s.evaluate_deg(d, deg, 600.0);
            let (want_rs, want_rp) = abeles(1.5, 1.0, 1.5, d, deg, 600.0);
            assert!(
                (res.rs - want_rs).abs() < 1e-10,
                "d={d} θ={deg}: {res:?} vs {want_rs}"
            );
            assert!(
                (res.rp - want_rp).abs() < 1e-10,
                "d={d} θ={deg}: {res:?} vs {want_rp}"
            );
            assert!(res.t() > 0.0 && res.t() < 1.0);
        }
    }
}

/// Reflectance by the characteristic matrix of a single layer (Born & Wolf §1.6), with
/// complex arithmetic written out on tuples so it shares no code with the library.
fn abeles(n0: f64, nf: f64, n3: f64, d: f64, deg: f64, lambda: f64) -> (f64, f64) {
    type C = (f64, f64);
    let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let add = |a: C, b: C| (a.0 + b.0, a.1 + b.1);
    let sub = |a: C, b: C| (a.0 - b.0, a.1 - b.1);
    let div = |a: C, b: C| {
        let m = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / m, (a.1 * b.0 - a.0 * b.1) / m)
    };
    let csqrt = |x: f64| {
        if x >= 0.0 {
            (x.sqrt(), 0.0)
        } else {
            (0.0, (-x).sqrt())
        }
    };
    let s0 = n0 * deg.to_radians().sin();
    let cos = |n: f64| csqrt(1.0 - (s0 / n) * (s0 / n));
    let (c0, cf, c3) = (cos(n0), cos(nf), cos(n3));
    // cos β and sin β for β = k nf cf d (complex).
    let beta = mul((2.0 * std::f64::consts::PI * nf * d / lambda, 0.0), cf);
    let cosb = (beta.0.cos() * beta.1.cosh(), -beta.0.sin() * beta.1.sinh());
    let sinb = (beta.0.sin() * beta.1.cosh(), beta.0.cos() * beta.1.sinh());
    let i = (0.0, 1.0);
    let refl = |y0: C, yf: C, y3: C| {
        // M = [[cos β, −i sin β / yf], [−i yf sin β, cos β]]
        let m11 = cosb;
        let m12 = div(mul((0.0, -1.0), sinb), yf);
        let m21 = mul(mul((0.0, -1.0), yf), sinb);
        let m22 = cosb;
        let _ = i;
        let a = add(mul(y0, m11), mul(mul(y0, y3), m12));
        let b = add(m21, mul(y3, m22));
        let r = div(sub(a, b), add(a, b));
        r.0 * r.0 + r.1 * r.1
    };
    let ys = |n: f64, c: C| mul((n, 0.0), c);
    let yp = |n: f64, c: C| div((n, 0.0), c);
    (
        refl(ys(n0, c0), ys(nf, cf), ys(n3, c3)),
        refl(yp(n0, c0), yp(nf, cf), yp(n3, c3)),
    )
}
