//! The conservative step bound: per-vertex allowances around reference positions
//! within which no two faces of the mesh can meet.
//!
//! **Why a bound and not continuous collision detection.** CCD for deforming
//! triangles (Bridson, Fedkiw & Anderson 2002; LosTopos) finds the roots of cubics
//! in time for every vertex–face and edge–edge pair near each other, every step,
//! and needs exact or carefully filtered arithmetic to be right. The film's steps
//! are short against its edge lengths (`Dt::Auto` moves a vertex at most a quarter
//! of an edge), so a bound that only asks "could anything have moved far enough to
//! touch?" decides nearly every step with one O(V) pass and no pair work at all.
//!
//! **The bound.** Let every vertex `i` stay within `rᵢ` of a reference position
//! `Xᵢ`. Each point of a face is a fixed barycentric combination of its corners,
//! so it stays within `r_t = max_{i∈t} rᵢ` of its place in the reference face. Two
//! faces at reference distance `e` therefore cannot meet while `r_t + r_u < e`, at
//! any time, whatever path the vertices took inside their balls: a step moves each
//! vertex linearly, and a ball is convex, so checking both ends of every step is
//! enough. Faces that share vertices always touch there; for them `e` is the
//! distance whose vanishing their meeting *elsewhere* needs
//! ([`super::distance::pair_clearance_sq`]), so folds are covered by the same
//! argument. With the clearance `c_t = min_u e(t, u)` (capped at [`CAP`] times the
//! mesh's mean edge, so the broad phase stays local) and the allowance
//! `aᵢ = ½ min_{t∋i} c_t`, `|xᵢ − Xᵢ| < aᵢ` for all `i` gives `r_t + r_u < c_t/2 +
//! c_u/2 ≤ e(t, u)` for every pair. The reference need not be a state the mesh was
//! in: any positions will do, one per vertex, which is what lets a step re-measure
//! at its start, and re-measure only around the vertices that need it.
//!
//! **Local refresh.** A foam's few tiny faces have tiny allowances and leave them
//! every other step; measuring the whole mesh for them would cost more than the
//! step. [`Clearance::refresh`] moves the reference of just the vertices outside
//! their allowance to the step's start, measures the faces around them afresh and
//! lowers their partners' clearances to what the new pairs give (a partner's old
//! figure may come from its pair with the old face, so keeping the lesser value is
//! conservative). The uniform cap makes that complete: a pair is found from the
//! refreshed side whenever it could lower a clearance. The broad phase stays the
//! BVH of the last full measurement, its queries widened by how far any reference
//! has moved since ([`Clearance::drift`]); past a share of the mesh or a drift of
//! half the cap, the whole mesh is measured again.
//!
//! [`SAFETY`] replaces the ½ to leave room for the rounding of the f64 distances,
//! and an absolute [`ABS_EPS`] of the mesh's extent covers clearances at the
//! rounding level.

use super::bvh::{box_distance_sq, triangle_box, Aabb, Bvh};
use super::distance::pair_clearance_sq;
use crate::foam::intersect::triangles_intersect;
use glam::DVec3;
use rayon::prelude::*;

/// Clearances are capped at this many mean edges of the mesh: beyond it the
/// allowance is set by a face's own neighbourhood anyway (about 0.87 edge on a good
/// mesh), and the cap bounds the radius of every broad-phase query.
pub const CAP: f64 = 0.75;
/// The share of a clearance each side may use (½ in exact arithmetic; 2% left for
/// the rounding of the distances and of the displacement test).
pub const SAFETY: f64 = 0.49;
/// Allowances are reduced by this fraction of the mesh's bounding-box diagonal.
pub const ABS_EPS: f64 = 1e-12;
/// A refresh touching more than this share of the vertices measures everything.
const LOCAL_SHARE: f64 = 0.05;

/// Reference positions and the squared allowance of each vertex around them.
#[derive(Clone, Debug, Default)]
pub struct Clearance {
    pub reference: Vec<DVec3>,
    pub allowance_sq: Vec<f64>,
    /// Per face: its clearance at the reference.
    face: Vec<f64>,
    /// Faces with a pair the clearances leave out (meeting at the reference, or
    /// duplicates), sorted: the bound promises nothing for them.
    uncovered: Vec<u32>,
    cap: f64,
    eps: f64,
    /// Over the face boxes at `built`, the reference of the last full measurement.
    bvh: Bvh,
    built: Vec<DVec3>,
    /// Largest distance of a reference from `built`.
    pub drift: f64,
    /// Faces around each vertex (CSR).
    start: Vec<u32>,
    faces: Vec<u32>,
}

