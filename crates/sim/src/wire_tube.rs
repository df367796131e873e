//! The wire itself as a closed tube mesh, so renders show what holds the film.
//!
//! Cross-sections follow the curve by parallel transport (rotation-minimising
//! frames) rather than a fixed up vector, which would twist the tube wherever the
//! tangent passes near it. A closed curve's transported frame comes back rotated by
//! its holonomy; that angle is spread evenly along the loop so the last ring meets
//! the first without a seam.

use crate::wire::Wire;
use crate::TriangleSoup;
use glam::DVec3;

/// Points a circle is sampled at for its tube: smooth at any screen size a film
/// is usually rendered at, and cheap (`sides × 192 × 2` triangles).
const CIRCLE_SEGMENTS: usize = 192;

/// A closed tube of `radius` around `wire` with `sides` vertices per cross-section
/// (at least 3), outward-facing triangles, watertight. Empty for a wire of fewer
/// than 3 distinct points or a non-positive radius.
pub fn tube(wire: &Wire, radius: f64, sides: usize) -> TriangleSoup {
    let pts = match wire {
        Wire::Circle { .. } => wire.sample(CIRCLE_SEGMENTS),
        Wire::Polyline { points } => points.clone(),
    };
    if !(radius > 0.0 && radius.is_finite()) {
        return TriangleSoup::default();
    }
    let radii = vec![radius; pts.len()];
    closed_tube(pts, radii, sides)
}

/// A closed tube round the loop `points` (the last joined to the first) whose radius
/// is `radii[i]` at `points[i]`: a Plateau border loop whose liquid varies along it.
/// Empty for fewer than 3 distinct points, mismatched lengths or a radius that is
/// not finite and positive.
pub fn closed_tube_with_radii(points: &[DVec3], radii: &[f64], sides: usize) -> TriangleSoup {
    if points.len() != radii.len() || !radii.iter().all(|r| *r > 0.0 && r.is_finite()) {
        return TriangleSoup::default();
    }
    closed_tube(points.to_vec(), radii.to_vec(), sides)
}

/// Points equal to their predecessor dropped, with their radii.
fn dedup(pts: &mut Vec<DVec3>, radii: &mut Vec<f64>) {
    let mut keep = 0;
    for i in 0..pts.len() {
        if keep == 0 || pts[i].distance_squared(pts[keep - 1]) != 0.0 {
            pts[keep] = pts[i];
            radii[keep] = radii[i];
            keep += 1;
        }
    }
    pts.truncate(keep);
    radii.truncate(keep);
}

fn closed_tube(mut pts: Vec<DVec3>, mut radii: Vec<f64>, sides: usize) -> TriangleSoup {
    dedup(&mut pts, &mut radii);
    if pts.len() > 1 && pts[0] == pts[pts.len() - 1] {
        pts.pop();
        radii.pop();
    }
    let n = pts.len();
    let sides = sides.max(3);
    if n < 3 {
        return TriangleSoup::default();
    }
    // Tangents: central differences, which bisect the corners of a polyline.
    let tangents: Vec<DVec3> = (0..n)
        .map(|i| {
            let d = pts[(i + 1) % n] - pts[(i + n - 1) % n];
            d.try_normalize()
                .unwrap_or_else(|| (pts[(i + 1) % n] - pts[i]).normalize_or_zero())
        })
        .collect();
    // Parallel transport of a normal around the loop (double reflection, Wang et
    // al. 2008), then once more onto the first tangent to measure the holonomy.
    let mut normals = Vec::with_capacity(n + 1);
    normals.push(tangents[0].any_orthonormal_vector());
    for i in 0..n {
        let (j, prev) = ((i + 1) % n, normals[i]);
        normals.push(transport(prev, pts[i], pts[j], tangents[i], tangents[j]));
    }
    let back = normals[n];
    let first = normals[0];
    let t0 = tangents[0];
    let holonomy = t0.dot(first.cross(back)).atan2(first.dot(back));
    let mut soup = TriangleSoup::default();
    soup.positions.reserve(n * sides);
    for i in 0..n {
        // Undo the share of the holonomy accumulated up to ring i.
        let angle = -holonomy * i as f64 / n as f64;
        let t = tangents[i];
        let nrm = rotate(normals[i], t, angle);
        let bin = t.cross(nrm);
        for k in 0..sides {
            let a = std::f64::consts::TAU * k as f64 / sides as f64;
            soup.positions
                .push(pts[i] + (nrm * a.cos() + bin * a.sin()) * radii[i]);
        }
    }
    let id = |ring: usize, k: usize| ((ring % n) * sides + k % sides) as u32;
    for i in 0..n {
        for k in 0..sides {
            let (a, b, c, d) = (id(i, k), id(i, k + 1), id(i + 1, k), id(i + 1, k + 1));
            // (nrm, bin, t) is right-handed, so this winding faces outward.
            soup.triangles.push([a, b, c]);
            soup.triangles.push([b, d, c]);
        }
    }
    soup
}

