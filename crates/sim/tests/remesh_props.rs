//! Property tests: remeshing irregular spheres and tori always yields a valid,
//! fold-free mesh of the same topology, and attributes follow their rules.

use bubble_sim::mesh::{BuildOptions, EdgeId, HalfedgeMesh};
use bubble_sim::remesh::{
    remesh, remesh_compact, Channel, MeshQuality, RemeshParams, TransferRule, VertexAttributes,
};
use bubble_sim::shapes::icosphere;
use bubble_sim::TriangleSoup;
use glam::DVec3;
use proptest::prelude::*;

fn torus(big_r: f64, r: f64, n: u32, m: u32) -> TriangleSoup {
    let mut s = TriangleSoup::default();
    for i in 0..n {
        let u = i as f64 / n as f64 * std::f64::consts::TAU;
        for j in 0..m {
            let v = j as f64 / m as f64 * std::f64::consts::TAU;
            let rr = big_r + r * v.cos();
            s.positions
                .push(DVec3::new(rr * u.cos(), rr * u.sin(), r * v.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % n) * m + (j % m);
    for i in 0..n {
        for j in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            s.triangles.push([a, b, c]);
            s.triangles.push([a, c, d]);
        }
    }
    s
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Jitters every vertex by up to `amount × local edge length` and randomly
/// collapses a fraction of edges, giving a badly shaped starting mesh.
fn roughen(mesh: &mut HalfedgeMesh, seed: u64, jitter: f64, decimate: f64) {
    let mut rng = Rng(seed);
    let l = mesh.mean_edge_length();
    for e in 0..mesh.edge_capacity() as u32 {
        let e = EdgeId(e);
        if !mesh.edge_is_live(e) || rng.next() > decimate {
            continue;
        }
        let h = e.halfedge();
        if !mesh.can_collapse(h) {
            continue;
        }
        // Keep the decimation itself fold-free so the input is a fair surface.
        let p = mesh.position(mesh.head(h));
        let a = mesh.tail(h);
        let ok = mesh.vertex_faces(a).all(|f| {
            let vs = mesh.face_vertices(f);
            if vs.contains(&mesh.head(h)) {
                return true;
            }
            let q = vs.map(|v| if v == a { p } else { mesh.position(v) });
            let n_new = (q[1] - q[0]).cross(q[2] - q[0]);
            n_new.dot(mesh.face_area_vector(f))
                > 0.3 * n_new.length() * mesh.face_area_vector(f).length()
        });
        if ok {
            mesh.collapse_edge(h, p);
        }
    }
    mesh.compact();
    for v in 0..mesh.vertex_capacity() as u32 {
        let v = bubble_sim::mesh::VertexId(v);
        let d = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * (jitter * l);
        let p = mesh.position(v);
        mesh.set_position(v, p + d);
    }
}

fn check_result(mesh: &HalfedgeMesh, chi: i64, components: u32) -> Result<(), TestCaseError> {
    mesh.validate()
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert!(mesh.is_compact());
    prop_assert_eq!(mesh.euler_characteristic(), chi);
    prop_assert_eq!(mesh.n_components(), components);
    prop_assert!(mesh.boundary_loops().is_empty(), "closed stays closed");
    let l = mesh.mean_edge_length();
    for f in mesh.faces() {
        let area = mesh.face_area(f);
        prop_assert!(
            area > 1e-8 * l * l,
            "degenerate triangle {} (area {})",
            f,
            area
        );
        let n = mesh.face_area_vector(f).normalize();
        for h in mesh.face_halfedges(f) {
            let g = mesh.face(h.twin());
            let m = mesh.face_area_vector(g).normalize();
            prop_assert!(n.dot(m) > -0.5, "fold between faces {} and {}", f, g);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn remeshed_spheres_and_tori_stay_valid(
        seed in any::<u64>(),
        is_torus in any::<bool>(),
        jitter in 0.0f64..0.15,
        decimate in 0.0f64..0.3,
        target_factor in 0.5f64..2.0,
        adaptive in any::<bool>(),
    ) {
        let soup = if is_torus { torus(1.0, 0.35, 28, 12) } else { icosphere(3) };
        let mut mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).unwrap().mesh;
        roughen(&mut mesh, seed, jitter, decimate);
        mesh.validate().unwrap();
        // Random decimation can itself fold the surface; such inputs are not fair.
        prop_assume!(min_dihedral_dot(&mesh) > 0.0);
        let chi = mesh.euler_characteristic();
        prop_assert_eq!(chi, if is_torus { 0 } else { 2 });
        let vol0 = mesh.signed_volume(0);
        // A tube of radius 0.35 cannot be drawn with edges much coarser than now.
        let target_factor = if is_torus { target_factor.min(1.4) } else { target_factor };
        let l = soup_mean_edge(&soup) * target_factor;
        let params = RemeshParams { target_edge: Some(l), adaptive, ..Default::default() };
        let mut attrs = VertexAttributes::new();
        let report = remesh(&mut mesh, &mut attrs, &params).unwrap();
        check_result(&mesh, chi, 1)?;
        prop_assert!(report.topology_changed || report.positions_changed);
        let vol1 = mesh.signed_volume(0);
        prop_assert!(vol1 > 0.0, "orientation kept");
        // Coarsening a thin tube to a few segments around must lose some volume
        // (inscribed polygons); anything gross would be a bug.
        let tol = if target_factor >= 1.0 { 0.3 } else if is_torus { 0.1 } else { 0.05 };
        prop_assert!((vol1 / vol0 - 1.0).abs() < tol, "volume {} -> {}", vol0, vol1);
    }
}

fn min_dihedral_dot(mesh: &HalfedgeMesh) -> f64 {
    let mut m: f64 = 1.0;
    for f in mesh.faces() {
        let n = mesh.face_area_vector(f).normalize();
        for h in mesh.face_halfedges(f) {
            m = m.min(n.dot(mesh.face_area_vector(mesh.face(h.twin())).normalize()));
        }
    }
    m
}

fn soup_mean_edge(s: &TriangleSoup) -> f64 {
    MeshQuality::measure(&s.positions, &s.triangles).edge_length_mean
}

#[test]
fn remeshing_improves_a_rough_sphere() {
    let mut mesh = HalfedgeMesh::from_soup(&icosphere(4), &BuildOptions::closed())
        .unwrap()
        .mesh;
    roughen(&mut mesh, 7, 0.5, 0.4);
    let (s0, _) = mesh.to_compact();
    let q0 = MeshQuality::measure(&s0.positions, &s0.triangles);
    let report = remesh(
        &mut mesh,
        &mut VertexAttributes::new(),
        &RemeshParams::default(),
    )
    .unwrap();
    let (s1, _) = mesh.to_compact();
    let q1 = MeshQuality::measure(&s1.positions, &s1.triangles);
    assert!(
        report.splits > 0 && report.collapses > 0 && report.flips > 0,
        "{report:?}"
    );
    assert!(
        q1.valence6_fraction > q0.valence6_fraction + 0.1,
        "{q0:?} -> {q1:?}"
    );
    assert!(
        q1.edge_length_cv < 0.7 * q0.edge_length_cv,
        "{q0:?} -> {q1:?}"
    );
    assert!(q1.min_angle_deg > q0.min_angle_deg, "{q0:?} -> {q1:?}");
    assert!(
        q1.valence6_fraction > 0.6 && q1.edge_length_cv < 0.2,
        "{q1:?}"
    );
    // Edge lengths end near the target.
    assert!(
        (q1.edge_length_mean / report.target_edge - 1.0).abs() < 0.15,
        "{q1:?} {report:?}"
    );
}

#[test]
fn target_edge_controls_resolution() {
    let soup = icosphere(3);
    let l0 = soup_mean_edge(&soup);
    for factor in [0.5, 2.0] {
        let mut mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
            .unwrap()
            .mesh;
        let params = RemeshParams {
            target_edge: Some(l0 * factor),
            ..Default::default()
        };
        remesh(&mut mesh, &mut VertexAttributes::new(), &params).unwrap();
        mesh.validate().unwrap();
        let ratio = mesh.mean_edge_length() / (l0 * factor);
        assert!(
            (ratio - 1.0).abs() < 0.2,
            "factor {factor}: mean/target {ratio}"
        );
        // Face count scales like 1/L².
        let expect = soup.triangles.len() as f64 / (factor * factor);
        let got = mesh.n_faces() as f64;
        assert!(
            got > 0.6 * expect && got < 1.6 * expect,
            "factor {factor}: {got} faces vs ~{expect}"
        );
    }
}

#[test]
fn compact_arrays_keep_components_and_transfer_attributes() {
    let mut soup = icosphere(3);
    let mut second = torus(1.0, 0.4, 30, 12);
    second.transform(1.0, DVec3::new(5.0, 0.0, 0.0));
    soup.append(&second);
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).unwrap();
    let (compact, mut component) = built.mesh.to_compact();
    let (mut positions, mut triangles) = (compact.positions, compact.triangles);
    let n = positions.len();
    // Velocity: constant per bubble; thickness: varies with height; "id": linear.
    let mut vel: Vec<DVec3> = component
        .iter()
        .map(|&c| {
            if c == 0 {
                DVec3::X
            } else {
                DVec3::new(0.0, 2.0, -1.0)
            }
        })
        .collect();
    let thick: Vec<f64> = positions.iter().map(|p| 500.0 + 100.0 * p.z).collect();
    let mut h = thick.clone();
    let mut x: Vec<f64> = positions.iter().map(|p| p.x).collect();
    let integral = |pos: &[DVec3], tris: &[[u32; 3]], comp: &[u32], h: &[f64], c: u32| -> f64 {
        tris.iter()
            .filter(|t| comp[t[0] as usize] == c)
            .map(|t| {
                let [a, b, d] = t.map(|i| pos[i as usize]);
                let area = 0.5 * (b - a).cross(d - a).length();
                area / 3.0 * t.iter().map(|&i| h[i as usize]).sum::<f64>()
            })
            .sum()
    };
    let before = [0, 1].map(|c| integral(&positions, &triangles, &component, &thick, c));
    let vol_before = volumes(&positions, &triangles, &component);
    let params = RemeshParams {
        target_edge: Some(0.08),
        ..Default::default()
    };
    let report = remesh_compact(
        &mut positions,
        &mut triangles,
        &mut component,
        &mut VertexAttributes::new()
            .with(Channel::new(
                "velocity",
                &mut vel,
                TransferRule::MassWeighted,
            ))
            .with(Channel::new("thickness", &mut h, TransferRule::Conserved))
            .with(Channel::new("x", &mut x, TransferRule::Linear)),
        &params,
    )
    .unwrap();
    assert!(report.topology_changed && report.positions_changed);
    assert!(positions.len() > n, "finer target adds vertices");
    assert_eq!(component.len(), positions.len());
    assert!(
        component.windows(2).all(|w| w[0] <= w[1]),
        "vertices ordered by component"
    );
    for t in &triangles {
        assert!(
            component[t[0] as usize] == component[t[1] as usize]
                && component[t[1] as usize] == component[t[2] as usize]
        );
    }
    let mesh = HalfedgeMesh::from_compact(&positions, &triangles, &component).unwrap();
    mesh.validate().unwrap();
    assert_eq!(mesh.euler_characteristic(), 2);
    let vol_after = volumes(&positions, &triangles, &component);
    for c in 0..2 {
        assert!(
            (vol_after[c] / vol_before[c] - 1.0).abs() < 0.02,
            "component {c} volume"
        );
    }
    for (name, len) in [
        ("velocity", vel.len()),
        ("thickness", h.len()),
        ("x", x.len()),
    ] {
        assert_eq!(len, positions.len(), "{name}");
    }
    for (v, &c) in vel.iter().zip(&component) {
        let want = if c == 0 {
            DVec3::X
        } else {
            DVec3::new(0.0, 2.0, -1.0)
        };
        assert!(
            v.distance(want) < 1e-12,
            "mass-weighted blend of equal velocities"
        );
    }
    for c in 0..2u32 {
        let after = integral(&positions, &triangles, &component, &h, c);
        assert!(
            (after / before[c as usize] - 1.0).abs() < 1e-9,
            "∫h dA conserved: {} vs {after}",
            before[c as usize]
        );
    }
    // The thickness field is still the smooth function of height it was.
    for (p, &t) in positions.iter().zip(h.iter()) {
        assert!(
            (t - (500.0 + 100.0 * p.z)).abs() < 10.0,
            "thickness {t} at {p}"
        );
    }
    for (p, &xv) in positions.iter().zip(x.iter()) {
        assert!(
            (xv - p.x).abs() < 0.1,
            "linear attribute {xv} at x = {}",
            p.x
        );
    }
}

fn volumes(pos: &[DVec3], tris: &[[u32; 3]], comp: &[u32]) -> [f64; 2] {
    let mut v = [0.0; 2];
    for t in tris {
        let [a, b, c] = t.map(|i| pos[i as usize]);
        v[comp[t[0] as usize] as usize] += a.dot(b.cross(c)) / 6.0;
    }
    v
}

#[test]
fn open_film_keeps_its_boundary() {
    let mut soup = icosphere(3);
    // Cut a cap off: drop the triangles above z = 0.6.
    soup.triangles
        .retain(|t| t.iter().map(|&i| soup.positions[i as usize].z).sum::<f64>() / 3.0 < 0.6);
    let mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::default())
        .unwrap()
        .mesh;
    let boundary_before: Vec<(DVec3, DVec3)> = mesh
        .boundary_loops()
        .concat()
        .iter()
        .map(|&h| (mesh.position(mesh.tail(h)), mesh.position(mesh.head(h))))
        .collect();
    let chi = mesh.euler_characteristic();
    for l in [0.5, 1.6] {
        let mut m = mesh.clone();
        let params = RemeshParams {
            target_edge: Some(m.mean_edge_length() * l),
            ..Default::default()
        };
        remesh(&mut m, &mut VertexAttributes::new(), &params).unwrap();
        m.validate().unwrap();
        assert_eq!(m.euler_characteristic(), chi);
        assert_eq!(m.boundary_loops().len(), 1);
        // Every boundary vertex lies on the original boundary polyline.
        for h in m.boundary_loops().concat() {
            let p = m.position(m.tail(h));
            let d = boundary_before
                .iter()
                .map(|&(a, b)| {
                    let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                    p.distance(a + t * (b - a))
                })
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-12, "boundary vertex moved off the wire by {d}");
        }
    }
    // Boundary vertices are never collapsed inward and keep their positions when pinned.
    let mut m = mesh.clone();
    remesh(
        &mut m,
        &mut VertexAttributes::new(),
        &RemeshParams::default(),
    )
    .unwrap();
    let kept = m
        .vertices()
        .filter(|&v| m.is_boundary_vertex(v))
        .filter(|&v| boundary_before.iter().any(|&(a, _)| a == m.position(v)))
        .count();
    assert!(kept > 0);
}

#[test]
fn adaptive_sizing_refines_where_curved() {
    // Prolate ellipsoid: curvature 3 at the tips, 1 around the waist.
    let mut soup = icosphere(4);
    for p in &mut soup.positions {
        p.x *= 3.0;
    }
    let mut mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
        .unwrap()
        .mesh;
    let params = RemeshParams {
        target_edge: Some(0.2),
        adaptive: true,
        ..Default::default()
    };
    remesh(&mut mesh, &mut VertexAttributes::new(), &params).unwrap();
    mesh.validate().unwrap();
    let mean_len = |pred: &dyn Fn(f64) -> bool| {
        let ls: Vec<f64> = mesh
            .edges()
            .filter(|&e| {
                pred(
                    mesh.edge_vertices(e)
                        .map(|v| mesh.position(v).x.abs())
                        .iter()
                        .sum::<f64>()
                        / 2.0,
                )
            })
            .map(|e| mesh.edge_length(e))
            .collect();
        ls.iter().sum::<f64>() / ls.len() as f64
    };
    let tips = mean_len(&|x| x > 2.8);
    let waist = mean_len(&|x| x < 0.5);
    assert!(tips < 0.8 * waist, "tips {tips} vs waist {waist}");
}

#[test]
fn bad_attribute_length_is_an_error() {
    let mut mesh = HalfedgeMesh::from_soup(&icosphere(1), &BuildOptions::closed())
        .unwrap()
        .mesh;
    let mut h = vec![1.0; 3];
    let mut attrs =
        VertexAttributes::new().with(Channel::new("h", &mut h, TransferRule::Conserved));
    let e = remesh(&mut mesh, &mut attrs, &RemeshParams::default()).unwrap_err();
    assert_eq!(e.to_string(), "attribute 'h' has 3 values for 42 vertices");
}