/// A re-measured face's clearance and coverage, and the pairs it found.
type Measured = ((f64, bool), Vec<(u32, f64)>);

/// The cap of a mesh: [`CAP`] mean edges.
fn cap_of(positions: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    if triangles.is_empty() {
        return 0.0;
    }
    let sum: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            a.distance(b) + b.distance(c) + c.distance(a)
        })
        .sum();
    CAP * sum / (3.0 * triangles.len() as f64)
}

/// The clearance of face `f` at `positions` (distance to the nearest other face in
/// the sense of [`pair_clearance_sq`], at most `cap`), and whether some pair of it
/// is left uncovered; `visit(u, e²)` is called for every other face `u` measured
/// closer than `cap` (with `e² = 0` for an uncovered pair). Duplicate faces (all
/// three vertices shared) and pairs at distance 0 are left out of the clearance: a
/// pair that already meets at the reference (given so) cannot be undone by any
/// allowance, and a zero would freeze both faces; both faces are marked uncovered
/// instead, so the exact test of a step beyond the bound ([`Clearance::meets_anew`])
/// looks at them.
fn face_clearance(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    bvh: &Bvh,
    widen: f64,
    cap: f64,
    f: usize,
    mut visit: Option<&mut dyn FnMut(u32, f64)>,
) -> (f64, bool) {
    let t = triangles[f];
    let bx = triangle_box(positions, t);
    let r = DVec3::splat(cap + widen);
    let cap2 = cap * cap;
    let mut best = cap2;
    let mut uncovered = false;
    bvh.query(bx.0 - r, bx.1 + r, |u| {
        let ui = u as usize;
        if ui == f {
            return;
        }
        let tu = triangles[ui];
        // Without a visitor only the least distance matters: prune by it. Pruning
        // can skip a pair at distance 0 only where the box distance is positive,
        // and then the pair does not meet.
        let bound = if visit.is_some() { cap2 } else { best };
        if box_distance_sq(bx, triangle_box(positions, tu)) >= bound {
            return;
        }
        match pair_clearance_sq(positions, t, tu) {
            Some(e) if e > 0.0 => {
                if e < cap2 {
                    best = best.min(e);
                    if let Some(v) = visit.as_mut() {
                        v(u, e);
                    }
                }
            }
            _ => {
                uncovered = true;
                if let Some(v) = visit.as_mut() {
                    v(u, 0.0);
                }
            }
        }
    });
    (best.sqrt(), uncovered)
}

