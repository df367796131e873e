//! Collision safety of the remesher's operations, as LosTopos checks its collapses
//! and flips (`check_triangle_vs_triangle_collisions`, `collision_safety.cpp`): an
//! operation whose new or moved faces would meet any
//! other face of the foam (or each other) anywhere but at shared vertices is
//! refused. The decision is the exact predicate of [`crate::foam::intersect`]
//! (Shewchuk's `orient3d` via `robust`), on the state the operation would leave.
//!
//! The broad phase is a uniform hash grid of the live faces' boxes with a cell of
//! about the target edge, kept up to date as the pass edits the foam: faces new
//! since the last query (splits) are inserted lazily, faces an operation changed
//! are inserted again after it (stale entries are harmless: every candidate's box
//! is tested against its current one). Splits need no check: the new vertex is the
//! chord midpoint, so the halves cover exactly the face they replace. Smoothing
//! moves are not checked one by one: an exact test per move cost about 40× the
//! whole remesh on HGF's sample (110,000 tests a pass); the run tests the pass's
//! result exactly instead and refuses it whole if faces meet
//! (`run::remesh_foam_simulation`).

use std::collections::HashMap;

use glam::DVec3;

use super::work::Work;
use crate::foam::intersect::triangles_intersect;

/// A face whose box spans more cells than this goes into a list every query
/// visits, so one huge face cannot blow the grid up.
const MAX_CELLS: i64 = 64;

type Cell = [i64; 3];

pub(super) struct FaceGrid {
    inv_cell: f64,
    cells: HashMap<Cell, Vec<u32>>,
    big: Vec<u32>,
    /// Faces `0..synced` have been inserted.
    synced: usize,
    /// Scratch: faces seen by the current query.
    seen: Vec<u32>,
}

fn face_box(w: &Work, t: [u32; 3]) -> (DVec3, DVec3) {
    let [a, b, c] = t.map(|v| w.pos[v as usize]);
    (a.min(b).min(c), a.max(b).max(c))
}

impl FaceGrid {
    pub fn new(w: &Work, cell: f64) -> Self {
        let mut g = Self {
            inv_cell: 1.0 / cell,
            cells: HashMap::new(),
            big: Vec::new(),
            synced: 0,
            seen: Vec::new(),
        };
        g.sync(w);
        g
    }

    fn range(&self, (lo, hi): (DVec3, DVec3)) -> Option<(Cell, Cell)> {
        let c = |x: f64| (x * self.inv_cell).floor() as i64;
        let (l, h) = ([c(lo.x), c(lo.y), c(lo.z)], [c(hi.x), c(hi.y), c(hi.z)]);
        let n = (0..3).map(|k| h[k] - l[k] + 1).product::<i64>();
        (n <= MAX_CELLS && lo.is_finite() && hi.is_finite()).then_some((l, h))
    }

    /// (Re-)enters face `f` at its current box.
    pub fn insert(&mut self, w: &Work, f: u32) {
        let Some((l, h)) = self.range(face_box(w, w.tris[f as usize])) else {
            self.big.push(f);
            return;
        };
        for x in l[0]..=h[0] {
            for y in l[1]..=h[1] {
                for z in l[2]..=h[2] {
                    self.cells.entry([x, y, z]).or_default().push(f);
                }
            }
        }
    }

    fn sync(&mut self, w: &Work) {
        for f in self.synced..w.tris.len() {
            if w.face_live[f] {
                self.insert(w, f as u32);
            }
        }
        self.synced = w.tris.len();
    }

    /// Whether one of the triangles `cands` (vertex ids into `w.pos`, as the
    /// operation would leave them) meets another of them or a live face outside
    /// `skip` (the faces the operation replaces or rewrites).
    pub fn meets(&mut self, w: &Work, cands: &[[u32; 3]], skip: &[u32]) -> bool {
        self.sync(w);
        for (k, &c) in cands.iter().enumerate() {
            if cands[k + 1..]
                .iter()
                .any(|&d| triangles_intersect(&w.pos, c, d))
            {
                return true;
            }
            let bx = face_box(w, c);
            self.seen.clear();
            let range = self.range(bx);
            let mut hit = false;
            let mut test = |f: u32, seen: &mut Vec<u32>| {
                let fi = f as usize;
                if hit || !w.face_live[fi] || skip.contains(&f) || seen.contains(&f) {
                    return;
                }
                seen.push(f);
                let u = w.tris[fi];
                let ub = face_box(w, u);
                if ub.0.cmpgt(bx.1).any() || ub.1.cmplt(bx.0).any() {
                    return;
                }
                hit = triangles_intersect(&w.pos, c, u);
            };
            let mut seen = std::mem::take(&mut self.seen);
            for &f in &self.big {
                test(f, &mut seen);
            }
            match range {
                Some((l, h)) => {
                    for x in l[0]..=h[0] {
                        for y in l[1]..=h[1] {
                            for z in l[2]..=h[2] {
                                if let Some(list) = self.cells.get(&[x, y, z]) {
                                    for &f in list {
                                        test(f, &mut seen);
                                    }
                                }
                            }
                        }
                    }
                }
                None => {
                    // A huge candidate: every live face.
                    for f in 0..w.tris.len() as u32 {
                        test(f, &mut seen);
                    }
                }
            }
            self.seen = seen;
            if hit {
                return true;
            }
        }
        false
    }
}
