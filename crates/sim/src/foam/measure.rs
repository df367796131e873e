//! How close a foam is to Plateau's laws, measured on a plain soup.
//!
//! Plateau's laws for a dry foam in equilibrium: films meet three at a time along a
//! border at 120° to each other, and borders meet four at a time at a vertex at the
//! tetrahedral angle arccos(−1/3) ≈ 109.4712°. Neither is imposed by the simulation
//! (they emerge from surface tension, as in HGF), so they are what its tests and
//! statistics check. The border figure follows HGF's `tq_junc_acurracy`
//! (`HGF_Utility.cpp`): |angle − 120°| over the angles between consecutive films at
//! every 3-face edge.
//!
//! Works on any soup: no labels, orientation or manifoldness needed. Edges are
//! identified by vertex index, like [`super::LabelledSoup::validate`].

use std::collections::HashMap;

use glam::DVec3;
use serde::Serialize;

/// The angle between two borders meeting at a regular foam vertex: arccos(−1/3).
pub const TETRAHEDRAL_ANGLE_DEG: f64 = 109.471_220_634_490_7;

/// Plateau-law figures of one foam surface. Angles are in degrees; the deviations are
/// 0 where nothing was measured (see the counts beside them), so they stay finite in
/// JSON.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FoamMetrics {
    /// Entry k: the number of edges with exactly k faces (index 0 is always 0).
    pub edge_histogram: Vec<usize>,
    /// Edges with 3 or more faces (Plateau borders, regular or not).
    pub border_edges: usize,
    /// Of those, edges with 4 or more faces: unstable junctions that a T1 transition
    /// resolves. They are left out of the angle figures.
    pub border_edges_4plus: usize,
    /// Angles measured at 3-face edges (three per edge whose conormals are defined).
    pub border_angles: usize,
    pub border_angle_mean_dev_deg: f64,
    pub border_angle_rms_dev_deg: f64,
    pub border_angle_max_dev_deg: f64,
    /// Vertices with 3 or more incident border edges (corners where borders meet).
    pub border_vertices: usize,
    /// Of those, the ones with exactly 4 border edges, all of 3 faces (regular
    /// corners), whose 6 pairwise angles are measured.
    pub border_vertices_4: usize,
    pub corner_angle_mean_dev_deg: f64,
    pub corner_angle_max_dev_deg: f64,
}

impl FoamMetrics {
    /// Measures a soup. Out-of-range indices and degenerate faces are skipped rather
    /// than panicking; a face whose conormal is undefined (its opposite vertex on the
    /// edge's line) leaves its edge out of the angle figures.
    pub fn measure(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let nv = positions.len();
        // (undirected edge, the vertex opposite it) per face side, sorted so that each
        // edge's faces are adjacent and the figures do not depend on face order
        // (float sums). A sort is cheaper than a map of vectors on big meshes.
        let mut sides: Vec<([u32; 2], u32)> = Vec::with_capacity(triangles.len() * 3);
        for t in triangles {
            if t.iter().any(|&i| i as usize >= nv) {
                continue;
            }
            for k in 0..3 {
                let (u, w, x) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                if u != w {
                    sides.push(([u.min(w), u.max(w)], x));
                }
            }
        }
        sides.sort_unstable();

        let mut m = FoamMetrics::default();
        // Per vertex: the other end of each incident border edge, and its face count.
        let mut border_of_vertex: HashMap<u32, Vec<(u32, usize)>> = HashMap::new();
        let mut dev = Deviations::default();
        for group in sides.chunk_by(|a, b| a.0 == b.0) {
            let [u, w] = group[0].0;
            let k = group.len();
            if m.edge_histogram.len() <= k {
                m.edge_histogram.resize(k + 1, 0);
            }
            m.edge_histogram[k] += 1;
            if k < 3 {
                continue;
            }
            m.border_edges += 1;
            border_of_vertex.entry(u).or_default().push((w, k));
            border_of_vertex.entry(w).or_default().push((u, k));
            if k > 3 {
                m.border_edges_4plus += 1;
                continue;
            }
            let p = |i: u32| positions[i as usize];
            if let Some(angles) = film_angles_deg(p(u), p(w), [0, 1, 2].map(|i| p(group[i].1))) {
                for a in angles {
                    dev.add((a - 120.0).abs());
                }
            }
        }
        m.border_angles = dev.count;
        (
            m.border_angle_mean_dev_deg,
            m.border_angle_rms_dev_deg,
            m.border_angle_max_dev_deg,
        ) = dev.summary();

        let mut corners: Vec<(&u32, &Vec<(u32, usize)>)> = border_of_vertex
            .iter()
            .filter(|(_, ends)| ends.len() >= 3)
            .collect();
        corners.sort_unstable_by_key(|(v, _)| **v);
        m.border_vertices = corners.len();
        let mut corner_dev = Deviations::default();
        for (&v, ends) in corners {
            // Regular corners only: four borders, each of three films.
            if ends.len() != 4 || ends.iter().any(|&(_, k)| k != 3) {
                continue;
            }
            m.border_vertices_4 += 1;
            let o = positions[v as usize];
            let dirs: Vec<DVec3> = ends
                .iter()
                .map(|&(e, _)| (positions[e as usize] - o).normalize_or_zero())
                .collect();
            for i in 0..4 {
                for j in i + 1..4 {
                    let a = dirs[i].angle_between(dirs[j]).to_degrees();
                    if a.is_finite() && dirs[i] != DVec3::ZERO && dirs[j] != DVec3::ZERO {
                        corner_dev.add((a - TETRAHEDRAL_ANGLE_DEG).abs());
                    }
                }
            }
        }
        (m.corner_angle_mean_dev_deg, _, m.corner_angle_max_dev_deg) = corner_dev.summary();
        m
    }

