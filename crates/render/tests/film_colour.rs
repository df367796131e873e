//! Colour: the CIE tables, the integral against colour-science, and the LUT against the
//! integral it tabulates.
// Channel loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use bubble_render::colour::spaces::apply;
use bubble_render::colour::{rec709_to_ap1, AP1_LUMINANCE};
use bubble_render::film::cie::{observer, xyz_to_linear_srgb, CIE_COUNT};
use bubble_render::film::{
    film_ap1_unmapped, film_rgb_integrated, film_rgb_rgb3, ColourModel, FilmLut, FilmRgb,
    FilmStack, LUT_MAX_THICKNESS_NM,
};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/reference/");

#[test]
fn film_cie_tables_reproduce_d65_white() {
    let obs = observer();
    assert_eq!(obs.wavelength_nm.len(), CIE_COUNT);
    // The D65 white point from the 5 nm tables (CIE 015:2004: 95.04, 100, 108.88 at 5 nm;
    // 95.047, 100, 108.883 at 1 nm).
    let [x, y, z] = obs.white_xyz;
    assert!((y - 1.0).abs() < 1e-12);
    assert!((x - 0.95047).abs() < 1e-4, "X = {x}");
    assert!((z - 1.08883).abs() < 1e-4, "Z = {z}");
    // The CMFs are normalised to equal area (an equal-energy spectrum is white, x = y = 1/3).
    let sums: Vec<f64> = (0..3)
        .map(|c| obs.cmf.iter().map(|v| v[c]).sum::<f64>())
        .collect();
    assert!(
        (sums[0] - sums[1]).abs() < 1e-3 && (sums[2] - sums[1]).abs() < 1e-3,
        "{sums:?}"
    );
    // D65 white maps to sRGB (1, 1, 1), and to exactly (1, 1, 1) in the working space.
    for c in xyz_to_linear_srgb(obs.white_xyz) {
        assert!((c - 1.0).abs() < 1e-3, "{c}");
    }
    for c in apply(&obs.xyz_to_working, obs.white_xyz) {
        assert!((c - 1.0).abs() < 1e-12, "{c}");
    }
    // The per-channel renormalisation of XYZ → AP1 is a tiny correction: the tables' white
    // is D65 to the 1e-4 of their 5 nm rounding.
    let plain = bubble_render::colour::spaces::xyz_d65_to_rgb(&bubble_render::colour::AP1);
    for c in apply(&plain, obs.white_xyz) {
        assert!((c - 1.0).abs() < 1e-3, "{c}");
    }
}

#[test]
fn film_colour_matches_colour_science_every_row() {
    let path = format!("{SHARED}film_colour_shared.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut n = 0;
    let mut worst = 0.0f64;
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
        let stack = FilmStack::in_air(v[0]);
        // The reference is linear sRGB; the renderer's colour is AP1, so the reference is
        // converted (linear sRGB → ACEScg, Bradford), the tolerance unchanged.
        let want = apply(rec709_to_ap1(), [v[3], v[4], v[5]]);
        let got = film_ap1_unmapped(&stack, v[1], v[2].to_radians().cos());
        let mapped = film_rgb_integrated(&stack, v[1], v[2].to_radians().cos());
        for c in 0..3 {
            let err = (got.r[c] - want[c]).abs();
            worst = worst.max(err);
            assert!(err < 1e-3, "{line}: got {:?}, want {want:?}", got.r);
            // Every reference colour lies inside AP1: the gamut mapping leaves it alone.
            assert!(want[c] >= 0.0, "{line}");
            assert_eq!(mapped.r[c], got.r[c], "{line}");
        }
        n += 1;
    }
    assert!(n > 100, "only {n} rows");
    eprintln!("worst |error| against colour-science (in AP1) over {n} rows: {worst:e}");
}

