//! Undirected edge lists with their incident faces and the vertex → edge CSR,
//! built once per topology change so the per-step transport is flat array work.

/// Edges `(i, j)` with `i < j`, each with its incident faces and a flag saying
/// whether the face runs `i → j` (counter-clockwise) or `j → i`; plus, for each
/// vertex, its edges, which end it is and the vertex at the other end. Boundary
/// edges (open films) have one face, non-manifold edges more; nothing else differs.
#[derive(Clone, Debug, Default)]
pub(crate) struct EdgeGraph {
    pub num_vertices: usize,
    pub num_faces: usize,
    pub edges: Vec<[u32; 2]>,
    face_offsets: Vec<u32>,
    /// `face << 1 | reversed` (reversed: the face runs `j → i`).
    faces: Vec<u32>,
    /// The same as two slots per edge when no edge has more than two faces (then
    /// the per-step edge pass needs no offsets and no inner loop); see
    /// [`EdgeGraph::pairs`] for the missing face of a boundary edge.
    pairs: Option<Vec<[u32; 4]>>,
    vertex_offsets: Vec<u32>,
    /// `edge << 1 | is_second_end`.
    vertex_edges: Vec<u32>,
    /// The other end of each of those edges, apart because only the limited
    /// substeps need it and the hot pass should not load it.
    vertex_others: Vec<u32>,
    /// Build scratch, kept for the next rebuild.
    half: Vec<u64>,
    fill: Vec<u32>,
    edge_start: Vec<u32>,
}

impl EdgeGraph {
    #[cfg(test)]
    pub fn new(num_vertices: usize, triangles: &[[u32; 3]]) -> Self {
        let mut g = Self::default();
        g.rebuild(num_vertices, triangles);
        g
    }

    /// Rebuilds for a new triangle list, reusing the buffers: after a remesh the
    /// sizes barely change, and fresh allocations of this size cost a page fault
    /// per 4 KiB, which was a third of the build.
    ///
    /// Half-edges are bucketed by their low end (a counting sort, O(F)), each
    /// vertex's few then sorted by high end and face, in parallel: the same order a
    /// global sort of `(lo, hi, face)` keys gives, at a fraction of its cost, which
    /// matters because this reruns after every remesh. Indices must already be
    /// validated (by `Topology::new` or the same checks).
    pub fn rebuild(&mut self, num_vertices: usize, triangles: &[[u32; 3]]) {
        use rayon::prelude::*;
        let n = num_vertices;
        let lo_hi = |a: u32, b: u32| if a < b { (a, b, 0) } else { (b, a, 1) };
        // Bucket half-edges, keyed `hi << 32 | face << 1 | reversed`, by `lo`.
        let mut half_start = std::mem::take(&mut self.vertex_offsets);
        reset(&mut half_start, n + 1);
        for t in triangles {
            for k in 0..3 {
                half_start[lo_hi(t[k], t[(k + 1) % 3]).0 as usize + 1] += 1;
            }
        }
        prefix_sum(&mut half_start);
        let mut half: Vec<u64> = std::mem::take(&mut self.half);
        reset(&mut half, triangles.len() * 3);
        let mut fill = std::mem::take(&mut self.fill);
        fill.clear();
        fill.extend_from_slice(&half_start);
        for (f, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (lo, hi, rev) = lo_hi(t[k], t[(k + 1) % 3]);
                let slot = &mut fill[lo as usize];
                half[*slot as usize] = (hi as u64) << 32 | ((f as u64) << 1 | rev);
                *slot += 1;
            }
        }
        // Sort each bucket; count its distinct edges.
        let mut edge_start = std::mem::take(&mut self.edge_start);
        reset(&mut edge_start, n + 1);
        let one_each: Vec<u32> = (0..=n as u32).collect();
        split_by_vertex(&mut half, &half_start)
            .into_par_iter()
            .zip(split_by_vertex(&mut edge_start[1..], &one_each))
            .for_each(|((vertices, buckets), (_, counts))| {
                let base = half_start[vertices.start] as usize;
                for (v, count) in vertices.zip(counts) {
                    let b = &mut buckets
                        [half_start[v] as usize - base..half_start[v + 1] as usize - base];
                    insertion_sort(b);
                    *count = (0..b.len())
                        .filter(|&x| x == 0 || b[x] >> 32 != b[x - 1] >> 32)
                        .count() as u32;
                }
            });
        prefix_sum(&mut edge_start);
        let num_edges = edge_start[n] as usize;
        // Edges and where their faces start, each vertex writing its own range.
        reset(&mut self.edges, num_edges);
        reset(&mut self.face_offsets, num_edges + 1);
        self.face_offsets[num_edges] = half.len() as u32;
        split_by_vertex(&mut self.edges, &edge_start)
            .into_par_iter()
            .zip(split_by_vertex(
                &mut self.face_offsets[..num_edges],
                &edge_start,
            ))
            .for_each(|((vertices, edges), (_, offsets))| {
                let mut e = 0;
                for v in vertices {
                    let (a, b) = (half_start[v] as usize, half_start[v + 1] as usize);
                    for x in a..b {
                        if x == a || half[x] >> 32 != half[x - 1] >> 32 {
                            edges[e] = [v as u32, (half[x] >> 32) as u32];
                            offsets[e] = x as u32;
                            e += 1;
                        }
                    }
                }
            });
        reset(&mut self.faces, half.len());
        self.faces
            .par_iter_mut()
            .zip(half.par_iter())
            .with_min_len(8192)
            .for_each(|(f, &h)| *f = h as u32);
        let (face_offsets, faces) = (&self.face_offsets, &self.faces);
        let no_face = (triangles.len() as u32) << 1;
        let manifold = face_offsets.par_windows(2).all(|w| w[1] - w[0] <= 2);
        let mut pairs = self.pairs.take().unwrap_or_default();
        if manifold {
            reset(&mut pairs, num_edges);
            pairs
                .par_iter_mut()
                .zip(face_offsets.par_windows(2))
                .zip(self.edges.par_iter())
                .with_min_len(8192)
                .for_each(|((p, w), e)| {
                    let f = &faces[w[0] as usize..w[1] as usize];
                    *p = [e[0], e[1], f[0], f.get(1).copied().unwrap_or(no_face)];
                });
            self.pairs = Some(pairs);
        }

