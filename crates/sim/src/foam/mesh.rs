//! A halfedge mesh whose edges may carry any number of faces: the connectivity of a
//! foam, where sheets (2 faces per edge) meet three at a time along Plateau borders.
//!
//! Modelled on geometry-central's non-manifold `SurfaceMesh` (Sharp & Crane): the
//! halfedges are the face corners, implicit in the triangle array — halfedge `3f + k`
//! runs from `triangle[f][k]` to `triangle[f][(k + 1) % 3]`, so `next`, `face` and
//! `tail` are arithmetic — and the manifold twin is generalised to `sibling`, the
//! next halfedge in the ring of all halfedges on the same undirected edge, whatever
//! their direction. A 2-face edge has a ring of two (the manifold twin), a Plateau
//! border a ring of three. Only the sibling ring, the edge of each halfedge, one
//! halfedge per edge and the outgoing halfedges of each vertex (CSR) are stored.
//!
//! The mesh is static: built from a [`LabelledSoup`] in O(F log F) by sorting the
//! edge keys, queried, and rebuilt when the soup changes (the foam remesher keeps its
//! own incremental vertex → face incidence, as LosTopos's `NonDestructiveTriMesh`
//! does, and uses this mesh for classification).

use glam::DVec3;

use super::{FoamError, LabelledSoup};
use crate::mesh::{EdgeId, FaceId, VertexId};

/// A face corner used as a directed edge. Unlike the manifold
/// [`crate::mesh::HalfedgeId`] it has no `h ^ 1` twin: see [`FoamMesh::sibling`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FoamHalfedge(pub u32);

impl FoamHalfedge {
    #[inline]
    pub fn idx(self) -> usize {
        self.0 as usize
    }
    /// The face this corner belongs to.
    #[inline]
    pub fn face(self) -> FaceId {
        FaceId(self.0 / 3)
    }
    /// The next halfedge around the same face.
    #[inline]
    pub fn next(self) -> Self {
        let f = self.0 / 3 * 3;
        Self(f + (self.0 - f + 1) % 3)
    }
    /// The previous halfedge around the same face.
    #[inline]
    pub fn prev(self) -> Self {
        let f = self.0 / 3 * 3;
        Self(f + (self.0 - f + 2) % 3)
    }
}

/// What a vertex is to the foam's feature curves, in increasing order of how much
/// remeshing must respect it (the order collapses keep the higher of two).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VertexKind {
    /// Inside a sheet: every incident edge has two faces.
    Sheet,
    /// On an open film's rim (an incident edge has one face) and on no border.
    Rim,
    /// On one Plateau border: exactly two incident border edges.
    Border,
    /// Where borders meet (three or more incident border edges: four Plateau borders
    /// at a tetrahedral vertex, or the ends of HGF's 4-face edges), every vertex on an
    /// edge of four or more faces (an irregular junction, left for T1 to resolve), and
    /// every other irregular vertex (a border that ends, a border reaching a rim).
    Corner,
}

/// Why a labelled soup has no foam mesh. One line each.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FoamMeshError {
    #[error(transparent)]
    Labels(#[from] FoamError),
    #[error("face {face} repeats vertex {vertex}")]
    DegenerateFace { face: usize, vertex: u32 },
}

/// The non-manifold halfedge mesh of a labelled soup; see the module notes.
#[derive(Clone, Debug, Default)]
pub struct FoamMesh {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    labels: Vec<[u32; 2]>,
    regions: u32,
    /// Per halfedge: the next halfedge on the same undirected edge (a cycle).
    sibling: Vec<u32>,
    /// Per halfedge: its undirected edge.
    he_edge: Vec<u32>,
    /// Per edge: one of its halfedges (the one with the smallest id).
    edge_he: Vec<u32>,
    /// Per edge: the number of faces on it.
    edge_degree: Vec<u32>,
    /// CSR of outgoing halfedges per vertex: `vertex_out[vertex_start[v]..vertex_start[v + 1]]`.
    vertex_start: Vec<u32>,
    vertex_out: Vec<u32>,
}

