use super::*;
use crate::shapes::{cube, icosphere};

fn build(soup: &TriangleSoup) -> BuiltMesh {
    HalfedgeMesh::from_soup(soup, &BuildOptions::default()).expect("builds")
}

fn err(soup: &TriangleSoup, opts: &BuildOptions) -> String {
    HalfedgeMesh::from_soup(soup, opts)
        .expect_err("must be rejected")
        .to_string()
}

/// Every triangle gets its own three vertices, like a glTF with split normals.
fn split_vertices(s: &TriangleSoup) -> TriangleSoup {
    let mut out = TriangleSoup::default();
    for t in &s.triangles {
        let base = out.positions.len() as u32;
        for &i in t {
            out.positions.push(s.positions[i as usize]);
        }
        out.triangles.push([base, base + 1, base + 2]);
    }
    out
}

fn mobius(n: u32) -> TriangleSoup {
    let mut s = TriangleSoup::default();
    for i in 0..n {
        let u = i as f64 / n as f64 * std::f64::consts::TAU;
        for w in [-0.3, 0.3] {
            let r = 1.0 + w * (u / 2.0).cos();
            s.positions
                .push(DVec3::new(r * u.cos(), r * u.sin(), w * (u / 2.0).sin()));
        }
    }
    for i in 0..n {
        let (a, b) = (2 * i, 2 * i + 1);
        // The last strip joins with a half twist: the top meets the bottom.
        let (c, d) = if i + 1 == n {
            (1, 0)
        } else {
            (2 * i + 2, 2 * i + 3)
        };
        s.triangles.push([a, c, b]);
        s.triangles.push([b, c, d]);
    }
    s
}

#[test]
fn icosphere_and_cube_invariants() {
    for soup in [icosphere(0), icosphere(3), cube(1), cube(4)] {
        let b = build(&soup);
        b.mesh.validate().unwrap();
        assert_eq!(b.mesh.n_vertices(), soup.positions.len());
        assert_eq!(b.mesh.n_faces(), soup.triangles.len());
        assert_eq!(b.mesh.euler_characteristic(), 2);
        assert_eq!(b.report.components.len(), 1);
        assert!(b.report.components[0].closed);
        assert_eq!(b.report.faces_reoriented, 0);
        assert!(!b.report.components[0].flipped);
        assert!(b.mesh.boundary_loops().is_empty());
        for v in b.mesh.vertices() {
            assert!(!b.mesh.is_boundary_vertex(v));
            assert_eq!(b.mesh.neighbors(v).count(), b.mesh.vertex_faces(v).count());
        }
    }
    let b = build(&icosphere(0));
    assert!(b.mesh.vertices().all(|v| b.mesh.valence(v) == 5));
    let vol = b.mesh.signed_volume(0);
    assert!(vol > 0.0 && vol < 4.0 / 3.0 * std::f64::consts::PI);
}

#[test]
fn welds_split_cube() {
    let soup = split_vertices(&cube(2));
    assert_eq!(soup.positions.len(), 3 * 48);
    let b = build(&soup);
    b.mesh.validate().unwrap();
    assert_eq!(b.mesh.n_vertices(), 26);
    assert_eq!(b.report.welded_vertices, 3 * 48 - 26);
    assert_eq!(b.mesh.euler_characteristic(), 2);
    assert!(b.report.components[0].closed);
    assert!((b.mesh.signed_volume(0) - 8.0).abs() < 1e-9);
    // Without welding it is 48 separate open triangles.
    let opts = BuildOptions {
        weld: false,
        ..Default::default()
    };
    let loose = HalfedgeMesh::from_soup(&soup, &opts).unwrap();
    assert_eq!(loose.report.components.len(), 48);
    // Jitter below the tolerance still welds; above it does not.
    let mut jittered = soup.clone();
    for (i, p) in jittered.positions.iter_mut().enumerate() {
        p.x += (i % 3) as f64 * 1e-8;
    }
    assert_eq!(build(&jittered).mesh.n_vertices(), 26);
    let mut far = soup;
    far.positions[0].x += 1e-3;
    assert_eq!(build(&far).mesh.n_vertices(), 27);
}

#[test]
fn weld_carries_attributes() {
    let soup = split_vertices(&cube(1));
    let n = soup.positions.len();
    let b = build(&soup);
    let mut ids: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let mut one = vec![1.0; n];
    let mut ids_first = ids.clone();
    let mut one_first = one.clone();
    let mut attrs = VertexAttributes::new()
        .with(Channel::new("i", &mut ids, TransferRule::Linear))
        .with(Channel::new("one", &mut one, TransferRule::Linear));
    let mut first = VertexAttributes::new()
        .with(Channel::new("i", &mut ids_first, TransferRule::Linear))
        .with(Channel::new("one", &mut one_first, TransferRule::Linear));
    attrs.weld(&b.vertex_map, b.mesh.n_vertices(), WeldMode::Average);
    first.weld(&b.vertex_map, b.mesh.n_vertices(), WeldMode::First);
    attrs.check_len(b.mesh.n_vertices()).unwrap();
    drop((attrs, first));
    assert!(one.iter().all(|&x| (x - 1.0).abs() < 1e-12));
    for v in 0..b.mesh.n_vertices() {
        let inputs: Vec<usize> = (0..n).filter(|&i| b.vertex_map[i] == v as u32).collect();
        let mean = inputs.iter().sum::<usize>() as f64 / inputs.len() as f64;
        assert!((ids[v] - mean).abs() < 1e-12);
        assert_eq!(ids_first[v], inputs[0] as f64);
    }
}

