//! Remeshing cost: the bunny (the 150 ms budget for 5 iterations) and
//! jittered cubed spheres of 5k, 50k and 500k triangles, reported per 1k triangles
//! to show the cost is linear.

use bubble_sim::mesh::{BuildOptions, HalfedgeMesh};
use bubble_sim::remesh::{remesh, RemeshParams, VertexAttributes};
use bubble_sim::shapes::cube;
use bubble_sim::TriangleSoup;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use std::time::Duration;

/// `cube(n)` projected to the unit sphere (12 n² triangles) with a deterministic jitter.
fn cubed_sphere(n: u32) -> TriangleSoup {
    let mut s = cube(n);
    let h = 0.6 / n as f64;
    for (i, p) in s.positions.iter_mut().enumerate() {
        let r = |k: u64| ((i as u64 * 2654435761 + k * 40503) % 1000) as f64 / 1000.0 - 0.5;
        *p = (p.normalize() + DVec3::new(r(1), r(2), r(3)) * h).normalize();
    }
    s
}

fn bunny() -> Option<TriangleSoup> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/assets/models/bunny.glb"
    );
    let (doc, buffers, _) = gltf::import(path).ok()?;
    let mut soup = TriangleSoup::default();
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let base = soup.positions.len() as u32;
            soup.positions.extend(
                reader
                    .read_positions()?
                    .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)),
            );
            let idx: Vec<u32> = reader.read_indices()?.into_u32().collect();
            soup.triangles.extend(
                idx.chunks_exact(3)
                    .map(|c| [c[0] + base, c[1] + base, c[2] + base]),
            );
        }
    }
    Some(soup)
}

fn bench(c: &mut Criterion) {
    let params = RemeshParams::default();
    if let Some(soup) = bunny() {
        let mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
            .unwrap()
            .mesh;
        let mut g = c.benchmark_group("remesh_bunny");
        g.sample_size(20);
        g.bench_function("5_iterations", |b| {
            b.iter_batched(
                || mesh.clone(),
                |mut m| remesh(&mut m, &mut VertexAttributes::new(), &params).unwrap(),
                criterion::BatchSize::LargeInput,
            )
        });
        g.finish();
    }
    let mut g = c.benchmark_group("remesh_sphere");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for n in [20u32, 65, 204] {
        let soup = cubed_sphere(n);
        let tris = soup.triangles.len() as u64;
        let mesh = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
            .unwrap()
            .mesh;
        // Throughput in "elements" = triangles: criterion prints time per element.
        g.throughput(Throughput::Elements(tris));
        g.bench_with_input(BenchmarkId::from_parameter(tris), &mesh, |b, mesh| {
            b.iter_batched(
                || mesh.clone(),
                |mut m| remesh(&mut m, &mut VertexAttributes::new(), &params).unwrap(),
                criterion::BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
