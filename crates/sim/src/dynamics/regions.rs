//! Which film of a foam each vertex lies on, derived once per mesh from the face
//! labels: the volume solve ([`super::region_volumes`]) moves a sheet vertex along its
//! film's normal and a border vertex by its neighbours' mean, and needs both lists as
//! flat arrays.
//!
//! Terms as in `foam/mod.rs`: a face labelled `[a, b]` has its normal pointing out of
//! region `a` into `b`; a *sheet* is the set of faces between one unordered pair of
//! regions; a vertex all of whose faces lie on one sheet is a *sheet vertex*, any
//! other vertex with faces a *border vertex* (it lies on a Plateau border, an edge of
//! three or more faces, or touches two sheets at a point); a *corner* is a border
//! vertex with three or more incident border edges (where four borders meet).

use super::error::SimError;
use crate::foam::FaceLabels;
use crate::geometry::{Topology, NEXT};
use std::collections::HashMap;

/// Flag of `vertex_pair` for a border vertex: `BORDER_BIT | k`, `k` its index in
/// [`RegionTopology::border`].
pub(crate) const BORDER_BIT: u32 = 1 << 31;
/// `vertex_pair` of a vertex without faces (it never moves in the solve).
pub(crate) const NO_FACE: u32 = u32::MAX;
/// `vertex_pair` of a border vertex while the lists are built.
const BORDER: u32 = u32::MAX - 1;
/// Slot of a region that is not in the volume system (the outside, or unused).
pub(crate) const OPEN: u32 = u32::MAX;

/// The region structure of one labelled mesh.
#[derive(Clone, Debug, Default)]
pub(crate) struct RegionTopology {
    pub regions: u32,
    /// The sheets: distinct unordered label pairs `[lo, hi]`, `lo < hi`, ascending.
    pub pairs: Vec<[u32; 2]>,
    /// Per face: `pair << 1 | reversed`; reversed when the face is labelled `[hi, lo]`,
    /// i.e. its normal points out of `hi`. Sheet normals are oriented out of `lo`.
    pub face_pair: Vec<u32>,
    /// Per vertex: `pair << 1 | reversed` for a sheet vertex whose faces all have the
    /// same orientation, `BORDER_BIT | k` for border vertex `k`, or [`NO_FACE`]
    /// (see [`vertex_kind`]). A sheet vertex whose faces are
    /// wound both ways has `reversed = 0` and is listed in [`Self::mixed`].
    pub vertex_pair: Vec<u32>,
    /// Sheet vertices whose faces are wound both ways: the integrator's unoriented
    /// area vector means nothing there, so the solve recomputes their direction.
    pub mixed: Vec<u32>,
    /// Border vertices, ascending, each with its sheet neighbours (CSR).
    pub border: Vec<u32>,
    pub border_offsets: Vec<u32>,
    pub border_neighbours: Vec<u32>,
    /// Faces with a border vertex, ascending, and a flag per face: their volume
    /// depends on the moves of several sheets, so the solve evaluates them one by one.
    pub border_faces: Vec<u32>,
    pub is_border_face: Vec<bool>,
    /// The vertices of the border faces, ascending, once each, and each border
    /// face's corners as indices into it: the solve moves each of them once per
    /// evaluation rather than once per face.
    pub border_face_vertices: Vec<u32>,
    pub border_face_corners: Vec<[u32; 3]>,
    /// Per border vertex (by its index in [`Self::border`]): the indices, in
    /// `border`, of its neighbours across border edges when it is a corner (CSR; empty
    /// for the regular border vertices).
    pub corner_offsets: Vec<u32>,
    pub corner_neighbours: Vec<u32>,
    /// Per region id: its row in the volume system, or [`OPEN`].
    pub slot: Vec<u32>,
    /// The closed regions (id ≥ 1 bounding a face), ascending: row `k` is `closed[k]`.
    pub closed: Vec<u32>,
    /// Per region id: the mesh component its faces lie in (`u32::MAX`: none).
    pub region_component: Vec<u32>,
    /// Per sheet: the component its faces lie in.
    pub pair_component: Vec<u32>,
}

/// What a `vertex_pair` code says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum VertexKind {
    /// On one sheet: `pair << 1 | reversed`.
    Sheet(u32),
    /// Border vertex number `k`.
    Border(usize),
    NoFace,
}

#[inline(always)]
pub(crate) fn vertex_kind(code: u32) -> VertexKind {
    if code & BORDER_BIT == 0 {
        VertexKind::Sheet(code)
    } else if code == NO_FACE {
        VertexKind::NoFace
    } else {
        VertexKind::Border((code & !BORDER_BIT) as usize)
    }
}

