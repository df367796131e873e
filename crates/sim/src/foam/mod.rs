//! Foams as labelled triangle soups: every face is one film with a region on each side.
//!
//! This is the representation of LosTopos's `NonDestructiveTriMesh` as used by HGF
//! (sdsgisd/HGF, Ishida et al. 2017): a plain soup plus one label pair per face, with
//! no adjacency stored, so edges may carry any number of faces (1 on a rim, 2 in a
//! sheet, 3 or more on a Plateau border). Checking it needs only the soup, which lets
//! files be rejected before any halfedge structure is built.
//!
//! Orientation follows HGF's file format: the face's right-hand normal points out of
//! region `a = label[0]` and into region `b = label[1]`. A face seen from region `a`
//! is therefore already outward; seen from `b` it is reversed. Region 0 is the outside
//! air.

pub mod borders;
pub mod burst;
pub mod intersect;
pub mod measure;
pub mod merge;
pub mod mesh;
pub mod remesh;
pub mod shapes;

pub use mesh::{FoamHalfedge, FoamMesh, FoamMeshError, VertexKind};

use std::collections::BTreeMap;

use glam::DVec3;

use crate::TriangleSoup;

/// Relative tolerance of the "volumes sum to zero" invariant. Exact arithmetic makes
/// the sum vanish identically (each face adds to one side what it takes from the
/// other), so only rounding is allowed for.
pub const VOLUME_SUM_TOLERANCE: f64 = 1e-9;

/// A triangle soup whose faces carry the pair of regions on their two sides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LabelledSoup {
    pub soup: TriangleSoup,
    /// Per face `[a, b]`: the normal points from region `a` into region `b`.
    pub labels: Vec<[u32; 2]>,
    /// Number of region ids, the outside air (0) included. Some ids may bound no face:
    /// HGF's six-bubble sample declares 11 regions and uses 7 (ids freed by bubbles
    /// that burst or merged, presumably).
    pub regions: u32,
}

/// The labels of a [`LabelledSoup`] without its soup: what a simulation keeps beside its
/// own position and triangle arrays (face `f` of the simulation's triangles is
/// `labels[f]`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FaceLabels {
    /// Per face `[a, b]`: the normal points from region `a` into region `b`.
    pub labels: Vec<[u32; 2]>,
    /// Number of region ids, the outside air (0) included.
    pub regions: u32,
}

impl FaceLabels {
    /// `faces` faces of bubble 1 against the outside ([`LabelledSoup::single_bubble`]).
    pub fn single_bubble(faces: usize) -> Self {
        Self {
            labels: vec![[1, 0]; faces],
            regions: 2,
        }
    }

    /// Whether these are the labels of one bubble against the outside (every face
    /// `[1, 0]`), which plain mesh files imply: writers need no label file then.
    pub fn is_single_bubble(&self) -> bool {
        self.regions == 2 && self.labels.iter().all(|&l| l == [1, 0])
    }
}

/// A broken foam invariant. `Display` is one line naming the face, edge or region.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FoamError {
    #[error("{labels} label pairs for {faces} faces")]
    LabelCount { labels: usize, faces: usize },
    #[error("face {face} uses vertex {index} but there are only {vertices} vertices")]
    VertexOutOfRange {
        face: usize,
        index: u32,
        vertices: usize,
    },
    #[error("face {face} is labelled with region {region} but there are only {regions} regions")]
    RegionOutOfRange {
        face: usize,
        region: u32,
        regions: u32,
    },
    #[error("face {face} has region {region} on both sides")]
    SameRegion { face: usize, region: u32 },
    /// `face` is the region's first face holding `edge` in the direction that occurs
    /// too often, for error locations.
    #[error(
        "region {region} does not close: edge {}→{} (outward from the region, e.g. on face {face}) occurs {forward}× but its reverse {backward}×",
        .edge[0], .edge[1]
    )]
    NotClosed {
        region: u32,
        edge: [u32; 2],
        face: usize,
        forward: u32,
        backward: u32,
    },
    #[error("region {region} has non-positive volume {volume:e} (faces oriented inward?)")]
    NonPositiveVolume { region: u32, volume: f64 },
    #[error("outside volume {outside:e} is not minus the bubbles' total {inside:e}")]
    VolumeSum { outside: f64, inside: f64 },
    #[error(
        "edge {}–{} has two faces that separate different regions: face {} ({}|{}) and face {} ({}|{})",
        .edge[0], .edge[1], .faces[0], .pairs[0][0], .pairs[0][1], .faces[1], .pairs[1][0], .pairs[1][1]
    )]
    SheetMismatch {
        edge: [u32; 2],
        faces: [usize; 2],
        pairs: [[u32; 2]; 2],
    },
}

