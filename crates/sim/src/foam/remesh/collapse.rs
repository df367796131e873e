//! Edge collapses (LosTopos `EdgeCollapser`): the vertex with more feature edges is
//! kept where it is, so borders stay on their curves and corners never move; two
//! vertices of the same kind meet at the midpoint (or, on a rim, at one of them).
//!
//! Refused when the collapse would
//! - merge two feature curves: both ends are on features (border, corner or rim) but
//!   the edge is not a feature edge of their kind; two corners; a border edge with an
//!   end off the border;
//! - change the border graph: an apex `c` of a face on the edge whose edges `a–c`,
//!   `b–c` would merge into one edge with more faces than either (two borders fused);
//! - break the generalised link condition: a vertex adjacent to both ends that is not
//!   the apex of a face on the edge (a tunnel would pinch), or two surviving faces
//!   that become the same triangle;
//! - fold, flatten or turn a surviving face by more than the allowed angle;
//! - create an edge longer than 4/3 of its target (the sizing field's, `sizing.rs`);
//! - spend more than the volume budget of a region ([`super::work::VolumeBudget`]).

use glam::DVec3;

use super::work::{kind_of, tet_volume};
use super::Remesher;
use crate::foam::mesh::VertexKind;

impl Remesher<'_, '_> {
    /// Collapses edges shorter than 4/5 of their target ([`Remesher::edge_size`]),
    /// shortest relative to it first.
    pub(super) fn collapse_short(&mut self) -> usize {
        let uniform = self.sizing.is_uniform();
        let mut short: Vec<(f64, u32, u32)> = self
            .w
            .edges()
            .into_iter()
            .filter_map(|e| {
                let d2 = self.w.pos[e.a as usize].distance_squared(self.w.pos[e.b as usize]);
                let s = self.edge_size(e.a, e.b);
                let lo = 0.8 * s;
                let key = if uniform { d2 } else { d2 / (s * s) };
                (d2 < lo * lo).then_some((key, e.a, e.b))
            })
            .collect();
        short.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
        let mut n = 0;
        for &(_, a, b) in &short {
            if !(self.w.vert_live[a as usize] && self.w.vert_live[b as usize]) {
                continue;
            }
            let (pa, pb) = (self.w.pos[a as usize], self.w.pos[b as usize]);
            let lo = 0.8 * self.edge_size(a, b);
            if pa.distance_squared(pb) >= lo * lo {
                continue;
            }
            let faces = self.w.edge_faces(a, b);
            if faces.is_empty() {
                continue;
            }
            if self.try_collapse(a, b, &faces) {
                n += 1;
            }
        }
        n
    }

    fn try_collapse(&mut self, a: u32, b: u32, faces: &[u32]) -> bool {
        let (na, nb) = (self.w.neighbors(a), self.w.neighbors(b));
        let (ka, kb) = (kind_of(&na), kind_of(&nb));
        let degree = faces.len();
        let (border_edge, rim_edge) = (degree >= 3, degree == 1);
        use VertexKind::*;
        if ka == Corner && kb == Corner {
            return false;
        }
        let feature = |k: VertexKind| k != Sheet;
        if feature(ka) && feature(kb) {
            let fits = match (ka.max(kb), ka.min(kb)) {
                (Rim, Rim) => rim_edge,
                (Border | Corner, Border | Corner) => border_edge,
                _ => false,
            };
            if !fits {
                return false;
            }
        }
        if border_edge && (ka < Border || kb < Border) {
            return false;
        }
        if rim_edge && (ka != Rim || kb != Rim) {
            return false;
        }
        // Link condition: the common neighbours are exactly the apices on the edge.
        let mut apices: Vec<u32> = faces
            .iter()
            .map(|&f| {
                let t = self.w.tris[f as usize];
                t.into_iter().find(|&v| v != a && v != b).unwrap_or(a)
            })
            .collect();
        apices.sort_unstable();
        if apices.windows(2).any(|p| p[0] == p[1]) {
            return false;
        }
        let degree_to = |list: &[(u32, u32)], v: u32| {
            list.binary_search_by_key(&v, |e| e.0)
                .map(|i| list[i].1)
                .unwrap_or(0)
        };
        for &(c, dac) in &na {
            if c == b {
                continue;
            }
            let dbc = degree_to(&nb, c);
            if dbc == 0 {
                continue;
            }
            if apices.binary_search(&c).is_err() {
                return false;
            }
            // a–c and b–c become one edge with dac + dbc − 2 faces.
            if dac.min(dbc) != 2 {
                return false;
            }
        }
        let (pa, pb) = (self.w.pos[a as usize], self.w.pos[b as usize]);
        let mid = 0.5 * (pa + pb);
        // (kept, gone, position, linear weights of (gone, kept)).
        let candidates: Vec<(u32, u32, DVec3, (f64, f64))> = match ka.cmp(&kb) {
            std::cmp::Ordering::Greater => vec![(a, b, pa, (0.0, 1.0))],
            std::cmp::Ordering::Less => vec![(b, a, pb, (0.0, 1.0))],
            std::cmp::Ordering::Equal if ka == Rim => {
                vec![(a, b, pa, (0.0, 1.0)), (b, a, pb, (0.0, 1.0))]
            }
            std::cmp::Ordering::Equal if ka == Sheet => {
                // Inside a sheet the midpoint is lifted along the normal so that the
                // collapse keeps both sides' volumes (see `Work::volume_neutral`).
                // On a border the chord midpoint is kept: lifting it off the chord to
                // balance two regions at once was measured to leave worse slivers.
                let mut touched: Vec<u32> = self.w.vfaces[a as usize]
                    .iter()
                    .chain(&self.w.vfaces[b as usize])
                    .copied()
                    .filter(|f| !faces.contains(f))
                    .collect();
                touched.sort_unstable();
                touched.dedup();
                let p = self.w.volume_neutral(&[a, b], mid, &touched, faces);
                let p = if p.distance(mid) <= 0.25 * self.edge_size(a, b) {
                    p
                } else {
                    mid
                };
                vec![(a, b, p, (0.5, 0.5))]
            }
            std::cmp::Ordering::Equal => vec![(a, b, mid, (0.5, 0.5))],
        };
        for (kept, gone, p, lin) in candidates {
            if !self.collapse_is_safe(a, b, faces, kept, p, &na, &nb) {
                continue;
            }
            let w = self.mass_weights(gone, kept);
            self.attrs.set_blend(kept, gone, kept, lin, w);
            self.apply_collapse(faces, kept, gone, p);
            return true;
        }
        false
    }

