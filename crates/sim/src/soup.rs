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
