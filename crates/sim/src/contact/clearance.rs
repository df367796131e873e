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
//! **Close pairs.** A relaxing foam's sheets come within a fraction of an edge of
//! their walls near Plateau borders, and the ½ min rule hands every vertex of those
//! faces the same sliver: on `cluster:20` that left two refreshes, one shortened
//! retry and two clamped vertices a step. Pairs nearer than [`CLOSE`] caps at the
//! reference are therefore left out of both faces' clearances, which puts every
//! allowance at `SAFETY · CLOSE · cap` or more, and each step tests them one by
//! one: the step moves vertex `i` by `dᵢ = xnᵢ − xᵢ`, a point of a face by the
//! barycentric mix of its corners' `dᵢ`, so against any common drift `m` it moves
//! at most `D_t(m) = max_{i∈t} |dᵢ − m|`, and the gap between any point of `t` and
//! any of `u` shrinks by at most `s (D_t(m) + D_u(m))` by the fraction `s` of the
//! step (the motion is linear). With `e_x(t, u)` their clearance at the step's
//! start (the same [`pair_clearance_sq`], so shared vertices are covered as above),
//! they meet at no state of the step while `D_t(m) + D_u(m) < e_x`. The test takes
//! the lesser of `m = 0` and `m` = the mean of the six steps (two films drifting
//! together cancel), against `2 (SAFETY e_x − ε)`; `e_x` is bounded from below by
//! the reference's figure less both faces' farthest corner from its reference (a
//! distance between point sets moves by at most what its points do) and measured
//! only when that bound is not enough. Every pair is then close and tested, or
//! uncovered, or covered by the allowances; a refresh re-measures the close pairs
//! of its faces with them.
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
/// Pairs of faces nearer than this many caps at the reference are close: tested
/// pair by pair on every step instead of through the allowances, so that no
/// vertex's allowance falls below `SAFETY · CLOSE · cap`.
pub const CLOSE: f64 = 0.3;

/// A pair of faces nearer than [`CLOSE`] caps at the reference.
#[derive(Clone, Copy, Debug)]
struct ClosePair {
    faces: [u32; 2],
    tris: [[u32; 3]; 2],
    /// Their clearance ([`pair_clearance_sq`], not squared) at the reference.
    e: f64,
}

impl ClosePair {
    fn new(triangles: &[[u32; 3]], f: u32, u: u32, e_sq: f64) -> Self {
        let faces = [f.min(u), f.max(u)];
        Self {
            faces,
            tris: faces.map(|f| triangles[f as usize]),
            e: e_sq.sqrt(),
        }
    }
}

/// Sorts by faces and keeps one entry a pair (found from both sides, or again):
/// the least figure, as either side's measurement is a valid one.
fn sort_close(close: &mut Vec<ClosePair>) {
    close.sort_unstable_by(|a, b| a.faces.cmp(&b.faces).then(a.e.total_cmp(&b.e)));
    close.dedup_by_key(|p| p.faces);
}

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
    /// Pairs nearer than [`CLOSE`] caps at the reference, sorted by faces: left out
    /// of both faces' clearances and tested by themselves on every step.
    close: Vec<ClosePair>,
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

/// A measured face's clearance, coverage and close partners.
type Found = (f64, bool, Vec<(u32, f64)>);

/// A re-measured face's clearance and coverage, the pairs it found, and its close
/// partners.
type Measured = ((f64, bool), Vec<(u32, f64)>, Vec<(u32, f64)>);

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

/// How far [`face_clearance`] looks: `cap` (and `widen` more for boxes that moved
/// since the BVH was built), and below which squared distance `tau2` a pair is close.
#[derive(Clone, Copy)]
struct Reach {
    widen: f64,
    cap: f64,
    tau2: f64,
}