    /// The geometric guards of a collapse of `a–b` into `kept` at `p`, and the
    /// volume budget (charged when everything else passes).
    #[allow(clippy::too_many_arguments)]
    fn collapse_is_safe(
        &mut self,
        a: u32,
        b: u32,
        faces: &[u32],
        kept: u32,
        p: DVec3,
        na: &[(u32, u32)],
        nb: &[(u32, u32)],
    ) -> bool {
        for &(w, _) in na.iter().chain(nb) {
            if w == a || w == b {
                continue;
            }
            let hi = 4.0 / 3.0 * self.edge_size(kept, w);
            if self.w.pos[w as usize].distance_squared(p) > hi * hi {
                return false;
            }
        }
        let mut touched: Vec<u32> = self.w.vfaces[a as usize]
            .iter()
            .chain(&self.w.vfaces[b as usize])
            .copied()
            .filter(|f| !faces.contains(f))
            .collect();
        touched.sort_unstable();
        touched.dedup();
        let mut triples: Vec<[u32; 3]> = Vec::with_capacity(touched.len());
        self.budget.clear();
        for &f in &touched {
            let t = self.w.tris[f as usize];
            let old = t.map(|v| self.w.pos[v as usize]);
            let moved = t.map(|v| {
                if v == a || v == b {
                    p
                } else {
                    self.w.pos[v as usize]
                }
            });
            let n_old = (old[1] - old[0]).cross(old[2] - old[0]);
            let n_new = (moved[1] - moved[0]).cross(moved[2] - moved[0]);
            if !self.normal_ok(n_old, n_new) || !super::not_needle(moved[0], moved[1], moved[2]) {
                self.budget.clear();
                return false;
            }
            let mut s = t.map(|v| if v == a || v == b { kept } else { v });
            s.sort_unstable();
            triples.push(s);
            self.budget.add(
                self.w.labels[f as usize],
                tet_volume(moved) - tet_volume(old),
            );
        }
        triples.sort_unstable();
        if triples.windows(2).any(|p| p[0] == p[1]) {
            self.budget.clear();
            return false;
        }
        for &f in faces {
            let old = self.w.tris[f as usize].map(|v| self.w.pos[v as usize]);
            self.budget.add(self.w.labels[f as usize], -tet_volume(old));
        }
        if self.grid.is_some() {
            // The state the collapse leaves: `kept` at p, a and b merged.
            let cands: Vec<[u32; 3]> = touched
                .iter()
                .map(|&f| self.w.tris[f as usize].map(|v| if v == a || v == b { kept } else { v }))
                .collect();
            let mut skip = touched.clone();
            skip.extend_from_slice(faces);
            let old = std::mem::replace(&mut self.w.pos[kept as usize], p);
            let hit = self.collides(&cands, &skip);
            self.w.pos[kept as usize] = old;
            if hit {
                self.budget.clear();
                return false;
            }
        }
        if !self.budget.accept() {
            self.volume_refused += 1;
            return false;
        }
        true
    }

    fn apply_collapse(&mut self, faces: &[u32], kept: u32, gone: u32, p: DVec3) {
        for &f in faces {
            self.w.kill_face(f);
        }
        let moved = std::mem::take(&mut self.w.vfaces[gone as usize]);
        for &f in &moved {
            for v in &mut self.w.tris[f as usize] {
                if *v == gone {
                    *v = kept;
                }
            }
        }
        self.w.vfaces[kept as usize].extend(moved);
        self.w.vert_live[gone as usize] = false;
        self.w.pos[kept as usize] = p;
        if self.grid.is_some() {
            let changed = self.w.vfaces[kept as usize].clone();
            self.reinsert(&changed);
        }
    }
}
