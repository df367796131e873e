//! Blender's AgX image formation for one colour, the function its `AgX_Base_sRGB.cube`
//! samples (Eary Chow's formation, Blender 4.0 onwards, after Troy Sobotka's AgX):
//! linear Rec.2020 scene light in, Rec.709 display light encoded for a 2.4-power display
//! out. In order:
//! 1. the *lower guard rail* lifts colours with a negative channel into the gamut while
//!    holding their luminance;
//! 2. the *inset* pulls the primaries toward white (and turns them a little), so that
//!    bright colours desaturate as each channel nears the top of the curve;
//! 3. each channel goes through log2 (−10 to +6.5 stops around 0.18) and the sigmoid;
//! 4. per-channel curves shift hues (orange drifts to yellow); the formation takes back
//!    60 % of that by mixing the HSV hue from before the curve with the one after it;
//! 5. the *outset* gives back part of the chroma the inset took;
//! 6. Rec.709, whose lower guard rail lifts what the outset pushed out of its gamut;
//!    encoded for a 2.4-power display and clipped to [0, 1].
//!
//! Parameters are those of Blender's LUT (its header and the `AgX Log` colour space of
//! Blender's config.ocio); the luminance weights are those the shipped LUT was made with.

use super::primaries::{moved_primaries, moved_to_base};
use crate::colour::spaces::{apply, invert, rgb_to_rgb, M3, REC2020, REC709};
use std::sync::OnceLock;

/// Middle grey, the pivot of the log encodings.
pub const MID_GREY: f64 = 0.18;
/// Stops below and above middle grey the curve spans.
pub const CURVE_STOPS: [f64; 2] = [-10.0, 6.5];
/// Slope of the sigmoid's straight middle, in display-encoded output per normalised log.
pub const CURVE_SLOPE: f64 = 2.4;
/// How sharply toe and shoulder bend (the power of their hyperbolic blend).
pub const CURVE_POWER: f64 = 1.5;
/// Display encoding of the curve's output (Rec.1886; Blender's sRGB display reads it so).
pub const DISPLAY_GAMMA: f64 = 2.4;
/// Share of the curve's hue shift that the formation keeps.
pub const HUE_SHIFT_KEPT: f64 = 0.4;
/// Inset: degrees each Rec.709 primary turns about white, and the fraction it moves in.
pub const INSET_ROTATE_DEG: [f64; 3] = [3.0, -1.0, -2.0];
pub const INSET_SCALE: [f64; 3] = [0.4, 0.22, 0.13];
/// Outset: the fractions it moves the primaries back out (no rotation).
pub const OUTSET_SCALE: [f64; 3] = [0.4, 0.22, 0.04];
/// Rec.2020 luminance weights of the guard rails (CIE 2015 2° functions, a 6504 K
/// blackbody white: what the LUT Blender ships was built with).
pub const RAIL_LUMINANCE: [f64; 3] = [
    0.265_818_037_025_044_9,
    0.598_469_860_453_65,
    0.135_712_102_521_305_2,
];

struct Mats {
    inset: M3,
    outset: M3,
    to_709: M3,
    from_709: M3,
}

fn mats() -> &'static Mats {
    static M: OnceLock<Mats> = OnceLock::new();
    M.get_or_init(|| {
        let inset = moved_primaries(&REC709, INSET_ROTATE_DEG, INSET_SCALE);
        let outset = moved_primaries(&REC709, [0.0; 3], OUTSET_SCALE);
        Mats {
            inset: moved_to_base(&REC709, &inset),
            outset: invert(&moved_to_base(&REC709, &outset)),
            to_709: rgb_to_rgb(&REC2020, &REC709),
            from_709: rgb_to_rgb(&REC709, &REC2020),
        }
    })
}

/// The inset matrix (applied to linear Rec.2020).
pub fn inset_matrix() -> &'static M3 {
    &mats().inset
}

