//! The remesher's editable foam: a soup with dead-face marks and an incremental
//! vertex → face incidence, as LosTopos's `NonDestructiveTriMesh` keeps
//! (`m_vertex_to_triangle_map`). Edge → faces is derived from it on demand (the faces
//! of `a` that contain `b`), which stays correct through splits, collapses and flips
//! with no edge table to patch; the static [`crate::foam::FoamMesh`] is for queries
//! between remeshings.

use glam::DVec3;

use crate::foam::mesh::{classify, VertexKind};

pub(super) struct Work {
    pub pos: Vec<DVec3>,
    pub tris: Vec<[u32; 3]>,
    pub labels: Vec<[u32; 2]>,
    pub face_live: Vec<bool>,
    pub vert_live: Vec<bool>,
    /// Live faces around each vertex.
    pub vfaces: Vec<Vec<u32>>,
    /// Connected component of each vertex, carried through the operations, for the
    /// per-component integrals of conserved channels.
    pub component: Vec<u32>,
}

/// An undirected edge `a < b` and its number of faces.
#[derive(Clone, Copy, Debug)]
pub(super) struct EdgeRec {
    pub a: u32,
    pub b: u32,
    pub degree: u32,
}

impl Work {
    pub fn new(pos: Vec<DVec3>, tris: Vec<[u32; 3]>, labels: Vec<[u32; 2]>) -> Self {
        let nv = pos.len();
        let mut vfaces = vec![Vec::new(); nv];
        for (f, t) in tris.iter().enumerate() {
            for &v in t {
                vfaces[v as usize].push(f as u32);
            }
        }
        let component = components(nv, &tris);
        Self {
            face_live: vec![true; tris.len()],
            vert_live: vec![true; nv],
            pos,
            tris,
            labels,
            vfaces,
            component,
        }
    }

