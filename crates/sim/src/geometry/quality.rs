//! Mesh quality figures on compact arrays, for remeshing tests, the CLI and the
//! simulation's statistics (none of which hold a halfedge mesh). Works on open
//! meshes too: edges are deduplicated by sorting, not by orientation.

use glam::DVec3;

/// Summary of triangle quality. Edges are counted once each.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshQuality {
    pub vertices: usize,
    pub faces: usize,
    pub edges: usize,
    pub edge_length_mean: f64,
    /// Coefficient of variation (standard deviation / mean) of edge lengths.
    pub edge_length_cv: f64,
    /// Fraction of vertices (used by some triangle) with exactly 6 edges.
    pub valence6_fraction: f64,
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
}

impl MeshQuality {
    /// Computes the figures; ignores out-of-range indices rather than panicking.
    pub fn measure(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let nv = positions.len();
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 3);
        let (mut min_a, mut max_a) = (f64::INFINITY, 0.0f64);
        let mut faces = 0;
        for t in triangles {
            if t.iter().any(|&i| i as usize >= nv) {
                continue;
            }
            faces += 1;
            let p = t.map(|i| positions[i as usize]);
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b)));
                let u = p[(k + 1) % 3] - p[k];
                let w = p[(k + 2) % 3] - p[k];
                let ang = u.angle_between(w).to_degrees();
                if ang.is_finite() {
                    min_a = min_a.min(ang);
                    max_a = max_a.max(ang);
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut valence = vec![0u32; nv];
        let (mut sum, mut sum2) = (0.0, 0.0);
        for &(a, b) in &edges {
            valence[a as usize] += 1;
            valence[b as usize] += 1;
            let l = positions[a as usize].distance(positions[b as usize]);
            sum += l;
            sum2 += l * l;
        }
        let ne = edges.len();
        let mean = if ne > 0 { sum / ne as f64 } else { 0.0 };
        let var = if ne > 0 {
            (sum2 / ne as f64 - mean * mean).max(0.0)
        } else {
            0.0
        };
        let used = valence.iter().filter(|&&v| v > 0).count();
        let six = valence.iter().filter(|&&v| v == 6).count();
        Self {
            vertices: used,
            faces,
            edges: ne,
            edge_length_mean: mean,
            edge_length_cv: if mean > 0.0 { var.sqrt() / mean } else { 0.0 },
            valence6_fraction: if used > 0 {
                six as f64 / used as f64
            } else {
                0.0
            },
            min_angle_deg: if faces > 0 { min_a } else { 0.0 },
            max_angle_deg: max_a,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::{cube, icosphere};

    #[test]
    fn regular_grid_figures() {
        // A flat hexagon fan around vertex 0: 6 equilateral triangles.
        let mut pos = vec![DVec3::ZERO];
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::FRAC_PI_3;
            pos.push(DVec3::new(a.cos(), a.sin(), 0.0));
        }
        let tris: Vec<[u32; 3]> = (0..6).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        let q = MeshQuality::measure(&pos, &tris);
        assert_eq!((q.vertices, q.faces, q.edges), (7, 6, 12));
        assert!((q.edge_length_mean - 1.0).abs() < 1e-12);
        assert!(q.edge_length_cv < 1e-9);
        assert!((q.valence6_fraction - 1.0 / 7.0).abs() < 1e-12);
        assert!((q.min_angle_deg - 60.0).abs() < 1e-9 && (q.max_angle_deg - 60.0).abs() < 1e-9);
        // Squash one vertex: angles spread, CV grows.
        pos[1].x = 0.3;
        let q = MeshQuality::measure(&pos, &tris);
        assert!(q.min_angle_deg < 40.0 && q.max_angle_deg > 90.0 && q.edge_length_cv > 0.1);
    }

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
