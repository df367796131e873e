//! Exact-in-f64 distances between the pieces of two triangles: point–triangle and
//! segment–segment after Ericson, *Real-Time Collision Detection* (2005), §5.1.5
//! (`ClosestPtPointTriangle`, by Voronoi regions) and §5.1.9
//! (`ClosestPtSegmentSegment`), and the triangle–triangle distance as the least of
//! the 6 vertex–triangle and 9 edge–edge distances (the closest pair of two disjoint
//! triangles has a vertex of one or a point on an edge of each), or 0 where an edge
//! of one pierces the other.
//!
//! Everything is squared distance (no square root in the hot loop). The figures are
//! what f64 arithmetic gives, not certified bounds: the contact step bound
//! ([`super::clearance`]) leaves a margin for their rounding.

use glam::DVec3;

/// Squared distance from `p` to the closed triangle `abc`.
pub fn point_triangle_sq(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length_squared();
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + ab * v)).length_squared();
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length_squared();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + ac * w)).length_squared();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + (c - b) * w)).length_squared();
    }
    let sum = va + vb + vc;
    if !(sum > 0.0 && sum.is_finite()) {
        // Collinear corners: the triangle is its three edges.
        return segment_segment_sq(p, p, a, b)
            .min(segment_segment_sq(p, p, b, c))
            .min(segment_segment_sq(p, p, c, a));
    }
    let v = vb / sum;
    let w = vc / sum;
    (p - (a + ab * v + ac * w)).length_squared()
}

/// Squared distance between the closed segments `p1q1` and `p2q2` (either may be a
/// point).
pub fn segment_segment_sq(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    let (s, t) = if a <= 0.0 && e <= 0.0 {
        (0.0, 0.0)
    } else if a <= 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let s = if denom > 0.0 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    (p1 + d1 * s - (p2 + d2 * t)).length_squared()
}

/// Whether the segment `pq` crosses the plane of `abc` at a point of the closed
/// triangle. A segment lying in the plane is not counted: where it meets the
/// triangle, an endpoint lies in it or it crosses an edge, which the point and edge
/// distances see.
fn segment_pierces(p: DVec3, q: DVec3, [a, b, c]: [DVec3; 3]) -> bool {
    let n = (b - a).cross(c - a);
    let dp = n.dot(p - a);
    let dq = n.dot(q - a);
    if dp * dq > 0.0 || (dp == 0.0 && dq == 0.0) || !(dp - dq).is_finite() {
        return false;
    }
    let x = p + (q - p) * (dp / (dp - dq));
    (b - a).cross(x - a).dot(n) >= 0.0
        && (c - b).cross(x - b).dot(n) >= 0.0
        && (a - c).cross(x - c).dot(n) >= 0.0
}

/// Squared distance between the closed segment `pq` and the closed triangle `t`.
pub fn segment_triangle_sq(p: DVec3, q: DVec3, t: [DVec3; 3]) -> f64 {
    if segment_pierces(p, q, t) {
        return 0.0;
    }
    let [a, b, c] = t;
    point_triangle_sq(p, a, b, c)
        .min(point_triangle_sq(q, a, b, c))
        .min(segment_segment_sq(p, q, a, b))
        .min(segment_segment_sq(p, q, b, c))
        .min(segment_segment_sq(p, q, c, a))
}

/// Squared distance between two closed triangles (0 where they meet).
pub fn triangle_triangle_sq(t: [DVec3; 3], u: [DVec3; 3]) -> f64 {
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let (c, d) = (u[k], u[(k + 1) % 3]);
        if segment_pierces(a, b, u) || segment_pierces(c, d, t) {
            return 0.0;
        }
    }
    let mut best = f64::INFINITY;
    for k in 0..3 {
        best = best
            .min(point_triangle_sq(t[k], u[0], u[1], u[2]))
            .min(point_triangle_sq(u[k], t[0], t[1], t[2]));
        let (a, b) = (t[k], t[(k + 1) % 3]);
        for l in 0..3 {
            best = best.min(segment_segment_sq(a, b, u[l], u[(l + 1) % 3]));
        }
    }
    best
}

