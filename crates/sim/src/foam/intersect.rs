//! Exact triangle–triangle intersection over a whole soup: the "no two films cross"
//! invariant of a foam (issue 14), as HGF/LosTopos require after every step.
//!
//! Candidate pairs come from a uniform grid of cell size about the mean edge length
//! (each pair is tested in one cell only: the one holding the lower corner of the
//! overlap of their bounding boxes); triangles whose box spans many cells are tested
//! against every box instead, so one huge face cannot blow the grid up. Each candidate
//! is then decided exactly with Shewchuk's adaptive `orient3d`/`orient2d` (the
//! `robust` crate): no tolerance, so touching counts and a film folded flat onto its
//! neighbour is seen.
//!
//! The rule for triangles that share vertices (by index) — they always meet there, so
//! only other contact counts:
//! - **no shared vertex**: any common point of the two closed triangles;
//! - **one shared vertex v**: a common point other than v. The intersection is convex,
//!   so if it is more than {v} it has an extreme point ≠ v on an edge of one triangle:
//!   either an edge opposite v meets the other (closed) triangle, or an edge from v
//!   runs into the other triangle, which needs the edge to be coplanar with it and to
//!   point into its corner at v;
//! - **one shared edge**: the planes meet in the edge's line unless they coincide, so
//!   the triangles only meet beyond the edge when coplanar with both apexes on the
//!   same side of it: a fold (a sheet turned back onto itself, or two films of a
//!   border at 0°). Coplanar apexes on opposite sides are a flat sheet;
//! - **three shared vertices**: duplicate faces, always reported.
//!
//! Exactly degenerate triangles (collinear corners) have no plane to test against and
//! are skipped. Unwelded duplicate vertices count as different vertices, so faces that
//! only touch through them are reported.

use glam::DVec3;
use rayon::prelude::*;
use robust::Coord3D;

/// A triangle's box may span at most this many grid cells; bigger ones are tested
/// against all boxes.
const MAX_CELLS_PER_TRIANGLE: i64 = 64;

/// A grid cell and a triangle whose box touches it.
type GridEntry = ((i64, i64, i64), u32);

