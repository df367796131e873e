//! Indexed triangles: the exchange format between file readers, built-in shapes,
//! the halfedge mesh, the simulation and the renderer.
//!
//! Kept deliberately dumb (no adjacency) so that every producer and consumer can
//! agree on it without depending on the halfedge mesh.

use glam::DVec3;

/// A bag of triangles over shared vertex positions. Triangles are counter-clockwise
/// seen from outside (outward normal by the right-hand rule) once a mesh is built.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleSoup {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleSoup {
    pub fn new(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self {
            positions,
            triangles,
        }
    }

    /// Axis-aligned bounds `(min, max)`; `None` for an empty soup.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
        )
    }

    /// Applies `p -> p * scale + offset` to every position.
    pub fn transform(&mut self, scale: f64, offset: DVec3) {
        for p in &mut self.positions {
            *p = *p * scale + offset;
        }
    }

    /// The connected piece of every vertex (pieces joined by shared vertices), numbered
    /// from 0 in the order of their first vertex; a vertex without triangles is a
    /// piece of its own. This is the `component_of_vertex` a simulation of the soup
    /// takes, and it works for non-manifold soups (foams), where the halfedge mesh's
    /// components are not available. Indices must be in range.
    pub fn vertex_components(&self) -> Vec<u32> {
        fn root(parent: &mut [u32], mut v: u32) -> u32 {
            while parent[v as usize] != v {
                let up = parent[parent[v as usize] as usize];
                parent[v as usize] = up;
                v = up;
            }
            v
        }
        let mut parent: Vec<u32> = (0..self.positions.len() as u32).collect();
        for t in &self.triangles {
            for &v in &t[1..] {
                let (a, b) = (root(&mut parent, t[0]), root(&mut parent, v));
                // The smaller root wins, so each piece's root is its first vertex.
                parent[a.max(b) as usize] = a.min(b);
            }
        }
        let mut id = vec![u32::MAX; parent.len()];
        let mut count = 0;
        (0..parent.len() as u32)
            .map(|v| {
                let r = root(&mut parent, v) as usize;
                if id[r] == u32::MAX {
                    id[r] = count;
                    count += 1;
                }
                id[r]
            })
            .collect()
    }

    /// Appends another soup, re-indexing its triangles.
    pub fn append(&mut self, other: &TriangleSoup) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
}
