//! The standard double bubble: two spherical caps and a spherical wall meeting at
//! 120° on one circle (Hutchings, Morgan, Ritoré & Ros 2002 proved it minimal).
//!
//! Geometry (the table in `shared/design/foams.md`): centres `d` apart with
//! `d² = r1² + r2² − r1·r2`; the wall's curvature is the pressure difference,
//! `1/r3 = 1/r1 − 1/r2`, so it bulges into the larger bubble and is flat for equal
//! radii; the border circle has radius `ρ = (√3/2)·r1·r2/d`.
//!
//! Layout: the border circle lies in the plane `z = 0` around the Z axis, bubble 1
//! below (`z < 0` side), bubble 2 above. Each of the three pieces is meshed as rings
//! from its pole to the border ring (rings about `(√3/2)·h` apart, each with
//! `≈ circumference / h` vertices, neighbouring rings zipped), and all three share
//! the border ring's vertices.

use std::f64::consts::TAU;

use glam::DVec3;

use super::builder::{segments, Builder};
use crate::foam::LabelledSoup;

/// Faces the default edge length aims at, whatever the radii.
const DEFAULT_FACES: f64 = 4000.0;

/// Area of an equilateral triangle of unit edge.
const EQUILATERAL: f64 = 0.433_012_701_892_219_3;

/// The analytic double bubble, as the builders and the tests use it.
#[derive(Clone, Copy, Debug)]
struct Lens {
    /// Border circle radius ρ.
    rho: f64,
    /// Signed heights of the three poles above the border plane: bubble 1's outer cap
    /// (negative), bubble 2's (positive), the wall (towards the larger bubble).
    poles: [f64; 3],
}

impl Lens {
    fn new(r1: f64, r2: f64) -> Self {
        let d = (r1 * r1 + r2 * r2 - r1 * r2).sqrt();
        let rho = 0.75f64.sqrt() * r1 * r2 / d;
        // Signed distance from centre 1 to the border plane, towards centre 2.
        let x1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let x2 = d - x1;
        // Sagitta of the wall, written so that equal radii give exactly 0.
        let kappa = 1.0 / r1 - 1.0 / r2;
        let s = kappa * rho * rho / (1.0 + (1.0 - kappa * kappa * rho * rho).sqrt());
        Lens {
            rho,
            poles: [-(r1 + x1), r2 + x2, s],
        }
    }
}

/// The default edge length of [`double_bubble`]: about 4000 faces, but no more than
/// 0.3 of the smaller radius (which gives more faces for radius ratios past ≈ 4).
/// Volumes are then low by ≈ 0.4·(h/r)² of each bubble's own radius r (inscribed
/// polyhedron): 0.43% for `double:1,1`.
pub fn double_edge(r1: f64, r2: f64) -> f64 {
    let lens = Lens::new(r1, r2);
    // A cap of base radius a and height H has area π(a² + H²).
    let area: f64 = lens
        .poles
        .iter()
        .map(|h| std::f64::consts::PI * (lens.rho * lens.rho + h * h))
        .sum();
    (area / (DEFAULT_FACES * EQUILATERAL))
        .sqrt()
        .min(0.3 * r1.min(r2))
}

/// The standard double bubble of radii `r1` (region 1) and `r2` (region 2), either
/// order, with edges about `h` long. Region 0 is the air; the wall's faces are
/// labelled `[1, 2]` (normal from bubble 1 into bubble 2), the outer caps `[1, 0]`
/// and `[2, 0]`. Radii and `h` must be positive and finite; `h` is clamped to at
/// least `min(r1, r2)/1000` so a bad caller cannot ask for billions of faces.
pub fn double_bubble(r1: f64, r2: f64, h: f64) -> LabelledSoup {
    let h = h.max(1e-3 * r1.min(r2));
    let lens = Lens::new(r1, r2);
    let rho = lens.rho;
    let mut b = Builder::default();
    let n = segments(TAU * rho, h, 6);
    let border: Vec<u32> = (0..n)
        .map(|j| {
            let t = TAU * j as f64 / n as f64;
            b.vertex(DVec3::new(rho * t.cos(), rho * t.sin(), 0.0))
        })
        .collect();
    // (pole height, label, whether the label's normal points to +z at the pole).
    let pieces = [
        (lens.poles[0], [1, 0], false),
        (lens.poles[1], [2, 0], true),
        (lens.poles[2], [1, 2], true),
    ];
    for (height, label, up) in pieces {
        cap(&mut b, rho, height, &border, label, up, h);
    }
    b.finish(3)
}

