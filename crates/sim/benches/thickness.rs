//! Cost of one thickness update on icosphere:7 (the issue-7 budget: ≤ 30 % of a
//! simulation step, `cargo bench -p bubble-sim --bench step`).
//!
//! `all_terms` keeps the surface still, so the swirl noise stays cached, as it does
//! in a simulation between moves of more than 2 % of the swirl scale;
//! `all_terms_moving` shifts the whole surface back and forth by more than that
//! every step, the worst case: every step pays for resampling the noise at all
//! 163,842 vertices.
//! `on_topology_change` is what each remesh costs on top. `coupled` measures the
//! film's share of a step the way a run pays it (see [`bench_coupled`]).

use bubble_sim::dynamics::{SimParams, Simulation};
use bubble_sim::geometry::{reorder_for_locality, Topology};
use bubble_sim::shapes::icosphere;
use bubble_sim::thickness::{FilmCadence, ThicknessInit, ThicknessParams, ThicknessSolver};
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
    // Two surfaces 0.01 apart, more than the 2 % × 0.3 resampling distance.
    let shifted: Vec<DVec3> = s
        .positions
        .iter()
        .map(|&x| x + DVec3::new(0.01, 0.0, 0.0))
        .collect();
    let surfaces = [&s.positions, &shifted];
    let g = DVec3::new(0.0, -9.81, 0.0);
    let dt = 1e-3;
    let mut t = 0.0;
    let mut group = c.benchmark_group("thickness");
    group.sample_size(20);
    for (name, params, moving) in [
        ("step_icosphere7_all_terms", &all_terms, false),
        ("step_icosphere7_all_terms_moving", &all_terms, true),
        ("step_icosphere7_no_swirl", &no_swirl, false),
    ] {
        let info = solver
            .step(&mut h, &s.positions, &s.triangles, &topo, g, dt, t, params)
            .unwrap();
        eprintln!(
            "{name}: {} substeps, {} edges",
            info.substeps,
            solver.num_edges()
        );
        let resamples = solver.swirl_resamples();
        let mut iters = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += dt;
                iters += 1;
                let p = if moving {
                    surfaces[iters as usize % 2]
                } else {
                    &s.positions
                };
                solver
                    .step(&mut h, p, &s.triangles, &topo, g, dt, t, params)
                    .unwrap()
            })
        });
        if moving {
            solver
                .step(&mut h, &s.positions, &s.triangles, &topo, g, dt, t, params)
                .unwrap();
        }
        eprintln!(
            "{name}: swirl noise resampled {} times in {iters} steps",
            solver.swirl_resamples() - resamples
        );
    }
    group.sample_size(10);
    group.bench_function("on_topology_change_icosphere7", |b| {
        b.iter(|| {
            solver
                .on_topology_change(&s.positions, &s.triangles, &topo)
                .unwrap()
        })
    });
    group.finish();
}

/// What the film adds to a simulation step in a run: the coupled loop of
/// `bubble simulate` (dynamics step, then the film when [`FilmCadence`] says it is
/// due) against the dynamics alone, both on Morton-ordered icosphere:7 with the
/// default parameters. `(with_film − step_only) / step_only` is the issue-7 figure.
fn bench_coupled(c: &mut Criterion) {
    let mut soup = icosphere(7);
    let mut comp = vec![0u32; soup.positions.len()];
    reorder_for_locality(&mut soup.positions, &mut soup.triangles, &mut [&mut comp]);
    let make =
        || Simulation::with_params(soup.clone(), comp.clone(), SimParams::default()).unwrap();
    let mut group = c.benchmark_group("coupled");
    group.sample_size(20);
    let mut sim = make();
    group.bench_function("icosphere7_step_only", |b| b.iter(|| sim.step().unwrap()));
    let mut sim = make();
    let params = ThicknessParams::default();
    let mut h = ThicknessInit::Noise {
        mean: 500.0,
        amplitude: 200.0,
        scale: 0.3,
        seed: 1,
    }
    .build(sim.positions())
    .unwrap();
    let mut solver =
        ThicknessSolver::new(sim.positions(), sim.triangles(), sim.topology()).unwrap();
    let mut cadence = FilmCadence::default();
    let g = DVec3::new(0.0, -9.81, 0.0);
    let (mut steps, mut updates) = (0u64, 0u64);
    let (mut last_dt, mut max_cfl) = (0.0f64, 0.0f64);
    group.bench_function("icosphere7_step_with_film", |b| {
        b.iter(|| {
            let r = sim.step().unwrap();
            steps += 1;
            if let Some(interval) = cadence.tick(r.dt, false) {
                let info = solver
                    .step(
                        &mut h,
                        sim.positions(),
                        sim.triangles(),
                        sim.topology(),
                        g,
                        interval,
                        sim.time(),
                        &params,
                    )
                    .unwrap();
                cadence.advanced(&info, interval, r.dt, &params);
                updates += 1;
                last_dt = r.dt;
                max_cfl = max_cfl.max(info.cfl / interval * r.dt);
            }
        })
    });
    eprintln!(
        "coupled: {updates} film updates in {steps} steps ({:.2} steps per update), dt {last_dt:.3e} s, CFL number per step up to {max_cfl:.3e}",
        steps as f64 / updates.max(1) as f64
    );
    group.finish();
}

criterion_group!(benches, bench, bench_coupled);
criterion_main!(benches);
