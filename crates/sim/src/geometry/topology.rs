//! Vertex → incident-corner adjacency in compressed sparse row form.

use thiserror::Error;

/// Slot of the next corner in a triangle's counter-clockwise order.
pub const NEXT: [usize; 3] = [1, 2, 0];

/// Problems that make a triangle list unusable for the geometry operators.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum TopologyError {
    #[error("mesh topology: triangle {face} refers to vertex {vertex} but there are only {num_vertices} vertices")]
    VertexOutOfRange {
        face: usize,
        vertex: u32,
        num_vertices: usize,
    },
    #[error("mesh topology: triangle {face} repeats vertex {vertex}")]
    RepeatedVertex { face: usize, vertex: u32 },
    #[error("mesh topology: {num_faces} triangles exceed the 2^30 that a corner id can address")]
    TooManyFaces { num_faces: usize },
}

/// Incident corners of every vertex, so per-vertex sums over incident triangles can
/// run in parallel as gathers (each vertex writes only its own output).
///
/// A corner is packed as `face << 2 | k` where `k ∈ {0,1,2}` is the vertex's slot in
/// the triangle: one `u32` per corner instead of two, which is what keeps the whole
/// simulation state under 200 bytes per vertex.
#[derive(Clone, Debug, Default)]
pub struct Topology {
    offsets: Vec<u32>,
    corners: Vec<u32>,
    num_faces: usize,
}

impl Topology {
    /// Builds the adjacency of `triangles` over `num_vertices` vertices in O(V + F).
    pub fn new(num_vertices: usize, triangles: &[[u32; 3]]) -> Result<Self, TopologyError> {
        if triangles.len() >= 1 << 30 {
            return Err(TopologyError::TooManyFaces {
                num_faces: triangles.len(),
            });
        }
        let mut counts = vec![0u32; num_vertices + 1];
        for (face, t) in triangles.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                if v as usize >= num_vertices {
                    return Err(TopologyError::VertexOutOfRange {
                        face,
                        vertex: v,
                        num_vertices,
                    });
                }
                if t[(k + 1) % 3] == v {
                    return Err(TopologyError::RepeatedVertex { face, vertex: v });
                }
                counts[v as usize + 1] += 1;
            }
        }
        for i in 0..num_vertices {
            counts[i + 1] += counts[i];
        }
        let offsets = counts;
        let mut fill = offsets.clone();
        let mut corners = vec![0u32; triangles.len() * 3];
        for (face, t) in triangles.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                let slot = &mut fill[v as usize];
                corners[*slot as usize] = (face as u32) << 2 | k as u32;
                *slot += 1;
            }
        }
        Ok(Self {
            offsets,
            corners,
            num_faces: triangles.len(),
        })
    }

    pub fn num_vertices(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    pub fn num_faces(&self) -> usize {
        self.num_faces
    }

    /// Packed incident corners of vertex `v` (see [`Topology::unpack`]).
    #[inline]
    pub fn corners(&self, v: usize) -> &[u32] {
        &self.corners[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// `(face, slot)` of a packed corner.
    #[inline]
    pub fn unpack(corner: u32) -> (usize, usize) {
        ((corner >> 2) as usize, (corner & 3) as usize)
    }

    /// Number of incident triangles of `v`; equals the valence on a closed manifold.
    #[inline]
    pub fn face_count(&self, v: usize) -> usize {
        (self.offsets[v + 1] - self.offsets[v]) as usize
    }

    /// Heap bytes held (for the bytes-per-vertex budget).
    pub fn heap_bytes(&self) -> usize {
        self.offsets.capacity() * 4 + self.corners.capacity() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_round_trip() {
        let s = crate::shapes::icosphere(2);
        let t = Topology::new(s.positions.len(), &s.triangles).unwrap();
        let mut seen = 0;
        for v in 0..t.num_vertices() {
            for &c in t.corners(v) {
                let (f, k) = Topology::unpack(c);
                assert_eq!(s.triangles[f][k] as usize, v);
                seen += 1;
            }
        }
        assert_eq!(seen, s.triangles.len() * 3);
    }

    #[test]
    fn rejects_bad_indices() {
        assert!(matches!(
            Topology::new(3, &[[0, 1, 3]]),
            Err(TopologyError::VertexOutOfRange {
                face: 0,
                vertex: 3,
                ..
            })
        ));
        assert!(matches!(
            Topology::new(3, &[[0, 1, 1]]),
            Err(TopologyError::RepeatedVertex { face: 0, .. })
        ));
    }
}
