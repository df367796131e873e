//! A thickness field given at sample points (a previous run's exported mesh, a
//! CSV of measurements) carried onto the vertices of the mesh being simulated.
//!
//! By nearest sample rather than by index: loading welds, drops unused vertices
//! and renumbers for locality, so a file's vertex order is not the simulation's,
//! while a vertex's position is the same on both sides. On the same mesh the
//! transfer is exact; on another it is piecewise constant at the sample spacing.

use glam::DVec3;
use rayon::prelude::*;
use std::collections::HashMap;

type Cell = (i64, i64, i64);

/// The value of the nearest of `points` (ties: the lower index) for every target;
/// empty `points` give `None`. Lengths of `points` and `values` must agree.
pub fn nearest_values(points: &[DVec3], values: &[f64], targets: &[DVec3]) -> Option<Vec<f64>> {
    if points.is_empty() || points.len() != values.len() {
        return None;
    }
    let grid = Grid::new(points);
    Some(
        targets
            .par_iter()
            .map(|&t| values[grid.nearest(points, t)])
            .collect(),
    )
}

/// Points bucketed in cubes of about the sample spacing of a surface.
struct Grid {
    lo: DVec3,
    cell: f64,
    buckets: HashMap<Cell, Vec<u32>>,
    /// Cells spanned by the points' bounds: a search never needs more rings.
    max_ring: i64,
}

impl Grid {
    fn new(points: &[DVec3]) -> Self {
        let (lo, hi) = points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let diag = (hi - lo).length();
        // Points on a surface: about √n of them across it.
        let cell = if diag > 0.0 {
            diag / (points.len() as f64).sqrt().max(1.0)
        } else {
            1.0
        };
        let mut buckets: HashMap<Cell, Vec<u32>> = HashMap::new();
        for (i, &p) in points.iter().enumerate() {
            buckets.entry(key(lo, cell, p)).or_default().push(i as u32);
        }
        let max_ring = ((hi - lo).max_element() / cell).ceil() as i64 + 1;
        Grid {
            lo,
            cell,
            buckets,
            max_ring,
        }
    }

    /// Index of the point nearest to `t`: rings of cells outward until the next
    /// ring cannot hold anything nearer than the best found.
    fn nearest(&self, points: &[DVec3], t: DVec3) -> usize {
        let c = key(self.lo, self.cell, t);
        let mut best = (f64::INFINITY, usize::MAX);
        for r in 0..=self.max_ring.max(0) + ring_offset(c, self) {
            for cell in ring(c, r) {
                if let Some(ids) = self.buckets.get(&cell) {
                    for &i in ids {
                        let d = points[i as usize].distance_squared(t);
                        if d < best.0 || (d == best.0 && (i as usize) < best.1) {
                            best = (d, i as usize);
                        }
                    }
                }
            }
            // Everything in ring r+1 is at least r cells away.
            let reach = r as f64 * self.cell;
            if best.1 != usize::MAX && reach * reach > best.0 {
                break;
            }
        }
        best.1
    }
}

/// Extra rings for a target outside the points' bounds.
fn ring_offset(c: Cell, g: &Grid) -> i64 {
    let span = g.max_ring;
    [c.0, c.1, c.2]
        .iter()
        .map(|&k| (-k).max(k - span).max(0))
        .max()
        .unwrap_or(0)
}

fn key(lo: DVec3, cell: f64, p: DVec3) -> Cell {
    let k = ((p - lo) / cell).floor();
    (k.x as i64, k.y as i64, k.z as i64)
}

/// The cells at Chebyshev distance exactly `r` from `c`.
fn ring(c: Cell, r: i64) -> impl Iterator<Item = Cell> {
    (-r..=r).flat_map(move |x| {
        (-r..=r).flat_map(move |y| {
            let on_shell = x.abs() == r || y.abs() == r;
            // Inside the shell only the two z faces are on it.
            let zs: Vec<i64> = if on_shell {
                (-r..=r).collect()
            } else if r == 0 {
                vec![0]
            } else {
                vec![-r, r]
            };
            zs.into_iter().map(move |z| (c.0 + x, c.1 + y, c.2 + z))
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;

    #[test]
    fn matches_a_brute_force_search() {
        let s = icosphere(3);
        let values: Vec<f64> = (0..s.positions.len()).map(|i| i as f64).collect();
        let mut targets: Vec<DVec3> = icosphere(4).positions.iter().map(|p| *p * 1.03).collect();
        // Far outside the samples' bounds, and exactly on samples.
        targets.extend([DVec3::new(9.0, -7.0, 3.0), s.positions[17], DVec3::ZERO]);
        let got = nearest_values(&s.positions, &values, &targets).unwrap();
        for (t, g) in targets.iter().zip(&got) {
            let brute = s
                .positions
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    a.1.distance_squared(*t)
                        .total_cmp(&b.1.distance_squared(*t))
                        .then(a.0.cmp(&b.0))
                })
                .unwrap()
                .0;
            assert_eq!(*g, brute as f64, "target {t}");
        }
        assert_eq!(got[got.len() - 2], 17.0);
        assert!(nearest_values(&[], &[], &targets).is_none());
        assert_eq!(
            nearest_values(&[DVec3::ONE], &[4.0], &targets[..2]).unwrap(),
            [4.0, 4.0]
        );
    }
}