        // Vertex → edge lists: a counting-sort transpose of the edge list.
        let mut vertex_offsets = half_start;
        reset(&mut vertex_offsets, n + 1);
        for e in &self.edges {
            vertex_offsets[e[0] as usize + 1] += 1;
            vertex_offsets[e[1] as usize + 1] += 1;
        }
        prefix_sum(&mut vertex_offsets);
        fill.clear();
        fill.extend_from_slice(&vertex_offsets);
        reset(&mut self.vertex_edges, num_edges * 2);
        reset(&mut self.vertex_others, num_edges * 2);
        for (ei, e) in self.edges.iter().enumerate() {
            for (end, &v) in e.iter().enumerate() {
                let slot = &mut fill[v as usize];
                self.vertex_edges[*slot as usize] = (ei as u32) << 1 | end as u32;
                self.vertex_others[*slot as usize] = e[1 - end];
                *slot += 1;
            }
        }
        self.vertex_offsets = vertex_offsets;
        self.num_vertices = n;
        self.num_faces = triangles.len();
        self.half = half;
        self.fill = fill;
        self.edge_start = edge_start;
    }

    /// Incident faces of edge `e` as `(face, reversed)`.
    #[cfg(test)]
    pub fn faces(&self, e: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.faces_packed(e)
            .iter()
            .map(|&p| ((p >> 1) as usize, p & 1 == 1))
    }

    /// Incident faces of edge `e`, packed `face << 1 | reversed`.
    #[inline]
    pub fn faces_packed(&self, e: usize) -> &[u32] {
        &self.faces[self.face_offsets[e] as usize..self.face_offsets[e + 1] as usize]
    }

    /// `[i, j, face, face]` for every edge (its ends, then both faces packed) when
    /// no edge has more than two faces: one stream for the per-step edge pass. The
    /// slot of a boundary edge's missing face holds face `num_faces` (not
    /// reversed), so callers give their per-face data one zero entry more instead
    /// of branching.
    #[inline]
    pub fn pairs(&self) -> Option<&[[u32; 4]]> {
        self.pairs.as_deref()
    }

    /// Ends of the edges with exactly one face (an open film's rim), sorted, once
    /// each.
    pub fn boundary_vertices(&self) -> Vec<u32> {
        let mut rim: Vec<u32> = (0..self.edges.len())
            .filter(|&e| self.face_offsets[e + 1] - self.face_offsets[e] == 1)
            .flat_map(|e| self.edges[e])
            .collect();
        rim.sort_unstable();
        rim.dedup();
        rim
    }

    /// Edges of vertex `v`, packed `edge << 1 | v_is_second_end`.
    #[inline]
    pub fn vertex_edges(&self, v: usize) -> &[u32] {
        &self.vertex_edges[self.vertex_offsets[v] as usize..self.vertex_offsets[v + 1] as usize]
    }

    /// Edges of vertex `v` as `(edge, v_is_second_end, other_end)`.
    #[inline]
    pub fn vertex_edges_with_others(
        &self,
        v: usize,
    ) -> impl Iterator<Item = (usize, bool, usize)> + '_ {
        let range = self.vertex_offsets[v] as usize..self.vertex_offsets[v + 1] as usize;
        self.vertex_edges[range.clone()]
            .iter()
            .zip(&self.vertex_others[range])
            .map(|(&p, &o)| ((p >> 1) as usize, p & 1 == 1, o as usize))
    }
}

