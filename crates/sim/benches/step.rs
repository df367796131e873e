//! One full simulation step (Laplacian, mass, integration, volume correction and
//! blow-up checks) on icosphere:7, 163,842 vertices.

use bubble_sim::dynamics::{Integrator, SimParams, Simulation, VolumeCorrection};
use bubble_sim::geometry::reorder_for_locality;
use bubble_sim::shapes::icosphere;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn sim(params: SimParams) -> Simulation {
    let soup = icosphere(7);
    let n = soup.positions.len();
    Simulation::with_params(soup, vec![0; n], params).expect("icosphere is a valid bubble")
}

/// The same mesh renumbered along a Morton curve (what a caller should do once
/// after loading or remeshing).
fn sim_local(params: SimParams) -> Simulation {
    let mut soup = icosphere(7);
    let mut comp = vec![0; soup.positions.len()];
    reorder_for_locality(&mut soup.positions, &mut soup.triangles, &mut [&mut comp]);
    Simulation::with_params(soup, comp, params).expect("icosphere is a valid bubble")
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(30);
    for (name, params) in [
        ("icosphere7_semi_implicit_scale", SimParams::default()),
        (
            "icosphere7_semi_implicit_normal",
            SimParams {
                volume_correction: VolumeCorrection::Normal,
                ..SimParams::default()
            },
        ),
    ] {
        let mut s = sim(params);
        eprintln!(
            "{name}: {} vertices, {:.1} bytes/vertex",
            s.positions().len(),
            s.heap_bytes() as f64 / s.positions().len() as f64
        );
        group.bench_function(name, |b| b.iter(|| black_box(s.step().expect("stable"))));
        let mut s = sim_local(params);
        group.bench_function(format!("{name}_morton"), |b| {
            b.iter(|| black_box(s.step().expect("stable")))
        });
    }
    group.sample_size(10);
    let mut s = sim(SimParams {
        integrator: Integrator::Implicit,
        ..SimParams::default()
    });
    let r = s.step().expect("stable");
    eprintln!(
        "implicit: {} CG iterations per step, {:.1} bytes/vertex",
        r.cg_iterations,
        s.heap_bytes() as f64 / s.positions().len() as f64
    );
    group.bench_function("icosphere7_implicit_scale", |b| {
        b.iter(|| black_box(s.step().expect("stable")))
    });
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
