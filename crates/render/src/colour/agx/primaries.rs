//! AgX's inset and outset matrices from their parameters. AgX describes each as a new set
//! of primaries drawn on the chromaticity diagram: every primary of a reference triangle
//! is turned about the white point by a few degrees, followed along that direction to the
//! triangle's edge, and pulled toward white by a fraction of its distance. The matrix
//! takes RGB in those primaries to RGB in the reference ones (same white, same XYZ).
//!
//! Blender's formation computes both on the Rec.709 triangle and applies them to Rec.2020
//! values (the LUT's header names the parameters; its `AgX Log` colour space publishes
//! the resulting inset matrix, which the tests reproduce).

use crate::colour::spaces::{invert, mul, rgb_to_xyz, Chromaticities, M3};

/// Primaries of `base` turned by `rotate_deg` (counter-clockwise on the xy diagram, about
/// the white) to the triangle's edge and moved toward white by `inset` of the way.
pub fn moved_primaries(
    base: &Chromaticities,
    rotate_deg: [f64; 3],
    inset: [f64; 3],
) -> Chromaticities {
    let w = base.white;
    let corners = [base.red, base.green, base.blue];
    let moved: [[f64; 2]; 3] = [0, 1, 2].map(|k| {
        let (s, c) = rotate_deg[k].to_radians().sin_cos();
        let p = [corners[k][0] - w[0], corners[k][1] - w[1]];
        let d = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
        let t = exit_distance(&corners, w, d);
        let f = (1.0 - inset[k]) * t;
        [w[0] + f * d[0], w[1] + f * d[1]]
    });
    Chromaticities {
        red: moved[0],
        green: moved[1],
        blue: moved[2],
        white: w,
    }
}

/// The smallest `t > 0` with `w + t·d` on an edge of the triangle (`w` inside it).
fn exit_distance(tri: &[[f64; 2]; 3], w: [f64; 2], d: [f64; 2]) -> f64 {
    let mut best = f64::INFINITY;
    for k in 0..3 {
        let (a, b) = (tri[k], tri[(k + 1) % 3]);
        let e = [b[0] - a[0], b[1] - a[1]];
        // w + t d = a + u e, by Cramer's rule.
        let det = -d[0] * e[1] + d[1] * e[0];
        if det.abs() < 1e-15 {
            continue;
        }
        let r = [a[0] - w[0], a[1] - w[1]];
        let t = (-r[0] * e[1] + r[1] * e[0]) / det;
        let u = (d[0] * r[1] - d[1] * r[0]) / det;
        if t > 0.0 && (-1e-12..=1.0 + 1e-12).contains(&u) {
            best = best.min(t);
        }
    }
    best
}

/// RGB in `moved` → RGB in `base` (the inset direction; invert it for an outset).
pub fn moved_to_base(base: &Chromaticities, moved: &Chromaticities) -> M3 {
    mul(&invert(&rgb_to_xyz(base)), &rgb_to_xyz(moved))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::spaces::REC709;

    #[test]
    fn no_rotation_no_inset_is_the_identity() {
        let m = moved_to_base(&REC709, &moved_primaries(&REC709, [0.0; 3], [0.0; 3]));
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12, "{m:?}");
            }
        }
    }

    #[test]
    fn a_rotated_primary_lands_on_the_edge_and_an_inset_one_inside() {
        let m = moved_primaries(&REC709, [10.0, 0.0, 0.0], [0.0, 0.5, 0.0]);
        // Red turned toward green stays on the red-green edge (the line through both).
        let (r, g) = (REC709.red, REC709.green);
        let cross = (g[0] - r[0]) * (m.red[1] - r[1]) - (g[1] - r[1]) * (m.red[0] - r[0]);
        assert!(cross.abs() < 1e-12, "{:?}", m.red);
        assert!(
            m.red[1] > r[1],
            "counter-clockwise is toward green: {:?}",
            m.red
        );
        // Green halfway to white.
        let half = |c: usize| 0.5 * (g[c] + REC709.white[c]);
        assert!((m.green[0] - half(0)).abs() < 1e-12 && (m.green[1] - half(1)).abs() < 1e-12);
    }
}