/// Exclusive prefix sum in place over counts stored one slot to the right.
fn prefix_sum(a: &mut [u32]) {
    for i in 1..a.len() {
        a[i] += a[i - 1];
    }
}

/// Buckets hold a vertex's half-edges, about six: `sort_unstable`'s set-up cost
/// more than the sorting.
fn insertion_sort(b: &mut [u64]) {
    for i in 1..b.len() {
        let x = b[i];
        let mut j = i;
        while j > 0 && b[j - 1] > x {
            b[j] = b[j - 1];
            j -= 1;
        }
        b[j] = x;
    }
}

/// Zeroes `v` at length `len`, keeping its allocation.
fn reset<T: Copy + Default>(v: &mut Vec<T>, len: usize) {
    v.clear();
    v.resize(len, T::default());
}

/// Vertices per parallel block when building.
const BLOCK: usize = 4096;

/// Splits `data`, laid out per vertex by `offsets` (`offsets[v]..offsets[v + 1]`,
/// starting at `offsets[0]`), into blocks of [`BLOCK`] vertices, each with its
/// vertex range: disjoint `&mut` pieces that rayon can fill in parallel without
/// atomics.
fn split_by_vertex<'a, T>(
    mut data: &'a mut [T],
    offsets: &[u32],
) -> Vec<(std::ops::Range<usize>, &'a mut [T])> {
    let n = offsets.len() - 1;
    let mut out = Vec::with_capacity(n / BLOCK + 1);
    let mut first = 0;
    while first < n {
        let last = (first + BLOCK).min(n);
        let (piece, rest) = data.split_at_mut((offsets[last] - offsets[first]) as usize);
        out.push((first..last, piece));
        data = rest;
        first = last;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Edges and their packed faces by a plain global sort of the half-edges.
    fn reference(triangles: &[[u32; 3]]) -> (Vec<[u32; 2]>, Vec<Vec<u32>>) {
        let mut half = vec![];
        for (f, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (lo, hi, rev) = if a < b { (a, b, 0) } else { (b, a, 1) };
                half.push(([lo, hi], (f as u32) << 1 | rev));
            }
        }
        half.sort();
        let mut edges: Vec<[u32; 2]> = vec![];
        let mut faces: Vec<Vec<u32>> = vec![];
        for (e, f) in half {
            if edges.last() != Some(&e) {
                edges.push(e);
                faces.push(vec![]);
            }
            faces.last_mut().unwrap().push(f);
        }
        (edges, faces)
    }

    #[test]
    fn bucketed_build_matches_a_global_sort() {
        let mut s = crate::shapes::icosphere(5);
        let mut comp = vec![0u32; s.positions.len()];
        crate::geometry::reorder_for_locality(&mut s.positions, &mut s.triangles, &mut [&mut comp]);
        // Plus a non-manifold fin and an open flap on fresh vertices, so some
        // buckets are irregular and the build spans several blocks.
        let n = s.positions.len() as u32;
        let mut tris = s.triangles.clone();
        let [a, b, _] = tris[100];
        tris.extend([[a, b, n], [n, n + 1, n + 2], [n + 2, n + 1, n + 3]]);
        let g = EdgeGraph::new(n as usize + 4, &tris);
        let (edges, faces) = reference(&tris);
        assert!(g.num_vertices > 2 * BLOCK);
        assert_eq!(g.edges, edges);
        for (e, f) in faces.iter().enumerate() {
            assert_eq!(g.faces_packed(e), &f[..]);
        }
        assert!(g.pairs().is_none());
        // The first vertices, some at block seams, the fin and the flap.
        let seams = (1..3).flat_map(|b| b * BLOCK - 2..b * BLOCK + 2);
        for v in (0..50)
            .chain(seams)
            .chain(g.num_vertices - 8..g.num_vertices)
        {
            let mut want: Vec<(usize, bool, usize)> = edges
                .iter()
                .enumerate()
                .filter(|(_, e)| e.contains(&(v as u32)))
                .map(|(i, e)| {
                    let second = e[1] as usize == v;
                    (i, second, e[if second { 0 } else { 1 }] as usize)
                })
                .collect();
            want.sort();
            let got: Vec<_> = g.vertex_edges_with_others(v).collect();
            assert_eq!(got, want, "vertex {v}");
        }
    }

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
        let degree: usize = (0..g.num_vertices).map(|v| g.vertex_edges(v).len()).sum();
        assert_eq!(degree, 2 * g.edges.len());
        let pairs = g.pairs().expect("a closed manifold has two faces per edge");
        for (e, p) in pairs.iter().enumerate() {
            assert_eq!(&p[2..], g.faces_packed(e));
            assert_eq!(&p[..2], &g.edges[e]);
        }
        for v in 0..g.num_vertices {
            for (e, second, other) in g.vertex_edges_with_others(v) {
                let [i, j] = g.edges[e];
                assert_eq!(
                    (i as usize, j as usize),
                    if second { (other, v) } else { (v, other) }
                );
            }
        }
    }

    #[test]
    fn open_fan_has_boundary_edges_with_one_face() {
        // Four triangles around vertex 0, one gap: an open fan (a disc with a notch).
        let tris = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]];
        let g = EdgeGraph::new(6, &tris);
        // 5 spokes + 4 rim edges.
        assert_eq!(g.edges.len(), 9);
        let one: usize = (0..9).filter(|&e| g.faces(e).count() == 1).count();
        // Rim (4) and the two spokes at the gap (0-1, 0-5).
        assert_eq!(one, 6);
        assert!((0..9).all(|e| (1..=2).contains(&g.faces(e).count())));
        // A boundary edge's empty slot points at the extra zero face.
        let pairs = g.pairs().unwrap();
        let rim = g.edges.iter().position(|&e| e == [1, 2]).unwrap();
        assert_eq!(pairs[rim][3], 4 << 1);
        // Every vertex of a notched fan is on its boundary, the centre included.
        assert_eq!(g.boundary_vertices(), [0, 1, 2, 3, 4, 5]);
        // A closed surface has none.
        let tet = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        assert!(EdgeGraph::new(4, &tet).boundary_vertices().is_empty());
    }

    #[test]
    fn non_manifold_edge_keeps_all_faces_and_has_no_pairs() {
        // Three fins on edge 0-1.
        let tris = [[0, 1, 2], [1, 0, 3], [0, 1, 4]];
        let g = EdgeGraph::new(5, &tris);
        let e01 = g.edges.iter().position(|&e| e == [0, 1]).unwrap();
        let f: Vec<_> = g.faces(e01).collect();
        assert_eq!(f, vec![(0, false), (1, true), (2, false)]);
        assert!(g.pairs().is_none());
    }
}