    /// The figures as a JSON object with the field names above.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }
}

/// The three angles (degrees, summing to 360) between consecutive films around the
/// edge u→w, each film given by the vertex opposite the edge. A film's direction is
/// its conormal: the unit vector in its plane, perpendicular to the edge, pointing
/// into the face. `None` if a conormal is undefined.
fn film_angles_deg(u: DVec3, w: DVec3, opposite: [DVec3; 3]) -> Option<[f64; 3]> {
    let axis = (w - u).try_normalize()?;
    let mut conormals = [DVec3::ZERO; 3];
    for (c, x) in conormals.iter_mut().zip(opposite) {
        let d = x - u;
        *c = (d - axis * d.dot(axis)).try_normalize()?;
    }
    // Angles about the axis, measured from the first conormal.
    let b1 = conormals[0];
    let b2 = axis.cross(b1);
    let mut around =
        conormals.map(|c| c.dot(b2).atan2(c.dot(b1)).rem_euclid(std::f64::consts::TAU));
    around[0] = 0.0;
    around.sort_unstable_by(f64::total_cmp);
    let deg = |a: f64| a.to_degrees();
    Some([
        deg(around[1] - around[0]),
        deg(around[2] - around[1]),
        deg(std::f64::consts::TAU - around[2] + around[0]),
    ])
}

/// Running mean, RMS and maximum of absolute deviations.
#[derive(Default)]
struct Deviations {
    count: usize,
    sum: f64,
    sum2: f64,
    max: f64,
}

impl Deviations {
    fn add(&mut self, d: f64) {
        self.count += 1;
        self.sum += d;
        self.sum2 += d * d;
        self.max = self.max.max(d);
    }

