//! AgX, the view transform Blender uses by default since 4.0: scene-linear light to
//! display sRGB that rolls highlights off toward white instead of clipping each channel
//! (clipping turns bright saturated colours into flat primaries and secondaries).
//!
//! Blender's view `AgX` on display `sRGB` (its config.ocio: view transform
//! `AgX Base Rec.1886`) takes scene light to linear FilmLight E-Gamut, encodes each channel
//! as log2 over −10 to +15 stops around 0.18, reads a 57³ 3D LUT (`AgX_Base_sRGB.cube`)
//! with tetrahedral interpolation, decodes its 2.4-power output as Rec.709 display light
//! and encodes that for the sRGB display. The LUT samples Eary Chow's formation
//! ([`formation`]). We do the same, building the LUT at first use from the formula (same
//! grid, same domain; 57³ evaluations, rayon-parallel) rather than shipping one: between
//! the grid points the interpolation is then Blender's too, which matters for saturated
//! colours, where the formation bends fastest. `tests/agx_blender.rs` holds the result
//! to Blender 5.3's own output (scripts/agx_reference.py).
//!
//! The working space is AP1; it reaches E-Gamut through XYZ with the Bradford adaptation
//! of the ACES white to D65, as Blender's `ACES2065-1` → `Linear CIE-XYZ D65` does.

pub mod formation;
pub mod primaries;

use super::lut3d::Lut3;
use super::spaces::{apply, rgb_to_rgb, to_f32, Chromaticities, AP1, D65_XY, REC2020};
use std::sync::OnceLock;

/// FilmLight E-Gamut (FilmLight TN-2020-01), D65 white: the LUT's input primaries, wide
/// enough that scene colours do not go negative in it.
pub const E_GAMUT: Chromaticities = Chromaticities {
    red: [0.8, 0.3177],
    green: [0.18, 0.9],
    blue: [0.065, -0.0805],
    white: D65_XY,
};
/// Points per axis of the formation LUT (as Blender's).
pub const LUT_SIZE: usize = 57;
/// Stops around middle grey the LUT's log2 input spans (Blender's `AllocationTransform`
/// `lg2` over [−12.47393, 12.5260688]).
pub const LUT_STOPS: [f64; 2] = [-10.0, 15.0];

struct View {
    ap1_to_egamut: [[f32; 3]; 3],
    lut: Lut3,
}

fn view() -> &'static View {
    static V: OnceLock<View> = OnceLock::new();
    V.get_or_init(|| View {
        ap1_to_egamut: to_f32(&rgb_to_rgb(&AP1, &E_GAMUT)),
        lut: build_lut(),
    })
}

/// The formation sampled on the LUT's grid of E-Gamut log2 (what the view reads; public
/// for the benchmark of its cost).
pub fn build_lut() -> Lut3 {
    let to_2020 = rgb_to_rgb(&E_GAMUT, &REC2020);
    let span = LUT_STOPS[1] - LUT_STOPS[0];
    Lut3::build(LUT_SIZE, |u| {
        let e = u.map(|u| formation::MID_GREY * (LUT_STOPS[0] + u * span).exp2());
        formation::form(apply(&to_2020, e))
    })
}

/// Display-linear Rec.709 in [0, 1] for a working-space (AP1) colour; encode with the sRGB
/// curve for 8-bit output. Anything, negative, NaN or infinite included, gives a colour in
/// range: light at or below −10 stops in E-Gamut reads as −10 stops (as in Blender), NaN
/// as no light, above +15 stops as +15.
pub fn agx_display_linear(ap1: [f32; 3]) -> [f32; 3] {
    let v = view();
    let m = &v.ap1_to_egamut;
    let lo = (formation::MID_GREY.log2() + LUT_STOPS[0]) as f32;
    let inv_span = 1.0 / (LUT_STOPS[1] - LUT_STOPS[0]) as f32;
    let u = [0, 1, 2].map(|i| {
        let e = m[i][0] * ap1[0] + m[i][1] * ap1[1] + m[i][2] * ap1[2];
        // `max` maps NaN and everything non-positive to the smallest normal float, whose
        // log lies far below the LUT (the lookup clamps).
        (e.max(f32::MIN_POSITIVE).log2() - lo) * inv_span
    });
    v.lut
        .lookup(u)
        .map(|d| d.clamp(0.0, 1.0).powf(formation::DISPLAY_GAMMA as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agx_is_monotone_on_grey_and_rolls_off_to_white() {
        let mut last = -1.0;
        for k in -40..40 {
            let v = 0.18 * 2f32.powf(k as f32 * 0.25);
            let g = agx_display_linear([v; 3]);
            assert!(g[1] >= last - 1e-6, "{v}: {g:?}");
            assert!(
                (g[0] - g[1]).abs() < 2e-3 && (g[2] - g[1]).abs() < 2e-3,
                "grey stays grey: {g:?}"
            );
            last = g[1];
        }
        // A very bright saturated red goes to (near) white, not to a flat primary.
        let hot = agx_display_linear([500.0, 5.0, 5.0]);
        assert!(hot.iter().all(|v| *v > 0.8), "{hot:?}");
    }

    #[test]
    fn the_lut_is_the_formation_on_its_grid() {
        // Grid point (i, j, k) of E-Gamut log2; the lookup there returns the formula.
        let to_2020 = rgb_to_rgb(&E_GAMUT, &REC2020);
        let step = 1.0 / (LUT_SIZE - 1) as f64;
        for idx in [
            [0, 0, 0],
            [56, 0, 0],
            [30, 12, 5],
            [22, 22, 22],
            [3, 40, 51],
        ] {
            let u = idx.map(|i| i as f64 * step);
            let e = u.map(|u| formation::MID_GREY * (-10.0 + 25.0 * u).exp2());
            let want = formation::form(apply(&to_2020, e));
            let got = view().lut.lookup(u.map(|v| v as f32));
            for c in 0..3 {
                assert!(
                    (got[c] as f64 - want[c]).abs() < 1e-5,
                    "{idx:?}: {got:?} {want:?}"
                );
            }
        }
    }

    #[test]
    fn any_input_gives_a_colour_in_range() {
        let odd = [
            [0.0, 0.0, 0.0],
            [-1.0, -1.0, -1.0],
            [-5.0, 2.0, 0.3],
            [f32::NAN, 0.5, 0.5],
            [f32::INFINITY, 0.0, 0.0],
            [f32::NEG_INFINITY, 1.0, 1.0],
            [1e30, 1e30, -1e30],
            [f32::MAX, f32::MIN_POSITIVE, 0.0],
        ];
        for c in odd {
            let d = agx_display_linear(c);
            assert!(
                d.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
                "{c:?}: {d:?}"
            );
        }
        // Black and below read as the LUT's floor, Blender's black.
        assert!(agx_display_linear([0.0; 3]).iter().all(|v| *v < 1e-6));
    }
}
