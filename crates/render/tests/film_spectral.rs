//! The spectral model's helpers: hero wavelengths, per-wavelength weights, and the uplift.
// Channel loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use bubble_render::film::spectral::{hero_wavelengths, spectral_weight, uplift, uplift_basis};
use bubble_render::film::{film_rgb_integrated, FilmStack};

/// Mean over a fine uniform λ grid: what a converged hero-wavelength estimator gives.
fn mean_over_lambda(f: impl Fn(f64) -> [f64; 3]) -> [f64; 3] {
    let n = 8000;
    let mut acc = [0.0; 3];
    for i in 0..n {
        let lambda = 380.0 + 400.0 * (i as f64 + 0.5) / n as f64;
        let v = f(lambda);
        for c in 0..3 {
            acc[c] += v[c] / n as f64;
        }
    }
    acc
}

#[test]
fn film_hero_wavelengths_cover_the_range() {
    for u in [0.0, 0.3, 0.99] {
        let l = hero_wavelengths(u);
        assert_eq!(l[0], 380.0 + 400.0 * u);
        for x in l {
            assert!((380.0..780.0).contains(&x));
        }
        let mut s = l;
        s.sort_by(f64::total_cmp);
        for w in s.windows(2) {
            assert!((w[1] - w[0] - 100.0).abs() < 1e-9);
        }
    }
}

#[test]
fn film_uplift_round_trips_rgb() {
    for rgb in [
        [1.0, 1.0, 1.0],
        [0.2, 0.5, 0.9],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [3.0, 2.0, 0.5],
    ] {
        let got = mean_over_lambda(|l| {
            let w = spectral_weight(l);
            let s = uplift(rgb, l);
            [w[0] * s, w[1] * s, w[2] * s]
        });
        for c in 0..3 {
            assert!(
                (got[c] - rgb[c]).abs() < 2e-3 * rgb[c].max(1.0),
                "{rgb:?} → {got:?}"
            );
        }
    }
    // White is a flat spectrum (the bands are a partition of unity).
    for l in [400.0, 490.0, 555.0, 600.0, 700.0] {
        let b = uplift_basis(l);
        assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((uplift([1.0, 1.0, 1.0], l) - 1.0).abs() < 2e-3, "{l}");
    }
}

#[test]
fn film_spectral_estimator_converges_to_the_integrated_colour() {
    let stack = FilmStack::in_air(1.33);
    for (d, c) in [(0.0, 1.0), (150.0, 1.0), (300.0, 0.7), (450.0, 0.3)] {
        let got = mean_over_lambda(|l| {
            let w = spectral_weight(l);
            let r = stack.evaluate(d, c, l).r();
            [w[0] * r, w[1] * r, w[2] * r]
        });
        let want = film_rgb_integrated(&stack, d, c).r;
        for ch in 0..3 {
            assert!(
                (got[ch] - want[ch]).abs() < 1e-3,
                "d={d}: {got:?} vs {want:?}"
            );
        }
    }
}
