//! The issue's acceptance figures on the Stanford bunny.

use bubble_sim::mesh::{BuildOptions, HalfedgeMesh, MeshError};
use bubble_sim::remesh::{
    remesh, Channel, MeshQuality, RemeshParams, TransferRule, VertexAttributes,
};
use bubble_sim::TriangleSoup;
use glam::DVec3;

fn model(name: &str) -> String {
    format!(
        "{}/../../../shared/assets/models/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// Positions and indices of every primitive (node transforms ignored: these
/// models have none that matter for topology).
fn load_glb(name: &str) -> TriangleSoup {
    let (doc, buffers, _) = gltf::import(model(name)).expect("readable glb");
    let mut soup = TriangleSoup::default();
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let base = soup.positions.len() as u32;
            let pos: Vec<DVec3> = reader
                .read_positions()
                .expect("positions")
                .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
                .collect();
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..pos.len() as u32).collect(),
            };
            soup.positions.extend(pos);
            soup.triangles.extend(
                idx.chunks_exact(3)
                    .map(|c| [c[0] + base, c[1] + base, c[2] + base]),
            );
        }
    }
    soup
}

#[test]
fn bunny_builds_closed_genus_zero() {
    let soup = load_glb("bunny.glb");
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).unwrap();
    built.mesh.validate().unwrap();
    assert_eq!(built.mesh.n_vertices(), 2826);
    assert_eq!(built.mesh.n_faces(), 5648);
    eprintln!(
        "{} input vertices, {:?}",
        soup.positions.len(),
        built.report
    );
    assert_eq!(
        built.report.welded_vertices + built.report.unused_vertices + 2826,
        soup.positions.len()
    );
    assert_eq!(built.mesh.euler_characteristic(), 2);
    assert_eq!(built.report.components.len(), 1);
    assert!(built.mesh.signed_volume(0) > 0.0);
}

#[test]
fn bunny_remeshes_to_issue_quality() {
    let soup = load_glb("bunny.glb");
    let mut mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
        .unwrap()
        .mesh;
    let vol0 = mesh.signed_volume(0);
    let area0: f64 = mesh.faces().map(|f| mesh.face_area(f)).sum();
    let n = mesh.n_vertices();
    let mut velocity = vec![DVec3::new(0.1, 0.0, 0.0); n];
    let mut thickness = vec![500e-9; n];
    let mut attrs = VertexAttributes::new()
        .with(Channel::new(
            "velocity",
            &mut velocity,
            TransferRule::MassWeighted,
        ))
        .with(Channel::new(
            "thickness",
            &mut thickness,
            TransferRule::Conserved,
        ));
    let report = remesh(&mut mesh, &mut attrs, &RemeshParams::default()).unwrap();
    mesh.validate().unwrap();
    assert!(report.topology_changed);
    assert_eq!(mesh.euler_characteristic(), 2);
    assert!(mesh.boundary_loops().is_empty(), "watertight");
    let (s, comp) = mesh.to_compact();
    assert!(comp.iter().all(|&c| c == 0));
    let q = MeshQuality::measure(&s.positions, &s.triangles);
    let before = MeshQuality::measure(&soup.positions, &soup.triangles);
    eprintln!("bunny before {before:?}\nbunny after  {q:?}\n{report:?}");
    assert!(q.valence6_fraction >= 0.62, "{q:?}");
    assert!(q.edge_length_cv <= 0.18, "{q:?}");
    let vol1 = mesh.signed_volume(0);
    assert!((vol1 / vol0 - 1.0).abs() < 0.01, "volume {vol0} -> {vol1}");
    attrs.check_len(mesh.n_vertices()).unwrap();
    drop(attrs);
    assert!(velocity
        .iter()
        .all(|v| v.distance(DVec3::new(0.1, 0.0, 0.0)) < 1e-12));
    // A uniform thickness stays uniform and its integral is conserved.
    let h = &thickness;
    assert!(h.iter().all(|&x| (x / h[0] - 1.0).abs() < 1e-12));
    let area1: f64 = mesh.faces().map(|f| mesh.face_area(f)).sum();
    assert!((h[0] * area1 / (500e-9 * area0) - 1.0).abs() < 1e-9);
    // Fine surface detail below L is smoothed away, so area drops a little.
    assert!(
        (area1 / area0 - 1.0).abs() < 0.05,
        "area {area0} -> {area1}"
    );
}

#[test]
fn open_suzanne_is_rejected_as_a_bubble() {
    let soup = load_glb("suzanne_open.glb");
    let e = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).unwrap_err();
    assert!(matches!(e, MeshError::NotClosed { .. }), "{e}");
    assert!(
        e.to_string().starts_with("mesh is not closed: component "),
        "{e}"
    );
    // As an open film it builds, with boundary loops.
    let open = HalfedgeMesh::from_soup(&soup, &BuildOptions::default()).unwrap();
    open.mesh.validate().unwrap();
    assert!(!open.mesh.boundary_loops().is_empty());
}