/// The rim of a bubble, where Bubble and Cycles part (README, "Against Cycles"): 60–87.5°
/// of incidence, which the shared table (0° and 45°) does not reach. The reference is
/// tmm + colour-science under the shared table's definition, written by
/// `scripts/film_angle_compare.py --reference-csv`; it holds Bubble's integral to it, so
/// the Cycles differences that script prints are Cycles' own.
#[test]
fn film_colour_matches_tmm_at_grazing_incidence() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/film_colour_grazing_tmm.csv"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let (mut n, mut grazing, mut worst) = (0, 0, 0.0f64);
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
        let want = apply(rec709_to_ap1(), [v[3], v[4], v[5]]);
        let got = film_ap1_unmapped(&FilmStack::in_air(v[0]), v[1], v[2].to_radians().cos());
        for c in 0..3 {
            let err = (got.r[c] - want[c]).abs();
            worst = worst.max(err);
            assert!(err < 1e-3, "{line}: got {:?}, want {want:?}", got.r);
        }
        n += 1;
        grazing += usize::from(v[2] >= 80.0);
    }
    assert!(
        n >= 30 && grazing >= 12,
        "only {n} rows, {grazing} at 80° or more"
    );
    eprintln!("worst |error| against tmm at 60–87.5° (in AP1) over {n} rows: {worst:e}");
}

#[test]
fn film_colour_lossless_r_plus_t_is_white() {
    let stack = FilmStack::in_air(1.33);
    for d in [0.0, 120.0, 800.0] {
        for c in [1.0, 0.5, 0.1, 0.01] {
            let rgb = film_rgb_integrated(&stack, d, c);
            for ch in 0..3 {
                assert!((rgb.r[ch] + rgb.t[ch] - 1.0).abs() < 1e-12);
            }
        }
    }
}

/// No film colour is negative in the working space, and R + T = 1 holds after the
/// gamut mapping too, over thickness, angle and film index (including the grazing rim
/// where the reflectance is most saturated and the LUT's table).
#[test]
fn film_colour_is_never_negative_in_the_working_space() {
    let mut outside = 0;
    for nf in [1.33, 1.6, 2.4] {
        let stack = FilmStack::in_air(nf);
        let lut = FilmLut::build(nf, 1.0).unwrap();
        for n in 1..=4000 {
            let c = halton(n, 2).powi(3);
            let d = halton(n, 3) * LUT_MAX_THICKNESS_NM;
            let raw = film_ap1_unmapped(&stack, d, c);
            if raw.r.iter().chain(&raw.t).any(|v| *v < 0.0) {
                outside += 1;
            }
            for f in [film_rgb_integrated(&stack, d, c), lut.lookup(c, d)] {
                for ch in 0..3 {
                    assert!(
                        f.r[ch] >= -2e-4 && f.t[ch] >= -2e-4,
                        "n_f={nf} c={c} d={d}: {f:?}"
                    );
                }
            }
            let f = film_rgb_integrated(&stack, d, c);
            for ch in 0..3 {
                assert!(f.r[ch] >= 0.0 && f.t[ch] >= 0.0);
                assert!((f.r[ch] + f.t[ch] - 1.0).abs() < 1e-12);
            }
            let y = |v: [f64; 3]| (0..3).map(|i| v[i] * AP1_LUMINANCE[i]).sum::<f64>();
            assert!(
                (y(f.r) - y(raw.r)).abs() < 1e-12,
                "the mapping keeps luminance"
            );
        }
    }
    eprintln!("film colours outside AP1 before mapping: {outside} of 12000");
}

#[test]
fn film_rgb3_is_three_wavelengths() {
    let stack = FilmStack::in_air(1.33);
    let rgb = film_rgb_rgb3(&stack, 300.0, 0.8);
    for (c, lambda) in [650.0, 550.0, 450.0].into_iter().enumerate() {
        let res = stack.evaluate(300.0, 0.8, lambda);
        assert_eq!(rgb.r[c], res.r());
        assert_eq!(rgb.t[c], res.t());
    }
}

#[test]
fn film_colour_model_parses() {
    assert_eq!("lut".parse::<ColourModel>().unwrap(), ColourModel::Lut);
    assert_eq!("RGB3".parse::<ColourModel>().unwrap(), ColourModel::Rgb3);
    assert_eq!(
        "spectral".parse::<ColourModel>().unwrap(),
        ColourModel::Spectral
    );
    assert_eq!(ColourModel::default(), ColourModel::Lut);
    let err = "rgb4".parse::<ColourModel>().unwrap_err().to_string();
    assert!(err.contains("rgb4") && !err.contains('\n'), "{err}");
}

