use bubble_sim::mesh::{BuildOptions, HalfedgeMesh};
use bubble_sim::remesh::{remesh, RemeshParams, VertexAttributes};
use bubble_sim::shapes::icosphere;

#[test]
fn debug_compact() {
    let soup = torus(1.0, 0.4, 30, 12); let _ = icosphere(0);
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).unwrap();
    let mut mesh = built.mesh;
    mesh.validate().unwrap();
    eprintln!("valid, chi {}", mesh.euler_characteristic());
    for (name, l) in [("nosplit", 10.0), ("nocollapse", 0.08)] {
        let mut m = mesh.clone();
        let params = RemeshParams { target_edge: Some(l), iterations: 1, smoothing_passes: 0, ..Default::default() };
        let r = remesh(&mut m, &mut VertexAttributes::new(), &params).unwrap();
        eprintln!("{name} {r:?}");
    }
    for it in 0..5 {
        let params = RemeshParams { target_edge: Some(0.08), iterations: 1, smoothing_passes: 0, ..Default::default() };
        let r = remesh(&mut mesh, &mut VertexAttributes::new(), &params).unwrap();
        eprintln!("it {it} {r:?} v={}", mesh.n_vertices());
        mesh.validate().unwrap();
        let params = RemeshParams { target_edge: Some(0.08), iterations: 1, smoothing_passes: 1, ..Default::default() };
        let r = remesh(&mut mesh, &mut VertexAttributes::new(), &params).unwrap();
        eprintln!("smooth {it} {r:?} v={} finite={}", mesh.n_vertices(), mesh.positions().iter().all(|p| p.is_finite()));
    }
}

fn torus(big_r: f64, r: f64, n: u32, m: u32) -> bubble_sim::TriangleSoup {
    use glam::DVec3;
    let mut s = bubble_sim::TriangleSoup::default();
    for i in 0..n {
        let u = i as f64 / n as f64 * std::f64::consts::TAU;
        for j in 0..m {
            let v = j as f64 / m as f64 * std::f64::consts::TAU;
            let rr = big_r + r * v.cos();
            s.positions.push(DVec3::new(rr * u.cos(), rr * u.sin(), r * v.sin()));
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