impl RegionTopology {
    /// Derives everything from the labels. Checks what the solve relies on beyond
    /// [`crate::foam::LabelledSoup::check_labels`] (which the caller ran): that no
    /// region spans two mesh components (each component's volume sums use their own
    /// origin, which is exact only for surfaces that close within the component).
    pub(crate) fn new(
        triangles: &[[u32; 3]],
        topology: &Topology,
        component_of_vertex: &[u32],
        labels: &FaceLabels,
    ) -> Result<Self, SimError> {
        let regions = labels.regions;
        let mut region_component = vec![u32::MAX; regions as usize];
        let mut ids: HashMap<[u32; 2], u32> = HashMap::new();
        for (face, (t, &[a, b])) in triangles.iter().zip(&labels.labels).enumerate() {
            let c = component_of_vertex[t[0] as usize];
            for r in [a, b] {
                let rc = &mut region_component[r as usize];
                if r != 0 && *rc != u32::MAX && *rc != c {
                    return Err(SimError::RegionSpansComponents {
                        region: r,
                        face,
                        a: *rc,
                        b: c,
                    });
                }
                *rc = c;
            }
            let next = ids.len() as u32;
            ids.entry([a.min(b), a.max(b)]).or_insert(next);
        }
        region_component[0] = u32::MAX;
        // Ascending pair order, so everything downstream is independent of hashing.
        let mut pairs: Vec<[u32; 2]> = ids.keys().copied().collect();
        pairs.sort_unstable();
        for (k, p) in pairs.iter().enumerate() {
            ids.insert(*p, k as u32);
        }
        let face_pair: Vec<u32> = labels
            .labels
            .iter()
            .map(|&[a, b]| ids[&[a.min(b), a.max(b)]] << 1 | u32::from(a > b))
            .collect();
        let pair_component: Vec<u32> = pairs
            .iter()
            .map(|&[_, hi]| region_component[hi as usize])
            .collect();

        let n = topology.num_vertices();
        let mut vertex_pair = vec![NO_FACE; n];
        let mut mixed = Vec::new();
        let mut border = Vec::new();
        for (v, code) in vertex_pair.iter_mut().enumerate() {
            let mut corners = topology.corners(v).iter();
            let Some(&first) = corners.next() else {
                continue;
            };
            let fp = face_pair[Topology::unpack(first).0];
            let (mut same_pair, mut same_side) = (true, true);
            for &c in corners {
                let q = face_pair[Topology::unpack(c).0];
                same_pair &= q >> 1 == fp >> 1;
                same_side &= q == fp;
            }
            *code = if !same_pair {
                border.push(v as u32);
                BORDER
            } else if same_side {
                fp
            } else {
                mixed.push(v as u32);
                fp & !1
            };
        }

        let mut border_index = vec![u32::MAX; n];
        for (k, &v) in border.iter().enumerate() {
            border_index[v as usize] = k as u32;
        }
        let mut border_offsets = vec![0u32];
        let mut border_neighbours = Vec::new();
        let mut corner_offsets = vec![0u32];
        let mut corner_neighbours = Vec::new();
        let mut ring = Vec::new();
        for &v in &border {
            // Each neighbour once per face holding the edge, so runs of equal ids
            // count the faces of each edge.
            ring.clear();
            for &c in topology.corners(v as usize) {
                let (face, k) = Topology::unpack(c);
                let t = triangles[face];
                ring.push(t[NEXT[k]]);
                ring.push(t[NEXT[NEXT[k]]]);
            }
            ring.sort_unstable();
            let start = corner_neighbours.len();
            for run in ring.chunk_by(|a, b| a == b) {
                let j = run[0];
                if vertex_pair[j as usize] != BORDER {
                    if vertex_pair[j as usize] != NO_FACE {
                        border_neighbours.push(j);
                    }
                } else if run.len() >= 3 {
                    corner_neighbours.push(border_index[j as usize]);
                }
            }
            if corner_neighbours.len() - start < 3 {
                corner_neighbours.truncate(start);
            }
            border_offsets.push(border_neighbours.len() as u32);
            corner_offsets.push(corner_neighbours.len() as u32);
        }

        let mut is_border_face = vec![false; triangles.len()];
        for (f, t) in triangles.iter().enumerate() {
            is_border_face[f] = t.iter().any(|&v| vertex_pair[v as usize] == BORDER);
        }
        let border_faces: Vec<u32> = (0..triangles.len() as u32)
            .filter(|&f| is_border_face[f as usize])
            .collect();
        let mut border_face_vertices: Vec<u32> = border_faces
            .iter()
            .flat_map(|&f| triangles[f as usize])
            .collect();
        border_face_vertices.sort_unstable();
        border_face_vertices.dedup();
        let border_face_corners = border_faces
            .iter()
            .map(|&f| {
                triangles[f as usize]
                    .map(|v| border_face_vertices.partition_point(|&u| u < v) as u32)
            })
            .collect();

        for (k, &v) in border.iter().enumerate() {
            vertex_pair[v as usize] = BORDER_BIT | k as u32;
        }

        let mut slot = vec![OPEN; regions as usize];
        let mut closed = Vec::new();
        for r in 1..regions {
            if region_component[r as usize] != u32::MAX {
                slot[r as usize] = closed.len() as u32;
                closed.push(r);
            }
        }
        Ok(Self {
            regions,
            pairs,
            face_pair,
            vertex_pair,
            mixed,
            border,
            border_offsets,
            border_neighbours,
            border_faces,
            is_border_face,
            border_face_vertices,
            border_face_corners,
            corner_offsets,
            corner_neighbours,
            slot,
            closed,
            region_component,
            pair_component,
        })
    }

