//! Halfedge mesh of a (possibly multi-component, possibly open) oriented 2-manifold
//! triangle surface, modelled on geometry-central.
//!
//! Layout: the two halfedges of edge `e` are `2e` and `2e + 1`, so `twin(h) = h ^ 1`
//! and `edge(h) = h / 2` need no storage. Each halfedge stores only `next`, its
//! tail vertex and its face; boundary halfedges have no face and their `next`
//! runs along the boundary loop. That keeps the mesh at about 110 bytes per vertex
//! (6 halfedges × 12 B + vertex 32 B + 2 faces × 4 B).
//!
//! Elements removed by local operations (edge collapse) are marked dead in place
//! (`INVALID` in their first array) and squeezed out by [`HalfedgeMesh::compact`],
//! so ids stay stable during a remeshing pass and no hash map is ever needed.

mod attributes;
mod build;
mod error;
mod ops;
#[cfg(test)]
mod tests;

pub use crate::renumber::Renumbering;
pub use attributes::{
    restoring_scales, Attribute, Channel, TransferRule, VertexAttributes, VertexChannel, WeldMode,
};
pub use build::{BuildOptions, BuildReport, BuiltMesh, ComponentInfo};
pub use error::MeshError;

use crate::soup::TriangleSoup;
use glam::DVec3;

/// Marker for "no element" in every id type.
pub const INVALID: u32 = u32::MAX;

macro_rules! id_type {
    ($(#[$m:meta])* $name:ident) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);

        impl $name {
            pub const INVALID: Self = Self(INVALID);
            #[inline]
            pub fn idx(self) -> usize {
                self.0 as usize
            }
            #[inline]
            pub fn is_valid(self) -> bool {
                self.0 != INVALID
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}", self.0)
            }
        }
    };
}

id_type!(
    /// A vertex.
    VertexId
);
id_type!(
    /// A directed edge; its tail is the vertex it starts from.
    HalfedgeId
);
id_type!(
    /// An undirected edge (a pair of twin halfedges).
    EdgeId
);
id_type!(
    /// A triangle.
    FaceId
);

impl HalfedgeId {
    #[inline]
    pub fn twin(self) -> Self {
        Self(self.0 ^ 1)
    }
    #[inline]
    pub fn edge(self) -> EdgeId {
        EdgeId(self.0 >> 1)
    }
}

impl EdgeId {
    /// The edge's first halfedge (the second is its twin).
    #[inline]
    pub fn halfedge(self) -> HalfedgeId {
        HalfedgeId(self.0 << 1)
    }
}

/// The mesh. Fields are crate-visible so remeshing can run its hot loops on raw
/// arrays; everyone else goes through the accessors.
#[derive(Clone, Debug, Default)]
pub struct HalfedgeMesh {
    pub(crate) positions: Vec<DVec3>,
    /// One outgoing halfedge per vertex; the boundary one for boundary vertices
    /// (so `is_boundary_vertex` is O(1)). `INVALID` marks a dead vertex.
    pub(crate) vertex_he: Vec<HalfedgeId>,
    /// Connected component (bubble) of each vertex, kept through remeshing.
    pub(crate) vertex_component: Vec<u32>,
    pub(crate) he_next: Vec<HalfedgeId>,
    /// `INVALID` marks a dead halfedge (both halfedges of an edge die together).
    pub(crate) he_tail: Vec<VertexId>,
    /// `INVALID` on boundary halfedges.
    pub(crate) he_face: Vec<FaceId>,
    /// `INVALID` marks a dead face.
    pub(crate) face_he: Vec<HalfedgeId>,
    pub(crate) live_vertices: usize,
    pub(crate) live_edges: usize,
    pub(crate) live_faces: usize,
    pub(crate) n_components: u32,
}

impl HalfedgeMesh {
    // ---- counts -------------------------------------------------------------