impl FoamMesh {
    /// Builds the mesh: sorts the 3F (edge key, halfedge) pairs so that each run of
    /// equal keys is one edge, whose halfedges are then linked into a sibling ring.
    /// Checks the labels' ranges ([`LabelledSoup::check_labels`]) and rejects faces
    /// that repeat a vertex; closure is not required (open films are foams too).
    pub fn new(foam: &LabelledSoup) -> Result<Self, FoamMeshError> {
        foam.check_labels()?;
        let tris = &foam.soup.triangles;
        for (face, t) in tris.iter().enumerate() {
            if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
                let vertex = if t[0] == t[1] || t[0] == t[2] {
                    t[0]
                } else {
                    t[1]
                };
                return Err(FoamMeshError::DegenerateFace { face, vertex });
            }
        }
        let nh = tris.len() * 3;
        let mut keys: Vec<(u32, u32, u32)> = Vec::with_capacity(nh);
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                keys.push((u.min(v), u.max(v), (3 * f + k) as u32));
            }
        }
        keys.sort_unstable();
        let mut sibling = vec![0u32; nh];
        let mut he_edge = vec![0u32; nh];
        let mut edge_he = Vec::new();
        let mut edge_degree = Vec::new();
        let mut i = 0;
        while i < nh {
            let mut j = i + 1;
            while j < nh && keys[j].0 == keys[i].0 && keys[j].1 == keys[i].1 {
                j += 1;
            }
            let e = edge_he.len() as u32;
            edge_he.push(keys[i].2);
            edge_degree.push((j - i) as u32);
            for k in i..j {
                let h = keys[k].2 as usize;
                he_edge[h] = e;
                sibling[h] = keys[if k + 1 < j { k + 1 } else { i }].2;
            }
            i = j;
        }
        let nv = foam.soup.positions.len();
        let mut vertex_start = vec![0u32; nv + 1];
        for t in tris {
            for &v in t {
                vertex_start[v as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            vertex_start[v + 1] += vertex_start[v];
        }
        let mut fill = vertex_start.clone();
        let mut vertex_out = vec![0u32; nh];
        for (f, t) in tris.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                vertex_out[fill[v as usize] as usize] = (3 * f + k) as u32;
                fill[v as usize] += 1;
            }
        }
        Ok(Self {
            positions: foam.soup.positions.clone(),
            triangles: tris.clone(),
            labels: foam.labels.clone(),
            regions: foam.regions,
            sibling,
            he_edge,
            edge_he,
            edge_degree,
            vertex_start,
            vertex_out,
        })
    }

    // ---- counts -------------------------------------------------------------

    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }
    pub fn n_faces(&self) -> usize {
        self.triangles.len()
    }
    pub fn n_edges(&self) -> usize {
        self.edge_he.len()
    }
    pub fn n_halfedges(&self) -> usize {
        self.sibling.len()
    }
    pub fn n_regions(&self) -> u32 {
        self.regions
    }

    // ---- halfedge navigation -------------------------------------------------

    #[inline]
    pub fn tail(&self, h: FoamHalfedge) -> VertexId {
        VertexId(self.triangles[h.idx() / 3][h.idx() % 3])
    }
    #[inline]
    pub fn head(&self, h: FoamHalfedge) -> VertexId {
        self.tail(h.next())
    }
    /// The next halfedge on the same undirected edge, in either direction; following
    /// it `edge_degree` times returns to `h`.
    #[inline]
    pub fn sibling(&self, h: FoamHalfedge) -> FoamHalfedge {
        FoamHalfedge(self.sibling[h.idx()])
    }
    #[inline]
    pub fn edge(&self, h: FoamHalfedge) -> EdgeId {
        EdgeId(self.he_edge[h.idx()])
    }
    /// Whether `h` runs the same way as its edge's representative halfedge.
    #[inline]
    pub fn same_direction(&self, h: FoamHalfedge, g: FoamHalfedge) -> bool {
        self.tail(h) == self.tail(g)
    }
    #[inline]
    pub fn edge_halfedge(&self, e: EdgeId) -> FoamHalfedge {
        FoamHalfedge(self.edge_he[e.idx()])
    }
    #[inline]
    pub fn face_halfedge(&self, f: FaceId) -> FoamHalfedge {
        FoamHalfedge(f.0 * 3)
    }

    // ---- elements ------------------------------------------------------------

    pub fn vertices(&self) -> impl Iterator<Item = VertexId> + '_ {
        (0..self.positions.len() as u32).map(VertexId)
    }
    pub fn edges(&self) -> impl Iterator<Item = EdgeId> + '_ {
        (0..self.edge_he.len() as u32).map(EdgeId)
    }
    pub fn faces(&self) -> impl Iterator<Item = FaceId> + '_ {
        (0..self.triangles.len() as u32).map(FaceId)
    }
    #[inline]
    pub fn position(&self, v: VertexId) -> DVec3 {
        self.positions[v.idx()]
    }
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }
    #[inline]
    pub fn face_vertices(&self, f: FaceId) -> [VertexId; 3] {
        self.triangles[f.idx()].map(VertexId)
    }
    /// `[a, b]`: the face's right-hand normal points out of region `a` into `b`.
    #[inline]
    pub fn face_labels(&self, f: FaceId) -> [u32; 2] {
        self.labels[f.idx()]
    }
    /// Right-hand normal, twice the area long.
    pub fn face_area_vector(&self, f: FaceId) -> DVec3 {
        let [a, b, c] = self.face_vertices(f).map(|v| self.position(v));
        (b - a).cross(c - a)
    }
    pub fn face_area(&self, f: FaceId) -> f64 {
        0.5 * self.face_area_vector(f).length()
    }
    /// The two ends, tail of the representative halfedge first.
    pub fn edge_vertices(&self, e: EdgeId) -> [VertexId; 2] {
        let h = self.edge_halfedge(e);
        [self.tail(h), self.head(h)]
    }
    pub fn edge_length(&self, e: EdgeId) -> f64 {
        let [a, b] = self.edge_vertices(e);
        self.position(a).distance(self.position(b))
    }
    pub fn mean_edge_length(&self) -> f64 {
        if self.edge_he.is_empty() {
            return 0.0;
        }
        self.edges().map(|e| self.edge_length(e)).sum::<f64>() / self.n_edges() as f64
    }

    // ---- rings ---------------------------------------------------------------

    /// The halfedges on edge `e`, one per face, starting at its representative.
    pub fn edge_halfedges(&self, e: EdgeId) -> impl Iterator<Item = FoamHalfedge> + '_ {
        let start = self.edge_halfedge(e);
        let mut h = Some(start);
        std::iter::from_fn(move || {
            let cur = h?;
            let nxt = self.sibling(cur);
            h = (nxt != start).then_some(nxt);
            Some(cur)
        })
    }
    /// The faces on edge `e` (1 on a rim, 2 in a sheet, 3+ on a Plateau border).
    pub fn edge_faces(&self, e: EdgeId) -> impl Iterator<Item = FaceId> + '_ {
        self.edge_halfedges(e).map(FoamHalfedge::face)
    }
    #[inline]
    pub fn edge_degree(&self, e: EdgeId) -> usize {
        self.edge_degree[e.idx()] as usize
    }
    /// A Plateau border: three or more faces on the edge.
    #[inline]
    pub fn is_border(&self, e: EdgeId) -> bool {
        self.edge_degree[e.idx()] >= 3
    }
    /// An open film's rim: one face on the edge.
    #[inline]
    pub fn is_rim(&self, e: EdgeId) -> bool {
        self.edge_degree[e.idx()] == 1
    }

    /// The corners at `v`: the halfedges leaving it, one per incident face.
    pub fn outgoing(&self, v: VertexId) -> impl Iterator<Item = FoamHalfedge> + '_ {
        let (s, e) = (
            self.vertex_start[v.idx()] as usize,
            self.vertex_start[v.idx() + 1] as usize,
        );
        self.vertex_out[s..e].iter().map(|&h| FoamHalfedge(h))
    }
    /// The faces around `v` (each once).
    pub fn vertex_faces(&self, v: VertexId) -> impl Iterator<Item = FaceId> + '_ {
        self.outgoing(v).map(FoamHalfedge::face)
    }
    /// The edges at `v`, each once: every edge at `v` is the outgoing or the
    /// incoming (previous) halfedge of some corner at `v`.
    pub fn vertex_edges(&self, v: VertexId) -> Vec<EdgeId> {
        let mut edges: Vec<EdgeId> = self
            .outgoing(v)
            .flat_map(|h| [self.edge(h), self.edge(h.prev())])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }
    /// The vertices sharing an edge with `v`, each once, in edge order.
    pub fn neighbors(&self, v: VertexId) -> Vec<VertexId> {
        self.vertex_edges(v)
            .into_iter()
            .map(|e| {
                let [a, b] = self.edge_vertices(e);
                if a == v {
                    b
                } else {
                    a
                }
            })
            .collect()
    }
    pub fn valence(&self, v: VertexId) -> usize {
        self.vertex_edges(v).len()
    }

    // ---- classification ------------------------------------------------------

    /// See [`VertexKind`]. An isolated vertex counts as a sheet vertex.
    pub fn vertex_kind(&self, v: VertexId) -> VertexKind {
        let (mut border, mut rim, mut irregular) = (0, 0, 0);
        for e in self.vertex_edges(v) {
            match self.edge_degree(e) {
                1 => rim += 1,
                2 => {}
                3 => border += 1,
                _ => irregular += 1,
            }
        }
        classify(border + irregular, rim, irregular)
    }
    /// [`Self::vertex_kind`] of every vertex, in one pass over the edges.
    pub fn vertex_kinds(&self) -> Vec<VertexKind> {
        // Per vertex: border edges (3+ faces), rim edges, irregular edges (4+ faces).
        let mut count = vec![[0usize; 3]; self.n_vertices()];
        for e in self.edges() {
            let d = self.edge_degree(e);
            for v in self.edge_vertices(e) {
                let c = &mut count[v.idx()];
                c[0] += usize::from(d >= 3);
                c[1] += usize::from(d == 1);
                c[2] += usize::from(d >= 4);
            }
        }
        count.iter().map(|c| classify(c[0], c[1], c[2])).collect()
    }
    /// Number of edges per face count: entry k counts the edges with k faces (the
    /// same figures as [`LabelledSoup::edge_face_histogram`]).
    pub fn edge_degree_histogram(&self) -> Vec<usize> {
        let mut hist = Vec::new();
        for &d in &self.edge_degree {
            let d = d as usize;
            if hist.len() <= d {
                hist.resize(d + 1, 0);
            }
            hist[d] += 1;
        }
        hist
    }
    /// Total length of the Plateau borders.
    pub fn border_length(&self) -> f64 {
        self.edges()
            .filter(|&e| self.is_border(e))
            .map(|e| self.edge_length(e))
            .sum()
    }
}