/// The squared clearance of two faces of one mesh that touches nothing but what
/// they share by index: the distance whose vanishing is necessary for them to meet
/// anywhere else, so that no motion smaller than it can make them cross.
///
/// - **no shared vertex:** the triangle–triangle distance;
/// - **one shared vertex `v`:** their intersection is convex and holds `v`, so if it
///   is more than `{v}` it reaches an edge opposite `v` of one of them (an edge
///   through `v` that ran into the other triangle ends in it or leaves it through
///   an opposite edge): the lesser distance of either opposite edge to the other
///   triangle;
/// - **a shared edge `va`, apexes `b` (of `t`) and `c` (of `u`):** outside the edge
///   they meet only when coplanar with `b` and `c` on one side of it, where `b` lies
///   in `u`, `c` in `t`, or the edges `vb`, `ac` or `ab`, `vc` cross: the least of
///   those four distances (in a flat sheet, about the triangle height);
/// - **three shared vertices:** a duplicate face; `None` (nothing can be promised).
pub fn pair_clearance_sq(positions: &[DVec3], t: [u32; 3], u: [u32; 3]) -> Option<f64> {
    let p = |i: u32| positions[i as usize];
    let in_u = t.map(|i| u.contains(&i));
    let shared = in_u.iter().filter(|&&s| s).count();
    let tp = t.map(p);
    let up = u.map(p);
    match shared {
        0 => Some(triangle_triangle_sq(tp, up)),
        1 => {
            let k = in_u.iter().position(|&s| s).unwrap_or(0);
            let v = t[k];
            let l = u.iter().position(|&i| i == v).unwrap_or(0);
            let ot = (tp[(k + 1) % 3], tp[(k + 2) % 3]);
            let ou = (up[(l + 1) % 3], up[(l + 2) % 3]);
            Some(segment_triangle_sq(ot.0, ot.1, up).min(segment_triangle_sq(ou.0, ou.1, tp)))
        }
        2 => {
            let k = in_u.iter().position(|&s| !s).unwrap_or(0);
            let b = tp[k];
            let l = u.iter().position(|i| !t.contains(i)).unwrap_or(0);
            let c = up[l];
            let (v, a) = (tp[(k + 1) % 3], tp[(k + 2) % 3]);
            Some(
                point_triangle_sq(b, up[0], up[1], up[2])
                    .min(point_triangle_sq(c, tp[0], tp[1], tp[2]))
                    .min(segment_segment_sq(v, b, a, c))
                    .min(segment_segment_sq(a, b, v, c)),
            )
        }
        _ => None,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::foam::intersect::triangles_intersect;

    /// A small deterministic generator (SplitMix64), so the sampled checks need no
    /// dependency and replay exactly.
    pub(crate) struct Rng(pub u64);
    impl Rng {
        pub fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        pub fn vec(&mut self, scale: f64) -> DVec3 {
            DVec3::new(self.next() - 0.5, self.next() - 0.5, self.next() - 0.5) * (2.0 * scale)
        }
    }

    fn tri_point(t: [DVec3; 3], u: f64, v: f64) -> DVec3 {
        let (u, v) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v
    }

    /// Brute force: the least distance over a barycentric grid of both triangles
    /// (an upper bound of the true distance that converges to it).
    fn sampled(t: [DVec3; 3], u: [DVec3; 3], n: usize) -> f64 {
        let pts = |t: [DVec3; 3]| {
            let mut v = Vec::new();
            for i in 0..=n {
                for j in 0..=(n - i) {
                    v.push(tri_point(t, i as f64 / n as f64, j as f64 / n as f64));
                }
            }
            v
        };
        let (a, b) = (pts(t), pts(u));
        let mut best = f64::INFINITY;
        for p in &a {
            for q in &b {
                best = best.min(p.distance(*q));
            }
        }
        best
    }

    #[test]
    fn known_configurations() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        // A parallel copy 0.5 above: 0.5.
        let up = t.map(|p| p + DVec3::Z * 0.5);
        assert!((triangle_triangle_sq(t, up).sqrt() - 0.5).abs() < 1e-15);
        // Point above the interior, beyond a vertex, beyond an edge.
        let d = point_triangle_sq(DVec3::new(0.25, 0.25, 2.0), t[0], t[1], t[2]);
        assert!((d - 4.0).abs() < 1e-15);
        let d = point_triangle_sq(DVec3::new(-3.0, -4.0, 0.0), t[0], t[1], t[2]);
        assert!((d - 25.0).abs() < 1e-12);
        let d = point_triangle_sq(DVec3::new(0.5, -2.0, 0.0), t[0], t[1], t[2]);
        assert!((d - 4.0).abs() < 1e-12);
        // Crossed skew segments one apart, parallel segments, a point segment.
        let d = segment_segment_sq(
            -DVec3::X,
            DVec3::X,
            DVec3::new(0.0, -1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        );
        assert!((d - 1.0).abs() < 1e-15);
        let d = segment_segment_sq(
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(2.0, 1.0, 0.0),
            DVec3::new(3.0, 1.0, 0.0),
        );
        assert!((d - 2.0).abs() < 1e-12);
        let d = segment_segment_sq(DVec3::Y, DVec3::Y, DVec3::ZERO, DVec3::X);
        assert!((d - 1.0).abs() < 1e-15);
        // An edge piercing the interior: 0 although no vertex or edge pair is close.
        let pierce = [
            DVec3::new(0.2, 0.2, -1.0),
            DVec3::new(0.2, 0.2, 1.0),
            DVec3::new(5.0, 5.0, 0.0),
        ];
        assert_eq!(triangle_triangle_sq(t, pierce), 0.0);
        // Edge-to-edge closest pair (two triangles crossed like an X, 0.3 apart).
        let a = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        let b = [
            DVec3::new(0.0, -1.0, 0.3),
            DVec3::new(0.0, 1.0, 0.3),
            DVec3::new(0.0, 0.0, 1.3),
        ];
        assert!((triangle_triangle_sq(a, b).sqrt() - 0.3).abs() < 1e-15);
    }

    /// Against a dense barycentric sampling on random pairs: never above the sampled
    /// distance, and within the sampling's resolution of it; 0 exactly where the exact
    /// predicate says they meet.
    #[test]
    fn matches_dense_sampling_on_random_pairs() {
        let mut rng = Rng(7);
        let n = 40;
        for case in 0..300 {
            let t = [rng.vec(1.0), rng.vec(1.0), rng.vec(1.0)];
            let offset = rng.vec(1.2);
            let u = [
                rng.vec(1.0) + offset,
                rng.vec(1.0) + offset,
                rng.vec(1.0) + offset,
            ];
            let d = triangle_triangle_sq(t, u).sqrt();
            let s = sampled(t, u, n);
            let diam = t.iter().chain(&u).map(|p| p.length()).fold(0.0, f64::max) * 2.0;
            assert!(d <= s + 1e-12, "case {case}: {d} above sampled {s}");
            assert!(
                s - d <= 2.0 * diam / n as f64,
                "case {case}: {d} vs sampled {s}"
            );
            let mut pos = t.to_vec();
            pos.extend(u);
            let meet = triangles_intersect(&pos, [0, 1, 2], [3, 4, 5]);
            assert_eq!(meet, d == 0.0, "case {case}: meet {meet}, distance {d}");
        }
    }

    #[test]
    fn pair_clearance_of_a_flat_fan_is_about_the_height() {
        // A hexagonal fan around the origin, unit edges: every clearance is
        // √3/2 (edge sharing: the apex heights; one shared vertex: the far corner's
        // distance to the near edge).
        let mut pos = vec![DVec3::ZERO];
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::PI / 3.0;
            pos.push(DVec3::new(a.cos(), a.sin(), 0.0));
        }
        let tri = |k: u32| [0, 1 + k, 1 + (k + 1) % 6];
        let h = 3f64.sqrt() / 2.0;
        let edge = pair_clearance_sq(&pos, tri(0), tri(1)).unwrap().sqrt();
        assert!((edge - h).abs() < 1e-12, "{edge}");
        let vertex = pair_clearance_sq(&pos, tri(0), tri(2)).unwrap().sqrt();
        assert!((vertex - h).abs() < 1e-12, "{vertex}");
        let opposite = pair_clearance_sq(&pos, tri(0), tri(3)).unwrap().sqrt();
        // The far edge's distance to the shared corner.
        assert!((opposite - h).abs() < 1e-12, "{opposite}");
        assert_eq!(pair_clearance_sq(&pos, tri(0), tri(0)), None);
    }

    /// A fold: the shared-edge clearance vanishes when the apex of one face is
    /// turned down onto the other, and the shared-vertex one when an opposite edge
    /// is pushed through the other face, as the exact predicate says they meet.
    #[test]
    fn pair_clearance_vanishes_at_contact() {
        let mut pos = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::new(0.5, -1.0, 0.0),
        ];
        // Shared edge 0-1; fold the apex 3 over onto the other side at z = 0.
        pos[3] = DVec3::new(0.5, 0.5, 0.0);
        assert!(triangles_intersect(&pos, [0, 1, 2], [1, 0, 3]));
        assert_eq!(pair_clearance_sq(&pos, [0, 1, 2], [1, 0, 3]), Some(0.0));
        pos[3] = DVec3::new(0.5, 0.5, 0.1);
        assert!(!triangles_intersect(&pos, [0, 1, 2], [1, 0, 3]));
        assert!(pair_clearance_sq(&pos, [0, 1, 2], [1, 0, 3]).unwrap() > 0.0);
        // One shared vertex 0; the other face's far edge pierces the first.
        let pos = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(0.3, 0.3, -1.0),
            DVec3::new(0.3, 0.3, 1.0),
        ];
        assert!(triangles_intersect(&pos, [0, 1, 2], [0, 3, 4]));
        assert_eq!(pair_clearance_sq(&pos, [0, 1, 2], [0, 3, 4]), Some(0.0));
    }
}
