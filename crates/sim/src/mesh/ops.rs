//! Local topological operations: edge split, flip and collapse.
//!
//! They only rewire connectivity; whether an operation is geometrically wise
//! (normal flips, edge lengths) is the caller's decision (remeshing). Collapse
//! has a topological guard, [`HalfedgeMesh::can_collapse`], that keeps the mesh a
//! manifold of the same genus with closed components staying closed.

use super::{EdgeId, FaceId, HalfedgeId, HalfedgeMesh, VertexId};

impl HalfedgeMesh {
    fn new_edge(&mut self) -> HalfedgeId {
        let h = HalfedgeId(self.he_tail.len() as u32);
        self.he_next.extend([HalfedgeId::INVALID; 2]);
        self.he_tail.extend([VertexId::INVALID; 2]);
        self.he_face.extend([FaceId::INVALID; 2]);
        self.live_edges += 1;
        h
    }
    fn new_face(&mut self) -> FaceId {
        self.face_he.push(HalfedgeId::INVALID);
        self.live_faces += 1;
        FaceId(self.face_he.len() as u32 - 1)
    }
    fn kill_edge(&mut self, h: HalfedgeId) {
        for g in [h, h.twin()] {
            self.he_tail[g.idx()] = VertexId::INVALID;
            self.he_next[g.idx()] = HalfedgeId::INVALID;
            self.he_face[g.idx()] = FaceId::INVALID;
        }
        self.live_edges -= 1;
    }
    fn kill_face(&mut self, f: FaceId) {
        self.face_he[f.idx()] = HalfedgeId::INVALID;
        self.live_faces -= 1;
    }
    /// Restores "a boundary vertex points at its boundary halfedge", starting the
    /// scan from a known live outgoing halfedge.
    fn fix_vertex_he(&mut self, v: VertexId, live_out: HalfedgeId) {
        self.vertex_he[v.idx()] = live_out;
        let mut g = live_out;
        loop {
            if !self.he_face[g.idx()].is_valid() {
                self.vertex_he[v.idx()] = g;
                return;
            }
            g = self.he_next[g.twin().idx()];
            if g == live_out {
                return;
            }
        }
    }

    /// Splits edge `e` at its midpoint. Returns the new vertex (component of the
    /// edge's ends); its outgoing halfedge toward the old `tail(e.halfedge())`
    /// side keeps the edge id `e`.
    pub fn split_edge(&mut self, e: EdgeId) -> VertexId {
        let mut h = e.halfedge();
        if !self.he_face[h.idx()].is_valid() {
            h = h.twin();
        }
        let t = h.twin();
        let a = self.tail(h);
        let b = self.tail(t);
        let t_boundary = !self.he_face[t.idx()].is_valid();
        let pt = if t_boundary {
            self.prev(t)
        } else {
            HalfedgeId::INVALID
        };

        let m = VertexId(self.vertex_he.len() as u32);
        let pos = 0.5 * (self.positions[a.idx()] + self.positions[b.idx()]);
        self.positions.push(pos);
        self.vertex_he.push(HalfedgeId::INVALID);
        self.vertex_component.push(self.vertex_component[a.idx()]);
        self.live_vertices += 1;

        // Side of h: face (a, b, c) -> (a, m, c) + (m, b, c).
        let h1 = self.next(h);
        let h2 = self.next(h1);
        let c = self.tail(h2);
        let f0 = self.face(h);
        let g = self.new_edge(); // g: m -> b, g^1: b -> m
        let k = self.new_edge(); // k: m -> c, k^1: c -> m
        let f2 = self.new_face();
        self.he_tail[g.idx()] = m;
        self.he_tail[g.twin().idx()] = b;
        self.he_tail[k.idx()] = m;
        self.he_tail[k.twin().idx()] = c;
        self.he_tail[t.idx()] = m;
        // (a, m, c): h -> k -> h2
        self.he_next[h.idx()] = k;
        self.he_next[k.idx()] = h2;
        self.he_face[k.idx()] = f0;
        self.face_he[f0.idx()] = h;
        // (m, b, c): g -> h1 -> k^1
        self.he_next[g.idx()] = h1;
        self.he_next[h1.idx()] = k.twin();
        self.he_next[k.twin().idx()] = g;
        self.he_face[g.idx()] = f2;
        self.he_face[h1.idx()] = f2;
        self.he_face[k.twin().idx()] = f2;
        self.face_he[f2.idx()] = g;

        if t_boundary {
            // Boundary ... -> pt -> g^1 (b -> m) -> t (m -> a) -> ...
            self.he_next[pt.idx()] = g.twin();
            self.he_next[g.twin().idx()] = t;
            self.vertex_he[m.idx()] = t;
        } else {
            // Side of t: face (b, a, d) -> (m, a, d) + (b, m, d).
            let t1 = self.next(t);
            let t2 = self.next(t1);
            let d = self.tail(t2);
            let f1 = self.face(t);
            let j = self.new_edge(); // j: m -> d, j^1: d -> m
            let f3 = self.new_face();
            self.he_tail[j.idx()] = m;
            self.he_tail[j.twin().idx()] = d;
            // (m, a, d): t -> t1 -> j^1
            self.he_next[t1.idx()] = j.twin();
            self.he_next[j.twin().idx()] = t;
            self.he_face[j.twin().idx()] = f1;
            self.face_he[f1.idx()] = t;
            // (b, m, d): g^1 -> j -> t2
            self.he_next[g.twin().idx()] = j;
            self.he_next[j.idx()] = t2;
            self.he_next[t2.idx()] = g.twin();
            self.he_face[g.twin().idx()] = f3;
            self.he_face[j.idx()] = f3;
            self.he_face[t2.idx()] = f3;
            self.face_he[f3.idx()] = g.twin();
            self.vertex_he[m.idx()] = g;
        }
        if self.vertex_he[b.idx()] == t {
            self.vertex_he[b.idx()] = g.twin();
        }
        m
    }

