//! A popped bubble's film as the renderers show it while the rupture hole opens: frozen
//! where it popped, losing every face within a geodesic radius of the rupture point
//! (its thinnest vertex) that grows linearly to the whole film over the hole duration.
//! The distance is the edge-path one ([`crate::geometry::edge_path_distances`]).

use crate::geometry::edge_path_distances;
use glam::DVec3;

#[derive(Clone, Debug)]
pub(super) struct Hole {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    thickness: Vec<f64>,
    /// The popped film's refractive index: the renderers shade what is left of it with
    /// its own film table, not another bubble's.
    ior: f64,
    /// Geodesic (edge-path) distance of each vertex from the rupture point.
    dist: Vec<f64>,
    reach: f64,
    start: f64,
    duration: f64,
}

impl Hole {
    pub(super) fn new(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        thickness: Vec<f64>,
        ior: f64,
        seed: usize,
        start: f64,
        duration: f64,
    ) -> Self {
        let dist = edge_path_distances(&positions, &triangles, seed);
        let reach = dist
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        Self {
            positions,
            triangles,
            thickness,
            ior,
            dist,
            reach,
            start,
            duration,
        }
    }

    pub(super) fn open(&self, time: f64) -> bool {
        time < self.start + self.duration
    }

    /// The faces still there at `time`, as a compact mesh (None once nothing is left).
    pub(super) fn remaining(&self, time: f64) -> Option<HoleFilm> {
        let r = self.reach * ((time - self.start) / self.duration).clamp(0.0, 1.0);
        let mut remap = vec![u32::MAX; self.positions.len()];
        let (mut pos, mut tris, mut h) = (Vec::new(), Vec::new(), Vec::new());
        for t in &self.triangles {
            if t.iter().any(|&v| self.dist[v as usize] <= r) {
                continue;
            }
            tris.push(t.map(|v| {
                let v = v as usize;
                if remap[v] == u32::MAX {
                    remap[v] = pos.len() as u32;
                    pos.push(self.positions[v]);
                    h.push(self.thickness[v]);
                }
                remap[v]
            }));
        }
        (!tris.is_empty()).then_some(HoleFilm {
            positions: pos,
            triangles: tris,
            thickness_nm: h,
            ior: self.ior,
        })
    }
}

/// What is left of a popped bubble's film while its hole opens.
#[derive(Clone, Debug, PartialEq)]
pub struct HoleFilm {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub thickness_nm: Vec<f64>,
    pub ior: f64,
}