/// Pairs `[i, j]` (i < j, sorted) of triangles that intersect other than along the
/// vertices and edges they share. Out-of-range indices and degenerate triangles are
/// skipped.
pub fn find_intersections(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let nv = positions.len();
    let usable: Vec<bool> = triangles
        .iter()
        .map(|t| {
            t.iter().all(|&i| (i as usize) < nv)
                && !collinear(t.map(|i| positions[i as usize]))
                && t.iter().all(|&i| positions[i as usize].is_finite())
        })
        .collect();
    let boxes: Vec<(DVec3, DVec3)> = triangles
        .iter()
        .zip(&usable)
        .map(|(t, &ok)| {
            if !ok {
                return (DVec3::ZERO, DVec3::ZERO);
            }
            let p = t.map(|i| positions[i as usize]);
            (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
        })
        .collect();
    let cell = mean_edge(positions, triangles, &usable);
    if cell <= 0.0 || !cell.is_finite() {
        return Vec::new();
    }
    let cell_of = |p: DVec3| (p / cell).floor().as_i64vec3();

    // Grid entries (cell key, triangle); big triangles go to their own list.
    let mut entries: Vec<GridEntry> = Vec::new();
    let mut big: Vec<u32> = Vec::new();
    for (f, &(lo, hi)) in boxes.iter().enumerate() {
        if !usable[f] {
            continue;
        }
        let (a, b) = (cell_of(lo), cell_of(hi));
        let span = b.as_dvec3() - a.as_dvec3() + 1.0;
        if span.x * span.y * span.z > MAX_CELLS_PER_TRIANGLE as f64 {
            big.push(f as u32);
            continue;
        }
        for x in a.x..=b.x {
            for y in a.y..=b.y {
                for z in a.z..=b.z {
                    entries.push(((x, y, z), f as u32));
                }
            }
        }
    }
    entries.par_sort_unstable();
    let mut groups: Vec<&[GridEntry]> = Vec::new();
    let mut start = 0;
    for i in 1..=entries.len() {
        if i == entries.len() || entries[i].0 != entries[start].0 {
            if i - start > 1 {
                groups.push(&entries[start..i]);
            }
            start = i;
        }
    }
    let overlap = |f: usize, g: usize| {
        let (a, b) = (boxes[f], boxes[g]);
        a.0.cmple(b.1).all() && b.0.cmple(a.1).all()
    };
    let test = |f: u32, g: u32| -> Option<[u32; 2]> {
        let (f, g) = (f.min(g), f.max(g));
        let hit = intersect(positions, triangles[f as usize], triangles[g as usize]);
        hit.then_some([f, g])
    };

    let mut found: Vec<[u32; 2]> = groups
        .par_iter()
        .flat_map_iter(|group| {
            let key = group[0].0;
            let mut hits = Vec::new();
            for (i, &(_, f)) in group.iter().enumerate() {
                for &(_, g) in &group[i + 1..] {
                    let (fu, gu) = (f as usize, g as usize);
                    if !overlap(fu, gu) {
                        continue;
                    }
                    let c = cell_of(boxes[fu].0.max(boxes[gu].0));
                    if (c.x, c.y, c.z) != key {
                        continue;
                    }
                    hits.extend(test(f, g));
                }
            }
            hits
        })
        .collect();
    let is_big = {
        let mut v = vec![false; triangles.len()];
        for &f in &big {
            v[f as usize] = true;
        }
        v
    };
    found.par_extend(big.par_iter().flat_map_iter(|&f| {
        let boxes = &boxes;
        let usable = &usable;
        let is_big = &is_big;
        (0..triangles.len() as u32).filter_map(move |g| {
            let gu = g as usize;
            // A pair of big triangles is tested once, from its smaller index.
            if gu == f as usize || !usable[gu] || (is_big[gu] && gu < f as usize) {
                return None;
            }
            let (a, b) = (boxes[f as usize], boxes[gu]);
            if !(a.0.cmple(b.1).all() && b.0.cmple(a.1).all()) {
                return None;
            }
            test(f, g)
        })
    }));
    found.sort_unstable();
    found.dedup();
    found
}

/// Whether two triangles intersect by the rule of the module documentation.
pub fn triangles_intersect(positions: &[DVec3], t: [u32; 3], u: [u32; 3]) -> bool {
    let nv = positions.len();
    if t.iter().chain(&u).any(|&i| i as usize >= nv) {
        return false;
    }
    let (p, q) = (
        t.map(|i| positions[i as usize]),
        u.map(|i| positions[i as usize]),
    );
    if collinear(p) || collinear(q) {
        return false;
    }
    intersect(positions, t, u)
}

fn intersect(positions: &[DVec3], t: [u32; 3], u: [u32; 3]) -> bool {
    let p = |i: u32| positions[i as usize];
    // Positions in t of vertices u shares with it, with their position in u.
    let shared: Vec<(usize, usize)> = (0..3)
        .filter_map(|i| u.iter().position(|&x| x == t[i]).map(|j| (i, j)))
        .collect();
    let tp = t.map(p);
    let up = u.map(p);
    match shared[..] {
        [] => closed_triangles_meet(tp, up),
        [(i, j)] => {
            // Rotate both so the shared vertex comes first.
            let tr = [tp[i], tp[(i + 1) % 3], tp[(i + 2) % 3]];
            let ur = [up[j], up[(j + 1) % 3], up[(j + 2) % 3]];
            segment_meets_triangle(tr[1], tr[2], ur)
                || segment_meets_triangle(ur[1], ur[2], tr)
                || edge_from_corner_enters(ur, tr[1])
                || edge_from_corner_enters(ur, tr[2])
                || edge_from_corner_enters(tr, ur[1])
                || edge_from_corner_enters(tr, ur[2])
        }
        [(i0, _), (i1, _)] => {
            let apex_t = tp[3 - i0 - i1];
            let Some(apex_u) = (0..3).find(|&j| !t.contains(&u[j])).map(|j| up[j]) else {
                return true;
            };
            let (a, b) = (tp[i0], tp[i1]);
            if orient3d(a, b, apex_t, apex_u) != 0.0 {
                return false;
            }
            let axis = drop_axis(a, b, apex_t);
            let s = orient2d(a, b, apex_t, axis);
            let r = orient2d(a, b, apex_u, axis);
            s * r > 0.0
        }
        _ => true,
    }
}

/// Do two closed triangles without shared vertices have a common point? Every
/// extreme point of their (convex) intersection lies on an edge of one of them.
fn closed_triangles_meet(t: [DVec3; 3], u: [DVec3; 3]) -> bool {
    // Cheap rejection: all of one triangle strictly on one side of the other's plane.
    let side = |a: [DVec3; 3], b: [DVec3; 3]| b.map(|x| sign(orient3d(a[0], a[1], a[2], x)));
    let su = side(t, u);
    if su.iter().all(|&s| s > 0.0) || su.iter().all(|&s| s < 0.0) {
        return false;
    }
    let st = side(u, t);
    if st.iter().all(|&s| s > 0.0) || st.iter().all(|&s| s < 0.0) {
        return false;
    }
    (0..3).any(|k| segment_meets_triangle(t[k], t[(k + 1) % 3], u))
        || (0..3).any(|k| segment_meets_triangle(u[k], u[(k + 1) % 3], t))
}

/// Does the closed segment ab meet the closed, non-degenerate triangle t?
fn segment_meets_triangle(a: DVec3, b: DVec3, t: [DVec3; 3]) -> bool {
    let sa = orient3d(t[0], t[1], t[2], a);
    let sb = orient3d(t[0], t[1], t[2], b);
    if sa * sb > 0.0 {
        return false;
    }
    if sa == 0.0 && sb == 0.0 {
        return coplanar_segment_meets_triangle(a, b, t);
    }
    // The segment crosses (or touches) the plane at one point: it is in the triangle
    // iff the line ab passes on the same side of all three edges (or on one).
    let o = [
        orient3d(a, b, t[0], t[1]),
        orient3d(a, b, t[1], t[2]),
        orient3d(a, b, t[2], t[0]),
    ];
    o.iter().all(|&x| x >= 0.0) || o.iter().all(|&x| x <= 0.0)
}

/// The coplanar case of [`segment_meets_triangle`], in the coordinate plane onto
/// which the triangle projects without degenerating (dropping a coordinate is exact).
fn coplanar_segment_meets_triangle(a: DVec3, b: DVec3, t: [DVec3; 3]) -> bool {
    let axis = drop_axis(t[0], t[1], t[2]);
    let o2 = |p: DVec3, q: DVec3, r: DVec3| orient2d(p, q, r, axis);
    let turn = sign(o2(t[0], t[1], t[2]));
    let inside = |x: DVec3| (0..3).all(|k| o2(t[k], t[(k + 1) % 3], x) * turn >= 0.0);
    if inside(a) || inside(b) {
        return true;
    }
    // Both ends outside: the segment meets the triangle iff it meets an edge.
    (0..3).any(|k| segments_meet_2d(a, b, t[k], t[(k + 1) % 3], axis))
}

/// Closed segments pq and rs in the projection dropping `axis`.
fn segments_meet_2d(p: DVec3, q: DVec3, r: DVec3, s: DVec3, axis: usize) -> bool {
    let o = |a: DVec3, b: DVec3, c: DVec3| sign(orient2d(a, b, c, axis));
    let (d1, d2) = (o(p, q, r), o(p, q, s));
    let (d3, d4) = (o(r, s, p), o(r, s, q));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    let on = |a: DVec3, b: DVec3, c: DVec3, d: f64| {
        let k = [(axis + 1) % 3, (axis + 2) % 3];
        d == 0.0
            && k.iter()
                .all(|&k| a[k].min(b[k]) <= c[k] && c[k] <= a[k].max(b[k]))
    };
    on(p, q, r, d1) || on(p, q, s, d2) || on(r, s, p, d3) || on(r, s, q, d4)
}

/// Does the segment from `t[0]` to `x` run into triangle `t` beyond `t[0]`? Only if it
/// lies in t's plane and points into t's corner at `t[0]` (the closed wedge between
/// its two edges there).
fn edge_from_corner_enters(t: [DVec3; 3], x: DVec3) -> bool {
    if orient3d(t[0], t[1], t[2], x) != 0.0 {
        return false;
    }
    let axis = drop_axis(t[0], t[1], t[2]);
    let turn = sign(orient2d(t[0], t[1], t[2], axis));
    orient2d(t[0], t[1], x, axis) * turn >= 0.0 && orient2d(t[0], x, t[2], axis) * turn >= 0.0
}

/// Exact sign of the volume of (a, b, c, d): positive when d is on the side of the
/// plane abc that abc's right-hand normal points to.
fn orient3d(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let c3 = |p: DVec3| Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    };
    // Shewchuk's convention is the opposite sign (positive for d below abc).
    -robust::orient3d(c3(a), c3(b), c3(c), c3(d))
}