/// A deterministic low-discrepancy point set, so failures reproduce.
fn halton(i: u32, base: u32) -> f64 {
    let (mut f, mut r, mut i) = (1.0, 0.0, i);
    while i > 0 {
        f /= base as f64;
        r += f * (i % base) as f64;
        i /= base;
    }
    r
}

fn lut_error(lut: &FilmLut, points: u32) -> f64 {
    let stack = lut.stack();
    let mut worst = 0.0f64;
    for n in 1..=points {
        let c = halton(n, 2);
        let d = halton(n, 3) * LUT_MAX_THICKNESS_NM;
        let want = film_rgb_integrated(&stack, d, c);
        let got = lut.lookup(c, d);
        for ch in 0..3 {
            worst = worst.max((got.r[ch] - want.r[ch]).abs());
            worst = worst.max((got.t[ch] - want.t[ch]).abs());
        }
    }
    worst
}

#[test]
fn film_lut_matches_direct_integration() {
    for (nf, n0) in [(1.33, 1.0), (1.45, 1.0), (1.6, 1.33), (2.4, 1.0)] {
        let lut = FilmLut::build(nf, n0).unwrap();
        let worst = lut_error(&lut, 3000);
        eprintln!("LUT n_f={nf} n0={n0}: worst |Δ| = {worst:e}");
        assert!(worst < 1e-3, "n_f={nf}: {worst}");
    }
    // Grid points and the d = 0 / grazing edges are hit exactly.
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    let stack = lut.stack();
    for (c, d) in [
        (1.0, 0.0),
        (0.0, 0.0),
        (0.0, 700.0),
        (1.0, 2000.0),
        (0.37, 0.0),
    ] {
        let want = film_rgb_integrated(&stack, d, c);
        let got = lut.lookup(c, d);
        for ch in 0..3 {
            assert!((got.r[ch] - want.r[ch]).abs() < 1e-3, "c={c} d={d}");
        }
    }
}

#[test]
fn film_lut_coarse_table_fails_the_bound() {
    // The accuracy test must be able to fail: a 16-column table cannot follow the fringes.
    let stack = FilmStack::in_air(1.33);
    let lut = FilmLut::build_stack(stack, 8, 16).unwrap();
    assert!(lut_error(&lut, 500) > 1e-3);
}

#[test]
fn film_lut_rejects_bad_input() {
    assert!(FilmLut::build(-1.0, 1.0).is_err());
    assert!(FilmLut::build(1.33, f64::NAN).is_err());
    assert!(FilmLut::build_stack(FilmStack::in_air(1.33), 1, 100).is_err());
    // Out-of-range lookups clamp rather than panic: each gives finite colours equal to the
    // lookup at the clamped arguments (cos θ into [0, 1] with NaN as normal incidence,
    // thickness to ≥ 0, path thickness d·cos θ_f to the table's last column).
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    let same = |got: FilmRgb, want: FilmRgb, tol: f64, what: &str| {
        for ch in 0..3 {
            for (g, w) in [(got.r[ch], want.r[ch]), (got.t[ch], want.t[ch])] {
                assert!(g.is_finite(), "{what}: channel {ch} is {g}");
                assert!((g - w).abs() <= tol, "{what}: channel {ch} {g} vs {w}");
            }
        }
    };
    let normal_bare = lut.lookup(1.0, 0.0);
    same(lut.lookup(f64::NAN, f64::NAN), normal_bare, 0.0, "NaN, NaN");
    same(lut.lookup(2.5, -50.0), normal_bare, 0.0, "cos 2.5, d -50");
    same(lut.lookup(-3.0, 1e9), lut.lookup(0.0, 1e9), 0.0, "cos -3");
    same(
        lut.lookup(-3.0, 300.0),
        lut.lookup(0.0, 300.0),
        0.0,
        "cos -3, d 300",
    );
    // beyond the last column: the colour at d = LUT_MAX_THICKNESS_NM / cos θ_f
    let cf = lut.path_thickness(0.6, 1.0);
    same(
        lut.lookup(0.6, 1e9),
        lut.lookup(0.6, LUT_MAX_THICKNESS_NM / cf),
        1e-9,
        "cos 0.6, d 1e9",
    );
    // and the clamp is not a constant: inside the range the colour varies
    let inside = lut.lookup(0.6, 400.0);
    assert!((inside.r[0] - lut.lookup(0.6, 1e9).r[0]).abs() > 1e-4);
}
