//! Tangential relaxation (LosTopos `MeshSmoother`, Botsch & Kobbelt's tangential
//! Laplacian): a sheet vertex moves toward the area-weighted centroid of its
//! neighbours (weighted for the sizing field, see `sizing.rs`), projected on its
//! tangent plane; a border vertex (and an inner vertex of a chain of four-film
//! edges, see [`SmoothTopology::slides`]) moves only along its
//! border, toward the midpoint of its two border neighbours, projected on the
//! direction between them, then back onto the circle through the three (the border's
//! osculating circle, so that sliding neither shortens the border nor cuts into the
//! bubbles); corners and rim vertices stay put. Each move must keep every incident
//! face's normal within the allowed turn and fit the volume budget.

use glam::DVec3;

use super::work::tet_volume;
use super::Remesher;
use crate::foam::mesh::{classify, VertexKind};

/// A border vertex where the border turns by more than this (degrees) is not moved.
pub const BORDER_KINK_DEG: f64 = 45.0;

/// What smoothing needs of the connectivity, which its passes do not change: built
/// once per outer iteration and shared by its passes.
pub(super) struct SmoothTopology {
    pub kind: Vec<VertexKind>,
    /// Vertices that slide along their border: [`VertexKind::Border`] ones, and the
    /// inner vertices of a chain of four-film edges (exactly two incident edges of
    /// four or more faces and no other border or rim edge), which [`VertexKind`]
    /// calls corners. Why the latter: the dynamics drifts every border vertex along
    /// its border, and on HGF's six-bubble sample, four of whose five four-film edges
    /// form a chain, nothing evened the chain's out: at border refinement 0.55
    /// (damping 2) its edge at a junction shrank from 0.45 L to 0.19 L in 1,000
    /// steps, with the chain's caps among the rows that set the automatic step
    /// (Gershgorin's bound); sliding keeps the four at 0.28–0.32 L, and the same
    /// 1,000 steps reached t = 2.65 instead of 1.73 (border angles 1.34° instead of
    /// 1.63°, `tests/foam_angles_experiment.rs`).
    pub slides: Vec<bool>,
    /// The face count of each vertex's border edges (0 off the borders).
    pub border_degree: Vec<u32>,
    /// The two border neighbours of each border vertex (empty otherwise).
    border_nb: Vec<[u32; 2]>,
    /// CSR of the neighbours of each vertex.
    pub start: Vec<u32>,
    nb: Vec<u32>,
}

