//! Bringing colours into a gamut by desaturating toward the grey of the same luminance.
//!
//! A colour c with luminance Y = w·c (weights summing to 1, so grey (Y, Y, Y) has luminance
//! Y) is replaced by g(s) = Y + s (c − Y) with the largest s ∈ [0, 1] that leaves every
//! channel ≥ 0. Hue (the direction of c − Y) and luminance are kept; only saturation is
//! given up, and only for colours that need it (c is returned unchanged when it is already
//! inside). This is the "desaturate to the same luminance" mapping that the ACES gamut
//! compression notes describe as the simplest hue-preserving choice; unlike clipping a
//! channel at 0 it neither brightens nor shifts hue, and it is exactly invertible inside
//! the gamut. The upper end is open: these are HDR values, so there is no clip at 1.

/// `c` desaturated toward its grey until no channel is negative. Non-finite channels and
/// colours of non-positive luminance become black.
pub fn desaturate_to_gamut(c: [f32; 3], w: [f32; 3]) -> [f32; 3] {
    if !c.iter().all(|v| v.is_finite()) {
        return [0.0; 3];
    }
    let y = w[0] * c[0] + w[1] * c[1] + w[2] * c[2];
    if y.is_nan() || y <= 0.0 {
        return [0.0; 3];
    }
    let lo = c[0].min(c[1]).min(c[2]);
    if lo >= 0.0 {
        return c;
    }
    let s = y / (y - lo);
    // Rounding can leave −1 ulp; the clamp only removes that.
    c.map(|v| (y + s * (v - y)).max(0.0))
}

/// The largest s ∈ [0, 1] for which every channel of y + s (c − y) is ≥ 0.
fn headroom(c: [f64; 3], y: f64) -> f64 {
    c.iter().fold(1.0f64, |s, &v| {
        if v >= 0.0 {
            s
        } else if y <= 0.0 {
            0.0
        } else {
            s.min(y / (y - v))
        }
    })
}

/// A film's reflectance `r` and transmittance `t` in the working space brought into the
/// physical range: every channel ≥ 0 (and so, for a lossless film, ≤ 1, since R + T = 1
/// per channel). Both are desaturated by the *same* factor s toward their own greys: with
/// r + t = 1, the desaturated pair sums to Y_r + Y_t + s (r + t − Y_r − Y_t) = 1, so the
/// white furnace stays exact. A non-finite input gives R = 0, T = 1 (a clear film).
pub fn film_pair_to_gamut(r: [f64; 3], t: [f64; 3], w: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    if !r.iter().chain(&t).all(|v| v.is_finite()) {
        return ([0.0; 3], [1.0; 3]);
    }
    let lum = |c: [f64; 3]| w[0] * c[0] + w[1] * c[1] + w[2] * c[2];
    let (yr, yt) = (lum(r), lum(t));
    let s = headroom(r, yr).min(headroom(t, yt));
    if s >= 1.0 {
        return (r, t);
    }
    let map = |c: [f64; 3], y: f64| c.map(|v| (y + s * (v - y)).max(0.0));
    (map(r, yr.max(0.0)), map(t, yt.max(0.0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::spaces::{AP1_LUMINANCE, REC709_LUMINANCE};

    #[test]
    fn inside_colours_are_unchanged_and_outside_ones_keep_luminance() {
        let w = REC709_LUMINANCE.map(|v| v as f32);
        assert_eq!(desaturate_to_gamut([0.2, 0.5, 0.1], w), [0.2, 0.5, 0.1]);
        let c = [-0.3, 0.8, 0.2];
        let m = desaturate_to_gamut(c, w);
        let y = |c: [f32; 3]| w[0] * c[0] + w[1] * c[1] + w[2] * c[2];
        assert!(m.iter().all(|v| *v >= 0.0), "{m:?}");
        assert!(
            m[0].abs() < 1e-6,
            "the most negative channel lands on 0: {m:?}"
        );
        assert!((y(m) - y(c)).abs() < 1e-6);
        // Hue kept: m − Y is parallel to c − Y.
        let (dc, dm) = (c.map(|v| v - y(c)), m.map(|v| v - y(m)));
        let k = dm[1] / dc[1];
        for i in 0..3 {
            assert!((dm[i] - k * dc[i]).abs() < 1e-6);
        }
        assert_eq!(desaturate_to_gamut([f32::NAN, 1.0, 1.0], w), [0.0; 3]);
        assert_eq!(desaturate_to_gamut([-1.0, -1.0, 0.5], w), [0.0; 3]);
    }

    #[test]
    fn film_pairs_keep_r_plus_t() {
        let w = AP1_LUMINANCE;
        let r = [-0.05, 0.3, 0.6];
        let t = r.map(|v| 1.0 - v);
        let (r2, t2) = film_pair_to_gamut(r, t, w);
        for c in 0..3 {
            assert!(r2[c] >= 0.0 && t2[c] >= 0.0);
            assert!((r2[c] + t2[c] - 1.0).abs() < 1e-12);
        }
        assert!(r2[0].abs() < 1e-12);
        // A reflectance above 1 in one channel is a negative transmittance there.
        let r = [1.04, 0.9, 0.8];
        let (r2, t2) = film_pair_to_gamut(r, r.map(|v| 1.0 - v), w);
        assert!(r2[0] <= 1.0 + 1e-12 && t2.iter().all(|v| *v >= 0.0));
        let ok = ([0.1, 0.2, 0.3], [0.9, 0.8, 0.7]);
        assert_eq!(film_pair_to_gamut(ok.0, ok.1, w), ok);
    }
}