/// Per face: its clearance in the sense of [`pair_clearance_sq`], capped at
/// [`CAP`] mean edges; duplicate faces and pairs meeting already are left out.
pub fn face_clearances(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<f64> {
    let boxes: Vec<Aabb> = triangles
        .par_iter()
        .with_min_len(1024)
        .map(|&t| triangle_box(positions, t))
        .collect();
    let bvh = Bvh::build(&boxes);
    let cap = cap_of(positions, triangles);
    (0..triangles.len())
        .into_par_iter()
        .with_min_len(64)
        .map(|f| face_clearance(positions, triangles, &bvh, 0.0, cap, f, None).0)
        .collect()
}

impl Clearance {
    /// Measures the allowances with `positions` as the reference.
    pub fn measure(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let boxes: Vec<Aabb> = triangles
            .par_iter()
            .with_min_len(1024)
            .map(|&t| triangle_box(positions, t))
            .collect();
        let bvh = Bvh::build(&boxes);
        let cap = cap_of(positions, triangles);
        let (face, uncovered): (Vec<f64>, Vec<bool>) = (0..triangles.len())
            .into_par_iter()
            .with_min_len(64)
            .map(|f| face_clearance(positions, triangles, &bvh, 0.0, cap, f, None))
            .unzip();
        let uncovered = uncovered
            .iter()
            .enumerate()
            .filter(|(_, &u)| u)
            .map(|(f, _)| f as u32)
            .collect();
        let n = positions.len();
        let mut start = vec![0u32; n + 1];
        for t in triangles {
            for &i in t {
                start[i as usize + 1] += 1;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut faces = vec![0u32; start[n] as usize];
        for (f, t) in triangles.iter().enumerate() {
            for &i in t {
                faces[fill[i as usize] as usize] = f as u32;
                fill[i as usize] += 1;
            }
        }
        let (lo, hi) = positions.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let mut c = Self {
            reference: positions.to_vec(),
            allowance_sq: vec![f64::INFINITY; n],
            face,
            uncovered,
            cap,
            eps: ABS_EPS * (hi - lo).length(),
            bvh,
            built: positions.to_vec(),
            drift: 0.0,
            start,
            faces,
        };
        for i in 0..n {
            c.update_allowance(i);
        }
        c
    }

    /// `aᵢ² = (SAFETY · min_{t∋i} c_t − ε)²`; ∞ for a vertex in no face (it can
    /// touch nothing).
    fn update_allowance(&mut self, i: usize) {
        let range = self.start[i] as usize..self.start[i + 1] as usize;
        let c = self.faces[range]
            .iter()
            .map(|&f| self.face[f as usize])
            .fold(f64::INFINITY, f64::min);
        self.allowance_sq[i] = if c.is_infinite() {
            f64::INFINITY
        } else {
            let a = (SAFETY * c - self.eps).max(0.0);
            a * a
        };
    }

    /// Moves the reference of the vertices that are outside their allowance at `xn`
    /// or at `x` (and not at `x` already) to `x`, and measures around them (see the
    /// module notes); the whole mesh when that would be most of it. Returns whether
    /// anything changed (false: every vertex outside is at its reference already).
    pub fn refresh(&mut self, x: &[DVec3], triangles: &[[u32; 3]], xn: &[DVec3]) -> bool {
        let moved: Vec<usize> = (0..x.len())
            .filter(|&i| {
                let a = self.allowance_sq[i];
                self.reference[i] != x[i]
                    && ((xn[i] - self.reference[i]).length_squared() >= a
                        || (x[i] - self.reference[i]).length_squared() >= a)
            })
            .collect();
        if moved.is_empty() {
            return false;
        }
        for &i in &moved {
            self.drift = self.drift.max(self.built[i].distance(x[i]));
        }
        if moved.len() as f64 > LOCAL_SHARE * x.len() as f64 || self.drift > 0.5 * self.cap {
            *self = Self::measure(x, triangles);
            return true;
        }
        for &i in &moved {
            self.reference[i] = x[i];
        }
        let mut around: Vec<u32> = moved
            .iter()
            .flat_map(|&i| {
                self.faces[self.start[i] as usize..self.start[i + 1] as usize]
                    .iter()
                    .copied()
            })
            .collect();
        around.sort_unstable();
        around.dedup();
        // The refreshed faces, measured in full; their partners lowered.
        let widen = 2.0 * self.drift;
        let measured: Vec<Measured> = around
            .par_iter()
            .with_min_len(16)
            .map(|&f| {
                let mut lowered = Vec::new();
                let mut push = |u: u32, e: f64| lowered.push((u, e));
                let c = face_clearance(
                    &self.reference,
                    triangles,
                    &self.bvh,
                    widen,
                    self.cap,
                    f as usize,
                    Some(&mut push),
                );
                (c, lowered)
            })
            .collect();
        let mut newly_uncovered: Vec<u32> = Vec::new();
        for (&f, ((c, uncovered), _)) in around.iter().zip(&measured) {
            self.face[f as usize] = *c;
            if *uncovered {
                newly_uncovered.push(f);
            }
        }
        let lowered = measured.into_iter().flat_map(|(_, l)| l);
        let mut touched: Vec<u32> = Vec::new();
        for (u, e) in lowered {
            if e == 0.0 {
                // Kept marked until the next whole measurement: conservative.
                newly_uncovered.push(u);
                continue;
            }
            let e = e.sqrt();
            if around.binary_search(&u).is_err() && e < self.face[u as usize] {
                self.face[u as usize] = e;
                touched.push(u);
            }
        }
        touched.extend_from_slice(&around);
        if !newly_uncovered.is_empty() {
            self.uncovered.append(&mut newly_uncovered);
            self.uncovered.sort_unstable();
            self.uncovered.dedup();
        }
        let mut verts: Vec<u32> = touched
            .iter()
            .flat_map(|&f| triangles[f as usize])
            .collect();
        verts.sort_unstable();
        verts.dedup();
        for v in verts {
            self.update_allowance(v as usize);
        }
        true
    }

    /// [`Clearance::worst_ratio_sq`] of both ends of the step from `x` to `xn`: the
    /// convexity argument needs both inside. `x` was inside when it was committed,
    /// but a refresh since may have lowered the allowance of a vertex whose reference
    /// stayed (a partner's clearance to a re-measured face).
    pub fn worst_ratio_sq_of_step(&self, x: &[DVec3], xn: &[DVec3]) -> f64 {
        self.worst_ratio_sq(xn).max(self.worst_ratio_sq(x))
    }

    /// The largest `|xᵢ − Xᵢ|² / aᵢ²` (0 where a vertex has not moved, ∞ where one
    /// with no allowance has): below 1, `x` is safe, and so was every state on the
    /// straight way to it from any safe state.
    pub fn worst_ratio_sq(&self, x: &[DVec3]) -> f64 {
        x.par_iter()
            .zip(self.reference.par_iter())
            .zip(self.allowance_sq.par_iter())
            .with_min_len(4096)
            .map(|((x, r), &a)| {
                let d = (*x - *r).length_squared();
                if d == 0.0 {
                    0.0
                } else if a > 0.0 {
                    d / a
                } else {
                    f64::INFINITY
                }
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Pulls every vertex of `xn` that is outside its allowance back along its
    /// step from `x` to [`CLAMP_TO`] of it; every such vertex must have its
    /// reference at `x` (after [`Clearance::refresh`] found nothing more to do,
    /// which also leaves every vertex of `x` inside).
    /// Returns how many moved.
    pub fn clamp(&self, x: &[DVec3], xn: &mut [DVec3]) -> usize {
        xn.par_iter_mut()
            .zip(x.par_iter())
            .zip(self.reference.par_iter())
            .zip(self.allowance_sq.par_iter())
            .with_min_len(4096)
            .map(|(((xn, x), r), &a)| {
                let d = (*xn - *r).length_squared();
                if d == 0.0 || d < a {
                    return 0;
                }
                debug_assert!(*r == *x, "clamp needs the reference at the step's start");
                let d = (*xn - *x).length_squared();
                let s = if a > 0.0 {
                    CLAMP_TO * (a / d).sqrt()
                } else {
                    0.0
                };
                *xn = *x + (*xn - *x) * s;
                1
            })
            .sum()
    }
}

impl Clearance {
    /// Whether some pair of faces meets at `xn` that did not at `x` (the exact test
    /// of [`triangles_intersect`]), as a test of the whole mesh would say, looking
    /// only at the pairs the bound leaves open: those with a face that has a vertex
    /// outside its allowance for `xn`, or that is uncovered. Every other pair has all
    /// six corners inside their balls and a positive clearance at the reference, so
    /// it meets at no state of the step, its end included.
    ///
    /// The broad phase is the BVH of the last whole measurement: a face's box at
    /// `xn` lies within `w = max |xnᵢ − builtᵢ|` of its box there, so queries are
    /// widened by `w`.
    pub fn meets_anew(&self, x: &[DVec3], triangles: &[[u32; 3]], xn: &[DVec3]) -> bool {
        let outside: Vec<bool> = xn
            .par_iter()
            .zip(self.reference.par_iter())
            .zip(self.allowance_sq.par_iter())
            .with_min_len(4096)
            .zip(x.par_iter())
            .map(|(((p, r), &a), q)| {
                let out = |p: DVec3| {
                    let d = (p - *r).length_squared();
                    d > 0.0 && (d >= a || a.is_nan())
                };
                out(*p) || out(*q)
            })
            .collect();
        let mut open: Vec<u32> = (0..triangles.len() as u32)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&f| triangles[f as usize].iter().any(|&i| outside[i as usize]))
            .collect();
        open.extend_from_slice(&self.uncovered);
        open.sort_unstable();
        open.dedup();
        if open.is_empty() {
            return false;
        }
        let w = xn
            .par_iter()
            .zip(self.built.par_iter())
            .with_min_len(4096)
            .map(|(p, b)| p.distance(*b))
            .reduce(|| 0.0, f64::max);
        let finite = |t: [u32; 3]| t.iter().all(|&i| xn[i as usize].is_finite());
        let r = DVec3::splat(w);
        open.par_iter().with_min_len(8).any(|&f| {
            let t = triangles[f as usize];
            if !finite(t) {
                return false;
            }
            let bx = triangle_box(xn, t);
            let mut found = false;
            self.bvh.query(bx.0 - r, bx.1 + r, |u| {
                let tu = triangles[u as usize];
                if found || u == f || !finite(tu) || box_distance_sq(bx, triangle_box(xn, tu)) > 0.0
                {
                    return;
                }
                found = triangles_intersect(xn, t, tu) && !triangles_intersect(x, t, tu);
            });
            found
        })
    }
}

/// Where [`Clearance::clamp`] puts a vertex: this fraction of its allowance.
pub const CLAMP_TO: f64 = 0.9;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foam::intersect::find_intersections;
    use crate::shapes::icosphere;

    /// On a sphere every face's clearance is its ring's, a little under an edge,
    /// and the allowance is about half of it.
    #[test]
    fn a_sphere_allows_about_half_its_face_height() {
        let s = icosphere(3);
        let c = face_clearances(&s.positions, &s.triangles);
        let t = s.triangles[0];
        let edge = s.positions[t[0] as usize].distance(s.positions[t[1] as usize]);
        let min = c.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            min > 0.6 * edge && min < 1.01 * edge,
            "{min} vs edge {edge}"
        );
        let cl = Clearance::measure(&s.positions, &s.triangles);
        let a = cl
            .allowance_sq
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        assert!((a - SAFETY * min).abs() < 1e-9);
    }

    /// The bound in action: random moves inside the allowances never make two
    /// faces of two nearly touching spheres meet, and moves of four times the allowance
    /// toward each other do (so the allowance is not vacuously small either).
    #[test]
    fn moves_inside_the_allowance_never_intersect() {
        let s = icosphere(2);
        let n = s.positions.len() as u32;
        let mut pos = s.positions.clone();
        pos.extend(s.positions.iter().map(|p| *p + DVec3::X * 2.05));
        let mut tris = s.triangles.clone();
        tris.extend(s.triangles.iter().map(|t| t.map(|i| i + n)));
        assert!(find_intersections(&pos, &tris).is_empty());
        let cl = Clearance::measure(&pos, &tris);
        let mut rng = crate::contact::distance::tests::Rng(3);
        for _ in 0..20 {
            let moved: Vec<DVec3> = pos
                .iter()
                .zip(&cl.allowance_sq)
                .map(|(p, a)| *p + rng.vec(1.0).normalize_or_zero() * (0.999 * a.sqrt()))
                .collect();
            assert!(cl.worst_ratio_sq(&moved) < 1.0);
            assert!(find_intersections(&moved, &tris).is_empty());
        }
        // Every vertex pushed toward the other sphere by four times its allowance.
        let moved: Vec<DVec3> = pos
            .iter()
            .zip(&cl.allowance_sq)
            .enumerate()
            .map(|(i, (p, a))| {
                let dir = if i < n as usize { DVec3::X } else { -DVec3::X };
                *p + dir * (4.0 * a.sqrt())
            })
            .collect();
        assert!(cl.worst_ratio_sq(&moved) > 1.0);
        assert!(!find_intersections(&moved, &tris).is_empty());
    }

    /// The local exact test against the whole mesh's: on two nearly touching
    /// spheres moved by random amounts up to several allowances (some vertices
    /// outside theirs, some pairs meeting), `meets_anew` says what a test of every
    /// pair says (a pair meeting at the end that did not at the start).
    #[test]
    fn the_local_exact_test_agrees_with_the_whole_mesh() {
        let s = icosphere(2);
        let n = s.positions.len() as u32;
        let mut pos = s.positions.clone();
        pos.extend(s.positions.iter().map(|p| *p + DVec3::X * 2.03));
        let mut tris = s.triangles.clone();
        tris.extend(s.triangles.iter().map(|t| t.map(|i| i + n)));
        let cl = Clearance::measure(&pos, &tris);
        let before = find_intersections(&pos, &tris);
        assert!(before.is_empty());
        let mut rng = crate::contact::distance::tests::Rng(17);
        let (mut met, mut open) = (0, 0);
        for case in 0..60 {
            let scale = 0.5 + 4.0 * rng.next();
            let share = rng.next();
            let moved: Vec<DVec3> = pos
                .iter()
                .zip(&cl.allowance_sq)
                .enumerate()
                .map(|(i, (p, a))| {
                    if rng.next() > share {
                        return *p;
                    }
                    let toward = if i < n as usize { DVec3::X } else { -DVec3::X };
                    *p + (toward + rng.vec(0.7)) * (scale * a.sqrt())
                })
                .collect();
            let want = !find_intersections(&moved, &tris).is_empty();
            assert_eq!(cl.meets_anew(&pos, &tris, &moved), want, "case {case}");
            met += want as usize;
            open += (cl.worst_ratio_sq(&moved) >= 1.0) as usize;
        }
        // Both answers came up, and often with vertices outside their allowance.
        assert!(met > 5 && met < 55, "{met} of 60 met");
        assert!(open > met + 5, "{open} outside, {met} met");
    }
}