impl Remesher<'_, '_> {
    pub(super) fn smooth_topology(&self) -> SmoothTopology {
        let nv = self.w.pos.len();
        let edges = self.w.edges();
        let mut count = vec![[0usize; 3]; nv];
        let mut border_nb = vec![[u32::MAX; 2]; nv];
        let mut border_degree = vec![0u32; nv];
        let mut start = vec![0u32; nv + 1];
        for e in &edges {
            start[e.a as usize + 1] += 1;
            start[e.b as usize + 1] += 1;
            for (v, w) in [(e.a, e.b), (e.b, e.a)] {
                let c = &mut count[v as usize];
                if e.degree >= 3 {
                    border_degree[v as usize] = border_degree[v as usize].max(e.degree);
                    if c[0] < 2 {
                        border_nb[v as usize][c[0]] = w;
                    }
                    c[0] += 1;
                }
                c[1] += usize::from(e.degree == 1);
                c[2] += usize::from(e.degree >= 4);
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut nb = vec![0u32; start[nv] as usize];
        for e in &edges {
            for (v, w) in [(e.a, e.b), (e.b, e.a)] {
                nb[fill[v as usize] as usize] = w;
                fill[v as usize] += 1;
            }
        }
        SmoothTopology {
            kind: count.iter().map(|c| classify(c[0], c[1], c[2])).collect(),
            slides: count
                .iter()
                .map(|c| c[0] == 2 && c[1] == 0 && (c[2] == 0 || c[2] == 2))
                .collect(),
            border_degree,
            border_nb,
            start,
            nb,
        }
    }

    /// One Gauss–Seidel pass; returns (anything moved, moves refused).
    pub(super) fn smooth(&mut self, step: f64, topo: &SmoothTopology) -> (bool, usize) {
        let nv = self.w.pos.len();
        // Vertex areas and normals, the sheet's normal oriented from its lower label to
        // its higher so that faces wound either way agree.
        let mut area = vec![0.0; nv];
        let mut normal = vec![DVec3::ZERO; nv];
        for (t, f) in self.w.live_faces() {
            let [p0, p1, p2] = t.map(|v| self.w.pos[v as usize]);
            let mut n = (p1 - p0).cross(p2 - p0);
            let [la, lb] = self.w.labels[f];
            if la > lb {
                n = -n;
            }
            let third = n.length() / 6.0;
            for &v in t {
                area[v as usize] += third;
                normal[v as usize] += n;
            }
        }
        let (mut moved, mut refused) = (false, 0);
        let uniform = self.sizing.is_uniform();
        for v in 0..nv as u32 {
            let vi = v as usize;
            if !self.w.vert_live[vi] || self.w.vfaces[vi].is_empty() {
                continue;
            }
            let p = self.w.pos[vi];
            let kind = topo.kind[vi];
            let delta = match kind {
                _ if topo.slides[vi] => {
                    let [q0, q1] = topo.border_nb[vi].map(|u| self.w.pos[u as usize]);
                    // A kink in the border (where it turns by more than
                    // BORDER_KINK_DEG) is a feature of its own and stays.
                    let (u0, u1) = ((p - q0).normalize_or_zero(), (q1 - p).normalize_or_zero());
                    if u0.dot(u1) < BORDER_KINK_DEG.to_radians().cos() {
                        continue;
                    }
                    let t = (q1 - q0).normalize_or_zero();
                    let slid = p + t * (t.dot(0.5 * (q0 + q1) - p) * step);
                    on_circle(q0, p, q1, slid) - p
                }
                VertexKind::Sheet => {
                    let (mut sum, mut wsum) = (DVec3::ZERO, 0.0);
                    let range = topo.start[vi] as usize..topo.start[vi + 1] as usize;
                    for &u in &topo.nb[range] {
                        // Graded sizes: weights A/s³ (≈ 1/s on a well-sized mesh), whose
                        // balance Σ w (x_u − x) = 0 holds with spacings ∝ s. Area weights
                        // alone would even the areas out and undo the grading.
                        let au = if uniform {
                            area[u as usize]
                        } else {
                            area[u as usize] / self.size[u as usize].powi(3)
                        };
                        sum += au * self.w.pos[u as usize];
                        wsum += au;
                    }
                    if wsum <= 0.0 {
                        continue;
                    }
                    let d = sum / wsum - p;
                    let n = normal[vi].normalize_or_zero();
                    (d - n * n.dot(d)) * step
                }
                VertexKind::Border | VertexKind::Corner | VertexKind::Rim => continue,
            };
            if delta.length_squared() <= 1e-30 * self.target * self.target {
                continue;
            }
            let mut q = p + delta;
            if kind == VertexKind::Sheet {
                // Back onto the volume the sheet had: the tangential move of a curved
                // sheet changes it at second order (see `Work::volume_neutral`).
                let fixed = self.w.volume_neutral(&[v], q, &self.w.vfaces[vi], &[]);
                if fixed.distance(q) <= delta.length() {
                    q = fixed;
                }
            }
            self.budget.clear();
            let mut safe = true;
            for &f in &self.w.vfaces[vi] {
                let t = self.w.tris[f as usize];
                let old = t.map(|u| self.w.pos[u as usize]);
                let new = t.map(|u| if u == v { q } else { self.w.pos[u as usize] });
                let (n0, n1) = (
                    (old[1] - old[0]).cross(old[2] - old[0]),
                    (new[1] - new[0]).cross(new[2] - new[0]),
                );
                if !self.normal_ok(n0, n1) {
                    safe = false;
                    break;
                }
                self.budget
                    .add(self.w.labels[f as usize], tet_volume(new) - tet_volume(old));
            }
            if safe && self.budget.accept() {
                self.w.pos[vi] = q;
                moved = true;
                if self.grid.is_some() {
                    // Not checked (an exact test per move cost 40× the remesh on
                    // HGF's sample; the run's whole-pass test catches what a move
                    // does), but later collapses and flips must see it.
                    let faces = self.w.vfaces[vi].clone();
                    self.reinsert(&faces);
                }
            } else {
                self.budget.clear();
                refused += 1;
            }
        }
        (moved, refused)
    }
}

/// `q` (in the plane of `a`, `p`, `b`) pulled radially onto the circle through `a`,
/// `p` and `b`; `q` itself where the three are (nearly) collinear.
fn on_circle(a: DVec3, p: DVec3, b: DVec3, q: DVec3) -> DVec3 {
    // Circumcentre: c = p + (|u|² (v×w)... ) with u = a − p, v = b − p, w = u × v.
    let (u, v) = (a - p, b - p);
    let w = u.cross(v);
    let w2 = w.length_squared();
    if w2 <= 1e-12 * u.length_squared() * v.length_squared() {
        return q;
    }
    let c = p + (v.cross(w) * u.length_squared() + w.cross(u) * v.length_squared()) / (2.0 * w2);
    let r = c.distance(p);
    let d = q - c;
    let l = d.length();
    if l > 0.0 {
        c + d * (r / l)
    } else {
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_circle_projects_onto_the_circumcircle() {
        // Unit circle in the xy plane through three of its points.
        let (a, p, b) = (DVec3::X, DVec3::Y, -DVec3::X);
        let q = on_circle(a, p, b, DVec3::new(0.3, 0.9, 0.0));
        assert!((q.length() - 1.0).abs() < 1e-12, "{q}");
        assert!((q.x / q.y - 0.3 / 0.9).abs() < 1e-12);
        // Collinear: unchanged.
        let q = on_circle(
            DVec3::ZERO,
            DVec3::X,
            2.0 * DVec3::X,
            DVec3::new(1.5, 0.0, 0.0),
        );
        assert_eq!(q, DVec3::new(1.5, 0.0, 0.0));
    }
}
