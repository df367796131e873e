//! Undirected edge lists with their incident faces and the vertex → edge CSR,
//! built once per topology change so the per-step transport is flat array work.

/// Edges `(i, j)` with `i < j`, each with its incident faces and a flag saying
/// whether the face runs `i → j` (counter-clockwise) or `j → i`; plus, for each
/// vertex, its edges and which end it is. Non-manifold edges simply have more faces.
#[derive(Clone, Debug, Default)]
pub(crate) struct EdgeGraph {
    pub num_vertices: usize,
    pub num_faces: usize,
    pub edges: Vec<[u32; 2]>,
    face_offsets: Vec<u32>,
    /// `face << 1 | reversed` (reversed: the face runs `j → i`).
    faces: Vec<u32>,
    vertex_offsets: Vec<u32>,
    /// `edge << 1 | is_second_end`.
    vertex_edges: Vec<u32>,
}

impl EdgeGraph {
    /// Sorting packed half-edge keys (not hashing) keeps this O(F log F) with no
    /// allocation per edge. Indices must already be validated (by `Topology::new`).
    pub fn new(num_vertices: usize, triangles: &[[u32; 3]]) -> Self {
        let mut half: Vec<(u64, u32)> = Vec::with_capacity(triangles.len() * 3);
        for (f, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (lo, hi, rev) = if a < b { (a, b, 0) } else { (b, a, 1) };
                half.push(((lo as u64) << 32 | hi as u64, (f as u32) << 1 | rev));
            }
        }
        half.sort_unstable();
        let mut edges = Vec::with_capacity(half.len() / 2 + 1);
        let mut face_offsets = Vec::with_capacity(half.len() / 2 + 2);
        let mut faces = Vec::with_capacity(half.len());
        let mut prev = u64::MAX;
        for &(key, face) in &half {
            if key != prev {
                face_offsets.push(faces.len() as u32);
                edges.push([(key >> 32) as u32, key as u32]);
                prev = key;
            }
            faces.push(face);
        }
        face_offsets.push(faces.len() as u32);

        let mut vertex_offsets = vec![0u32; num_vertices + 1];
        for e in &edges {
            vertex_offsets[e[0] as usize + 1] += 1;
            vertex_offsets[e[1] as usize + 1] += 1;
        }
        for i in 0..num_vertices {
            vertex_offsets[i + 1] += vertex_offsets[i];
        }
        let mut fill = vertex_offsets.clone();
        let mut vertex_edges = vec![0u32; edges.len() * 2];
        for (ei, e) in edges.iter().enumerate() {
            for (end, &v) in e.iter().enumerate() {
                let slot = &mut fill[v as usize];
                vertex_edges[*slot as usize] = (ei as u32) << 1 | end as u32;
                *slot += 1;
            }
        }
        Self {
            num_vertices,
            num_faces: triangles.len(),
            edges,
            face_offsets,
            faces,
            vertex_offsets,
            vertex_edges,
        }
    }

    /// Incident faces of edge `e` as `(face, reversed)`.
    #[inline]
    pub fn faces(&self, e: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.faces[self.face_offsets[e] as usize..self.face_offsets[e + 1] as usize]
            .iter()
            .map(|&p| ((p >> 1) as usize, p & 1 == 1))
    }

    /// Edges of vertex `v` as `(edge, v_is_second_end)`.
    #[inline]
    pub fn vertex_edges(&self, v: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.vertex_edges[self.vertex_offsets[v] as usize..self.vertex_offsets[v + 1] as usize]
            .iter()
            .map(|&p| ((p >> 1) as usize, p & 1 == 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_has_euler_edge_count_and_two_opposed_faces_per_edge() {
        let s = crate::shapes::icosphere(2);
        let g = EdgeGraph::new(s.positions.len(), &s.triangles);
        // Closed genus-0: E = V + F − 2.
        assert_eq!(g.edges.len(), s.positions.len() + s.triangles.len() - 2);
        for e in 0..g.edges.len() {
            let f: Vec<_> = g.faces(e).collect();
            assert_eq!(f.len(), 2);
            assert_ne!(
                f[0].1, f[1].1,
                "consistently oriented faces run an edge both ways"
            );
        }
        let degree: usize = (0..g.num_vertices).map(|v| g.vertex_edges(v).count()).sum();
        assert_eq!(degree, 2 * g.edges.len());
    }
}
