//! Cost of one thickness update on icosphere:7 (the issue-7 budget: ≤ 30 % of a
//! ~15 ms simulation step).

use bubble_sim::geometry::{reorder_for_locality, Topology};
use bubble_sim::shapes::icosphere;
use bubble_sim::thickness::{ThicknessInit, ThicknessParams, ThicknessSolver};
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;

fn bench(c: &mut Criterion) {
    // Morton-renumbered, as the simulation does after loading or remeshing.
    let mut s = icosphere(7);
    let mut comp = vec![0u32; s.positions.len()];
    reorder_for_locality(&mut s.positions, &mut s.triangles, &mut [&mut comp]);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut h = ThicknessInit::Noise {
        mean: 500.0,
        amplitude: 200.0,
        scale: 0.3,
        seed: 1,
    }
    .build(&s.positions)
    .unwrap();
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let all_terms = ThicknessParams {
        evaporation_rate: 1.0,
        ..Default::default()
    };
    let no_swirl = ThicknessParams {
        swirl_strength: 0.0,
        ..all_terms.clone()
    };
    let g = DVec3::new(0.0, -9.81, 0.0);
    let dt = 1e-3;
    let mut t = 0.0;
    let mut group = c.benchmark_group("thickness");
    group.sample_size(20);
    for (name, params) in [
        ("step_icosphere7_all_terms", &all_terms),
        ("step_icosphere7_no_swirl", &no_swirl),
    ] {
        let info = solver
            .step(&mut h, &s.positions, &s.triangles, &topo, g, dt, t, params)
            .unwrap();
        eprintln!(
            "{name}: {} substeps, {} edges",
            info.substeps,
            solver.num_edges()
        );
        group.bench_function(name, |b| {
            b.iter(|| {
                t += dt;
                solver
                    .step(&mut h, &s.positions, &s.triangles, &topo, g, dt, t, params)
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
