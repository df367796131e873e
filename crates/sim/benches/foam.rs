//! Foam steps beside a single bubble's, per face (issue 14's target: at most 1.5× a
//! single bubble's step per face, the region volume solve at most 10% of a step), and
//! the foam remesher on HGF's six-bubble sample.

use bubble_sim::dynamics::{SimParams, Simulation};
use bubble_sim::foam::remesh::{remesh_foam, FoamRemeshParams};
use bubble_sim::foam::shapes::{cluster, CLUSTER_EDGE};
use bubble_sim::foam::LabelledSoup;
use bubble_sim::io::load_labelled_obj;
use bubble_sim::mesh::VertexAttributes;
use bubble_sim::shapes::icosphere;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;

fn hgf() -> LabelledSoup {
    load_labelled_obj(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj"),
    )
    .expect("the shipped sample loads")
}

fn foam_sim(foam: LabelledSoup) -> Simulation {
    let comp = foam.soup.vertex_components();
    let (soup, labels) = foam.split();
    Simulation::with_labels(soup, comp, labels, SimParams::default()).expect("a valid foam")
}

fn bench_foam(c: &mut Criterion) {
    let mut group = c.benchmark_group("foam_step");
    group.sample_size(20);
    let single = icosphere(6);
    let n = single.positions.len();
    let mut cases = vec![(
        "icosphere6",
        Simulation::with_params(single, vec![0; n], SimParams::default()).expect("a bubble"),
    )];
    cases.push(("hgf_6bubbles", foam_sim(hgf())));
    cases.push(("cluster20", foam_sim(cluster(20, 1, CLUSTER_EDGE))));
    for (name, mut s) in cases {
        let faces = s.triangles().len();
        // The solve's share, from the step's own timers, over a few steps.
        let (mut step_ms, mut volume_ms) = (0.0, 0.0);
        for _ in 0..20 {
            let r = s.step().expect("stable");
            step_ms += r.step_ms;
            volume_ms += r.volume_ms;
        }
        eprintln!(
            "{name}: {faces} faces, volume correction {:.1}% of the step",
            100.0 * volume_ms / step_ms
        );
        group.bench_function(format!("{name}_{faces}_faces"), |b| {
            b.iter(|| black_box(s.step().expect("stable")))
        });
    }
    group.finish();

    let mut group = c.benchmark_group("foam_remesh");
    group.sample_size(10);
    let input = hgf();
    group.bench_function("hgf_6bubbles", |b| {
        b.iter(|| {
            let mut foam = input.clone();
            black_box(
                remesh_foam(
                    &mut foam,
                    &mut VertexAttributes::new(),
                    &FoamRemeshParams::default(),
                )
                .expect("remeshes"),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, bench_foam);
criterion_main!(benches);