impl FoamError {
    /// The face the error is about, where there is one: file readers turn it into the
    /// line of the label file to blame.
    pub fn face(&self) -> Option<usize> {
        match self {
            Self::VertexOutOfRange { face, .. }
            | Self::RegionOutOfRange { face, .. }
            | Self::SameRegion { face, .. }
            | Self::NotClosed { face, .. } => Some(*face),
            Self::SheetMismatch { faces, .. } => Some(faces[1]),
            Self::LabelCount { .. } | Self::NonPositiveVolume { .. } | Self::VolumeSum { .. } => {
                None
            }
        }
    }
}

impl LabelledSoup {
    /// Every face bounds bubble 1 against the outside: a closed surface read without
    /// labels, oriented outward, is then a valid single-bubble foam.
    pub fn single_bubble(soup: TriangleSoup) -> Self {
        let labels = vec![[1, 0]; soup.triangles.len()];
        Self {
            soup,
            labels,
            regions: 2,
        }
    }

    /// The soup and its labels apart (e.g. for [`crate::dynamics::Simulation::with_labels`]).
    pub fn split(self) -> (TriangleSoup, FaceLabels) {
        (
            self.soup,
            FaceLabels {
                labels: self.labels,
                regions: self.regions,
            },
        )
    }

    /// The inverse of [`Self::split`]; nothing is checked ([`Self::validate`] does).
    pub fn from_parts(soup: TriangleSoup, labels: FaceLabels) -> Self {
        Self {
            soup,
            labels: labels.labels,
            regions: labels.regions,
        }
    }

    /// Signed volume of every region, by the divergence theorem: the volume enclosed
    /// by outward faces is Σ p0·(p1×p2)/6. Each face adds its term to `a` (for which it
    /// is outward) and subtracts it from `b`, exactly as HGF accumulates them.
    /// Assumes in-range indices and labels ([`Self::check_labels`]).
    pub fn region_volumes(&self) -> Vec<f64> {
        let mut volumes = vec![0.0; self.regions as usize];
        for (t, &[a, b]) in self.soup.triangles.iter().zip(&self.labels) {
            let [p0, p1, p2] = t.map(|i| self.soup.positions[i as usize]);
            let v = p0.dot(p1.cross(p2)) / 6.0;
            volumes[a as usize] += v;
            volumes[b as usize] -= v;
        }
        volumes
    }

    /// Boundary area of every region: a face counts for both regions it separates.
    /// This is the diagonal A_ii of HGF's volume-correction matrix.
    pub fn region_areas(&self) -> Vec<f64> {
        let mut areas = vec![0.0; self.regions as usize];
        for (t, &[a, b]) in self.soup.triangles.iter().zip(&self.labels) {
            let area = self.face_normal(t).length() / 2.0;
            areas[a as usize] += area;
            areas[b as usize] += area;
        }
        areas
    }

    /// Histogram of faces per edge: entry k is the number of (undirected, by vertex
    /// index) edges with exactly k faces. Entries 3 and up count Plateau borders.
    pub fn edge_face_histogram(&self) -> Vec<usize> {
        let mut counts: BTreeMap<[u32; 2], usize> = BTreeMap::new();
        for t in &self.soup.triangles {
            for (u, v) in directed_edges(t) {
                *counts.entry(undirected(u, v)).or_default() += 1;
            }
        }
        let mut histogram = Vec::new();
        for &k in counts.values() {
            if histogram.len() <= k {
                histogram.resize(k + 1, 0);
            }
            histogram[k] += 1;
        }
        histogram
    }