#[test]
fn flipped_face_is_reoriented() {
    let mut soup = icosphere(2);
    soup.triangles[17].swap(1, 2);
    soup.triangles[101].swap(0, 1);
    let b = build(&soup);
    b.mesh.validate().unwrap();
    assert_eq!(b.report.faces_reoriented, 2);
    assert!(!b.report.components[0].flipped);
    // Orientation agrees with the untouched sphere: outward normals.
    for f in b.mesh.faces() {
        let [p, q, r] = b.mesh.face_vertices(f).map(|v| b.mesh.position(v));
        assert!(b.mesh.face_area_vector(f).dot(p + q + r) > 0.0);
    }
}

#[test]
fn inside_out_sphere_is_flipped_outward() {
    let mut soup = icosphere(2);
    for t in &mut soup.triangles {
        t.swap(0, 1);
    }
    let b = build(&soup);
    b.mesh.validate().unwrap();
    assert!(b.report.components[0].flipped);
    assert!(b.report.components[0].signed_volume > 0.0);
    assert!(b.mesh.signed_volume(0) > 4.0);
    let (compact, _) = b.mesh.to_compact();
    let [a, bb, c] = compact.triangles[0].map(|i| compact.positions[i as usize]);
    assert!((bb - a).cross(c - a).dot(a + bb + c) > 0.0);
    // Kept inside-out when asked not to orient.
    let opts = BuildOptions {
        orient_outward: false,
        ..Default::default()
    };
    assert!(
        HalfedgeMesh::from_soup(&soup, &opts)
            .unwrap()
            .mesh
            .signed_volume(0)
            < 0.0
    );
}

#[test]
fn mobius_strip_is_rejected() {
    let e = err(&mobius(12), &BuildOptions::default());
    assert!(e.contains("not orientable"), "{e}");
    // The same strip without the twist (an annulus) is fine.
    let mut annulus = mobius(12);
    let n = annulus.triangles.len();
    annulus.triangles[n - 2] = [22, 0, 23];
    annulus.triangles[n - 1] = [23, 0, 1];
    let b = build(&annulus);
    b.mesh.validate().unwrap();
    assert_eq!(b.mesh.boundary_loops().len(), 2);
    assert_eq!(b.mesh.euler_characteristic(), 0);
}

#[test]
fn bowtie_vertex_is_rejected() {
    // Two triangles touching at vertex 0 only.
    let p = |x: f64, y: f64| DVec3::new(x, y, 0.0);
    let soup = TriangleSoup::new(
        vec![
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(1.0, 1.0),
            p(-1.0, 0.0),
            p(-1.0, -1.0),
        ],
        vec![[0, 1, 2], [0, 3, 4]],
    );
    let e = err(&soup, &BuildOptions::default());
    assert_eq!(
        e,
        "non-manifold vertex 0 (2 separate fans of faces meet there)"
    );
    // Two closed tetrahedra sharing a vertex (no boundary at all).
    let mut two = TriangleSoup::new(
        vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::X,
            -DVec3::Y,
            -DVec3::Z,
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    );
    two.triangles
        .extend([[0, 5, 4], [0, 4, 6], [0, 6, 5], [4, 5, 6]]);
    let e = err(&two, &BuildOptions::default());
    assert!(e.starts_with("non-manifold vertex 0"), "{e}");
}

#[test]
fn three_face_edge_is_rejected() {
    let mut soup = icosphere(1);
    let n = soup.positions.len() as u32;
    let [a, b, _] = soup.triangles[3];
    soup.positions.push(DVec3::new(3.0, 0.0, 0.0));
    soup.triangles.push([a, b, n]);
    let e = err(&soup, &BuildOptions::default());
    assert_eq!(
        e,
        format!(
            "non-manifold edge between vertices {} and {} (3 faces)",
            a.min(b),
            a.max(b)
        )
    );
}

#[test]
fn two_spheres_are_two_components() {
    let mut soup = icosphere(1);
    let mut other = icosphere(2);
    other.transform(0.5, DVec3::new(4.0, 0.0, 0.0));
    soup.append(&other);
    let b = build(&soup);
    b.mesh.validate().unwrap();
    assert_eq!(b.mesh.n_components(), 2);
    let c = &b.report.components;
    assert_eq!(c.len(), 2);
    assert!(c.iter().all(|c| c.closed && c.boundary_edges == 0));
    assert_eq!(c[0].vertices, 0..42);
    assert_eq!(c[1].vertices, 42..42 + 162);
    assert_eq!(c[1].faces, 80..80 + 320);
    assert_eq!(b.mesh.euler_characteristic(), 4);
    assert!((b.mesh.signed_volume(1) / b.mesh.signed_volume(0) - 0.125 * 1.05).abs() < 0.1);
    let (compact, comp) = b.mesh.to_compact();
    assert_eq!(compact.positions.len(), 204);
    assert!(comp.windows(2).all(|w| w[0] <= w[1]));
    let back = HalfedgeMesh::from_compact(&compact.positions, &compact.triangles, &comp).unwrap();
    back.validate().unwrap();
    assert_eq!(back.n_components(), 2);
}