    /// Sheet neighbours of border vertex number `k` (HGF's rule moves a border
    /// vertex by their mean; the solve uses the gradient instead, see
    /// `region_volumes`).
    #[cfg(test)]
    pub(crate) fn sheet_neighbours(&self, k: usize) -> &[u32] {
        &self.border_neighbours
            [self.border_offsets[k] as usize..self.border_offsets[k + 1] as usize]
    }

    /// Border-edge neighbours (indices in [`Self::border`]) of border vertex number
    /// `k` when it is a corner; empty otherwise.
    #[cfg(test)]
    pub(crate) fn corner_neighbours(&self, k: usize) -> &[u32] {
        &self.corner_neighbours
            [self.corner_offsets[k] as usize..self.corner_offsets[k + 1] as usize]
    }

    /// Number of corners (border vertices where four borders meet).
    pub(crate) fn num_corners(&self) -> usize {
        self.corner_offsets
            .windows(2)
            .filter(|w| w[1] > w[0])
            .count()
    }

    pub(crate) fn heap_bytes(&self) -> usize {
        (self.pairs.capacity() * 2
            + self.face_pair.capacity()
            + self.vertex_pair.capacity()
            + self.mixed.capacity()
            + self.border.capacity()
            + self.border_offsets.capacity()
            + self.border_neighbours.capacity()
            + self.border_faces.capacity()
            + self.border_face_vertices.capacity()
            + self.border_face_corners.capacity() * 3
            + self.is_border_face.capacity() / 4
            + self.corner_offsets.capacity()
            + self.corner_neighbours.capacity()
            + self.slot.capacity()
            + self.closed.capacity()
            + self.region_component.capacity()
            + self.pair_component.capacity())
            * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The foam module's glued tetrahedra: region 1 above the triangle 0-1-2 (apex
    /// 3), region 2 below (apex 4).
    fn glued() -> (Vec<[u32; 3]>, FaceLabels) {
        let (soup, labels) = crate::foam::glued_tetrahedra().split();
        (soup.triangles, labels)
    }

    #[test]
    fn glued_tetrahedra_have_sheets_borders_and_slots() {
        let (t, labels) = glued();
        let topo = Topology::new(5, &t).unwrap();
        let r = RegionTopology::new(&t, &topo, &[0; 5], &labels).unwrap();
        assert_eq!(r.pairs, vec![[0, 1], [0, 2], [1, 2]]);
        // Every label has a > b, so every face is reversed against its sheet's lo.
        assert_eq!(r.face_pair, vec![5, 1, 1, 1, 3, 3, 3]);
        assert_eq!(vertex_kind(r.vertex_pair[3]), VertexKind::Sheet(1));
        assert_eq!(vertex_kind(r.vertex_pair[4]), VertexKind::Sheet(3));
        assert_eq!(r.border, vec![0, 1, 2]);
        for k in 0..3 {
            assert_eq!(vertex_kind(r.vertex_pair[k]), VertexKind::Border(k));
            assert_eq!(r.sheet_neighbours(k), &[3, 4]);
            // Two border edges each: regular border vertices, no corners.
            assert!(r.corner_neighbours(k).is_empty());
        }
        assert_eq!(r.num_corners(), 0);
        assert_eq!(r.closed, vec![1, 2]);
        assert_eq!(r.slot, vec![OPEN, 0, 1]);
        assert_eq!(r.border_faces.len(), 7);
        assert!(r.mixed.is_empty());
        assert_eq!(r.region_component, vec![u32::MAX, 0, 0]);
    }

    #[test]
    fn a_sheet_wound_both_ways_is_mixed_and_regions_stay_in_one_component() {
        let (mut t, mut labels) = glued();
        // The same film, its winding and labels both reversed.
        t[1] = [1, 0, 3];
        labels.labels[1] = [0, 1];
        let topo = Topology::new(5, &t).unwrap();
        let r = RegionTopology::new(&t, &topo, &[0; 5], &labels).unwrap();
        assert_eq!(r.mixed, vec![3]);
        assert_eq!(vertex_kind(r.vertex_pair[3]), VertexKind::Sheet(0));
        // Faces take the component of their first vertex: with vertex 0 apart, the
        // wall (0-1-2) and face 1-0-3 put region 1 into two components.
        let e = RegionTopology::new(&t, &topo, &[1, 0, 0, 0, 0], &labels).unwrap_err();
        assert!(
            matches!(e, SimError::RegionSpansComponents { region: 1, .. }),
            "{e}"
        );
    }
}