    /// The cheap per-face checks: label count, vertex and region ranges, two distinct
    /// sides. Everything else in this module assumes they hold.
    pub fn check_labels(&self) -> Result<(), FoamError> {
        let faces = self.soup.triangles.len();
        if self.labels.len() != faces {
            return Err(FoamError::LabelCount {
                labels: self.labels.len(),
                faces,
            });
        }
        let vertices = self.soup.positions.len();
        for (face, (t, &[a, b])) in self.soup.triangles.iter().zip(&self.labels).enumerate() {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= vertices) {
                return Err(FoamError::VertexOutOfRange {
                    face,
                    index,
                    vertices,
                });
            }
            if let Some(&region) = [a, b].iter().find(|&&r| r >= self.regions) {
                return Err(FoamError::RegionOutOfRange {
                    face,
                    region,
                    regions: self.regions,
                });
            }
            if a == b {
                return Err(FoamError::SameRegion { face, region: a });
            }
        }
        Ok(())
    }

    /// Checks the foam invariants of issue 14, in this order, reporting the first
    /// failure (deterministically: the smallest region, then edge):
    /// 1. [`Self::check_labels`];
    /// 2. every bubble (region ≥ 1) is closed: with its faces oriented outward, each
    ///    directed edge occurs as often as its reverse. The outside needs no check of
    ///    its own, since each face adds an edge to one side and its reverse to the
    ///    other, so the balances of all regions sum to zero;
    /// 3. every bubble that bounds a face has positive volume, and the outside's is
    ///    minus their sum to [`VOLUME_SUM_TOLERANCE`] relative (divergence theorem);
    /// 4. the two faces of an edge with exactly two faces separate the same pair of
    ///    regions, so regions only meet along Plateau borders. Closure implies this
    ///    (the region of one face must find the edge's reverse on the other), so it
    ///    only guards against a wrong closure check, at little cost.
    ///
    /// Regions that bound no face are allowed (see [`Self::regions`]). Edges are
    /// compared by vertex index: unwelded duplicate positions count as holes.
    pub fn validate(&self) -> Result<(), FoamError> {
        self.check_labels()?;
        self.check_closed()?;
        self.check_volumes()?;
        self.check_sheets()
    }

    fn check_closed(&self) -> Result<(), FoamError> {
        // (region, lo, hi) → occurrences of lo→hi and hi→lo, and a face holding each.
        let mut balance: BTreeMap<(u32, u32, u32), EdgeBalance> = BTreeMap::new();
        for (face, (t, &[a, b])) in self.soup.triangles.iter().zip(&self.labels).enumerate() {
            for (region, outward) in [(a, true), (b, false)] {
                if region == 0 {
                    continue;
                }
                for (u, v) in directed_edges(t) {
                    let (u, v) = if outward { (u, v) } else { (v, u) };
                    if u == v {
                        continue;
                    }
                    let entry = balance
                        .entry((region, u.min(v), u.max(v)))
                        .or_insert(([0, 0], [face, face]));
                    let direction = usize::from(u > v);
                    if entry.0[direction] == 0 {
                        entry.1[direction] = face;
                    }
                    entry.0[direction] += 1;
                }
            }
        }
        for (&(region, lo, hi), &([up, down], [up_face, down_face])) in &balance {
            if up != down {
                let (edge, face, forward, backward) = if up > down {
                    ([lo, hi], up_face, up, down)
                } else {
                    ([hi, lo], down_face, down, up)
                };
                return Err(FoamError::NotClosed {
                    region,
                    edge,
                    face,
                    forward,
                    backward,
                });
            }
        }
        Ok(())
    }

    fn check_volumes(&self) -> Result<(), FoamError> {
        let volumes = self.region_volumes();
        let mut used = vec![false; self.regions as usize];
        for &[a, b] in &self.labels {
            used[a as usize] = true;
            used[b as usize] = true;
        }
        let mut inside = 0.0;
        let mut scale = 0.0;
        for (region, &volume) in volumes.iter().enumerate().skip(1) {
            if !used[region] {
                continue;
            }
            // Written so that a NaN volume fails too.
            if volume.is_nan() || volume <= 0.0 {
                return Err(FoamError::NonPositiveVolume {
                    region: region as u32,
                    volume,
                });
            }
            inside += volume;
            scale += volume.abs();
        }
        let outside = volumes.first().copied().unwrap_or(0.0);
        let mismatch = (outside + inside).abs();
        if mismatch.is_nan() || mismatch > VOLUME_SUM_TOLERANCE * scale {
            return Err(FoamError::VolumeSum { outside, inside });
        }
        Ok(())
    }

    fn check_sheets(&self) -> Result<(), FoamError> {
        let mut faces_of: BTreeMap<[u32; 2], Vec<usize>> = BTreeMap::new();
        for (face, t) in self.soup.triangles.iter().enumerate() {
            for (u, v) in directed_edges(t) {
                if u != v {
                    faces_of.entry(undirected(u, v)).or_default().push(face);
                }
            }
        }
        for (&edge, faces) in &faces_of {
            if let [f, g] = faces[..] {
                let pair = |face: usize| {
                    let [a, b] = self.labels[face];
                    [a.min(b), a.max(b)]
                };
                if pair(f) != pair(g) {
                    return Err(FoamError::SheetMismatch {
                        edge,
                        faces: [f, g],
                        pairs: [self.labels[f], self.labels[g]],
                    });
                }
            }
        }
        Ok(())
    }

    /// Right-hand normal of a face, twice its area long, pointing from `a` into `b`.
    fn face_normal(&self, t: &[u32; 3]) -> DVec3 {
        let [p0, p1, p2] = t.map(|i| self.soup.positions[i as usize]);
        (p1 - p0).cross(p2 - p0)
    }
}

/// Occurrences of an edge lo→hi and hi→lo within one region, and the first face
/// holding each direction.
type EdgeBalance = ([u32; 2], [usize; 2]);