    /// (mean, rms, max); zeros when empty.
    fn summary(&self) -> (f64, f64, f64) {
        if self.count == 0 {
            return (0.0, 0.0, 0.0);
        }
        let n = self.count as f64;
        (self.sum / n, (self.sum2 / n).sqrt(), self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Three sheets (one triangle each) hinged on the edge (0,0,0)–(0,0,1), at angles
    /// `deg` about +z: each conormal is exactly (cos θ, sin θ, 0).
    fn sheets(deg: [f64; 3]) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut positions = vec![DVec3::ZERO, DVec3::Z];
        let mut triangles = Vec::new();
        for (k, d) in deg.iter().enumerate() {
            let (s, c) = d.to_radians().sin_cos();
            positions.push(DVec3::new(2.0 * c, 2.0 * s, 0.3));
            // Alternate the winding: orientation must not matter.
            triangles.push(if k % 2 == 0 {
                [0, 1, 2 + k as u32]
            } else {
                [1, 0, 2 + k as u32]
            });
        }
        (positions, triangles)
    }

    #[test]
    fn sheets_at_120_degrees_deviate_by_nothing() {
        let (p, t) = sheets([10.0, 130.0, 250.0]);
        let m = FoamMetrics::measure(&p, &t);
        assert_eq!(m.edge_histogram, vec![0, 6, 0, 1]);
        assert_eq!(
            (m.border_edges, m.border_edges_4plus, m.border_angles),
            (1, 0, 3)
        );
        assert!(m.border_angle_max_dev_deg < 1e-9, "{m:?}");
        assert_eq!(m.border_vertices, 0);
    }

    #[test]
    fn sheets_at_90_135_135_deviate_by_30_15_15() {
        // Given out of angular order: the sort around the axis must find the gaps.
        let (p, t) = sheets([225.0, 0.0, 90.0]);
        let m = FoamMetrics::measure(&p, &t);
        assert_eq!(m.border_angles, 3);
        assert!((m.border_angle_mean_dev_deg - 20.0).abs() < 1e-9, "{m:?}");
        assert!((m.border_angle_max_dev_deg - 30.0).abs() < 1e-9, "{m:?}");
        let rms = ((900.0 + 225.0 + 225.0) / 3.0f64).sqrt();
        assert!((m.border_angle_rms_dev_deg - rms).abs() < 1e-9);
    }

    #[test]
    fn four_sheets_on_an_edge_are_counted_apart() {
        let (mut p, mut t) = sheets([0.0, 120.0, 240.0]);
        p.push(DVec3::new(-1.0, 0.5, 0.5));
        t.push([0, 1, 5]);
        let m = FoamMetrics::measure(&p, &t);
        assert_eq!(
            (m.border_edges, m.border_edges_4plus, m.border_angles),
            (1, 1, 0)
        );
        assert_eq!(m.edge_histogram[4], 1);
        assert_eq!(m.border_angle_max_dev_deg, 0.0);
    }

    /// Four rays from a regular tetrahedron's centre to its vertices and the six planar
    /// wedges between pairs of them: four 3-face borders meeting at one corner.
    fn tetrahedral_corner() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let positions = vec![
            DVec3::ZERO,
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, -1.0),
            DVec3::new(-1.0, 1.0, -1.0),
            DVec3::new(-1.0, -1.0, 1.0),
        ];
        let mut triangles = Vec::new();
        for i in 1..5 {
            for j in i + 1..5 {
                triangles.push([0, i, j]);
            }
        }
        (positions, triangles)
    }

    #[test]
    fn regular_tetrahedral_corner_deviates_by_nothing() {
        let (p, t) = tetrahedral_corner();
        let m = FoamMetrics::measure(&p, &t);
        assert_eq!((m.border_edges, m.border_angles), (4, 12));
        assert_eq!((m.border_vertices, m.border_vertices_4), (1, 1));
        assert!(m.border_angle_max_dev_deg < 1e-9, "{m:?}");
        assert!(m.corner_angle_max_dev_deg < 1e-9, "{m:?}");
        assert!((TETRAHEDRAL_ANGLE_DEG - (-1.0f64 / 3.0).acos().to_degrees()).abs() < 1e-12);
    }

    #[test]
    fn a_corner_on_a_four_film_border_is_not_measured() {
        let (mut p, mut t) = tetrahedral_corner();
        p.push(DVec3::new(1.0, 0.0, 0.0));
        t.push([0, 1, 5]);
        let m = FoamMetrics::measure(&p, &t);
        assert_eq!((m.border_edges, m.border_edges_4plus), (4, 1));
        assert_eq!((m.border_vertices, m.border_vertices_4), (1, 0));
        assert_eq!(m.border_angles, 9);
        assert_eq!(m.corner_angle_max_dev_deg, 0.0);
    }

    #[test]
    fn a_skewed_corner_is_seen() {
        // Move one ray: its three angles to the others change, the corner figure must.
        let (mut p, t) = tetrahedral_corner();
        p[1] = DVec3::new(1.0, 1.0, 0.5);
        let m = FoamMetrics::measure(&p, &t);
        assert!(m.corner_angle_max_dev_deg > 1.0, "{m:?}");
        assert!(m.border_angle_max_dev_deg > 1.0, "{m:?}");
    }

    #[test]
    fn hgf_six_bubbles_figures() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj");
        let foam = crate::io::load_labelled_obj(&path).unwrap();
        let start = std::time::Instant::now();
        let m = FoamMetrics::measure(&foam.soup.positions, &foam.soup.triangles);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        println!("HGF 6bubbles ({ms:.1} ms): {}", m.to_json());
        assert_eq!(m.edge_histogram.get(3), Some(&212));
        assert_eq!(m.edge_histogram.get(4), Some(&5));
        assert_eq!(m.edge_histogram.len(), 5);
        assert_eq!((m.border_edges, m.border_edges_4plus), (217, 5));
        assert_eq!(m.border_angles, 3 * 212);
        for x in [
            m.border_angle_mean_dev_deg,
            m.border_angle_max_dev_deg,
            m.corner_angle_mean_dev_deg,
            m.corner_angle_max_dev_deg,
        ] {
            assert!(x.is_finite() && x >= 0.0, "{m:?}");
        }
        assert!(m.border_angle_mean_dev_deg <= m.border_angle_max_dev_deg);
        assert!(m.border_vertices > 0);
    }
}
