//! AgX, the view transform Blender uses by default since 4.0: scene-linear light to
//! display sRGB that rolls highlights off toward white instead of clipping each channel
//! (clipping turns bright saturated colours into flat primaries and secondaries).
//!
//! The structure is Troy Sobotka's AgX base (github.com/sobotka/AgX) in the Rec.2020 form
//! of Blender's OCIO configuration (Eary Chow's version, Blender 4.0 onwards):
//! 1. working space → linear Rec.2020, negatives clipped;
//! 2. the *inset* matrix of Blender's `AgX Log` colour space ([`AGX_INSET`]), which pulls
//!    the primaries toward white so that bright colours desaturate as they near the
//!    shoulder;
//! 3. log2 encoding normalised over [−12.47393, 12.5260688] (log2 of linear light: −10 to
//!    +15 stops around 0.18), the `AllocationTransform` of Blender 5's config;
//! 4. the tone curve: Blender's own, sampled along the neutral axis of its formation LUT
//!    (`AgX_Base_sRGB.cube`, 57 points, [`AGX_TONE_CURVE`]), linearly interpolated; its
//!    output is encoded for a 2.4-power display (Rec.1886);
//! 5. decode the 2.4 power, then the *outset*: the inverse of [`AGX_OUTSET_STRENGTH`] of the
//!    inset, restoring most of the chroma the inset took (Blender's formation outsets less
//!    than it insets, leaving bright colours a little paler);
//! 6. Rec.2020 → Rec.709, clip to [0, 1], and the caller's sRGB curve (Blender's `sRGB`
//!    display).
//!
//! Blender forms the image through a 3D LUT with per-hue rotations; this separable form
//! matches it exactly on the neutral axis and approximately off it: `tests/agx_blender.rs`
//! measures the difference against Blender 5.3's own output (scripts/agx_reference.py).

use super::spaces::{ap1_to_rec2020, apply, invert, rgb_to_rgb, M3, REC2020, REC709};
use std::sync::OnceLock;

/// Inset of Blender's `AgX Log` (config.ocio, Rec.2020 "rotate/inset" parameters).
pub const AGX_INSET: M3 = [
    [
        0.856_627_153_315_983,
        0.095_121_240_538_158_8,
        0.048_251_606_145_858_3,
    ],
    [
        0.137_318_972_929_847,
        0.761_241_990_602_591,
        0.101_439_036_467_562,
    ],
    [
        0.111_898_212_999_950,
        0.076_799_418_603_190_3,
        0.811_302_368_396_859,
    ],
];
/// The log2 range of the encoding (Blender 5 config.ocio, `AgX Log`).
pub const AGX_LOG2_MIN: f64 = -12.473_93;
pub const AGX_LOG2_MAX: f64 = 12.526_068_811_7;
/// Power the tone curve's output is encoded with (Rec.1886 display, as Blender's view).
pub const AGX_DISPLAY_GAMMA: f64 = 2.4;
/// How much of the inset the outset undoes. The one parameter chosen against Blender's
/// output (scripts/agx_reference.py's CSV): 0.7 halves the worst error of a full outset.
pub const AGX_OUTSET_STRENGTH: f64 = 0.7;
/// Spacing of [`AGX_TONE_CURVE`] in the normalised log domain (the cube's 57 points).
const CURVE_STEP: f64 = 1.0 / 56.0;

/// Blender's AgX tone curve: display-encoded output at normalised log2 input k/56, from the
/// neutral axis of `AgX_Base_sRGB.cube` (Blender 5.3); 1 from the last point on.
pub const AGX_TONE_CURVE: [f64; 38] = [
    0.0, 0.0044644, 0.0093629, 0.0147541, 0.0207069, 0.0273025, 0.0346366, 0.0428231, 0.0519976,
    0.0623223, 0.0739922, 0.0872416, 0.1023534, 0.1196688, 0.1395978, 0.1626307, 0.1893459,
    0.2204099, 0.2565595, 0.2985464, 0.3470117, 0.402234, 0.4636318, 0.528071, 0.5896666,
    0.6464788, 0.6979725, 0.7441525, 0.7853064, 0.8218579, 0.8542792, 0.8830408, 0.9085846,
    0.9313122, 0.9515801, 0.9697013, 0.985948, 1.0,
];

fn tone(x: f64) -> f64 {
    let t = (x / CURVE_STEP).max(0.0);
    let i = t.floor() as usize;
    if i + 1 >= AGX_TONE_CURVE.len() {
        return 1.0;
    }
    let f = t - i as f64;
    AGX_TONE_CURVE[i] * (1.0 - f) + AGX_TONE_CURVE[i + 1] * f
}

struct Mats {
    to_rec2020: M3,
    inset: M3,
    outset: M3,
    rec2020_to_709: M3,
}

fn mats() -> &'static Mats {
    static M: OnceLock<Mats> = OnceLock::new();
    M.get_or_init(|| {
        let k = AGX_OUTSET_STRENGTH;
        let partial: M3 = [0, 1, 2].map(|i| {
            [0, 1, 2].map(|j| {
                let id = if i == j { 1.0 } else { 0.0 };
                id + k * (AGX_INSET[i][j] - id)
            })
        });
        Mats {
            to_rec2020: *ap1_to_rec2020(),
            inset: AGX_INSET,
            outset: invert(&partial),
            rec2020_to_709: rgb_to_rgb(&REC2020, &REC709),
        }
    })
}

/// Display-linear Rec.709 in [0, 1] for a working-space (AP1) colour; encode with the sRGB
/// curve for 8-bit output.
pub fn agx_display_linear(ap1: [f64; 3]) -> [f64; 3] {
    let m = mats();
    let c = apply(&m.to_rec2020, ap1).map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 });
    let c = apply(&m.inset, c).map(|v| {
        if v <= 0.0 {
            return 0.0;
        }
        tone((v.log2() - AGX_LOG2_MIN) / (AGX_LOG2_MAX - AGX_LOG2_MIN))
    });
    let lin = apply(&m.outset, c.map(|v| v.max(0.0).powf(AGX_DISPLAY_GAMMA)));
    apply(&m.rec2020_to_709, lin).map(|v| v.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agx_is_monotone_on_grey_and_rolls_off_to_white() {
        let mut last = -1.0;
        for k in -40..40 {
            let v = 0.18 * 2f64.powf(k as f64 * 0.25);
            let g = agx_display_linear([v; 3]);
            assert!(g[1] >= last - 1e-9, "{v}: {g:?}");
            assert!(
                (g[0] - g[1]).abs() < 2e-3 && (g[2] - g[1]).abs() < 2e-3,
                "grey stays grey: {g:?}"
            );
            last = g[1];
        }
        // A very bright saturated red goes to (near) white, not to a flat primary.
        let hot = agx_display_linear([500.0, 5.0, 5.0]);
        assert!(hot.iter().all(|v| *v > 0.8), "{hot:?}");
        assert_eq!(agx_display_linear([0.0; 3]), [0.0; 3]);
    }
}