    /// Whether `e` can be flipped without breaking the mesh: interior edge,
    /// distinct opposite vertices not already joined, and both ends keep ≥ 3 edges.
    pub fn can_flip(&self, e: EdgeId) -> bool {
        let h = e.halfedge();
        let t = h.twin();
        if self.is_boundary_halfedge(h) || self.is_boundary_halfedge(t) {
            return false;
        }
        let c = self.tail(self.prev(h));
        let d = self.tail(self.prev(t));
        if c == d {
            return false;
        }
        let [a, b] = [self.tail(h), self.tail(t)];
        let min_val = |v: VertexId| if self.is_boundary_vertex(v) { 3 } else { 4 };
        if self.valence(a) < min_val(a) || self.valence(b) < min_val(b) {
            return false;
        }
        !self.neighbors(c).any(|w| w == d)
    }

    /// Flips interior edge `e` inside its two triangles (check [`Self::can_flip`]).
    /// Faces (a,b,c) and (b,a,d) become (c,a,d) and (d,b,c); the edge now joins d → c.
    pub fn flip_edge(&mut self, e: EdgeId) {
        let h = e.halfedge();
        let t = h.twin();
        let h1 = self.next(h);
        let h2 = self.next(h1);
        let t1 = self.next(t);
        let t2 = self.next(t1);
        let (a, b) = (self.tail(h), self.tail(t));
        let c = self.tail(h2);
        let d = self.tail(t2);
        let f0 = self.face(h);
        let f1 = self.face(t);
        // f0 = (c, a, d): h2 -> t1 -> h
        self.he_next[h2.idx()] = t1;
        self.he_next[t1.idx()] = h;
        self.he_next[h.idx()] = h2;
        self.he_face[t1.idx()] = f0;
        self.he_tail[h.idx()] = d;
        self.face_he[f0.idx()] = h;
        // f1 = (d, b, c): t2 -> h1 -> t
        self.he_next[t2.idx()] = h1;
        self.he_next[h1.idx()] = t;
        self.he_next[t.idx()] = t2;
        self.he_face[h1.idx()] = f1;
        self.he_tail[t.idx()] = c;
        self.face_he[f1.idx()] = t;
        if self.vertex_he[a.idx()] == h {
            self.vertex_he[a.idx()] = t1;
        }
        if self.vertex_he[b.idx()] == t {
            self.vertex_he[b.idx()] = h1;
        }
    }

    /// Whether collapsing `h` (removing `tail(h)`, keeping `head(h)`) keeps the
    /// mesh a manifold of the same topology: the link condition (the ends share
    /// exactly the opposite vertices), no vertex left with fewer than 3 edges (2
    /// on a boundary), no boundary vertex dragged off the boundary and no pinch of
    /// two boundary vertices across an interior edge.
    pub fn can_collapse(&self, h: HalfedgeId) -> bool {
        let t = h.twin();
        let a = self.tail(h);
        let b = self.tail(t);
        let hb = self.is_boundary_halfedge(h);
        let tb = self.is_boundary_halfedge(t);
        if hb && tb {
            return false;
        }
        let edge_boundary = hb || tb;
        let (a_bd, b_bd) = (self.is_boundary_vertex(a), self.is_boundary_vertex(b));
        if !edge_boundary && a_bd {
            // Interior edge: a boundary tail would move inward (or pinch with b).
            return false;
        }
        let mut opposite = [VertexId::INVALID; 2];
        let mut n_opp = 0;
        if !hb {
            opposite[n_opp] = self.tail(self.prev(h));
            n_opp += 1;
        }
        if !tb {
            opposite[n_opp] = self.tail(self.prev(t));
            n_opp += 1;
        }
        // Link condition.
        let mut common = 0;
        for x in self.neighbors(a) {
            if x == b {
                continue;
            }
            if self.neighbors(b).any(|y| y == x) {
                if !opposite[..n_opp].contains(&x) {
                    return false;
                }
                common += 1;
            }
        }
        if common != n_opp {
            return false;
        }
        let floor = |v: VertexId| if self.is_boundary_vertex(v) { 2 } else { 3 };
        for &x in &opposite[..n_opp] {
            if self.valence(x) - 1 < floor(x) {
                return false;
            }
        }
        let merged = self.valence(a) + self.valence(b) - 2 - n_opp;
        let merged_floor = if a_bd || b_bd { 2 } else { 3 };
        merged >= merged_floor
    }