fn directed_edges(t: &[u32; 3]) -> [(u32, u32); 3] {
    [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
}

fn undirected(u: u32, v: u32) -> [u32; 2] {
    [u.min(v), u.max(v)]
}

/// Two unit-corner tetrahedra glued along a triangle, the smallest foam with a border:
/// region 1 is the tetrahedron on one side of the shared face, region 2 its mirror,
/// region 0 outside. A fixture of this module's, the remesher's and the regions' tests.
#[cfg(test)]
pub(crate) fn glued_tetrahedra() -> LabelledSoup {
    let positions = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        DVec3::new(0.0, 0.0, -1.0),
    ];
    // Shared wall 0,1,2 (normal +z): from region 2 (below) into region 1 (above).
    let triangles = vec![
        [0, 1, 2],
        // Region 1 (apex +z), outward faces.
        [0, 1, 3],
        [1, 2, 3],
        [2, 0, 3],
        // Region 2 (apex -z), outward faces.
        [0, 4, 1],
        [1, 4, 2],
        [2, 4, 0],
    ];
    let labels = vec![[2, 1], [1, 0], [1, 0], [1, 0], [2, 0], [2, 0], [2, 0]];
    LabelledSoup {
        soup: TriangleSoup::new(positions, triangles),
        labels,
        regions: 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glued_tetrahedra_validate_with_analytic_volumes_and_areas() {
        let foam = glued_tetrahedra();
        foam.validate().unwrap();
        let v = foam.region_volumes();
        assert!((v[1] - 1.0 / 6.0).abs() < 1e-15 && (v[2] - 1.0 / 6.0).abs() < 1e-15);
        assert!((v[0] + 1.0 / 3.0).abs() < 1e-15);
        let a = foam.region_areas();
        let slanted = 3f64.sqrt() / 2.0;
        assert!((a[1] - (1.5 + slanted)).abs() < 1e-12);
        assert!((a[0] - 2.0 * (1.0 + slanted)).abs() < 1e-12);
        assert_eq!(foam.edge_face_histogram(), vec![0, 0, 6, 3]);
    }

    #[test]
    fn components_join_vertices_through_faces_only() {
        let mut foam = glued_tetrahedra();
        let comp = foam.soup.vertex_components();
        assert!(comp.iter().all(|&c| c == 0));
        // A second, disjoint copy and one stray vertex.
        let copy = foam.soup.clone();
        foam.soup.append(&copy);
        foam.labels.extend_from_within(..);
        foam.soup.positions.push(DVec3::ZERO);
        let comp = foam.soup.vertex_components();
        assert_eq!(&comp[..5], &[0; 5]);
        assert_eq!(&comp[5..10], &[1; 5]);
        assert_eq!(comp[10], 2);
        let (soup, labels) = foam.clone().split();
        assert_eq!(LabelledSoup::from_parts(soup, labels), foam);
    }

    #[test]
    fn each_broken_invariant_has_its_error() {
        let mut f = glued_tetrahedra();
        f.labels.pop();
        assert!(matches!(f.validate(), Err(FoamError::LabelCount { .. })));
        let mut f = glued_tetrahedra();
        f.labels[3] = [1, 3];
        assert!(matches!(
            f.validate(),
            Err(FoamError::RegionOutOfRange { face: 3, .. })
        ));
        let mut f = glued_tetrahedra();
        f.labels[3] = [1, 1];
        assert!(matches!(
            f.validate(),
            Err(FoamError::SameRegion { face: 3, .. })
        ));
        let mut f = glued_tetrahedra();
        f.labels[3] = [2, 0];
        let e = f.validate().unwrap_err();
        assert!(matches!(e, FoamError::NotClosed { region: 1, .. }), "{e}");
        let mut f = glued_tetrahedra();
        f.labels[0] = [1, 2];
        assert!(matches!(f.validate(), Err(FoamError::NotClosed { .. })));
        // Turn every face around: closed, but inside out.
        let mut f = glued_tetrahedra();
        for l in &mut f.labels {
            l.swap(0, 1);
        }
        for t in &mut f.soup.triangles {
            t.swap(1, 2);
        }
        f.validate().unwrap();
        for l in &mut f.labels {
            l.swap(0, 1);
        }
        let e = f.validate().unwrap_err();
        assert!(matches!(e, FoamError::NonPositiveVolume { .. }), "{e}");
        // Closure already implies matching sheets, so reach that check directly.
        let mut f = glued_tetrahedra();
        f.labels[1] = [2, 0];
        let e = f.check_sheets().unwrap_err();
        assert!(matches!(e, FoamError::SheetMismatch { .. }), "{e}");
    }
}