/// The kind of a vertex with `border` incident border edges (3+ faces), `rim`
/// incident rim edges and `irregular` incident edges of 4+ faces (see [`VertexKind`]).
pub(crate) fn classify(border: usize, rim: usize, irregular: usize) -> VertexKind {
    match (border, rim, irregular) {
        (0, 0, _) => VertexKind::Sheet,
        (0, _, _) => VertexKind::Rim,
        (2, 0, 0) => VertexKind::Border,
        _ => VertexKind::Corner,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::load_labelled_obj;
    use std::path::Path;

    pub(crate) fn hgf_sample() -> LabelledSoup {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj");
        load_labelled_obj(&path).unwrap()
    }

    fn check_rings(m: &FoamMesh) {
        for e in m.edges() {
            let [a, b] = m.edge_vertices(e);
            let ring: Vec<FoamHalfedge> = m.edge_halfedges(e).collect();
            assert_eq!(ring.len(), m.edge_degree(e));
            for &h in &ring {
                assert_eq!(m.edge(h), e);
                let (t, hd) = (m.tail(h), m.head(h));
                assert!((t, hd) == (a, b) || (t, hd) == (b, a));
            }
            // Following the sibling from any member closes after edge_degree steps.
            for &h in &ring {
                let mut g = h;
                for _ in 0..ring.len() {
                    g = m.sibling(g);
                }
                assert_eq!(g, h);
            }
        }
        // Every halfedge lies on exactly one ring.
        let total: usize = m.edges().map(|e| m.edge_degree(e)).sum();
        assert_eq!(total, m.n_halfedges());
    }

    #[test]
    fn hgf_sample_edge_degrees_match_the_soup_histogram() {
        let foam = hgf_sample();
        let start = std::time::Instant::now();
        let m = FoamMesh::new(&foam).unwrap();
        let build_ms = start.elapsed().as_secs_f64() * 1e3;
        let hist = m.edge_degree_histogram();
        assert_eq!(hist, foam.edge_face_histogram());
        assert_eq!(hist.get(2..5), Some(&[14_630, 212, 5][..]), "{hist:?}");
        check_rings(&m);
        let kinds = m.vertex_kinds();
        for v in m.vertices() {
            assert_eq!(m.vertex_kind(v), kinds[v.idx()]);
        }
        let count = |k: VertexKind| kinds.iter().filter(|&&x| x == k).count();
        let (corners, borders) = (count(VertexKind::Corner), count(VertexKind::Border));
        println!(
            "hgf sample: {} vertices, {} edges, {borders} border vertices, {corners} corners, border length {:.4}; FoamMesh::new {build_ms:.2} ms",
            m.n_vertices(),
            m.n_edges(),
            m.border_length()
        );
        assert_eq!(count(VertexKind::Rim), 0);
        assert!(corners > 0 && borders > 100);
        // Every vertex of a 4-face edge is a corner.
        for e in m.edges().filter(|&e| m.edge_degree(e) == 4) {
            for v in m.edge_vertices(e) {
                assert_eq!(kinds[v.idx()], VertexKind::Corner);
            }
        }
        // Each border vertex has exactly two border neighbours and its faces carry
        // at least three different label pairs.
        for v in m
            .vertices()
            .filter(|&v| kinds[v.idx()] == VertexKind::Border)
        {
            let mut pairs: Vec<[u32; 2]> = m
                .vertex_faces(v)
                .map(|f| {
                    let [a, b] = m.face_labels(f);
                    [a.min(b), a.max(b)]
                })
                .collect();
            pairs.sort_unstable();
            pairs.dedup();
            assert!(pairs.len() >= 3, "vertex {v}: {pairs:?}");
        }
    }

    #[test]
    fn icosphere_bubble_is_all_sheet() {
        let foam = LabelledSoup::single_bubble(crate::shapes::icosphere(3));
        let m = FoamMesh::new(&foam).unwrap();
        assert_eq!(m.n_faces(), 1280);
        assert_eq!(m.n_edges(), 1920);
        check_rings(&m);
        for e in m.edges() {
            assert_eq!(m.edge_degree(e), 2);
            assert!(!m.is_border(e));
            // The ring of two is the manifold twin: opposite directions.
            let h = m.edge_halfedge(e);
            assert_eq!(m.tail(m.sibling(h)), m.head(h));
        }
        for v in m.vertices() {
            assert_eq!(m.vertex_kind(v), VertexKind::Sheet);
            let nb = m.neighbors(v);
            assert!(nb.len() == 5 || nb.len() == 6);
            assert_eq!(m.vertex_faces(v).count(), nb.len());
        }
    }

    #[test]
    fn three_fins_on_one_edge_form_a_border_ring() {
        // Three triangles on edge 0–1 with apices at 120°; an open film (rims).
        let s3 = 3f64.sqrt() / 2.0;
        let positions = vec![
            DVec3::ZERO,
            DVec3::Z,
            DVec3::X,
            DVec3::new(-0.5, s3, 0.0),
            DVec3::new(-0.5, -s3, 0.0),
        ];
        let triangles = vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]];
        let foam = LabelledSoup {
            soup: crate::TriangleSoup::new(positions, triangles),
            labels: vec![[1, 2], [2, 3], [3, 1]],
            regions: 4,
        };
        let m = FoamMesh::new(&foam).unwrap();
        assert_eq!(m.edge_degree_histogram(), vec![0, 6, 0, 1]);
        check_rings(&m);
        let e = m.edges().find(|&e| m.is_border(e)).unwrap();
        let mut faces: Vec<FaceId> = m.edge_faces(e).collect();
        faces.sort_unstable();
        assert_eq!(faces, vec![FaceId(0), FaceId(1), FaceId(2)]);
        // Both ends carry one border edge and rims: irregular, so corners.
        assert_eq!(m.vertex_kind(VertexId(0)), VertexKind::Corner);
        assert_eq!(m.vertex_kind(VertexId(2)), VertexKind::Rim);
        let mut bad = foam.clone();
        bad.soup.triangles[1] = [1, 1, 3];
        assert!(matches!(
            FoamMesh::new(&bad),
            Err(FoamMeshError::DegenerateFace { face: 1, vertex: 1 })
        ));
    }
}