    /// Collapses `h`: removes `tail(h)` and its two (one on a boundary) faces,
    /// keeping `head(h)` at position `p`. Check [`Self::can_collapse`] first.
    /// Returns the kept vertex.
    pub fn collapse_edge(&mut self, h: HalfedgeId, p: glam::DVec3) -> VertexId {
        let t = h.twin();
        let a = self.tail(h);
        let b = self.tail(t);
        let hb = self.is_boundary_halfedge(h);
        let tb = self.is_boundary_halfedge(t);
        // Everything that needs orbit walks is gathered before rewiring.
        let side0 = (!hb).then(|| {
            let h1 = self.next(h);
            let h2 = self.next(h1);
            let o2 = h2.twin();
            (h1, h2, o2, self.prev(o2), self.tail(h2))
        });
        let side1 = (!tb).then(|| {
            let t1 = self.next(t);
            let t2 = self.next(t1);
            let p1 = t1.twin();
            (t1, t2, p1, self.prev(p1), self.tail(t2))
        });
        let ph = if hb {
            self.prev(h)
        } else {
            HalfedgeId::INVALID
        };
        let pt = if tb {
            self.prev(t)
        } else {
            HalfedgeId::INVALID
        };
        // All of a's outgoing halfedges now start at b.
        let start = self.vertex_he[a.idx()];
        let mut g = start;
        loop {
            self.he_tail[g.idx()] = b;
            g = self.he_next[g.twin().idx()];
            if g == start {
                break;
            }
        }
        let mut b_out = HalfedgeId::INVALID;
        if hb {
            // Boundary x -> a -> b -> y becomes x -> b -> y.
            self.he_next[ph.idx()] = self.he_next[h.idx()];
        }
        if let Some((h1, h2, o2, po2, c)) = side0 {
            // h1 (b -> c) takes the place of o2 (a -> c) in o2's face.
            self.he_next[h1.idx()] = self.he_next[o2.idx()];
            let fo = self.he_face[o2.idx()];
            self.he_face[h1.idx()] = fo;
            self.he_tail[h1.idx()] = b;
            self.he_next[po2.idx()] = h1;
            if fo.is_valid() && self.face_he[fo.idx()] == o2 {
                self.face_he[fo.idx()] = h1;
            }
            if self.vertex_he[c.idx()] == h2 {
                self.vertex_he[c.idx()] = h1.twin();
            }
            let f0 = self.he_face[h.idx()];
            self.kill_face(f0);
            self.kill_edge(h2);
            b_out = h1;
        }
        if let Some((t1, t2, p1, pp1, d)) = side1 {
            // t2 (d -> b) takes the place of p1 (d -> a) in p1's face.
            self.he_next[t2.idx()] = self.he_next[p1.idx()];
            let fp = self.he_face[p1.idx()];
            self.he_face[t2.idx()] = fp;
            self.he_next[pp1.idx()] = t2;
            if fp.is_valid() && self.face_he[fp.idx()] == p1 {
                self.face_he[fp.idx()] = t2;
            }
            if self.vertex_he[d.idx()] == p1 {
                self.vertex_he[d.idx()] = t2;
            }
            let f1 = self.he_face[t.idx()];
            self.kill_face(f1);
            self.kill_edge(t1);
            if !b_out.is_valid() {
                b_out = t2.twin();
            }
        }
        if tb {
            // Boundary x -> b -> a -> y becomes x -> b -> y.
            self.he_next[pt.idx()] = self.he_next[t.idx()];
        }
        self.kill_edge(h);
        self.vertex_he[a.idx()] = HalfedgeId::INVALID;
        self.live_vertices -= 1;
        self.positions[b.idx()] = p;
        self.fix_vertex_he(b, b_out);
        b
    }
}