/// −1, 0 or 1 (`f64::signum` gives ±1 for ±0, which would hide the exact zeros).
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Exact orientation of a, b, c projected by dropping coordinate `axis`.
fn orient2d(a: DVec3, b: DVec3, c: DVec3, axis: usize) -> f64 {
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    let c2 = |p: DVec3| robust::Coord { x: p[i], y: p[j] };
    robust::orient2d(c2(a), c2(b), c2(c))
}

/// The coordinate to drop so that triangle abc projects to a proper triangle: the
/// largest component of its normal (nonzero for a non-degenerate triangle, and large
/// enough that rounding in the cross product cannot hide a zero projection).
fn drop_axis(a: DVec3, b: DVec3, c: DVec3) -> usize {
    let n = (b - a).cross(c - a).abs();
    let mut axis = if n.x >= n.y && n.x >= n.z {
        0
    } else if n.y >= n.z {
        1
    } else {
        2
    };
    // Guard against a cross product rounded to the wrong axis: take an exactly
    // non-degenerate projection.
    if orient2d(a, b, c, axis) == 0.0 {
        axis = (0..3)
            .find(|&k| orient2d(a, b, c, k) != 0.0)
            .unwrap_or(axis);
    }
    axis
}

/// Exactly collinear corners (no plane): all three projections degenerate.
fn collinear(p: [DVec3; 3]) -> bool {
    (0..3).all(|k| orient2d(p[0], p[1], p[2], k) == 0.0)
}