    /// Live vertices.
    pub fn n_vertices(&self) -> usize {
        self.live_vertices
    }
    pub fn n_edges(&self) -> usize {
        self.live_edges
    }
    pub fn n_faces(&self) -> usize {
        self.live_faces
    }
    pub fn n_halfedges(&self) -> usize {
        2 * self.live_edges
    }
    /// Number of component ids in use (`vertex_component < n_components`).
    pub fn n_components(&self) -> u32 {
        self.n_components
    }
    /// Size of the vertex id space (live + dead); ids are `< vertex_capacity()`.
    pub fn vertex_capacity(&self) -> usize {
        self.vertex_he.len()
    }
    pub fn edge_capacity(&self) -> usize {
        self.he_tail.len() / 2
    }
    pub fn face_capacity(&self) -> usize {
        self.face_he.len()
    }
    /// True when no element is dead, i.e. ids are dense.
    pub fn is_compact(&self) -> bool {
        self.live_vertices == self.vertex_he.len()
            && self.live_faces == self.face_he.len()
            && 2 * self.live_edges == self.he_tail.len()
    }
    /// `V - E + F` over the whole mesh.
    pub fn euler_characteristic(&self) -> i64 {
        self.live_vertices as i64 - self.live_edges as i64 + self.live_faces as i64
    }

    // ---- liveness -----------------------------------------------------------

    #[inline]
    pub fn vertex_is_live(&self, v: VertexId) -> bool {
        v.idx() < self.vertex_he.len() && self.vertex_he[v.idx()].is_valid()
    }
    #[inline]
    pub fn edge_is_live(&self, e: EdgeId) -> bool {
        e.idx() < self.edge_capacity() && self.he_tail[e.halfedge().idx()].is_valid()
    }
    #[inline]
    pub fn face_is_live(&self, f: FaceId) -> bool {
        f.idx() < self.face_he.len() && self.face_he[f.idx()].is_valid()
    }