/// Meshes the surface of revolution through the border circle (radius `rho` in
/// `z = 0`, vertices `border`) and the pole `(0, 0, height)`: a spherical cap, or
/// the flat disc when `height` is 0. Its faces' normals point to `+z` at the pole
/// when `up`.
fn cap(b: &mut Builder, rho: f64, height: f64, border: &[u32], label: [u32; 2], up: bool, h: f64) {
    let sign = if up { 1.0 } else { -1.0 };
    let profile = Profile::new(rho, height);
    let point = |u: f64, t: f64| profile.point(u, t);
    let normal = |p: DVec3| profile.up(p) * sign;
    let length = profile.meridian();
    let rings = segments(length, 0.75f64.sqrt() * h, 1);
    let mut previous = vec![b.vertex(point(0.0, 0.0))];
    for k in 1..=rings {
        let ring: Vec<u32> = if k == rings {
            // Start at the border vertex nearest the previous ring's first.
            let first = b.positions[previous[0] as usize];
            let start = (0..border.len())
                .min_by(|&i, &j| {
                    let d = |v: usize| b.positions[border[v] as usize].distance_squared(first);
                    d(i).total_cmp(&d(j))
                })
                .unwrap_or(0);
            (0..=border.len())
                .map(|j| border[(start + j) % border.len()])
                .collect()
        } else {
            let u = k as f64 / rings as f64;
            let circumference = TAU * point(u, 0.0).truncate().length();
            let count = segments(circumference, h, 3);
            // Alternate rings start half a step on, like the rows of a triangle grid.
            let shift = 0.5 * (k % 2) as f64;
            let first = b.positions.len() as u32;
            for j in 0..count {
                b.vertex(point(u, TAU * (j as f64 + shift) / count as f64));
            }
            (0..=count as u32)
                .map(|j| first + j % count as u32)
                .collect()
        };
        b.zip(&previous, &ring, label, &normal);
        previous = ring;
    }
}

/// The meridian of a cap from its pole to the border circle.
enum Profile {
    /// The disc of radius `rho` in `z = 0`.
    Flat { rho: f64 },
    /// A sphere arc from the pole to polar angle `theta`, seen from `centre` with the
    /// pole on the `side` (±1) of the Z axis.
    Sphere {
        centre: DVec3,
        radius: f64,
        theta: f64,
        side: f64,
    },
}

impl Profile {
    fn new(rho: f64, height: f64) -> Self {
        if height == 0.0 {
            return Profile::Flat { rho };
        }
        let side = height.signum();
        let radius = (rho * rho + height * height) / (2.0 * height.abs());
        let centre = DVec3::new(0.0, 0.0, height - side * radius);
        Profile::Sphere {
            centre,
            radius,
            // Polar angle of the border seen from the centre, from the pole's side.
            theta: rho.atan2(-side * centre.z),
            side,
        }
    }

    /// The point at meridian fraction `u` (0 the pole, 1 the border) and azimuth `t`.
    fn point(&self, u: f64, t: f64) -> DVec3 {
        match *self {
            Profile::Flat { rho } => DVec3::new(rho * u * t.cos(), rho * u * t.sin(), 0.0),
            Profile::Sphere {
                centre,
                radius,
                theta,
                side,
            } => {
                let (sin, cos) = (u * theta).sin_cos();
                centre + radius * DVec3::new(sin * t.cos(), sin * t.sin(), side * cos)
            }
        }
    }