/// Display-encoded Rec.709 in [0, 1] for linear Rec.2020 scene light.
pub fn form(rec2020: [f64; 3]) -> [f64; 3] {
    let m = mats();
    let c = lower_rail(rec2020, &|v| dot(RAIL_LUMINANCE, v), false);
    let c = apply(&m.inset, c);
    let hue_before = hsv(c)[0];
    let curved = c.map(|v| {
        let x = (v.max(f64::MIN_POSITIVE) / MID_GREY).log2();
        let y = sigmoid((x - CURVE_STOPS[0]) / (CURVE_STOPS[1] - CURVE_STOPS[0]));
        y.max(0.0).powf(DISPLAY_GAMMA)
    });
    let [h, s, v] = hsv(curved);
    let c = from_hsv([mix_hue(hue_before, h, HUE_SHIFT_KEPT), s, v]);
    let c = apply(&m.to_709, apply(&m.outset, c));
    let lum709 = |v: [f64; 3]| dot(RAIL_LUMINANCE, apply(&m.from_709, v));
    lower_rail(c, &lum709, true).map(|v| {
        let e = v.max(0.0).powf(1.0 / DISPLAY_GAMMA);
        if e.is_finite() {
            e.min(1.0)
        } else {
            0.0
        }
    })
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The tone curve on normalised log2 (0 at −10 stops, 1 at +6.5): a straight line of slope
/// [`CURVE_SLOPE`] through (10/16.5, 0.18^(1/2.4)) (middle grey in, middle grey out on a
/// 2.4 display) that bends into (0, 0) and (1, 1). Either side is the p-norm blend
/// `(|line|^−p + s^−p)^(−1/p)` of the line with an asymptote `s` chosen so that the bend
/// meets its end point; beyond the ends it carries on flattening.
pub fn sigmoid(x: f64) -> f64 {
    let px = -CURVE_STOPS[0] / (CURVE_STOPS[1] - CURVE_STOPS[0]);
    let py = MID_GREY.powf(1.0 / DISPLAY_GAMMA);
    let p = CURVE_POWER;
    // (run, rise) from the pivot to the end point on this side.
    let (sign, run, rise) = if x >= px {
        (1.0, 1.0 - px, 1.0 - py)
    } else {
        (-1.0, px, py)
    };
    let line = CURVE_SLOPE * (x - px).abs();
    if line == 0.0 {
        return py;
    }
    let asymptote_pow = rise.powf(-p) - (CURVE_SLOPE * run).powf(-p);
    py + sign * (line.powf(-p) + asymptote_pow).powf(-1.0 / p)
}

/// Hue, saturation, value (hue in [0, 1), 0 for greys).
fn hsv(c: [f64; 3]) -> [f64; 3] {
    let max = c[0].max(c[1]).max(c[2]);
    let min = c[0].min(c[1]).min(c[2]);
    let d = max - min;
    if d <= 0.0 || !d.is_finite() {
        return [0.0, 0.0, max];
    }
    // Sector by the largest channel; on a tie blue wins over green over red.
    let h = if c[2] == max {
        4.0 + (c[0] - c[1]) / d
    } else if c[1] == max {
        2.0 + (c[2] - c[0]) / d
    } else {
        (c[1] - c[2]) / d
    };
    [(h / 6.0).rem_euclid(1.0), d / max, max]
}

fn from_hsv([h, s, v]: [f64; 3]) -> [f64; 3] {
    let h6 = h * 6.0;
    let sector = (h6.floor() as i64).rem_euclid(6);
    let f = h6 - h6.floor();
    let (lo, down, up) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    match sector {
        0 => [v, up, lo],
        1 => [down, v, lo],
        2 => [lo, v, up],
        3 => [lo, down, v],
        4 => [up, lo, v],
        _ => [v, lo, down],
    }
}

/// `from + t·(to − from)` the short way round the hue circle.
fn mix_hue(from: f64, to: f64, t: f64) -> f64 {
    let mut d = to - from;
    if d > 0.5 {
        d -= 1.0;
    } else if d < -0.5 {
        d += 1.0;
    }
    (from + t * d).rem_euclid(1.0)
}

/// Lifts a colour with a negative channel by that channel, then scales it back down so
/// that its *opponent luminance* (its luminance plus the chroma its complement lacks,
/// `max − min − Y(max − c) + Y(c)`) is no more than before. With `soften`, as after the
/// formation, each opponent luminance is mixed toward the plain one by `Y^0.08`, which
/// confines the compensation to dark colours, and a colour of negative luminance is only
/// lifted.
fn lower_rail(c: [f64; 3], lum: &dyn Fn([f64; 3]) -> f64, soften: bool) -> [f64; 3] {
    let target = |c: [f64; 3]| {
        let max = c[0].max(c[1]).max(c[2]);
        let min = c[0].min(c[1]).min(c[2]);
        let y = lum(c);
        let opponent = max - min - lum(c.map(|v| max - v)) + y;
        if soften {
            if y.is_nan() || y < 0.0 {
                return None;
            }
            let w = y.powf(0.08).clamp(0.0, 1.0);
            return Some(opponent + w * (y - opponent));
        }
        Some(opponent)
    };
    let before = target(c);
    let lift = (-c[0].min(c[1]).min(c[2])).max(0.0);
    let lifted = c.map(|v| v + lift);
    match (before, target(lifted)) {
        (Some(b), Some(a)) if a > b => lifted.map(|v| v * b / a.max(1e-100)),
        _ => lifted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inset_is_the_matrix_of_blenders_agx_log() {
        // config.ocio of Blender 5.3, colour space `AgX Log`, its MatrixTransform.
        let want = [
            [0.856627153315983, 0.0951212405381588, 0.0482516061458583],
            [0.137318972929847, 0.761241990602591, 0.101439036467562],
            [0.11189821299995, 0.0767994186031903, 0.811302368396859],
        ];
        crate::colour::spaces::assert_close(inset_matrix(), &want, 1e-12);
    }

    #[test]
    fn the_sigmoid_meets_its_ends_and_its_pivot_with_its_slope() {
        let px = 10.0 / 16.5;
        let py = 0.18f64.powf(1.0 / 2.4);
        assert!(sigmoid(0.0).abs() < 1e-12);
        assert!((sigmoid(1.0) - 1.0).abs() < 1e-12);
        assert!((sigmoid(px) - py).abs() < 1e-15);
        let h = 1e-7;
        for x in [px - h, px + h] {
            let slope = (sigmoid(x + 1e-9) - sigmoid(x - 1e-9)) / 2e-9;
            assert!((slope - CURVE_SLOPE).abs() < 1e-3, "{slope}");
        }
        let mut last = f64::NEG_INFINITY;
        for k in -100..=200 {
            let y = sigmoid(k as f64 / 100.0);
            assert!(y > last, "{k}");
            last = y;
        }
    }

    #[test]
    fn hsv_round_trips_and_hue_mixes_the_short_way() {
        for c in [
            [0.9, 0.2, 0.1],
            [0.1, 0.8, 0.3],
            [0.2, 0.3, 0.7],
            [0.5, 0.1, 0.6],
        ] {
            let back = from_hsv(hsv(c));
            for k in 0..3 {
                assert!((back[k] - c[k]).abs() < 1e-12, "{c:?} -> {back:?}");
            }
        }
        assert!((mix_hue(0.95, 0.05, 0.5) - 0.0).abs() < 1e-12);
        assert!((mix_hue(0.1, 0.3, 0.4) - 0.18).abs() < 1e-12);
    }

    #[test]
    fn the_guard_rail_leaves_the_gamut_alone_and_lifts_what_is_outside() {
        let lum = |v: [f64; 3]| dot(RAIL_LUMINANCE, v);
        for soften in [false, true] {
            assert_eq!(lower_rail([0.3, 0.2, 0.7], &lum, soften), [0.3, 0.2, 0.7]);
            let out = lower_rail([0.8, -0.2, 0.1], &lum, soften);
            assert!(out.iter().all(|v| *v >= 0.0), "{out:?}");
            assert!(
                out[1].abs() < 1e-12,
                "the negative channel lands on 0: {out:?}"
            );
        }
    }

    #[test]
    fn grey_in_grey_out_on_the_curve() {
        for ev in [-8.0, -2.0, 0.0, 3.0, 6.0] {
            let v = MID_GREY * f64::exp2(ev);
            let g = form([v; 3]);
            let want = sigmoid((ev + 10.0) / 16.5);
            for c in g {
                assert!((c - want.min(1.0)).abs() < 1e-9, "{ev}: {g:?} vs {want}");
            }
        }
    }
}