fn mean_edge(positions: &[DVec3], triangles: &[[u32; 3]], usable: &[bool]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, &ok) in triangles.iter().zip(usable) {
        if !ok {
            continue;
        }
        for k in 0..3 {
            sum += positions[t[k] as usize].distance(positions[t[(k + 1) % 3] as usize]);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;
    use std::path::Path;
    use std::time::Instant;

    fn v(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z)
    }

    #[test]
    fn icosphere_does_not_intersect_itself() {
        let s = icosphere(4);
        assert!(find_intersections(&s.positions, &s.triangles).is_empty());
    }

    #[test]
    fn crossing_triangles_are_found() {
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.25, 0.25, -1.0),
            v(0.25, 0.25, 1.0),
            v(2.0, 2.0, 0.5),
        ];
        let t = vec![[0, 1, 2], [3, 4, 5]];
        assert_eq!(find_intersections(&p, &t), vec![[0, 1]]);
        // Moved clear of the first triangle: nothing.
        let mut q = p.clone();
        for x in &mut q[3..] {
            x.x += 3.0;
        }
        assert!(find_intersections(&q, &t).is_empty());
    }

    #[test]
    fn a_vertex_touching_a_face_counts() {
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.25, 0.25, 0.0),
            v(0.25, 0.25, 1.0),
            v(0.5, 0.0, 1.0),
        ];
        let t = vec![[0, 1, 2], [3, 4, 5]];
        assert_eq!(find_intersections(&p, &t), vec![[0, 1]]);
    }

    #[test]
    fn coplanar_triangles_are_found_when_they_overlap() {
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            // Same plane, shifted: overlapping, then one inside the other, then apart,
            // then touching corner to edge.
            v(0.3, 0.1, 0.0),
            v(1.3, 0.1, 0.0),
            v(0.3, 1.1, 0.0),
            v(0.1, 0.1, 0.0),
            v(0.2, 0.1, 0.0),
            v(0.1, 0.2, 0.0),
            v(2.0, 0.0, 0.0),
            v(3.0, 0.0, 0.0),
            v(2.0, 1.0, 0.0),
            v(0.5, 0.5, 0.0),
            v(1.5, 0.5, 0.0),
            v(1.5, 1.5, 0.0),
        ];
        for (u, hit) in [
            ([3, 4, 5], true),
            ([6, 7, 8], true),
            ([9, 10, 11], false),
            ([12, 13, 14], true),
        ] {
            let found = find_intersections(&p, &[[0, 1, 2], u]);
            assert_eq!(!found.is_empty(), hit, "{u:?}");
        }
    }

    #[test]
    fn a_shared_edge_alone_is_no_intersection() {
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.3, 1.0, 0.0),
            v(0.6, -0.2, 0.8),
            // Coplanar, on the other side of the edge: a flat sheet.
            v(0.5, -1.0, 0.0),
        ];
        assert!(find_intersections(&p, &[[0, 1, 2], [1, 0, 3]]).is_empty());
        assert!(find_intersections(&p, &[[0, 1, 2], [1, 0, 4]]).is_empty());
    }

    #[test]
    fn a_folded_pair_is_found() {
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.3, 1.0, 0.0),
            // Coplanar, on the same side of the shared edge 0–1.
            v(0.6, 0.5, 0.0),
        ];
        assert_eq!(
            find_intersections(&p, &[[0, 1, 2], [1, 0, 3]]),
            vec![[0, 1]]
        );
        // A hair out of the plane it is a sharp but legal crease.
        let mut q = p.clone();
        q[3].z = 1e-300;
        assert!(find_intersections(&q, &[[0, 1, 2], [1, 0, 3]]).is_empty());
    }

    #[test]
    fn one_shared_vertex_is_decided_beyond_it() {
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            // Second triangle from vertex 0, through the first one's interior.
            v(0.5, 0.5, -1.0),
            v(0.5, 0.5, 1.0),
            // Coplanar with the first, its edge from 0 inside the first's corner.
            v(0.3, 0.3, 0.0),
            v(-1.0, 0.2, 0.0),
            // Coplanar but in the opposite quadrant: meets only at 0.
            v(-1.0, -0.2, 0.0),
        ];
        assert_eq!(
            find_intersections(&p, &[[0, 1, 2], [0, 3, 4]]),
            vec![[0, 1]]
        );
        assert_eq!(
            find_intersections(&p, &[[0, 1, 2], [0, 5, 6]]),
            vec![[0, 1]]
        );
        assert!(find_intersections(&p, &[[0, 1, 2], [0, 6, 7]]).is_empty());
        // The tetrahedral corner: six wedges around one vertex, none crossing.
        let mut p = vec![
            DVec3::ZERO,
            v(1.0, 1.0, 1.0),
            v(1.0, -1.0, -1.0),
            v(-1.0, 1.0, -1.0),
            v(-1.0, -1.0, 1.0),
        ];
        let mut t = Vec::new();
        for i in 1..5 {
            for j in i + 1..5 {
                t.push([0, i, j]);
            }
        }
        assert!(find_intersections(&p, &t).is_empty());
        // Swing ray 1 down so that wedge (0, 1, 4) passes through wedge (0, 2, 3) at
        // (0, 0, −0.5), inside it. (Moving it inside the cone of the other three
        // would still be an embedding.)
        p[1] = v(1.0, 1.0, -2.0);
        assert!(!find_intersections(&p, &t).is_empty());
    }

    #[test]
    fn duplicate_faces_are_found() {
        let p = vec![v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)];
        assert_eq!(
            find_intersections(&p, &[[0, 1, 2], [2, 1, 0]]),
            vec![[0, 1]]
        );
    }

    #[test]
    fn a_vertex_pushed_through_the_sphere_is_found() {
        let mut s = icosphere(3);
        s.positions[0] *= -1.3;
        let hits = find_intersections(&s.positions, &s.triangles);
        assert!(!hits.is_empty());
        // Every hit involves a face of the pushed vertex.
        for [f, g] in &hits {
            let touches = |f: u32| s.triangles[f as usize].contains(&0);
            assert!(touches(*f) || touches(*g), "{f} {g}");
        }
    }

    #[test]
    fn big_triangles_are_tested_too() {
        // One face far bigger than the mean edge, crossed by a small one.
        let mut s = icosphere(2);
        let n = s.positions.len() as u32;
        s.positions
            .extend([v(-5.0, -5.0, 0.0), v(5.0, -5.0, 0.0), v(0.0, 8.0, 0.0)]);
        s.triangles.push([n, n + 1, n + 2]);
        let hits = find_intersections(&s.positions, &s.triangles);
        let big = s.triangles.len() as u32 - 1;
        assert!(!hits.is_empty() && hits.iter().all(|h| h[1] == big));
        // Brute force over all pairs agrees.
        let mut brute = Vec::new();
        for f in 0..s.triangles.len() {
            for g in f + 1..s.triangles.len() {
                if triangles_intersect(&s.positions, s.triangles[f], s.triangles[g]) {
                    brute.push([f as u32, g as u32]);
                }
            }
        }
        assert_eq!(hits, brute);
    }

    /// On a small integer grid (so coplanar, collinear and touching cases are common)
    /// the answer must not depend on the order of the two triangles, the rotation of
    /// their corners or their winding, with and without shared vertices.
    #[test]
    fn the_decision_ignores_order_rotation_and_winding() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = |n: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % n
        };
        let (mut hits, mut cases) = (0, 0);
        for _ in 0..4000 {
            let p: Vec<DVec3> = (0..6)
                .map(|_| v(next(3) as f64, next(3) as f64, next(3) as f64))
                .collect();
            // 0, 1 or 2 shared vertices: u reuses the first k indices of t.
            let k = next(3) as u32;
            let t = [0, 1, 2];
            let u = [[3, 4, 5], [0, 4, 5], [0, 1, 5]][k as usize];
            if collinear(t.map(|i| p[i as usize])) || collinear(u.map(|i| p[i as usize])) {
                continue;
            }
            cases += 1;
            let want = triangles_intersect(&p, t, u);
            hits += usize::from(want);
            let rot = |a: [u32; 3]| [a[1], a[2], a[0]];
            let flip = |a: [u32; 3]| [a[0], a[2], a[1]];
            for (a, b) in [
                (u, t),
                (rot(t), u),
                (t, rot(rot(u))),
                (flip(t), u),
                (t, flip(u)),
                (flip(rot(u)), rot(t)),
            ] {
                assert_eq!(triangles_intersect(&p, a, b), want, "{p:?} {t:?} {u:?}");
            }
            assert_eq!(!find_intersections(&p, &[t, u]).is_empty(), want);
        }
        // Both answers occur often enough for the test to mean something.
        assert!(
            hits > cases / 10 && hits < cases * 9 / 10,
            "{hits} of {cases}"
        );
    }

    /// Independent float reference for triangles in general position: the separating
    /// axis test over the two normals and the nine edge×edge directions. Returns the
    /// largest gap found (> 0: disjoint; < 0 on every axis: they intersect).
    fn sat_gap(t: [DVec3; 3], u: [DVec3; 3]) -> f64 {
        let edges = |a: [DVec3; 3]| [a[1] - a[0], a[2] - a[1], a[0] - a[2]];
        let mut axes = vec![
            edges(t)[0].cross(edges(t)[1]),
            edges(u)[0].cross(edges(u)[1]),
        ];
        for e in edges(t) {
            for f in edges(u) {
                axes.push(e.cross(f));
            }
        }
        let mut gap = f64::NEG_INFINITY;
        for a in axes.into_iter().filter_map(|a| a.try_normalize()) {
            let span = |x: [DVec3; 3]| {
                let d = x.map(|p| p.dot(a));
                (d[0].min(d[1]).min(d[2]), d[0].max(d[1]).max(d[2]))
            };
            let ((t0, t1), (u0, u1)) = (span(t), span(u));
            gap = gap.max(u0 - t1).max(t0 - u1);
        }
        gap
    }

    #[test]
    fn random_triangles_agree_with_the_separating_axis_test() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut unit = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut hits, mut decided) = (0, 0);
        for _ in 0..20000 {
            let p: Vec<DVec3> = (0..6).map(|_| v(unit(), unit(), unit())).collect();
            let gap = sat_gap([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
            if gap.abs() < 1e-9 {
                continue;
            }
            decided += 1;
            let found = !find_intersections(&p, &[[0, 1, 2], [3, 4, 5]]).is_empty();
            assert_eq!(found, gap < 0.0, "{p:?} gap {gap}");
            hits += usize::from(found);
        }
        assert!(
            hits > decided / 20 && hits < decided * 19 / 20,
            "{hits} of {decided}"
        );
    }

    #[test]
    fn hgf_six_bubbles_do_not_intersect() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj");
        let foam = crate::io::load_labelled_obj(&path).unwrap();
        let start = Instant::now();
        let hits = find_intersections(&foam.soup.positions, &foam.soup.triangles);
        println!(
            "HGF 6bubbles: {} faces, {} intersecting pairs, {:.1} ms",
            foam.soup.triangles.len(),
            hits.len(),
            start.elapsed().as_secs_f64() * 1e3
        );
        assert!(hits.is_empty(), "{hits:?}");
    }
}
