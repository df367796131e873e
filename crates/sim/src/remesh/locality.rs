//! Compaction in locality order between remeshing phases.
//!
//! Splits append their vertices, edges and faces at the end of the arrays, so
//! after the first split round on a large mesh (about a fifth of the edges) a
//! vertex's new neighbours, halfedges and faces lie megabytes apart and the
//! gathers of collapsing, flipping and smoothing miss the cache: the cost per
//! triangle was 3.6× higher at 500k triangles than at 5k. Renumbering after such
//! a round (vertices along a Morton curve, edges and faces in the order their
//! lowest vertex reaches them) costs one linear pass plus a sort of the vertex
//! keys and keeps neighbours close in memory whatever the mesh size.

use crate::geometry::morton_order;
use crate::mesh::{HalfedgeMesh, INVALID};
use crate::renumber::Renumbering;

/// Squeezes out dead elements like [`HalfedgeMesh::compact`], but numbers
/// vertices by component, then along the Morton curve of their positions; edges
/// and faces follow in the order a walk over the new vertex order first meets
/// them. Each edge keeps its halfedge orientation. Returns the vertex
/// renumbering.
pub(super) fn compact_for_locality(mesh: &mut HalfedgeMesh) -> Renumbering {
    let live: Vec<u32> = mesh.vertices().map(|v| v.0).collect();
    let pos: Vec<_> = live.iter().map(|&v| mesh.positions[v as usize]).collect();
    let rank = morton_order(&pos);
    let mut v_new_to_old = vec![0u32; live.len()];
    for (&old, &r) in live.iter().zip(&rank) {
        v_new_to_old[r as usize] = old;
    }
    drop(pos);
    if mesh.n_components > 1 {
        // Stable: Morton order within each component.
        v_new_to_old.sort_by_key(|&v| mesh.vertex_component[v as usize]);
    }

    // Edges and faces in order of first visit around the vertices in new order.
    let mut e_old_to_new = vec![INVALID; mesh.edge_capacity()];
    let mut f_old_to_new = vec![INVALID; mesh.face_he.len()];
    let (mut n_edges, mut n_faces) = (0u32, 0u32);
    for &v in &v_new_to_old {
        let start = mesh.vertex_he[v as usize];
        let mut g = start;
        loop {
            let e = g.edge().idx();
            if e_old_to_new[e] == INVALID {
                e_old_to_new[e] = n_edges;
                n_edges += 1;
            }
            let f = mesh.he_face[g.idx()];
            if f.is_valid() && f_old_to_new[f.idx()] == INVALID {
                f_old_to_new[f.idx()] = n_faces;
                n_faces += 1;
            }
            g = mesh.he_next[g.twin().idx()];
            if g == start {
                break;
            }
        }
    }
    debug_assert_eq!(n_edges as usize, mesh.live_edges);
    debug_assert_eq!(n_faces as usize, mesh.live_faces);

    let vertices = Renumbering::from_new_to_old(v_new_to_old, mesh.vertex_he.len());
    let edges = Renumbering::from_old_to_new(e_old_to_new);
    let faces = Renumbering::from_old_to_new(f_old_to_new);
    mesh.renumber(&vertices, &edges, &faces);
    vertices
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{BuildOptions, HalfedgeId, VertexId};
    use crate::shapes::{cube, icosphere};
    use crate::TriangleSoup;
    use glam::DVec3;

    /// Each face as its three positions rotated to start at the smallest, so two
    /// meshes compare equal exactly when they have the same oriented triangles.
    fn face_set(m: &HalfedgeMesh) -> Vec<[[u64; 3]; 3]> {
        let mut v: Vec<[[u64; 3]; 3]> = m
            .faces()
            .map(|f| {
                let mut t = m
                    .face_vertices(f)
                    .map(|v| m.position(v).to_array().map(f64::to_bits));
                let k = (0..3).min_by_key(|&k| t[k]).unwrap();
                t.rotate_left(k);
                t
            })
            .collect();
        v.sort_unstable();
        v
    }

    #[test]
    fn keeps_the_surface_and_makes_ids_dense() {
        // Two components, holes from collapses and appended split elements.
        let mut soup = icosphere(3);
        let other = cube(6);
        let base = soup.positions.len() as u32;
        soup.positions.extend(
            other
                .positions
                .iter()
                .map(|&p| p + DVec3::new(5.0, 0.0, 0.0)),
        );
        soup.triangles
            .extend(other.triangles.iter().map(|t| t.map(|v| v + base)));
        let soup = TriangleSoup::new(soup.positions, soup.triangles);
        let mut mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
            .unwrap()
            .mesh;
        for e in (0..mesh.edge_capacity() as u32).step_by(7) {
            mesh.split_edge(crate::mesh::EdgeId(e));
        }
        let mut collapsed = 0;
        for h in (0..mesh.he_tail.len() as u32).step_by(13) {
            let h = HalfedgeId(h);
            if mesh.he_tail[h.idx()].is_valid() && mesh.can_collapse(h) {
                let p = mesh.position(mesh.head(h));
                mesh.collapse_edge(h, p);
                collapsed += 1;
            }
        }
        assert!(collapsed > 10 && !mesh.is_compact());
        mesh.validate().unwrap();
        let before = face_set(&mesh);
        let old = mesh.clone();
        let counts = (mesh.n_vertices(), mesh.n_edges(), mesh.n_faces());

        let map = compact_for_locality(&mut mesh);
        mesh.validate().unwrap();
        assert!(mesh.is_compact());
        assert_eq!(counts, (mesh.n_vertices(), mesh.n_edges(), mesh.n_faces()));
        assert_eq!(before, face_set(&mesh));
        for v in old.vertices() {
            let n = VertexId(map.old_to_new()[v.idx()]);
            assert_eq!(old.position(v), mesh.position(n));
            assert_eq!(old.component(v), mesh.component(n));
        }
        assert!((0..old.vertex_capacity())
            .filter(|&i| !old.vertex_is_live(VertexId(i as u32)))
            .all(|i| map.new_id(i as u32).is_none()));
        // Components are contiguous id ranges.
        let comp: Vec<u32> = mesh.vertices().map(|v| mesh.component(v)).collect();
        assert!(comp.windows(2).all(|w| w[0] <= w[1]));
        let fcomp: Vec<u32> = mesh
            .faces()
            .map(|f| mesh.component(mesh.face_vertices(f)[0]))
            .collect();
        assert!(fcomp.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn neighbours_end_up_close_in_memory() {
        // A cube grid with shuffled vertex ids (kept by `from_compact`): hardly any
        // edge joins vertices whose positions share a few cache lines until it is
        // renumbered.
        let soup = cube(40);
        let n = soup.positions.len() as u64;
        let shuffle = |v: u32| ((v as u64 * 7919) % n) as u32;
        let mut pos = soup.positions.clone();
        for (i, &p) in soup.positions.iter().enumerate() {
            pos[shuffle(i as u32) as usize] = p;
        }
        let tris: Vec<[u32; 3]> = soup.triangles.iter().map(|t| t.map(shuffle)).collect();
        let comp = vec![0; pos.len()];
        let mut mesh = HalfedgeMesh::from_compact(&pos, &tris, &comp).unwrap();
        // Fraction of edges whose ends are within 32 ids (32 × 24 B of positions).
        let near = |m: &HalfedgeMesh| {
            let k = m
                .edges()
                .filter(|&e| {
                    let [a, b] = m.edge_vertices(e);
                    a.0.abs_diff(b.0) < 32
                })
                .count();
            k as f64 / m.n_edges() as f64
        };
        // Edges and faces follow their lowest vertex (ids scaled by the counts). The
        // window is wider: an id range of vertices owns its perimeter's edges too.
        let face_near = |m: &HalfedgeMesh| {
            let nv = m.n_vertices() as f64;
            let (es, fs) = (nv / m.n_edges() as f64, nv / m.n_faces() as f64);
            let close = |id: u32, scale: f64, v: u32| (id as f64 * scale - v as f64).abs() < 256.0;
            let e = m
                .edges()
                .filter(|&e| close(e.0, es, m.edge_vertices(e).iter().min().unwrap().0))
                .count();
            let f = m
                .faces()
                .filter(|&f| close(f.0, fs, m.face_vertices(f).iter().min().unwrap().0))
                .count();
            (e as f64 / m.n_edges() as f64).min(f as f64 / m.n_faces() as f64)
        };
        let before = (near(&mesh), face_near(&mesh));
        compact_for_locality(&mut mesh);
        mesh.validate().unwrap();
        let after = (near(&mesh), face_near(&mesh));
        assert!(before.0 < 0.05 && after.0 > 0.5, "{before:?} -> {after:?}");
        assert!(before.1 < 0.1 && after.1 > 0.9, "{before:?} -> {after:?}");
    }

    /// `cube(n)` on the unit sphere with a deterministic jitter (the bench's mesh).
    fn jittered_sphere(n: u32) -> HalfedgeMesh {
        let mut s = cube(n);
        let h = 0.6 / n as f64;
        for (i, p) in s.positions.iter_mut().enumerate() {
            let r = |k: u64| ((i as u64 * 2654435761 + k * 40503) % 1000) as f64 / 1000.0 - 0.5;
            *p = (p.normalize() + DVec3::new(r(1), r(2), r(3)) * h).normalize();
        }
        HalfedgeMesh::from_soup(&s, &BuildOptions::closed())
            .unwrap()
            .mesh
    }

    #[test]
    fn large_remesh_renumbers_and_carries_attributes() {
        use crate::remesh::{remesh, Channel, RemeshParams, TransferRule, VertexAttributes};
        // Above the locality threshold, and splitting a fifth of its edges on the
        // first iteration. Without smoothing every new value is a blend at the
        // new position, so a channel linear in position must still equal that
        // function after the renumberings if they permuted the values correctly.
        let mut mesh = jittered_sphere(60);
        assert!(mesh.n_vertices() >= super::super::LOCALITY_MIN_VERTICES);
        let f = |p: DVec3| p.x + 2.0 * p.y - 3.0 * p.z + 4.0;
        let mut fs: Vec<f64> = mesh.positions.iter().map(|&p| f(p)).collect();
        let mut ps = mesh.positions.clone();
        let mut attrs = VertexAttributes::new()
            .with(Channel::new("f", &mut fs, TransferRule::Linear))
            .with(Channel::new("p", &mut ps, TransferRule::Linear));
        let params = RemeshParams {
            smoothing_passes: 0,
            ..RemeshParams::default()
        };
        let report = remesh(&mut mesh, &mut attrs, &params).unwrap();
        mesh.validate().unwrap();
        assert!(report.splits * 8 > mesh.n_vertices(), "{report:?}");
        assert!(mesh.is_compact());
        assert_eq!(mesh.euler_characteristic(), 2);
        attrs.check_len(mesh.n_vertices()).unwrap();
        drop(attrs);
        for v in mesh.vertices() {
            let p = mesh.position(v);
            assert!((fs[v.idx()] - f(p)).abs() < 1e-12, "vertex {v}");
            assert!(ps[v.idx()].distance(p) < 1e-12, "vertex {v}");
        }
        // The split vertices were not left at the end of the arrays.
        let near = mesh
            .edges()
            .filter(|&e| {
                let [a, b] = mesh.edge_vertices(e);
                a.0.abs_diff(b.0) < 32
            })
            .count();
        assert!(
            near * 4 > mesh.n_edges() * 3,
            "{near} of {}",
            mesh.n_edges()
        );
    }

    #[test]
    fn renumbering_between_phases_permutes_sizes_and_attributes() {
        use crate::remesh::{Channel, RemeshParams, TransferRule, VertexAttributes};
        // Split a fifth of the edges so the vertices appended by splits are
        // renumbered, then check that per-vertex sizes and attributes (here a
        // function of the position) still sit on their vertices.
        let mut mesh = jittered_sphere(60);
        for e in (0..mesh.edge_capacity() as u32).step_by(5) {
            mesh.split_edge(crate::mesh::EdgeId(e));
        }
        let f = |p: DVec3| p.x - 2.0 * p.y + 0.5 * p.z;
        let values: Vec<f64> = mesh.positions.iter().map(|&p| f(p)).collect();
        let mut fs = values.clone();
        let mut attrs =
            VertexAttributes::new().with(Channel::new("f", &mut fs, TransferRule::Linear));
        let params = RemeshParams::default();
        let mut r = super::super::Remesher {
            mesh: &mut mesh,
            attrs: &mut attrs,
            params: &params,
            cos_max: 0.0,
            size: values.iter().map(|&x| 3.0 * x).collect(),
            target: 1.0,
            need_mass: false,
            scratch: Vec::new(),
            renumbered_at: 0,
            locality: true,
            vertex_sums: Default::default(),
        };
        let splits = r.mesh.n_vertices() / 5;
        r.renumber_if_split(splits);
        assert_eq!(r.renumbered_at, splits);
        let size = std::mem::take(&mut r.size);
        drop(attrs);
        mesh.validate().unwrap();
        assert!(mesh.is_compact());
        assert_eq!(
            (size.len(), fs.len()),
            (mesh.n_vertices(), mesh.n_vertices())
        );
        for v in mesh.vertices() {
            let want = f(mesh.position(v));
            assert_eq!(fs[v.idx()], want, "vertex {v}");
            assert_eq!(size[v.idx()], 3.0 * want, "vertex {v}");
        }
    }
}
