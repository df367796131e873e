//! The Plateau borders as curves: the border edges (three or more faces) chained
//! through border vertices, from corner to corner or round a closed loop (the single
//! border circle of a double bubble). What renderers draw as liquid threads and what a
//! border's liquid will be carried along.

use super::mesh::{FoamMesh, VertexKind};
use crate::mesh::{EdgeId, VertexId};

/// One Plateau border: its vertices in order. A closed loop does not repeat its first
/// vertex; an open curve runs between two vertices where borders meet (corners).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BorderCurve {
    pub vertices: Vec<u32>,
    pub closed: bool,
}

/// Every border curve of `mesh`, each border edge in exactly one curve. A curve only
/// passes through [`VertexKind::Border`] vertices; corners and the ends of irregular
/// (4-face) edges end it. Deterministic: curves start from the lowest vertex ids.
pub fn border_curves(mesh: &FoamMesh) -> Vec<BorderCurve> {
    let kinds = mesh.vertex_kinds();
    let mut used = vec![false; mesh.n_edges()];
    let border_edges = |v: VertexId| -> Vec<EdgeId> {
        mesh.vertex_edges(v)
            .into_iter()
            .filter(|&e| mesh.is_border(e))
            .collect()
    };
    let other = |e: EdgeId, v: VertexId| {
        let [a, b] = mesh.edge_vertices(e);
        if a == v {
            b
        } else {
            a
        }
    };
    // Follows the border from `start` along `first` until a vertex that is not a
    // plain border vertex, or back at `start`.
    let walk = |start: VertexId, first: EdgeId, used: &mut [bool]| -> BorderCurve {
        let mut vertices = vec![start.0];
        let (mut v, mut e) = (start, first);
        loop {
            used[e.idx()] = true;
            let next = other(e, v);
            if next == start {
                return BorderCurve {
                    vertices,
                    closed: true,
                };
            }
            vertices.push(next.0);
            if kinds[next.idx()] != VertexKind::Border {
                return BorderCurve {
                    vertices,
                    closed: false,
                };
            }
            match border_edges(next).into_iter().find(|&f| !used[f.idx()]) {
                Some(f) => (v, e) = (next, f),
                None => {
                    return BorderCurve {
                        vertices,
                        closed: false,
                    }
                }
            }
        }
    };
    let mut curves = Vec::new();
    // Open curves first, from their ends; what is left are closed loops.
    for v in mesh.vertices() {
        if kinds[v.idx()] == VertexKind::Border {
            continue;
        }
        for e in border_edges(v) {
            if !used[e.idx()] {
                curves.push(walk(v, e, &mut used));
            }
        }
    }
    for v in mesh.vertices() {
        for e in border_edges(v) {
            if !used[e.idx()] {
                curves.push(walk(v, e, &mut used));
            }
        }
    }
    curves
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foam::LabelledSoup;
    use crate::io::load_labelled_obj;

    #[test]
    fn hgf_sample_borders_run_between_its_corners_and_cover_every_border_edge() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/foams/hgf/6bubbles.obj");
        let foam: LabelledSoup = load_labelled_obj(&path).unwrap();
        let mesh = FoamMesh::new(&foam).unwrap();
        let curves = border_curves(&mesh);
        let edges: usize = curves
            .iter()
            .map(|c| c.vertices.len() - usize::from(!c.closed))
            .sum();
        let border = mesh.edges().filter(|&e| mesh.is_border(e)).count();
        assert_eq!(edges, border);
        let kinds = mesh.vertex_kinds();
        for c in &curves {
            let inner = if c.closed {
                &c.vertices[..]
            } else {
                assert!(c.vertices.len() >= 2);
                assert_ne!(kinds[c.vertices[0] as usize], VertexKind::Border);
                assert_ne!(
                    kinds[*c.vertices.last().unwrap() as usize],
                    VertexKind::Border
                );
                &c.vertices[1..c.vertices.len() - 1]
            };
            for &v in inner {
                assert_eq!(kinds[v as usize], VertexKind::Border);
            }
        }
        // The remesher's tests count the same 16 curves (by union-find over border
        // vertices); one is a loop through no corner, where a bubble sits on another.
        assert_eq!(curves.len(), 16);
        assert_eq!(curves.iter().filter(|c| c.closed).count(), 1);
    }

    #[test]
    fn a_ring_of_fins_is_one_closed_border() {
        // Three fins (strips from a square ring to a displaced copy of it): every ring
        // edge has three faces and no ring vertex is a corner.
        use glam::DVec3;
        let ring = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        let mut positions = ring.to_vec();
        let (mut triangles, mut labels) = (Vec::new(), Vec::new());
        for (region, offset) in [(1, DVec3::Z), (2, -DVec3::Z), (3, DVec3::splat(0.5))] {
            let base = positions.len() as u32;
            positions.extend(ring.iter().map(|&p| p + offset));
            for i in 0..4u32 {
                let j = (i + 1) % 4;
                triangles.push([i, j, base + i]);
                triangles.push([j, base + j, base + i]);
                labels.extend([[region, 0]; 2]);
            }
        }
        let foam = LabelledSoup {
            soup: crate::TriangleSoup::new(positions, triangles),
            labels,
            regions: 4,
        };
        let mesh = FoamMesh::new(&foam).unwrap();
        let curves = border_curves(&mesh);
        assert_eq!(curves.len(), 1, "{curves:?}");
        assert!(curves[0].closed);
        let mut v = curves[0].vertices.clone();
        v.sort();
        assert_eq!(v, vec![0, 1, 2, 3]);
    }
}
