//! Contact without interpenetration (issue 15): no two faces of the simulated
//! surface may ever pass through each other.
//!
//! The dynamics use a conservative step bound rather than continuous collision
//! detection ([`clearance`] says why and proves it): every vertex gets an
//! allowance around reference positions within which no two faces can meet, a step
//! whose end state keeps every vertex inside costs one O(V) pass, and only a step
//! that leaves it pays for new clearances (a BVH broad phase, [`bvh`], and exact
//! f64 distances, [`distance`]) measured at the step's start, around the vertices
//! that left. The few pairs of faces that nearly touch (a foam's sheets next to
//! their walls) are kept out of the allowances and tested on every step by
//! themselves, against their relative motion. A step that still fails may be
//! shortened ([`crate::dynamics::Simulation::step`] documents how; by default it
//! is not). The bound is conservative: a long step (an implicit integrator at many
//! times the stable step) can leave the allowances with nothing near. Such a step
//! has its end state tested exactly ([`Clearance::meets_anew`], which looks only at
//! the pairs the bound leaves open) and is committed when no faces meet there that
//! did not meet at its start; only otherwise are the offending vertices clamped.
//! [`close_pairs`] is the query merge detection needs.

pub mod bvh;
pub mod clearance;
pub mod distance;

pub use clearance::Clearance;

use bvh::{box_distance_sq, triangle_box, Bvh};
use distance::triangle_triangle_sq;
use glam::DVec3;
use rayon::prelude::*;

/// Pairs `(t, u, distance)` with `t < u` of faces that share no vertex and are
/// closer than `d`, sorted by `(t, u)`: what merge detection needs (two films
/// within a merge distance). Distances are the f64 triangle–triangle distance (0
/// where they meet).
pub fn close_pairs(positions: &[DVec3], triangles: &[[u32; 3]], d: f64) -> Vec<(u32, u32, f64)> {
    if d.is_nan() || d <= 0.0 {
        return Vec::new();
    }
    let boxes: Vec<_> = triangles
        .par_iter()
        .with_min_len(1024)
        .map(|&t| triangle_box(positions, t))
        .collect();
    let bvh = Bvh::build(&boxes);
    let d2 = d * d;
    let r = DVec3::splat(d);
    let mut pairs: Vec<(u32, u32, f64)> = (0..triangles.len())
        .into_par_iter()
        .with_min_len(64)
        .flat_map_iter(|f| {
            let t = triangles[f];
            let tp = t.map(|i| positions[i as usize]);
            let bx = boxes[f];
            let mut found = Vec::new();
            bvh.query(bx.0 - r, bx.1 + r, |u| {
                let ui = u as usize;
                if ui <= f || box_distance_sq(bx, boxes[ui]) >= d2 {
                    return;
                }
                let tu = triangles[ui];
                if t.iter().any(|i| tu.contains(i)) {
                    return;
                }
                let e = triangle_triangle_sq(tp, tu.map(|i| positions[i as usize]));
                if e < d2 {
                    found.push((f as u32, u, e.sqrt()));
                }
            });
            found
        })
        .collect();
    pairs.sort_unstable_by_key(|&(t, u, _)| (t, u));
    pairs
}

/// What the contact check made of a candidate step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Verdict {
    /// Every vertex within its allowance: commit as it is.
    Safe,
    /// Safe after pulling this many vertices back along their step.
    Clamped(usize),
    /// Some vertex leaves its fresh allowance by this factor (> 1).
    Unsafe(f64),
}

/// The simulation's contact state: the clearance kept from earlier steps (its
/// reference is per vertex, refreshed where a step needs it).
#[derive(Clone, Debug, Default)]
pub(crate) struct ContactGuard {
    clearance: Option<Clearance>,
    /// Clearances measured or refreshed so far.
    pub refreshes: u64,
    /// End states tested exactly so far (steps beyond the bound).
    pub exact_checks: u64,
    /// Wall-clock seconds spent in [`ContactGuard::check`] so far.
    pub seconds: f64,
    /// Whole-mesh measurements so far (the rest of `refreshes` were local).
    pub measures: u64,
}

/// Local refreshes one check may make before it settles for what it has.
const REFRESH_ROUNDS: usize = 3;