    /// Every edge of the live faces once, sorted by (a, b), with its face count.
    pub fn edges(&self) -> Vec<EdgeRec> {
        let mut keys: Vec<(u32, u32)> = Vec::with_capacity(self.tris.len() * 3);
        for (t, _) in self.live_faces() {
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                keys.push((u.min(v), u.max(v)));
            }
        }
        keys.sort_unstable();
        let mut out: Vec<EdgeRec> = Vec::with_capacity(keys.len() / 2);
        for (a, b) in keys {
            match out.last_mut() {
                Some(e) if e.a == a && e.b == b => e.degree += 1,
                _ => out.push(EdgeRec { a, b, degree: 1 }),
            }
        }
        out
    }

    pub fn live_faces(&self) -> impl Iterator<Item = (&[u32; 3], usize)> + '_ {
        self.tris
            .iter()
            .enumerate()
            .filter(|(f, _)| self.face_live[*f])
            .map(|(f, t)| (t, f))
    }

    /// The live faces holding both `a` and `b`.
    pub fn edge_faces(&self, a: u32, b: u32) -> Vec<u32> {
        self.vfaces[a as usize]
            .iter()
            .copied()
            .filter(|&f| self.tris[f as usize].contains(&b))
            .collect()
    }

    /// The neighbours of `v` with the face count of the edge to each, sorted by id.
    pub fn neighbors(&self, v: u32) -> Vec<(u32, u32)> {
        let mut ws: Vec<u32> = Vec::with_capacity(2 * self.vfaces[v as usize].len());
        for &f in &self.vfaces[v as usize] {
            ws.extend(self.tris[f as usize].iter().copied().filter(|&w| w != v));
        }
        ws.sort_unstable();
        let mut out: Vec<(u32, u32)> = Vec::with_capacity(ws.len() / 2 + 1);
        for w in ws {
            match out.last_mut() {
                Some(e) if e.0 == w => e.1 += 1,
                _ => out.push((w, 1)),
            }
        }
        out
    }

    /// Barycentric area of `v`: a third of each incident face.
    pub fn vertex_area(&self, v: u32) -> f64 {
        self.vfaces[v as usize]
            .iter()
            .map(|&f| self.face_area_vector(f).length() / 6.0)
            .sum()
    }

    pub fn face_area_vector(&self, f: u32) -> DVec3 {
        let [a, b, c] = self.tris[f as usize].map(|i| self.pos[i as usize]);
        (b - a).cross(c - a)
    }

    /// Mass weights (by barycentric area) for blending `a` and `b`.
    pub fn mass_weights(&self, a: u32, b: u32) -> (f64, f64) {
        let (ma, mb) = (self.vertex_area(a), self.vertex_area(b));
        if ma + mb > 0.0 {
            (ma / (ma + mb), mb / (ma + mb))
        } else {
            (0.5, 0.5)
        }
    }

    /// Where to put a moving vertex near `p` so that every closed region around it
    /// keeps its volume exactly. The vertices `moving` (one, or both ends of a
    /// collapsing edge) go to the point; `touched` are the faces that hold one of
    /// them and survive, `removed` the faces that vanish. Each face's volume term
    /// `x·(q1×q2)/6` is linear in its moving corner `x`, so each region's change is
    /// affine in the point, `ΔV_r(x) = ΔV_r(p) + g_r·(x − p)`; the smallest step that
    /// cancels them is `x = p − Gᵀ(GGᵀ)⁻¹ΔV`. The changes of all regions involved sum
    /// to zero, so one of them (the outside air when it is involved) is implied by
    /// the others: a sheet needs one constraint (a step along its normal), a border
    /// two. Returns `p` unchanged where more than three constraints would remain or
    /// they are degenerate.
    pub fn volume_neutral(
        &self,
        moving: &[u32],
        p: DVec3,
        touched: &[u32],
        removed: &[u32],
    ) -> DVec3 {
        // (region, ΔV at p, gradient)
        let mut rows: Vec<(u32, f64, DVec3)> = Vec::with_capacity(4);
        let mut add = |label: [u32; 2], dv: f64, g: DVec3| {
            for (r, s) in [(label[0], 1.0), (label[1], -1.0)] {
                match rows.iter_mut().find(|e| e.0 == r) {
                    Some(e) => {
                        e.1 += s * dv;
                        e.2 += s * g;
                    }
                    None => rows.push((r, s * dv, s * g)),
                }
            }
        };
        for &f in touched {
            let t = self.tris[f as usize];
            let Some(k) = (0..3).find(|&k| moving.contains(&t[k])) else {
                return p;
            };
            let (q1, q2) = (
                self.pos[t[(k + 1) % 3] as usize],
                self.pos[t[(k + 2) % 3] as usize],
            );
            let old = tet_volume(t.map(|v| self.pos[v as usize]));
            add(
                self.labels[f as usize],
                tet_volume([p, q1, q2]) - old,
                q1.cross(q2) / 6.0,
            );
        }
        for &f in removed {
            let old = tet_volume(self.tris[f as usize].map(|v| self.pos[v as usize]));
            add(self.labels[f as usize], -old, DVec3::ZERO);
        }
        // Drop the implied row: the air's if present, else the last.
        match rows.iter().position(|e| e.0 == 0) {
            Some(i) => {
                rows.swap_remove(i);
            }
            None => {
                rows.pop();
            }
        }
        let step = match rows[..] {
            [] => return p,
            [(_, dv, g)] => {
                let g2 = g.length_squared();
                if g2 <= 0.0 {
                    return p;
                }
                g * (dv / g2)
            }
            [(_, d0, g0), (_, d1, g1)] => {
                let m =
                    glam::DMat2::from_cols_array(&[g0.dot(g0), g0.dot(g1), g0.dot(g1), g1.dot(g1)]);
                if m.determinant().abs() <= 1e-12 * m.col(0).x * m.col(1).y {
                    return p;
                }
                let y = m.inverse() * glam::DVec2::new(d0, d1);
                g0 * y.x + g1 * y.y
            }
            [(_, d0, g0), (_, d1, g1), (_, d2, g2)] => {
                let m = glam::DMat3::from_cols(g0, g1, g2).transpose();
                let det = m.determinant();
                if det.abs() <= 1e-12 * g0.length() * g1.length() * g2.length() {
                    return p;
                }
                m.inverse() * DVec3::new(d0, d1, d2)
            }
            _ => return p,
        };
        let x = p - step;
        if x.is_finite() {
            x
        } else {
            p
        }
    }

    pub fn add_face(&mut self, t: [u32; 3], label: [u32; 2]) -> u32 {
        let f = self.tris.len() as u32;
        self.tris.push(t);
        self.labels.push(label);
        self.face_live.push(true);
        for v in t {
            self.vfaces[v as usize].push(f);
        }
        f
    }

    pub fn add_vertex(&mut self, p: DVec3, component: u32) -> u32 {
        let v = self.pos.len() as u32;
        self.pos.push(p);
        self.vert_live.push(true);
        self.vfaces.push(Vec::new());
        self.component.push(component);
        v
    }

    pub fn kill_face(&mut self, f: u32) {
        self.face_live[f as usize] = false;
        for v in self.tris[f as usize] {
            remove(&mut self.vfaces[v as usize], f);
        }
    }
}

