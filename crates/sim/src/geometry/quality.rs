//! Mesh-quality figures for `bubble simulate` statistics, from compact arrays.

use glam::DVec3;
use rayon::prelude::*;

/// Shape statistics of a triangle mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshQuality {
    pub edge_length_mean: f64,
    /// Standard deviation over mean of the edge lengths.
    pub edge_length_cv: f64,
    /// Fraction of vertices (with at least one triangle) whose valence is 6.
    pub valence6_fraction: f64,
    pub min_angle_deg: f64,
}

impl MeshQuality {
    /// Measures `positions`/`triangles` in O(V + F) without building adjacency.
    ///
    /// Each edge is counted from the triangle side that runs from the lower to the
    /// higher vertex id: on a closed consistently oriented manifold exactly one of an
    /// edge's two sides does, so every edge is counted once without a hash set. The
    /// valence is the number of incident triangles, which equals the number of
    /// neighbours on a closed manifold.
    pub fn measure(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        if triangles.is_empty() {
            return Self::default();
        }
        let (n, sum, sum2, min_cos_angle) = triangles
            .par_iter()
            .with_min_len(1024)
            .map(|t| {
                let mut acc = (0usize, 0.0, 0.0, f64::INFINITY);
                for k in 0..3 {
                    let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                    let (pa, pb, pc) = (
                        positions[a as usize],
                        positions[b as usize],
                        positions[c as usize],
                    );
                    if a < b {
                        let l = (pb - pa).length();
                        acc.0 += 1;
                        acc.1 += l;
                        acc.2 += l * l;
                    }
                    let (u, w) = (pb - pa, pc - pa);
                    let angle = u.cross(w).length().atan2(u.dot(w));
                    acc.3 = acc.3.min(angle);
                }
                acc
            })
            .reduce(
                || (0, 0.0, 0.0, f64::INFINITY),
                |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3.min(b.3)),
            );
        let mean = if n > 0 { sum / n as f64 } else { 0.0 };
        let var = if n > 0 {
            (sum2 / n as f64 - mean * mean).max(0.0)
        } else {
            0.0
        };
        let mut valence = vec![0u32; positions.len()];
        for t in triangles {
            for &v in t {
                if let Some(c) = valence.get_mut(v as usize) {
                    *c += 1;
                }
            }
        }
        let used = valence.iter().filter(|&&c| c > 0).count();
        let six = valence.iter().filter(|&&c| c == 6).count();
        Self {
            edge_length_mean: mean,
            edge_length_cv: if mean > 0.0 { var.sqrt() / mean } else { 0.0 },
            valence6_fraction: if used > 0 {
                six as f64 / used as f64
            } else {
                0.0
            },
            min_angle_deg: min_cos_angle.to_degrees(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::{cube, icosphere};

    #[test]
    fn cube_grid_figures() {
        // cube(n): axis edges 2/n (count 12n² on 6 faces... ) and diagonals 2√2/n.
        let n = 4;
        let s = cube(n);
        let q = MeshQuality::measure(&s.positions, &s.triangles);
        let h = 2.0 / n as f64;
        // Edges = 3F/2 = 18n²; diagonals = 6n², axis edges = 12n².
        let mean = (12.0 * h + 6.0 * h * 2f64.sqrt()) / 18.0;
        assert!((q.edge_length_mean - mean).abs() < 1e-12, "{q:?}");
        let m2 = (12.0 * h * h + 6.0 * 2.0 * h * h) / 18.0;
        let cv = (m2 - mean * mean).sqrt() / mean;
        assert!((q.edge_length_cv - cv).abs() < 1e-12);
        assert!((q.min_angle_deg - 45.0).abs() < 1e-9);
    }

    #[test]
    fn icosphere_valence() {
        let s = icosphere(3);
        let q = MeshQuality::measure(&s.positions, &s.triangles);
        let v = s.positions.len() as f64;
        assert!((q.valence6_fraction - (v - 12.0) / v).abs() < 1e-12);
        assert!(q.min_angle_deg > 45.0 && q.min_angle_deg < 60.0);
    }
}
