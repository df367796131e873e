//! Foam steps beside a single bubble's, per face (issue 14's target: at most 1.5× a
//! single bubble's step per face, the region volume solve at most 10% of a step),
//! each with the contact check off and on (issue 15), and the foam remesher on HGF's
//! six-bubble sample.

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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn foam_sim(foam: LabelledSoup, params: SimParams) -> Simulation {
    let comp = foam.soup.vertex_components();
    let (soup, labels) = foam.split();
    Simulation::with_labels(soup, comp, labels, params).expect("a valid foam")
}

/// Each case with the contact check (`SimParams::collision_safe`, issue 15: at most
/// +50% on a foam, +5% on a lone bubble) off and on, side by side. A lone bubble is
/// stepped with it on here although `SimRun` leaves a lone plain surface unguarded:
/// the figure is what the guard costs where nothing is near.
fn bench_foam(c: &mut Criterion) {
    let mut group = c.benchmark_group("foam_step");
    group.sample_size(20);
    for on in [false, true] {
        let params = SimParams {
            collision_safe: on,
            ..SimParams::default()
        };
        let single = icosphere(6);
        let n = single.positions.len();
        let cases = vec![
            (
                "icosphere6",
                Simulation::with_params(single, vec![0; n], params).expect("a bubble"),
            ),
            ("hgf_6bubbles", foam_sim(hgf(), params)),
            ("cluster20", foam_sim(cluster(20, 1, CLUSTER_EDGE), params)),
        ];
        let label = if on { "on" } else { "off" };
        for (name, mut s) in cases {
            let faces = s.triangles().len();
            // The solve's share, from the step's own timers: medians over 40 steps,
            // so neither the contact guard's first whole-mesh measure nor another
            // process's burst on a shared machine makes the figure.
            let (mut step_ms, mut volume_ms, mut contact_ms) = (vec![], vec![], vec![]);
            for _ in 0..40 {
                let r = s.step().expect("stable");
                step_ms.push(r.step_ms);
                volume_ms.push(r.volume_ms);
                contact_ms.push(r.contact_ms);
            }
            let (step_ms, volume_ms) = (median(step_ms), median(volume_ms));
            eprintln!(
                "{name}_{label}: {faces} faces, medians: step {step_ms:.3} ms ({:.1} ns/face), \
                 volume correction {volume_ms:.3} ms ({:.1}% of the step), contact check \
                 {:.3} ms",
                1e6 * step_ms / faces as f64,
                100.0 * volume_ms / step_ms,
                median(contact_ms)
            );
            let (t0, mut steps, mut contact_ms) = (s.time(), 0u64, 0.0);
            group.bench_function(format!("{name}_{faces}_faces_contact_{label}"), |b| {
                b.iter(|| {
                    let r = s.step().expect("stable");
                    steps += 1;
                    contact_ms += r.contact_ms;
                    black_box(r)
                })
            });
            // Shortened steps cost simulated time: the mean step says how much.
            eprintln!(
                "{name}_{label}: mean dt {:.3e} over {steps} steps, contact check {:.3} ms/step",
                (s.time() - t0) / steps.max(1) as f64,
                contact_ms / steps.max(1) as f64
            );
        }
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