    fn meridian(&self) -> f64 {
        match *self {
            Profile::Flat { rho } => rho,
            Profile::Sphere { radius, theta, .. } => radius * theta,
        }
    }

    /// A normal at `p` pointing to `+z` at the pole.
    fn up(&self, p: DVec3) -> DVec3 {
        match *self {
            Profile::Flat { .. } => DVec3::Z,
            Profile::Sphere { centre, side, .. } => (p - centre) * side,
        }
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::super::builder::checks;
    use super::*;

    /// Volumes of the two bubbles from the spherical-cap formula alone: bubble i is
    /// the part of ball i beyond the radical plane, plus (bubble 1) or minus
    /// (bubble 2) the cap of the wall sphere r3 bulging past that plane.
    pub(super) fn analytic_volumes(r1: f64, r2: f64) -> [f64; 2] {
        let d = (r1 * r1 + r2 * r2 - r1 * r2).sqrt();
        let x1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let a = (r1 * r1 - x1 * x1).sqrt();
        // Cap volume from the sphere radius and the height: πH²(3R − H)/3.
        let cap = |radius: f64, height: f64| PI * height * height * (3.0 * radius - height) / 3.0;
        let wall = if r1 == r2 {
            0.0
        } else {
            let r3 = r1 * r2 / (r2 - r1);
            let sag = r3.signum() * (r3.abs() - (r3 * r3 - a * a).sqrt());
            sag.signum() * cap(r3.abs(), sag.abs())
        };
        [cap(r1, r1 + x1) + wall, cap(r2, r2 + d - x1) - wall]
    }

    fn radius_on_axis(p: DVec3) -> f64 {
        p.truncate().length()
    }

    #[test]
    fn double_bubbles_validate_with_lens_volumes() {
        for (r1, r2) in [(1.0, 1.0), (1.0, 2.0), (2.0, 1.0), (0.7, 1.3), (1.0, 5.0)] {
            let h = double_edge(r1, r2);
            let foam = double_bubble(r1, r2, h);
            foam.validate().unwrap();
            checks::assert_welded(&foam);
            let faces = foam.soup.triangles.len();
            if r1.max(r2) < 4.0 * r1.min(r2) {
                assert!((3500..=4500).contains(&faces), "{r1},{r2}: {faces} faces");
            }
            let v = foam.region_volumes();
            let exact = analytic_volumes(r1, r2);
            for (k, r) in [r1, r2].into_iter().enumerate() {
                let err = (v[k + 1] - exact[k]).abs() / exact[k];
                // An inscribed polyhedron: measured ≈ 0.35..0.5·(h/r)² low (0.43%
                // for 1,1, 1.35% for the small bubble of 1,2).
                let bound = 0.6 * (h / r).powi(2);
                assert!(
                    err < bound,
                    "{r1},{r2}: region {} volume error {err}",
                    k + 1
                );
                if r1 == 1.0 && r2 == 1.0 {
                    assert!(err < 5e-3);
                }
            }
            // One border ring, its edges the only ones with 3 faces.
            let hist = foam.edge_face_histogram();
            let ring = (TAU * Lens::new(r1, r2).rho / h).round() as usize;
            assert_eq!(hist.len(), 4, "{hist:?}");
            assert_eq!(hist[3], ring);
            assert_eq!(hist[1], 0);
        }
    }

    #[test]
    fn volume_error_shrinks_with_h() {
        let (r1, r2) = (1.0, 2.0);
        let exact = analytic_volumes(r1, r2);
        let err = |h: f64| {
            let v = double_bubble(r1, r2, h).region_volumes();
            ((v[1] - exact[0]) / exact[0])
                .abs()
                .max(((v[2] - exact[1]) / exact[1]).abs())
        };
        let h = double_edge(r1, r2);
        let (coarse, fine) = (err(h), err(h / 2.0));
        // Second order: halving h divides the error by about 4.
        assert!(fine < coarse / 3.0, "{coarse} → {fine}");
    }

    #[test]
    fn border_is_the_analytic_circle_with_120_degree_angles() {
        for (r1, r2) in [(1.0f64, 1.0f64), (1.0, 2.0), (3.0, 2.0)] {
            let d: f64 = (r1 * r1 + r2 * r2 - r1 * r2).sqrt();
            let rho = 0.75f64.sqrt() * r1 * r2 / d;
            let h = double_edge(r1, r2);
            let foam = double_bubble(r1, r2, h);
            let edges = checks::edge_faces(&foam);
            let mut border = 0;
            for (e, faces) in &edges {
                if faces.len() == 3 {
                    border += 1;
                    for &v in e {
                        let p = foam.soup.positions[v as usize];
                        assert!((radius_on_axis(p) - rho).abs() < 1e-12 && p.z.abs() < 1e-12);
                        // The border plane is the radical plane: both spheres pass.
                    }
                    let mut labels: Vec<[u32; 2]> = faces.iter().map(|&f| foam.labels[f]).collect();
                    labels.sort_unstable();
                    assert_eq!(labels, vec![[1, 0], [1, 2], [2, 0]]);
                }
            }
            assert!(border > 0);
            let (mean, max, n) = checks::border_angle_deviation(&foam);
            assert_eq!(n, border);
            // Only discretisation: each cap's faces lean off its tangent plane by half
            // the arc they span, ≈ (√3/4)·h/R rad. Measured at the default h (h/r
            // 0.11..0.18): mean 20..26·h/r degrees, max 37..48·h/r.
            let rel = h / r1.min(r2);
            assert!(
                mean < 30.0 * rel && max < 55.0 * rel,
                "{r1},{r2}: {mean}° mean, {max}° max"
            );
            // At h = r/20: mean 1.4°, max 2.7° for 1,1.
            let fine = double_bubble(r1, r2, 0.05 * r1.min(r2));
            let (fine_mean, fine_max, _) = checks::border_angle_deviation(&fine);
            assert!(
                fine_mean < 1.6 && fine_max < 3.2,
                "{fine_mean}° mean, {fine_max}° max"
            );
        }
    }

    #[test]
    fn wall_is_the_r3_sphere_and_caps_are_theirs() {
        let (r1, r2) = (1.0, 2.0);
        // Table: r3 = 2, d = √3, border radius 1; centre 1 on the border plane.
        let foam = double_bubble(r1, r2, double_edge(r1, r2));
        let c1 = DVec3::ZERO;
        let c2 = DVec3::new(0.0, 0.0, 3f64.sqrt());
        let c3 = DVec3::new(0.0, 0.0, -3f64.sqrt());
        for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
            let (centre, radius) = match l {
                [1, 0] => (c1, r1),
                [2, 0] => (c2, r2),
                _ => (c3, 2.0),
            };
            for &v in t {
                let p = foam.soup.positions[v as usize];
                assert!((p.distance(centre) - radius).abs() < 1e-12, "{l:?} {p}");
            }
            // Outward: the normal points away from the cap's centre.
            let [a, b, c] = t.map(|v| foam.soup.positions[v as usize]);
            assert!((b - a).cross(c - a).dot((a + b + c) / 3.0 - centre) > 0.0);
        }
    }

    #[test]
    fn triangles_are_near_equilateral_and_deterministic() {
        let foam = double_bubble(1.0, 2.0, double_edge(1.0, 2.0));
        let min = checks::min_angle(&foam);
        let ratio = checks::edge_ratio(&foam);
        assert!(
            min > 30.0 && ratio < 2.5,
            "min angle {min}°, edge ratio {ratio}"
        );
        assert_eq!(foam, double_bubble(1.0, 2.0, double_edge(1.0, 2.0)));
    }
}