pub(super) fn remove(list: &mut Vec<u32>, x: u32) {
    if let Some(i) = list.iter().position(|&y| y == x) {
        list.swap_remove(i);
    }
}

/// The kind of a vertex from its neighbours' edge face counts.
pub(super) fn kind_of(neighbors: &[(u32, u32)]) -> VertexKind {
    let border = neighbors.iter().filter(|e| e.1 >= 3).count();
    let rim = neighbors.iter().filter(|e| e.1 == 1).count();
    let irregular = neighbors.iter().filter(|e| e.1 >= 4).count();
    classify(border, rim, irregular)
}

/// `p0·(p1×p2)/6`: the face's term in the volume of the region it is outward for.
#[inline]
pub(super) fn tet_volume(p: [DVec3; 3]) -> f64 {
    p[0].dot(p[1].cross(p[2])) / 6.0
}

/// Connected components of the vertex graph (union–find), numbered densely.
fn components(nv: usize, tris: &[[u32; 3]]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in tris {
        let r0 = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let r = find(&mut parent, v);
            if r != r0 {
                parent[r as usize] = r0;
            }
        }
    }
    let mut id = vec![u32::MAX; nv];
    let mut next = 0;
    let mut out = vec![0; nv];
    for v in 0..nv as u32 {
        let r = find(&mut parent, v) as usize;
        if id[r] == u32::MAX {
            id[r] = next;
            next += 1;
        }
        out[v as usize] = id[r];
    }
    out
}

/// Signed volume changes per region of one operation, with the pass's budget: in
/// each outer iteration a closed region may drift by at most `limit` of its volume at
/// the start of the remeshing, summed with sign over the iteration's operations (so
/// opposite small changes cancel, and a pass stays bounded however many operations
/// it runs).
pub(super) struct VolumeBudget {
    pub start: Vec<f64>,
    pub drift: Vec<f64>,
    pub limit: f64,
    /// Scratch: (region, change) of the operation being checked.
    pending: Vec<(u32, f64)>,
}

impl VolumeBudget {
    pub fn new(start: Vec<f64>, limit: f64) -> Self {
        let n = start.len();
        Self {
            start,
            drift: vec![0.0; n],
            limit,
            pending: Vec::new(),
        }
    }

    pub fn clear(&mut self) {
        self.pending.clear();
    }

    /// Records that a face labelled `label` changes its volume term by `dv`.
    pub fn add(&mut self, label: [u32; 2], dv: f64) {
        for (r, s) in [(label[0], dv), (label[1], -dv)] {
            match self.pending.iter_mut().find(|e| e.0 == r) {
                Some(e) => e.1 += s,
                None => self.pending.push((r, s)),
            }
        }
    }

    /// Whether the pending changes fit the budget; if so they are charged.
    /// Starts a new pass: the drift allowed is again `limit` of the start volumes.
    pub fn new_pass(&mut self) {
        self.drift.iter_mut().for_each(|d| *d = 0.0);
    }

    pub fn accept(&mut self) -> bool {
        let fits = self.pending.iter().all(|&(r, dv)| {
            let v0 = self.start[r as usize];
            // The outside air and open regions (no positive volume) are not bounded.
            r == 0 || v0 <= 0.0 || (self.drift[r as usize] + dv).abs() <= self.limit * v0
        });
        if fits {
            for &(r, dv) in &self.pending {
                self.drift[r as usize] += dv;
            }
        }
        self.pending.clear();
        fits
    }
}