impl ContactGuard {
    /// The mesh was replaced or edited from outside: measure again before the next
    /// step is trusted.
    pub fn invalidate(&mut self) {
        self.clearance = None;
    }

    /// Decides the step from `x` to `xn`. Where the kept allowances reject it, the
    /// offending vertices' references move to `x` and are measured again
    /// ([`Clearance::refresh`]); close pairs are tested on the step itself
    /// ([`Clearance::close_excesses`]). A step they still reject by a factor below
    /// `shorten_below` is returned [`Verdict::Unsafe`], for the caller to shorten;
    /// one beyond it (all of them with 0: shortening would not bring it inside) is
    /// tested exactly and, if faces would meet, made safe by pulling the offending
    /// vertices back (`xn` changes).
    pub fn check(
        &mut self,
        x: &[DVec3],
        triangles: &[[u32; 3]],
        xn: &mut [DVec3],
        shorten_below: f64,
    ) -> Verdict {
        let start = std::time::Instant::now();
        let verdict = self.decide(x, triangles, xn, shorten_below);
        self.seconds += start.elapsed().as_secs_f64();
        verdict
    }

    fn decide(
        &mut self,
        x: &[DVec3],
        triangles: &[[u32; 3]],
        xn: &mut [DVec3],
        shorten_below: f64,
    ) -> Verdict {
        let c = match &mut self.clearance {
            Some(c) => c,
            None => {
                self.refreshes += 1;
                self.measures += 1;
                self.clearance.insert(Clearance::measure(x, triangles))
            }
        };
        let mut ratio = c.worst_ratio_sq_of_step(x, xn);
        for _ in 0..REFRESH_ROUNDS {
            if ratio < 1.0 || !c.refresh(x, triangles, xn) {
                break;
            }
            self.refreshes += 1;
            self.measures += (c.drift == 0.0) as u64;
            ratio = c.worst_ratio_sq_of_step(x, xn);
        }
        // Close pairs are measured at `x` on every step: a refresh cannot help them.
        let (close, failing) = c.close_excesses(x, xn);
        let ratio = ratio.sqrt().max(close);
        if ratio < 1.0 {
            return Verdict::Safe;
        }
        if ratio < shorten_below {
            return Verdict::Unsafe(ratio);
        }
        self.exact_checks += 1;
        if !c.meets_anew_with(x, triangles, xn, &failing) {
            return Verdict::Safe;
        }
        // Every vertex still outside must be at its reference for the clamp.
        while c.refresh(x, triangles, xn) {
            self.refreshes += 1;
            self.measures += (c.drift == 0.0) as u64;
        }
        Verdict::Clamped(c.clamp(x, xn))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::distance::tests::Rng;

    /// The BVH query against all pairs on random soups of small triangles.
    #[test]
    fn close_pairs_equal_brute_force_on_random_soups() {
        let mut rng = Rng(5);
        for (n, d) in [(0usize, 0.1), (2, 5.0), (60, 0.05), (300, 0.02), (300, 0.3)] {
            let mut pos = Vec::new();
            let mut tris = Vec::new();
            for k in 0..n as u32 {
                let c = rng.vec(1.0);
                for _ in 0..3 {
                    pos.push(c + rng.vec(0.08));
                }
                tris.push([3 * k, 3 * k + 1, 3 * k + 2]);
            }
            // Some faces share vertices with the next (they must be left out).
            for k in (1..tris.len()).step_by(7) {
                tris[k][0] = tris[k - 1][1];
            }
            let got = close_pairs(&pos, &tris, d);
            let mut want = Vec::new();
            for t in 0..tris.len() {
                for u in t + 1..tris.len() {
                    if tris[t].iter().any(|i| tris[u].contains(i)) {
                        continue;
                    }
                    let p = |f: usize| tris[f].map(|i| pos[i as usize]);
                    let e = triangle_triangle_sq(p(t), p(u));
                    if e < d * d {
                        want.push((t as u32, u as u32, e.sqrt()));
                    }
                }
            }
            assert_eq!(got, want, "n = {n}, d = {d}");
            if n >= 300 && d >= 0.3 {
                assert!(!want.is_empty());
            }
        }
    }
}