    /// Live vertex ids in increasing order.
    pub fn vertices(&self) -> impl Iterator<Item = VertexId> + '_ {
        (0..self.vertex_he.len() as u32)
            .map(VertexId)
            .filter(|&v| self.vertex_he[v.idx()].is_valid())
    }
    pub fn edges(&self) -> impl Iterator<Item = EdgeId> + '_ {
        (0..self.edge_capacity() as u32)
            .map(EdgeId)
            .filter(|&e| self.he_tail[e.halfedge().idx()].is_valid())
    }
    pub fn faces(&self) -> impl Iterator<Item = FaceId> + '_ {
        (0..self.face_he.len() as u32)
            .map(FaceId)
            .filter(|&f| self.face_he[f.idx()].is_valid())
    }

    // ---- connectivity ------------------------------------------------------

    #[inline]
    pub fn next(&self, h: HalfedgeId) -> HalfedgeId {
        self.he_next[h.idx()]
    }
    /// Previous halfedge in the face (or boundary loop). O(1) in a face, O(valence)
    /// on a boundary.
    pub fn prev(&self, h: HalfedgeId) -> HalfedgeId {
        if self.he_face[h.idx()].is_valid() {
            return self.he_next[self.he_next[h.idx()].idx()];
        }
        // Walk the outgoing orbit of tail(h): the halfedge before h there is twin(prev(h)).
        let mut o = h;
        loop {
            let n = self.he_next[o.twin().idx()];
            if n == h {
                return o.twin();
            }
            o = n;
        }
    }
    #[inline]
    pub fn tail(&self, h: HalfedgeId) -> VertexId {
        self.he_tail[h.idx()]
    }
    #[inline]
    pub fn head(&self, h: HalfedgeId) -> VertexId {
        self.he_tail[h.twin().idx()]
    }
    /// `FaceId::INVALID` for a boundary halfedge.
    #[inline]
    pub fn face(&self, h: HalfedgeId) -> FaceId {
        self.he_face[h.idx()]
    }
    #[inline]
    pub fn vertex_halfedge(&self, v: VertexId) -> HalfedgeId {
        self.vertex_he[v.idx()]
    }
    #[inline]
    pub fn face_halfedge(&self, f: FaceId) -> HalfedgeId {
        self.face_he[f.idx()]
    }
    #[inline]
    pub fn is_boundary_halfedge(&self, h: HalfedgeId) -> bool {
        !self.he_face[h.idx()].is_valid()
    }
    #[inline]
    pub fn is_boundary_edge(&self, e: EdgeId) -> bool {
        let h = e.halfedge();
        self.is_boundary_halfedge(h) || self.is_boundary_halfedge(h.twin())
    }
    #[inline]
    pub fn is_boundary_vertex(&self, v: VertexId) -> bool {
        self.is_boundary_halfedge(self.vertex_he[v.idx()])
    }
    /// The two end vertices of an edge.
    #[inline]
    pub fn edge_vertices(&self, e: EdgeId) -> [VertexId; 2] {
        let h = e.halfedge();
        [self.tail(h), self.head(h)]
    }
    #[inline]
    pub fn face_vertices(&self, f: FaceId) -> [VertexId; 3] {
        let h0 = self.face_he[f.idx()];
        let h1 = self.he_next[h0.idx()];
        let h2 = self.he_next[h1.idx()];
        [self.tail(h0), self.tail(h1), self.tail(h2)]
    }
    #[inline]
    pub fn face_halfedges(&self, f: FaceId) -> [HalfedgeId; 3] {
        let h0 = self.face_he[f.idx()];
        let h1 = self.he_next[h0.idx()];
        [h0, h1, self.he_next[h1.idx()]]
    }
    /// Outgoing halfedges of `v`, starting with its stored one (the boundary
    /// halfedge on a boundary vertex).
    pub fn outgoing(&self, v: VertexId) -> Outgoing<'_> {
        let start = self.vertex_he[v.idx()];
        Outgoing {
            mesh: self,
            start,
            cur: start,
            done: !start.is_valid(),
        }
    }
    /// Neighbouring vertices of `v` (heads of its outgoing halfedges).
    pub fn neighbors(&self, v: VertexId) -> impl Iterator<Item = VertexId> + '_ {
        self.outgoing(v).map(move |h| self.head(h))
    }
    /// Faces around `v` (boundary gaps skipped).
    pub fn vertex_faces(&self, v: VertexId) -> impl Iterator<Item = FaceId> + '_ {
        self.outgoing(v)
            .map(move |h| self.face(h))
            .filter(|f| f.is_valid())
    }
    /// Number of edges at `v`.
    pub fn valence(&self, v: VertexId) -> usize {
        self.outgoing(v).count()
    }
    /// Each boundary loop as its halfedges in `next` order.
    pub fn boundary_loops(&self) -> Vec<Vec<HalfedgeId>> {
        let mut seen = vec![false; self.he_tail.len()];
        let mut loops = Vec::new();
        for i in 0..self.he_tail.len() {
            let h = HalfedgeId(i as u32);
            if seen[i] || !self.he_tail[i].is_valid() || !self.is_boundary_halfedge(h) {
                continue;
            }
            let mut l = Vec::new();
            let mut g = h;
            while !seen[g.idx()] {
                seen[g.idx()] = true;
                l.push(g);
                g = self.next(g);
            }
            loops.push(l);
        }
        loops
    }

    // ---- geometry -----------------------------------------------------------

    #[inline]
    pub fn position(&self, v: VertexId) -> DVec3 {
        self.positions[v.idx()]
    }
    #[inline]
    pub fn set_position(&mut self, v: VertexId, p: DVec3) {
        self.positions[v.idx()] = p;
    }
    /// Positions indexed by vertex id (dead slots hold stale values).
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }
    pub fn positions_mut(&mut self) -> &mut [DVec3] {
        &mut self.positions
    }
    #[inline]
    pub fn component(&self, v: VertexId) -> u32 {
        self.vertex_component[v.idx()]
    }
    pub fn edge_length(&self, e: EdgeId) -> f64 {
        let [a, b] = self.edge_vertices(e);
        self.position(a).distance(self.position(b))
    }
    /// Twice-area vector (unnormalised normal) of a face.
    #[inline]
    pub fn face_area_vector(&self, f: FaceId) -> DVec3 {
        let [a, b, c] = self.face_vertices(f).map(|v| self.positions[v.idx()]);
        (b - a).cross(c - a)
    }
    pub fn face_area(&self, f: FaceId) -> f64 {
        0.5 * self.face_area_vector(f).length()
    }
    /// Barycentric vertex area: a third of each incident face. Used as the vertex
    /// mass for mass-weighted attribute transfer.
    pub fn vertex_area(&self, v: VertexId) -> f64 {
        self.vertex_faces(v).map(|f| self.face_area(f)).sum::<f64>() / 3.0
    }
    /// Area-weighted vertex normal (unit; zero if degenerate).
    pub fn vertex_normal(&self, v: VertexId) -> DVec3 {
        self.vertex_faces(v)
            .map(|f| self.face_area_vector(f))
            .sum::<DVec3>()
            .normalize_or_zero()
    }
    pub fn mean_edge_length(&self) -> f64 {
        let (sum, n) = self
            .edges()
            .fold((0.0, 0usize), |(s, n), e| (s + self.edge_length(e), n + 1));
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }
    /// Signed enclosed volume of the faces of component `c` (meaningful when closed).
    pub fn signed_volume(&self, c: u32) -> f64 {
        self.faces()
            .filter(|&f| self.component(self.tail(self.face_he[f.idx()])) == c)
            .map(|f| {
                let [a, b, p] = self.face_vertices(f).map(|v| self.position(v));
                a.dot(b.cross(p)) / 6.0
            })
            .sum()
    }
    /// Boundary edges per component id.
    pub fn boundary_edges_per_component(&self) -> Vec<usize> {
        let mut n = vec![0; self.n_components as usize];
        for e in self.edges() {
            if self.is_boundary_edge(e) {
                n[self.component(self.tail(e.halfedge())) as usize] += 1;
            }
        }
        n
    }

    // ---- compact arrays ------------------------------------------------------

    /// Builds a mesh directly on compact simulation arrays, keeping vertex ids
    /// (no welding, reorienting or reordering): the input is already a mesh this
    /// module produced, so only manifoldness is checked. Unreferenced vertices
    /// become dead slots.
    pub fn from_compact(
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        component: &[u32],
    ) -> Result<Self, MeshError> {
        build::from_indexed(positions, triangles, Some(component))
    }

    /// Dense triangle soup plus the component id of each vertex. Vertices are
    /// ordered by component (then by old id), so each bubble is a contiguous
    /// range; triangles likewise.
    pub fn to_compact(&self) -> (TriangleSoup, Vec<u32>) {
        let order = self.compact_vertex_order();
        let positions = order.apply(&self.positions);
        let component = order.apply(&self.vertex_component);
        let old_to_new = order.old_to_new();
        let mut tris: Vec<(u32, [u32; 3])> = self
            .faces()
            .map(|f| {
                let vs = self.face_vertices(f);
                (self.component(vs[0]), vs.map(|v| old_to_new[v.idx()]))
            })
            .collect();
        tris.sort_by_key(|t| t.0);
        (
            TriangleSoup::new(positions, tris.into_iter().map(|t| t.1).collect()),
            component,
        )
    }

    /// The vertex numbering of [`Self::to_compact`] / [`Self::compact`]: live
    /// vertices by component, then by old id.
    pub fn compact_vertex_order(&self) -> Renumbering {
        let mut new_to_old: Vec<u32> = self.vertices().map(|v| v.0).collect();
        new_to_old.sort_by_key(|&v| self.vertex_component[v as usize]);
        Renumbering::from_new_to_old(new_to_old, self.vertex_he.len())
    }

    /// Squeezes out dead elements in place so every id range is dense, vertices
    /// (and faces) ordered by component. Returns the vertex renumbering for
    /// carrying per-vertex data along ([`VertexAttributes::renumber`]).
    pub fn compact(&mut self) -> Renumbering {
        let vertices = self.compact_vertex_order();
        // Faces: live ones ordered by component.
        let mut f_new_to_old: Vec<u32> = self.faces().map(|f| f.0).collect();
        f_new_to_old.sort_by_key(|&f| {
            self.vertex_component[self.he_tail[self.face_he[f as usize].idx()].idx()]
        });
        let faces = Renumbering::from_new_to_old(f_new_to_old, self.face_he.len());
        // Edges keep their relative order (twin pairing must survive).
        let edges =
            Renumbering::from_new_to_old(self.edges().map(|e| e.0).collect(), self.edge_capacity());
        self.renumber(&vertices, &edges, &faces);
        vertices
    }

    /// Renumbers every element of the mesh, rewriting the links between them.
    /// Each map must keep every live element and drop every dead one; an edge's
    /// two halfedges move together and keep their orientation. The one routine
    /// behind [`Self::compact`] and the remesher's locality renumbering.
    pub(crate) fn renumber(
        &mut self,
        vertices: &Renumbering,
        edges: &Renumbering,
        faces: &Renumbering,
    ) {
        let (v_map, e_map, f_map) = (
            vertices.old_to_new(),
            edges.old_to_new(),
            faces.old_to_new(),
        );
        let map_h = |h: HalfedgeId| HalfedgeId(2 * e_map[h.idx() >> 1] + (h.0 & 1));
        let nh = 2 * edges.len();
        let mut he_next = Vec::with_capacity(nh);
        let mut he_tail = Vec::with_capacity(nh);
        let mut he_face = Vec::with_capacity(nh);
        for &e in edges.new_to_old() {
            for h in [2 * e as usize, 2 * e as usize + 1] {
                he_next.push(map_h(self.he_next[h]));
                he_tail.push(VertexId(v_map[self.he_tail[h].idx()]));
                let f = self.he_face[h];
                he_face.push(if f.is_valid() {
                    FaceId(f_map[f.idx()])
                } else {
                    FaceId::INVALID
                });
            }
        }
        vertices.apply_in_place(&mut self.positions);
        vertices.apply_in_place(&mut self.vertex_component);
        self.vertex_he = vertices
            .new_to_old()
            .iter()
            .map(|&o| map_h(self.vertex_he[o as usize]))
            .collect();
        self.face_he = faces
            .new_to_old()
            .iter()
            .map(|&o| map_h(self.face_he[o as usize]))
            .collect();
        self.he_next = he_next;
        self.he_tail = he_tail;
        self.he_face = he_face;
    }

    // ---- validation ---------------------------------------------------------

    /// Checks every structural invariant; the error names the first violation.
    pub fn validate(&self) -> Result<(), MeshError> {
        let bad = |what: String| Err(MeshError::Invalid(what));
        let nh = self.he_tail.len();
        let nv = self.vertex_he.len();
        let nf = self.face_he.len();
        if !nh.is_multiple_of(2) || self.he_next.len() != nh || self.he_face.len() != nh {
            return bad("halfedge arrays have inconsistent lengths".into());
        }
        if self.positions.len() != nv || self.vertex_component.len() != nv {
            return bad("vertex arrays have inconsistent lengths".into());
        }
        let (mut lv, mut le, mut lf) = (0, 0, 0);
        let mut outgoing_count = vec![0u32; nv];
        let mut boundary_out = vec![0u32; nv];
        for i in 0..nh {
            let h = HalfedgeId(i as u32);
            let t = self.he_tail[i];
            let twin_live = self.he_tail[i ^ 1].is_valid();
            if !t.is_valid() {
                if twin_live {
                    return bad(format!("halfedge {h} is dead but its twin is live"));
                }
                continue;
            }
            if i % 2 == 0 {
                le += 1;
            }
            if !twin_live {
                return bad(format!("halfedge {h} has a dead twin"));
            }
            if h.twin().twin() != h {
                return bad(format!("twin of twin of halfedge {h} is not itself"));
            }
            if t.idx() >= nv || !self.vertex_he[t.idx()].is_valid() {
                return bad(format!("halfedge {h} starts at dead or missing vertex {t}"));
            }
            if t == self.head(h) {
                return bad(format!("halfedge {h} is a loop at vertex {t}"));
            }
            outgoing_count[t.idx()] += 1;
            let n = self.he_next[i];
            if n.idx() >= nh || !self.he_tail[n.idx()].is_valid() {
                return bad(format!("halfedge {h} has a dead or missing next"));
            }
            if self.tail(n) != self.head(h) {
                return bad(format!("next of halfedge {h} does not start where it ends"));
            }
            let f = self.he_face[i];
            if self.he_face[n.idx()] != f {
                return bad(format!("halfedge {h} and its next lie in different faces"));
            }
            if f.is_valid() {
                if f.idx() >= nf || !self.face_he[f.idx()].is_valid() {
                    return bad(format!("halfedge {h} lies in dead or missing face {f}"));
                }
                if self.next(self.next(n)) != h {
                    return bad(format!(
                        "face {f} is not a triangle (next³ ≠ id at halfedge {h})"
                    ));
                }
            } else {
                boundary_out[t.idx()] += 1;
                if !self.he_face[i ^ 1].is_valid() {
                    return bad(format!("edge {} has no face on either side", h.edge()));
                }
            }
        }
        for (i, &h) in self.face_he.iter().enumerate() {
            if !h.is_valid() {
                continue;
            }
            lf += 1;
            if h.idx() >= nh || self.he_face[h.idx()] != FaceId(i as u32) {
                return bad(format!("face {i} points to a halfedge outside it"));
            }
            let [a, b, c] = self.face_vertices(FaceId(i as u32));
            if a == b || b == c || a == c {
                return bad(format!("face {i} has a repeated vertex"));
            }
        }
        let mut mark = vec![INVALID; nv];
        for v in 0..nv {
            let h = self.vertex_he[v];
            if !h.is_valid() {
                continue;
            }
            lv += 1;
            if h.idx() >= nh || self.he_tail[h.idx()] != VertexId(v as u32) {
                return bad(format!(
                    "vertex {v} points to a halfedge that does not start at it"
                ));
            }
            if boundary_out[v] > 1 {
                return bad(format!(
                    "vertex {v} is non-manifold ({} boundary gaps)",
                    boundary_out[v]
                ));
            }
            if boundary_out[v] == 1 && !self.is_boundary_halfedge(h) {
                return bad(format!(
                    "boundary vertex {v} does not point to its boundary halfedge"
                ));
            }
            // Orbit must visit every outgoing halfedge exactly once, with distinct heads.
            let mut g = h;
            let mut steps = 0u32;
            loop {
                let w = self.head(g);
                if mark[w.idx()] == v as u32 {
                    return bad(format!(
                        "vertices {v} and {w} are joined by more than one edge"
                    ));
                }
                mark[w.idx()] = v as u32;
                if self.vertex_component[w.idx()] != self.vertex_component[v] {
                    return bad(format!(
                        "neighbours {v} and {w} are in different components"
                    ));
                }
                steps += 1;
                if steps > outgoing_count[v] {
                    return bad(format!("orbit around vertex {v} does not close"));
                }
                g = self.next(g.twin());
                if g == h {
                    break;
                }
            }
            if steps != outgoing_count[v] {
                return bad(format!(
                    "vertex {v} is non-manifold ({} edges, fan reaches {steps})",
                    outgoing_count[v]
                ));
            }
            if self.vertex_component[v] >= self.n_components {
                return bad(format!("vertex {v} has component id out of range"));
            }
        }
        for (v, &count) in outgoing_count.iter().enumerate() {
            if !self.vertex_he[v].is_valid() && count > 0 {
                return bad(format!("dead vertex {v} still has edges"));
            }
            if self.vertex_he[v].is_valid() && count == 0 {
                return bad(format!("vertex {v} is isolated"));
            }
        }
        if (lv, le, lf) != (self.live_vertices, self.live_edges, self.live_faces) {
            return bad(format!(
                "live counts ({lv}, {le}, {lf}) differ from recorded ({}, {}, {})",
                self.live_vertices, self.live_edges, self.live_faces
            ));
        }
        Ok(())
    }
}

/// Outgoing halfedges around a vertex, in `next(twin(h))` order.
pub struct Outgoing<'a> {
    mesh: &'a HalfedgeMesh,
    start: HalfedgeId,
    cur: HalfedgeId,
    done: bool,
}

impl Iterator for Outgoing<'_> {
    type Item = HalfedgeId;
    #[inline]
    fn next(&mut self) -> Option<HalfedgeId> {
        if self.done {
            return None;
        }
        let h = self.cur;
        self.cur = self.mesh.he_next[h.twin().idx()];
        if self.cur == self.start {
            self.done = true;
        }
        Some(h)
    }
}