/// A tube of `radius` along the open curve `points` (at least 2 distinct points), with
/// `sides` vertices per cross-section and flat caps at both ends: watertight and
/// outward-facing, so a refracting material knows inside from outside. A Plateau
/// border between two corners is drawn with one; the frames are transported from the
/// first point, so an open curve needs no holonomy correction.
pub fn open_tube(points: &[DVec3], radius: f64, sides: usize) -> TriangleSoup {
    if !(radius > 0.0 && radius.is_finite()) {
        return TriangleSoup::default();
    }
    open_tube_with_radii(points, &vec![radius; points.len()], sides)
}

/// [`open_tube`] whose radius is `radii[i]` at `points[i]`: a Plateau border between
/// two corners, fatter where its liquid has gathered. Empty for mismatched lengths
/// or a radius that is not finite and positive.
pub fn open_tube_with_radii(points: &[DVec3], radii: &[f64], sides: usize) -> TriangleSoup {
    if points.len() != radii.len() || !radii.iter().all(|r| *r > 0.0 && r.is_finite()) {
        return TriangleSoup::default();
    }
    let (mut pts, mut radii) = (points.to_vec(), radii.to_vec());
    dedup(&mut pts, &mut radii);
    let n = pts.len();
    let sides = sides.max(3);
    if n < 2 {
        return TriangleSoup::default();
    }
    let tangents: Vec<DVec3> = (0..n)
        .map(|i| {
            let d = pts[(i + 1).min(n - 1)] - pts[i.saturating_sub(1)];
            d.normalize_or_zero()
        })
        .collect();
    let mut normal = tangents[0].any_orthonormal_vector();
    let mut soup = TriangleSoup::default();
    soup.positions.reserve(n * sides + 2);
    for i in 0..n {
        if i > 0 {
            normal = transport(normal, pts[i - 1], pts[i], tangents[i - 1], tangents[i]);
        }
        let t = tangents[i];
        let bin = t.cross(normal);
        for k in 0..sides {
            let a = std::f64::consts::TAU * k as f64 / sides as f64;
            soup.positions
                .push(pts[i] + (normal * a.cos() + bin * a.sin()) * radii[i]);
        }
    }
    let id = |ring: usize, k: usize| (ring * sides + k % sides) as u32;
    for i in 0..n - 1 {
        for k in 0..sides {
            let (a, b, c, d) = (id(i, k), id(i, k + 1), id(i + 1, k), id(i + 1, k + 1));
            soup.triangles.push([a, b, c]);
            soup.triangles.push([b, d, c]);
        }
    }
    // Caps: fans round the end points, wound to face along −t at the start and +t at
    // the end.
    let (start, end) = (soup.positions.len() as u32, soup.positions.len() as u32 + 1);
    soup.positions.push(pts[0]);
    soup.positions.push(pts[n - 1]);
    for k in 0..sides {
        soup.triangles.push([start, id(0, k + 1), id(0, k)]);
        soup.triangles.push([end, id(n - 1, k), id(n - 1, k + 1)]);
    }
    soup
}

/// `r` carried from the frame at `x0` (tangent `t0`) to `x1` (tangent `t1`).
fn transport(r: DVec3, x0: DVec3, x1: DVec3, t0: DVec3, t1: DVec3) -> DVec3 {
    let v1 = x1 - x0;
    let c1 = v1.length_squared();
    if c1 == 0.0 {
        return r;
    }
    let rl = r - v1 * (2.0 / c1 * v1.dot(r));
    let tl = t0 - v1 * (2.0 / c1 * v1.dot(t0));
    let v2 = t1 - tl;
    let c2 = v2.length_squared();
    let out = if c2 == 0.0 {
        rl
    } else {
        rl - v2 * (2.0 / c2 * v2.dot(rl))
    };
    // Keep it exactly normal to the tangent and unit, against drift over long loops.
    (out - t1 * t1.dot(out))
        .try_normalize()
        .unwrap_or_else(|| t1.any_orthonormal_vector())
}