/// The clearance of face `f` at `positions` (distance to the nearest other face in
/// the sense of [`pair_clearance_sq`], at most `cap`), and whether some pair of it
/// is left uncovered; `visit(u, e²)` is called for every other face `u` measured
/// closer than `cap` (with `e² = 0` for an uncovered pair). Partners closer than
/// `√tau2` go to `close` as `(u, e²)` instead and are left out of the clearance (the
/// step tests them pair by pair: see the module notes). Duplicate faces (all
/// three vertices shared) and pairs at distance 0 are left out of the clearance: a
/// pair that already meets at the reference (given so) cannot be undone by any
/// allowance, and a zero would freeze both faces; both faces are marked uncovered
/// instead, so the exact test of a step beyond the bound ([`Clearance::meets_anew`])
/// looks at them.
fn face_clearance(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    bvh: &Bvh,
    Reach { widen, cap, tau2 }: Reach,
    f: usize,
    close: &mut Vec<(u32, f64)>,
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
        // and then the pair does not meet; it never skips a close pair (`best`
        // only falls to figures of at least `tau2`).
        let bound = if visit.is_some() { cap2 } else { best };
        if box_distance_sq(bx, triangle_box(positions, tu)) >= bound {
            return;
        }
        match pair_clearance_sq(positions, t, tu) {
            Some(e) if e > 0.0 && e < tau2 => close.push((u, e)),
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
        .map(|f| {
            face_clearance(
                positions,
                triangles,
                &bvh,
                Reach {
                    widen: 0.0,
                    cap,
                    tau2: 0.0,
                },
                f,
                &mut Vec::new(),
                None,
            )
            .0
        })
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
        let tau = CLOSE * cap;
        let measured: Vec<Found> = (0..triangles.len())
            .into_par_iter()
            .with_min_len(64)
            .map(|f| {
                let mut close = Vec::new();
                let (c, u) = face_clearance(
                    positions,
                    triangles,
                    &bvh,
                    Reach {
                        widen: 0.0,
                        cap,
                        tau2: tau * tau,
                    },
                    f,
                    &mut close,
                    None,
                );
                (c, u, close)
            })
            .collect();
        let mut close = Vec::new();
        let mut face = Vec::with_capacity(measured.len());
        let mut uncovered = Vec::with_capacity(measured.len());
        for (f, (c, u, partners)) in measured.into_iter().enumerate() {
            face.push(c);
            uncovered.push(u);
            close.extend(
                partners
                    .into_iter()
                    .map(|(u, e)| ClosePair::new(triangles, f as u32, u, e)),
            );
        }
        sort_close(&mut close);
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
            close,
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
        let tau = CLOSE * self.cap;
        let measured: Vec<Measured> = around
            .par_iter()
            .with_min_len(16)
            .map(|&f| {
                let mut lowered = Vec::new();
                let mut close = Vec::new();
                let mut push = |u: u32, e: f64| lowered.push((u, e));
                let c = face_clearance(
                    &self.reference,
                    triangles,
                    &self.bvh,
                    Reach {
                        widen,
                        cap: self.cap,
                        tau2: tau * tau,
                    },
                    f as usize,
                    &mut close,
                    Some(&mut push),
                );
                (c, lowered, close)
            })
            .collect();
        // A close pair with a re-measured face is found again from that face (as
        // close, or as a partner lowered below).
        let kept = |f: u32| around.binary_search(&f).is_err();
        self.close.retain(|p| kept(p.faces[0]) && kept(p.faces[1]));
        let mut newly_uncovered: Vec<u32> = Vec::new();
        for (&f, ((c, uncovered), _, close)) in around.iter().zip(&measured) {
            self.face[f as usize] = *c;
            if *uncovered {
                newly_uncovered.push(f);
            }
            self.close.extend(
                close
                    .iter()
                    .map(|&(u, e)| ClosePair::new(triangles, f, u, e)),
            );
        }
        sort_close(&mut self.close);
        let lowered = measured.into_iter().flat_map(|(_, l, _)| l);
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
    /// step from `x` to [`CLAMP_TO`] of it, then the corners of close pairs the
    /// step would bring too near ([`Clearance::clamp_close`]); every vertex outside
    /// its allowance must have its reference at `x` (after [`Clearance::refresh`]
    /// found nothing more to do, which also leaves every vertex of `x` inside).
    /// Pulling back along the step keeps a vertex inside its allowance (its ball
    /// holds both ends, and is convex). Returns how many moves were made.
    pub fn clamp(&self, x: &[DVec3], xn: &mut [DVec3]) -> usize {
        self.clamp_allowances(x, xn) + self.clamp_close(x, xn)
    }

    fn clamp_allowances(&self, x: &[DVec3], xn: &mut [DVec3]) -> usize {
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
    /// Close pairs kept.
    pub fn close_pairs(&self) -> usize {
        self.close.len()
    }

    /// How far the step from `x` to `xn` takes close pair `p` toward meeting: the
    /// relative motion of its faces over the budget of its clearance at `x` (see
    /// the module notes); below 1 the pair meets at no state of the step.
    fn close_excess(&self, p: &ClosePair, x: &[DVec3], xn: &[DVec3]) -> f64 {
        let d = |i: u32| xn[i as usize] - x[i as usize];
        let ds = p.tris.map(|t| t.map(d));
        let side =
            |t: &[DVec3; 3], m: DVec3| t.iter().map(|v| (*v - m).length()).fold(0.0, f64::max);
        let still = side(&ds[0], DVec3::ZERO) + side(&ds[1], DVec3::ZERO);
        if still == 0.0 {
            return 0.0;
        }
        if !still.is_finite() {
            return f64::INFINITY;
        }
        let budget = |e: f64| 2.0 * (SAFETY * e - self.eps);
        // A corner `r` from its reference moves every point of its face at most
        // `r`: the clearance at `x` is at least the reference's less both faces'
        // farthest corners.
        let far = |t: [u32; 3]| {
            t.iter()
                .map(|&i| x[i as usize].distance(self.reference[i as usize]))
                .fold(0.0, f64::max)
        };
        let lower = budget(p.e - far(p.tris[0]) - far(p.tris[1]));
        if still < lower {
            return still / lower;
        }
        let mean = ds.iter().flatten().copied().sum::<DVec3>() / 6.0;
        let motion = still.min(side(&ds[0], mean) + side(&ds[1], mean));
        if motion < lower {
            return motion / lower;
        }
        match pair_clearance_sq(x, p.tris[0], p.tris[1]) {
            Some(e) if e > 0.0 && budget(e.sqrt()) > 0.0 => motion / budget(e.sqrt()),
            _ => f64::INFINITY,
        }
    }

    /// The largest [`Clearance::close_excess`] of the step from `x` to `xn` (0 with
    /// no close pairs), and the pairs whose excess is 1 or more.
    pub fn close_excesses(&self, x: &[DVec3], xn: &[DVec3]) -> (f64, Vec<usize>) {
        let excess: Vec<f64> = self
            .close
            .par_iter()
            .with_min_len(512)
            .map(|p| self.close_excess(p, x, xn))
            .collect();
        let worst = excess.iter().copied().fold(0.0, f64::max);
        let failing = (0..excess.len()).filter(|&k| excess[k] >= 1.0).collect();
        (worst, failing)
    }

    /// The close pairs the step from `x` to `xn` does not keep apart by their test.
    fn failing_close(&self, x: &[DVec3], xn: &[DVec3]) -> Vec<usize> {
        self.close_excesses(x, xn).1
    }

    /// Pulls the corners of every failing close pair back along their step until
    /// each moves at most [`CLAMP_TO`] of its share of the pair's clearance at `x`:
    /// then the pair passes with `m = 0`, and stays passing as later pulls only
    /// shorten steps, so rounds end once every pair that fails has been pulled.
    /// Returns the vertices moved.
    fn clamp_close(&self, x: &[DVec3], xn: &mut [DVec3]) -> usize {
        let mut moved = Vec::new();
        // Each round pulls every pair failing in it for good; the bound on rounds
        // only guards against arithmetic that is not finite.
        for _ in 0..=self.close.len() {
            let failing = self.failing_close(x, xn);
            if failing.is_empty() {
                break;
            }
            for k in failing {
                let p = &self.close[k];
                let e = pair_clearance_sq(x, p.tris[0], p.tris[1])
                    .filter(|&e| e > 0.0)
                    .map_or(0.0, f64::sqrt);
                let b = CLAMP_TO * (SAFETY * e - self.eps).max(0.0);
                for &i in p.tris.iter().flatten() {
                    let i = i as usize;
                    let step = xn[i] - x[i];
                    let len = step.length();
                    if len.is_nan() || len > b {
                        xn[i] = if len.is_finite() {
                            x[i] + step * (b / len)
                        } else {
                            x[i]
                        };
                        moved.push(i);
                    }
                }
            }
        }
        moved.sort_unstable();
        moved.dedup();
        moved.len()
    }

    /// Whether some pair of faces meets at `xn` that did not at `x` (the exact test
    /// of [`triangles_intersect`]), as a test of the whole mesh would say, looking
    /// only at the pairs the bound leaves open: those with a face that has a vertex
    /// outside its allowance for `xn`, or that is uncovered (against every face
    /// near), and the close pairs the step fails (by themselves). Every other pair
    /// is a close pair that passes, or has all six corners inside their balls and a
    /// positive clearance at the reference, so it meets at no state of the step, its
    /// end included.
    ///
    /// The broad phase is the BVH of the last whole measurement: a face's box at
    /// `xn` lies within `w = max |xnᵢ − builtᵢ|` of its box there, so queries are
    /// widened by `w`.
    pub fn meets_anew(&self, x: &[DVec3], triangles: &[[u32; 3]], xn: &[DVec3]) -> bool {
        self.meets_anew_with(x, triangles, xn, &self.failing_close(x, xn))
    }

    /// [`Clearance::meets_anew`] with the failing close pairs known.
    pub(crate) fn meets_anew_with(
        &self,
        x: &[DVec3],
        triangles: &[[u32; 3]],
        xn: &[DVec3],
        failing: &[usize],
    ) -> bool {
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
        // A failing close pair of faces that are otherwise inside is open alone:
        // their other pairs are close ones that pass, or covered by the bound.
        let finite = |t: [u32; 3]| t.iter().all(|&i| xn[i as usize].is_finite());
        let pair_meets = |t: [u32; 3], u: [u32; 3]| {
            finite(t) && finite(u) && triangles_intersect(xn, t, u) && !triangles_intersect(x, t, u)
        };
        if failing.par_iter().any(|&k| {
            let p = &self.close[k];
            pair_meets(p.tris[0], p.tris[1])
        }) {
            return true;
        }
        if open.is_empty() {
            return false;
        }
        let w = xn
            .par_iter()
            .zip(self.built.par_iter())
            .with_min_len(4096)
            .map(|(p, b)| p.distance(*b))
            .reduce(|| 0.0, f64::max);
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
                found = pair_meets(t, tu);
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
    /// toward each other do (so the allowance is not vacuously small either). The
    /// gap is just over the close threshold, so the allowances alone decide
    /// (`steps_the_close_pairs_pass_never_intersect` has spheres nearer).
    #[test]
    fn moves_inside_the_allowance_never_intersect() {
        let (pos, tris, n) = two_spheres(0.1);
        assert!(find_intersections(&pos, &tris).is_empty());
        let cl = Clearance::measure(&pos, &tris);
        assert_eq!(cl.close_pairs(), 0);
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
                let dir = if i < n { DVec3::X } else { -DVec3::X };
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
        let (pos, tris, n) = two_spheres(0.03);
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
                    let toward = if i < n { DVec3::X } else { -DVec3::X };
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

    /// Two spheres `gap` apart along x.
    fn two_spheres(gap: f64) -> (Vec<DVec3>, Vec<[u32; 3]>, usize) {
        let s = icosphere(2);
        let n = s.positions.len() as u32;
        let mut pos = s.positions.clone();
        pos.extend(s.positions.iter().map(|p| *p + DVec3::X * (2.0 + gap)));
        let mut tris = s.triangles.clone();
        tris.extend(s.triangles.iter().map(|t| t.map(|i| i + n)));
        (pos, tris, n as usize)
    }

    /// Two spheres a sliver apart: the pairs across the gap are close, so no
    /// allowance falls below its floor, and random steps (a common drift, motion
    /// toward each other, noise) that the allowances and the close-pair test both
    /// pass meet nowhere along the way (the exact test at states through the step),
    /// while many that they reject do meet at their end (the test has teeth).
    #[test]
    fn steps_the_close_pairs_pass_never_intersect() {
        let probe = two_spheres(0.0);
        let cap = cap_of(&probe.0, &probe.1);
        let gap = 0.2 * CLOSE * cap;
        let (pos, tris, n) = two_spheres(gap);
        assert!(find_intersections(&pos, &tris).is_empty());
        let cl = Clearance::measure(&pos, &tris);
        assert!(cl.close_pairs() > 0);
        let floor = SAFETY * CLOSE * cl.cap - cl.eps;
        let least = cl
            .allowance_sq
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        assert!(least >= floor * (1.0 - 1e-9), "{least} below {floor}");
        let mut rng = crate::contact::distance::tests::Rng(29);
        let (mut passed, mut met, mut pressed) = (0, 0, 0);
        for case in 0..300 {
            let drift = rng.vec(0.5 * floor);
            let press = 2.0 * gap * rng.next();
            let noise = gap * rng.next();
            let moved: Vec<DVec3> = pos
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let toward = if i < n { DVec3::X } else { -DVec3::X };
                    *p + drift + toward * (0.5 * press) + rng.vec(noise)
                })
                .collect();
            let passes = cl.worst_ratio_sq_of_step(&pos, &moved) < 1.0
                && cl.close_excesses(&pos, &moved).0 < 1.0;
            if passes {
                passed += 1;
                for k in 1..=8 {
                    let s = k as f64 / 8.0;
                    let at: Vec<DVec3> =
                        pos.iter().zip(&moved).map(|(a, b)| a.lerp(*b, s)).collect();
                    assert!(
                        find_intersections(&at, &tris).is_empty(),
                        "case {case}: passed, but faces meet at {s} of the step"
                    );
                }
            } else if !find_intersections(&moved, &tris).is_empty() {
                met += 1;
            }
            pressed += (press > gap) as usize;
        }
        assert!(
            passed > 30 && met > 30,
            "{passed} passed, {met} met, {pressed} pressed"
        );
    }

    /// A clamp leaves every step it touched passing the bound: random steps pressing
    /// two nearly touching spheres together, clamped where the exact test finds
    /// faces meeting, pass both tests afterwards and meet nowhere along the way.
    #[test]
    fn a_clamped_step_passes_the_bound() {
        let probe = two_spheres(0.0);
        let gap = 0.2 * CLOSE * cap_of(&probe.0, &probe.1);
        let (pos, tris, n) = two_spheres(gap);
        let mut rng = crate::contact::distance::tests::Rng(31);
        let mut clamped = 0;
        for case in 0..40 {
            let mut cl = Clearance::measure(&pos, &tris);
            let press = 4.0 * gap * (0.5 + rng.next());
            let mut moved: Vec<DVec3> = pos
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let toward = if i < n { DVec3::X } else { -DVec3::X };
                    *p + toward * (0.5 * press) + rng.vec(0.3 * gap)
                })
                .collect();
            if !cl.meets_anew(&pos, &tris, &moved) {
                continue;
            }
            while cl.refresh(&pos, &tris, &moved) {}
            clamped += (cl.clamp(&pos, &mut moved) > 0) as usize;
            assert!(cl.worst_ratio_sq_of_step(&pos, &moved) < 1.0, "case {case}");
            assert!(cl.close_excesses(&pos, &moved).0 < 1.0, "case {case}");
            for k in 1..=8 {
                let s = k as f64 / 8.0;
                let at: Vec<DVec3> = pos.iter().zip(&moved).map(|(a, b)| a.lerp(*b, s)).collect();
                assert!(
                    find_intersections(&at, &tris).is_empty(),
                    "case {case} at {s}"
                );
            }
        }
        assert!(clamped > 10, "{clamped} clamped");
    }
}
