//! Which triangles of a soup lie within a distance of each other: the proximity
//! query the merge runs on the faces near a contact.
//!
//! Kept behind the one function [`close_pairs`], with the signature of the contact
//! branch's broad phase (`contact::close_pairs`), so the two can be swapped. Here a
//! uniform hash grid of the boxes (inflated by half the distance, so boxes of
//! triangles within `d` overlap) gives the candidates, and the exact Euclidean
//! distance of two triangles decides: for triangles that do not cross it is the
//! smallest of the six vertex–triangle and nine edge–edge distances (Ericson,
//! *Real-Time Collision Detection*, 2005, §5.1.5 and §5.1.9).

use std::collections::HashMap;

use glam::DVec3;

/// Pairs `(i, j, distance)` (i < j, sorted) of triangles closer than `d` that share no
/// vertex (neighbours always touch). Triangles that cross each other report the
/// distance of their closest features, which is not 0; the merge only meets
/// films that have not crossed.
pub fn close_pairs(positions: &[DVec3], triangles: &[[u32; 3]], d: f64) -> Vec<(u32, u32, f64)> {
    if triangles.is_empty() || d.is_nan() || d <= 0.0 {
        return Vec::new();
    }
    let corners = |t: &[u32; 3]| t.map(|i| positions[i as usize]);
    let boxes: Vec<(DVec3, DVec3)> = triangles
        .iter()
        .map(|t| {
            let [p, q, r] = corners(t);
            let h = DVec3::splat(0.5 * d);
            (p.min(q).min(r) - h, p.max(q).max(r) + h)
        })
        .collect();
    let mean_extent = boxes
        .iter()
        .map(|(lo, hi)| (*hi - *lo).max_element())
        .sum::<f64>()
        / boxes.len() as f64;
    let cell = mean_extent.max(d);
    let key = |p: DVec3| {
        let c = (p / cell).floor();
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (f, (lo, hi)) in boxes.iter().enumerate() {
        let (a, b) = (key(*lo), key(*hi));
        for x in a.0..=b.0 {
            for y in a.1..=b.1 {
                for z in a.2..=b.2 {
                    grid.entry((x, y, z)).or_default().push(f as u32);
                }
            }
        }
    }
    let mut candidates: Vec<(u32, u32)> = Vec::new();
    for faces in grid.values() {
        for (k, &f) in faces.iter().enumerate() {
            for &g in &faces[k + 1..] {
                let (f, g) = (f.min(g), f.max(g));
                let (a, b) = (boxes[f as usize], boxes[g as usize]);
                if a.0.cmple(b.1).all() && b.0.cmple(a.1).all() {
                    candidates.push((f, g));
                }
            }
        }
    }
    candidates.sort_unstable();
    candidates.dedup();
    candidates
        .into_iter()
        .filter_map(|(f, g)| {
            let (t, u) = (triangles[f as usize], triangles[g as usize]);
            if t.iter().any(|v| u.contains(v)) {
                return None;
            }
            let dist = triangle_distance(corners(&t), corners(&u));
            (dist < d).then_some((f, g, dist))
        })
        .collect()
}

/// Distance between two triangles that do not cross.
pub fn triangle_distance(p: [DVec3; 3], q: [DVec3; 3]) -> f64 {
    let mut best = f64::INFINITY;
    for &x in &p {
        best = best.min(point_triangle_distance(x, q));
    }
    for &x in &q {
        best = best.min(point_triangle_distance(x, p));
    }
    for i in 0..3 {
        for j in 0..3 {
            let s = segment_distance(p[i], p[(i + 1) % 3], q[j], q[(j + 1) % 3]);
            best = best.min(s);
        }
    }
    best
}

/// Distance from `x` to the closed triangle `t` (Ericson's `ClosestPtPointTriangle`).
pub fn point_triangle_distance(x: DVec3, t: [DVec3; 3]) -> f64 {
    (x - closest_point_on_triangle(x, t)).length()
}

fn closest_point_on_triangle(p: DVec3, [a, b, c]: [DVec3; 3]) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom == 0.0 || denom.is_nan() {
        // Degenerate triangle: the nearest of its corners.
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| (p - *x).length().total_cmp(&(p - *y).length()))
            .unwrap_or(a);
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

/// Distance between segments `p1p2` and `q1q2` (Ericson's `ClosestPtSegmentSegment`).
fn segment_distance(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    let eps = 1e-300;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > 0.0 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_match_hand_computed_configurations() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        // Above the interior, beyond a corner, beside an edge.
        assert!((point_triangle_distance(DVec3::new(0.2, 0.2, 0.5), t) - 0.5).abs() < 1e-15);
        let corner = DVec3::new(-1.0, -1.0, 1.0);
        assert!((point_triangle_distance(corner, t) - 3f64.sqrt()).abs() < 1e-15);
        assert!((point_triangle_distance(DVec3::new(0.5, -2.0, 0.0), t) - 2.0).abs() < 1e-15);
        // A parallel copy 0.3 above: 0.3 apart; crossed edges 0.25 apart.
        let up = t.map(|p| p + DVec3::Z * 0.3);
        assert!((triangle_distance(t, up) - 0.3).abs() < 1e-15);
        let a = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        let b = [
            DVec3::new(0.0, -1.0, 0.25),
            DVec3::new(0.0, 1.0, 0.25),
            DVec3::new(0.0, 0.0, 1.0),
        ];
        assert!((triangle_distance(a, b) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn close_pairs_finds_near_faces_and_skips_neighbours() {
        // Two unit squares (two triangles each) 0.1 apart, and a far one.
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for z in [0.0, 0.1, 5.0] {
            let base = positions.len() as u32;
            positions.extend([
                DVec3::new(0.0, 0.0, z),
                DVec3::new(1.0, 0.0, z),
                DVec3::new(1.0, 1.0, z),
                DVec3::new(0.0, 1.0, z),
            ]);
            triangles.push([base, base + 1, base + 2]);
            triangles.push([base, base + 2, base + 3]);
        }
        let pairs = close_pairs(&positions, &triangles, 0.15);
        let ids: Vec<(u32, u32)> = pairs.iter().map(|&(f, g, _)| (f, g)).collect();
        assert_eq!(ids, [(0, 2), (0, 3), (1, 2), (1, 3)]);
        assert!(pairs.iter().all(|p| (p.2 - 0.1).abs() < 1e-12));
        assert!(close_pairs(&positions, &triangles, 0.05).is_empty());
    }
}