/// `v` rotated by `angle` about the unit `axis` (Rodrigues).
fn rotate(v: DVec3, axis: DVec3, angle: f64) -> DVec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{BuildOptions, HalfedgeMesh};

    fn closed_volume(s: &TriangleSoup) -> f64 {
        s.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s.positions[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn ring_tube_is_a_watertight_torus_of_the_right_size() {
        let (big_r, r) = (1.0, 0.02);
        let w = Wire::circle(DVec3::new(0.5, -1.0, 2.0), DVec3::new(1.0, 1.0, 0.0), big_r);
        let s = tube(&w, r, 12);
        assert_eq!(s.positions.len(), CIRCLE_SEGMENTS * 12);
        let built = HalfedgeMesh::from_soup(&s, &BuildOptions::closed()).unwrap();
        assert_eq!(built.report.components.len(), 1);
        assert!(built.report.components[0].closed);
        // A torus: V − E + F = 0.
        let (v, f) = (s.positions.len() as i64, s.triangles.len() as i64);
        assert_eq!(v - 3 * f / 2 + f, 0);
        // Every vertex sits `r` from the wire, and the volume is 2π²Rr² (less the
        // polygonal shortfall of 12 sides and 192 segments, under 5%).
        for p in &s.positions {
            assert!((w.distance(*p) - r).abs() < 1e-3 * r, "{}", w.distance(*p));
        }
        let exact = 2.0 * std::f64::consts::PI.powi(2) * big_r * r * r;
        let v = closed_volume(&s);
        assert!(v > 0.0, "inward-facing tube: volume {v}");
        assert!((v - exact).abs() < 0.05 * exact, "{v} vs {exact}");
    }

    #[test]
    fn open_tube_is_a_watertight_capped_cylinder() {
        // A bent curve: two straight legs of length 1 at a right angle.
        let pts = [
            DVec3::ZERO,
            DVec3::X * 0.5,
            DVec3::X,
            DVec3::new(1.0, 0.5, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
        ];
        let r = 0.05;
        let s = open_tube(&pts, r, 16);
        let built = HalfedgeMesh::from_soup(&s, &BuildOptions::closed()).unwrap();
        assert_eq!(built.report.components.len(), 1);
        assert!(built.report.components[0].closed);
        // A sphere's topology: V − E + F = 2.
        let (v, f) = (s.positions.len() as i64, s.triangles.len() as i64);
        assert_eq!(v - 3 * f / 2 + f, 2);
        assert!(closed_volume(&s) > 0.0, "inward-facing tube");
        // Straight, its volume is the 16-gon's area times the length.
        let straight = open_tube(&[DVec3::ZERO, DVec3::X, DVec3::X * 2.0], r, 16);
        let polygon = 8.0 * (std::f64::consts::TAU / 16.0).sin() * r * r;
        let vol = closed_volume(&straight);
        assert!(
            (vol - 2.0 * polygon).abs() < 1e-12,
            "{vol} vs {}",
            2.0 * polygon
        );
        assert!(open_tube(&pts[..1], r, 8).triangles.is_empty());
        assert!(open_tube(&pts, -1.0, 8).triangles.is_empty());
    }

    #[test]
    fn polyline_tube_closes_without_a_twist_seam() {
        // A non-planar square loop: its transported frame returns rotated, which the
        // holonomy spread must absorb, so the last ring lines up with the first.
        let pts = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.3),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.3),
        ];
        let w = Wire::Polyline { points: pts };
        let s = tube(&w, 0.05, 8);
        assert!(closed_volume(&s) > 0.0);
        // The quad strip between the last ring and the first is not twisted: its
        // edges along the curve are no longer than those elsewhere.
        let len = |a: usize, b: usize| s.positions[a].distance(s.positions[b]);
        let n = 4;
        for k in 0..8 {
            let seam = len((n - 1) * 8 + k, k);
            let inner = len(k, 8 + k);
            assert!(seam < inner * 1.05, "seam {seam} vs {inner}");
        }
        assert!(tube(
            &Wire::Polyline {
                points: vec![DVec3::ZERO, DVec3::X]
            },
            0.1,
            8
        )
        .triangles
        .is_empty());
        assert!(tube(&w, 0.0, 8).triangles.is_empty());
    }

    #[test]
    fn tubes_with_radii_follow_them_ring_by_ring() {
        let pts: Vec<DVec3> = (0..6)
            .map(|i| DVec3::new((i as f64).cos(), (i as f64).sin(), 0.1 * i as f64))
            .collect();
        let radii: Vec<f64> = (0..6).map(|i| 0.01 + 0.01 * i as f64).collect();
        let sides = 8;
        for closed in [false, true] {
            let s = if closed {
                closed_tube_with_radii(&pts, &radii, sides)
            } else {
                open_tube_with_radii(&pts, &radii, sides)
            };
            let built = HalfedgeMesh::from_soup(&s, &BuildOptions::closed()).unwrap();
            assert!(built.report.components[0].closed);
            assert!(closed_volume(&s) > 0.0);
            for (i, (p, r)) in pts.iter().zip(&radii).enumerate() {
                for k in 0..sides {
                    let d = s.positions[i * sides + k].distance(*p);
                    assert!((d - r).abs() < 1e-12, "ring {i}: {d} vs {r}");
                }
            }
            assert!(if closed {
                closed_tube_with_radii(&pts, &radii[1..], sides)
            } else {
                open_tube_with_radii(&pts, &[0.0; 6], sides)
            }
            .triangles
            .is_empty());
        }
        // One radius everywhere is the plain tube, bit for bit.
        assert_eq!(
            open_tube_with_radii(&pts, &[0.05; 6], sides).positions,
            open_tube(&pts, 0.05, sides).positions
        );
        let loop_ = Wire::Polyline {
            points: pts.clone(),
        };
        assert_eq!(
            closed_tube_with_radii(&pts, &[0.05; 6], sides).positions,
            tube(&loop_, 0.05, sides).positions
        );
    }
}
