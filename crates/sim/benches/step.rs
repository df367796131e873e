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

fn hgf() -> bubble_sim::foam::LabelledSoup {
    bubble_sim::io::load_labelled_obj(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/foams/hgf/6bubbles.obj"),
    )
    .expect("the shipped sample loads")
}

fn foam_sim(foam: bubble_sim::foam::LabelledSoup, params: SimParams) -> Simulation {
    let comp = foam.soup.vertex_components();
    let (soup, labels) = foam.split();
    Simulation::with_labels(soup, comp, labels, params).expect("a valid foam")
}

/// Issue 15's cost of contact safety (`SimParams::collision_safe`): a lone
/// icosphere:4 bubble (target +5% at most) and two foams (+50% at most, merge
/// detection included), each stepped with the check on and off. `BUBBLE_BENCH_STEPS`
/// warm-up steps first (default 20), and the clearance measurements per step
/// printed for the steps measured.
fn bench_contact(c: &mut Criterion) {
    use bubble_sim::foam::shapes::{cluster, CLUSTER_EDGE};
    let mut group = c.benchmark_group("contact");
    group.sample_size(10);
    let warm: usize = std::env::var("BUBBLE_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    for on in [false, true] {
        let params = SimParams {
            collision_safe: on,
            ..SimParams::default()
        };
        let single = icosphere(4);
        let n = single.positions.len();
        let cases = [
            (
                "icosphere4",
                Simulation::with_params(single, vec![0; n], params).expect("a bubble"),
            ),
            ("cluster20", foam_sim(cluster(20, 1, CLUSTER_EDGE), params)),
            ("hgf_6bubbles", foam_sim(hgf(), params)),
        ];
        for (name, mut s) in cases {
            for _ in 0..warm {
                s.step().expect("stable");
            }
            let (mut steps, mut refreshes) = (0u64, 0u64);
            let label = if on { "on" } else { "off" };
            group.bench_function(format!("{name}_{label}"), |b| {
                b.iter(|| {
                    let r = s.step().expect("stable");
                    steps += 1;
                    refreshes += r.contact_refreshes as u64;
                    black_box(r)
                })
            });
            eprintln!(
                "{name}_{label}: {} faces, {refreshes} clearance measurements in {steps} steps",
                s.triangles().len()
            );
        }
    }
    group.finish();
}

criterion_group!(benches, bench_step, bench_contact);
criterion_main!(benches);