#[test]
fn open_mesh_reports_boundary_and_require_closed_rejects_it() {
    let mut soup = icosphere(2);
    soup.triangles.remove(7);
    soup.triangles.remove(30);
    let b = build(&soup);
    b.mesh.validate().unwrap();
    let info = &b.report.components[0];
    assert!(!info.closed);
    assert_eq!(info.boundary_edges, 6);
    assert_eq!(b.mesh.boundary_loops().len(), 2);
    assert_eq!(b.mesh.euler_characteristic(), 0);
    let e = err(&soup, &BuildOptions::closed());
    assert_eq!(e, "mesh is not closed: component 0 has 6 boundary edges");
}

#[test]
fn degenerate_and_duplicate_triangles_are_dropped() {
    let mut soup = icosphere(1);
    let t = soup.triangles[0];
    soup.triangles.push(t);
    soup.triangles.push([t[1], t[0], t[2]]);
    soup.triangles.push([t[0], t[0], t[1]]);
    // Zero-area sliver over three collinear new vertices.
    let n = soup.positions.len() as u32;
    soup.positions.extend([
        DVec3::new(5.0, 0.0, 0.0),
        DVec3::new(6.0, 0.0, 0.0),
        DVec3::new(7.0, 0.0, 0.0),
    ]);
    soup.triangles.push([n, n + 1, n + 2]);
    let b = build(&soup);
    b.mesh.validate().unwrap();
    assert_eq!(b.report.duplicates_removed, 2);
    assert_eq!(b.report.degenerate_removed, 2);
    assert_eq!(b.report.unused_vertices, 3);
    assert_eq!(b.mesh.n_faces(), 80);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let soup = TriangleSoup::new(vec![DVec3::ZERO; 2], vec![[0, 1, 2]]);
    assert!(err(&soup, &BuildOptions::default()).contains("only 2 vertices"));
    let soup = TriangleSoup::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::splat(f64::NAN)],
        vec![[0, 1, 2]],
    );
    assert!(err(&soup, &BuildOptions::default()).contains("non-finite"));
    assert_eq!(
        err(&TriangleSoup::default(), &BuildOptions::default()),
        "mesh has no usable triangles"
    );
}

#[test]
fn local_operations_keep_invariants() {
    let mut m = build(&icosphere(2)).mesh;
    let chi = m.euler_characteristic();
    let n_edges = m.edge_capacity() as u32;
    for e in (0..n_edges).step_by(3) {
        m.split_edge(EdgeId(e));
        m.validate().unwrap();
    }
    for e in (0..m.edge_capacity() as u32).step_by(5) {
        if m.edge_is_live(EdgeId(e)) && m.can_flip(EdgeId(e)) {
            m.flip_edge(EdgeId(e));
            m.validate().unwrap();
        }
    }
    let mut collapsed = 0;
    for e in (0..m.edge_capacity() as u32).step_by(2) {
        let h = EdgeId(e).halfedge();
        if m.edge_is_live(EdgeId(e)) && m.can_collapse(h) {
            let p = m.position(m.head(h));
            m.collapse_edge(h, p);
            m.validate().unwrap();
            collapsed += 1;
        }
    }
    assert!(collapsed > 50);
    assert_eq!(m.euler_characteristic(), chi);
    let map = m.compact();
    m.validate().unwrap();
    assert!(m.is_compact());
    assert_eq!(
        map.old_to_new().iter().filter(|&&x| x != INVALID).count(),
        m.n_vertices()
    );
}

#[test]
fn local_operations_on_open_mesh_keep_boundary() {
    let mut soup = icosphere(2);
    soup.triangles.remove(0);
    let mut m = build(&soup).mesh;
    let boundary_before = m.boundary_loops()[0].len();
    let boundary: Vec<EdgeId> = m.edges().filter(|&e| m.is_boundary_edge(e)).collect();
    for e in boundary {
        m.split_edge(e);
        m.validate().unwrap();
    }
    assert_eq!(m.boundary_loops()[0].len(), 2 * boundary_before);
    let mut n = 0;
    for e in 0..m.edge_capacity() as u32 {
        let e = EdgeId(e);
        if !m.edge_is_live(e) {
            continue;
        }
        for h in [e.halfedge(), e.halfedge().twin()] {
            if m.can_collapse(h) {
                let bd = m.is_boundary_vertex(m.tail(h));
                let p = m.position(m.head(h));
                m.collapse_edge(h, p);
                m.validate().unwrap();
                n += usize::from(bd);
                break;
            }
        }
    }
    assert!(n > 0, "some boundary edge collapsed");
    assert_eq!(m.boundary_loops().len(), 1);
    assert_eq!(m.euler_characteristic(), 1);
}
