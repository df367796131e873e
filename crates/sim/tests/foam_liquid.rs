//! The Plateau borders as the foam's liquid reservoir (issue 14): films drain into
//! the borders, the borders drain down their network, and films plus borders hold
//! the same liquid to 1e-9 through drainage and remeshing; each border's radius
//! follows its liquid through the cross-section `(√3 − π/2) r²`.

mod common;

use bubble_sim::dynamics::{Dt, SimParams};
use bubble_sim::foam::shapes::{double_bubble, double_edge};
use bubble_sim::run::{RemeshConfig, RunConfig, RunInput, SimRun};
use bubble_sim::thickness::{border_cross_section, ThicknessParams};

/// `double:1,2` at 1.6× its default edge (a quick mesh), films at 500 nm.
fn double_input() -> RunInput {
    common::foam_input(double_bubble(1.0, 2.0, 1.6 * double_edge(1.0, 2.0)), 500.0)
}

fn config(film: Option<ThicknessParams>, remesh_every: usize) -> RunConfig {
    RunConfig {
        params: SimParams {
            dt: Dt::Fixed(2e-3),
            damping: 4.0,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: remesh_every,
            ..RemeshConfig::default()
        },
        film,
        ..RunConfig::default()
    }
}

/// Film drainage under gravity across the bubbles' axis, every step.
fn draining(border_thickness_nm: Option<f64>) -> ThicknessParams {
    ThicknessParams {
        gravity: Some([0.0, -9.81, 0.0]),
        drainage: 0.05,
        max_steps_per_update: 1,
        border_thickness_nm,
        border_drainage: 4000.0,
        ..ThicknessParams::default()
    }
}

#[test]
fn films_and_borders_conserve_their_liquid_through_suction_drainage_and_remeshing() {
    // Suction above 450 nm: the 500 nm films give the borders liquid at once.
    let mut run = SimRun::new(double_input(), config(Some(draining(Some(450.0))), 5)).unwrap();
    // Then remesh to a finer edge: the first remesh splits every border edge, and the
    // border liquid is carried onto the new border vertices.
    let edge = run.target_edge();
    run.set_remesh(5, 3, Some(0.7 * edge));
    let first = run.step().unwrap();
    let b0 = first.borders.unwrap();
    // Before the step, the borders held a·ℓ at the default radius.
    let total = b0.total_liquid;
    let mut remeshed = false;
    let mut last = b0;
    for _ in 0..29 {
        let rec = run.step().unwrap();
        remeshed |= rec.topology_changed && rec.vertices > first.vertices;
        let b = rec.borders.unwrap();
        let json = rec.to_json();
        assert_eq!(json["border_liquid"].as_f64(), Some(b.liquid));
        assert!(
            (b.total_liquid / total - 1.0).abs() < 1e-9,
            "step {}: total {:e} vs {total:e}",
            rec.report.step,
            b.total_liquid
        );
        last = b;
    }
    println!(
        "double:1,2, 30 steps: border liquid {:.6e} -> {:.6e} units³, total {total:.12e} -> {:.12e}, radius {:.4}..{:.4}",
        b0.liquid, last.liquid, last.total_liquid, last.radius_min, last.radius_max
    );
    assert!(remeshed, "the run remeshed the borders");
    assert!(
        last.liquid > b0.liquid,
        "the films drained into the borders"
    );
    assert!(run.thickness_nm.iter().all(|h| h.is_finite() && *h >= 0.0));
}

#[test]
fn gravity_gathers_the_border_liquid_at_the_bottom_of_the_ring() {
    // The border circle of `double:1,2` lies across the Z axis, so gravity along −Y
    // runs down both of its halves. No suction: only the border flow moves liquid.
    let mut run = SimRun::new(double_input(), config(Some(draining(None)), 0)).unwrap();
    let halves = |run: &SimRun| {
        let b = run.border_liquid().unwrap();
        let (mut lower, mut upper) = (0.0, 0.0);
        for (&v, &q) in b.vertices().iter().zip(b.liquid()) {
            if run.positions()[v as usize].y < 0.0 {
                lower += q;
            } else {
                upper += q;
            }
        }
        (lower, upper)
    };
    let (l0, u0) = halves(&run);
    assert!((l0 / u0 - 1.0).abs() < 0.2, "{l0} {u0}");
    let total = run.border_liquid().unwrap().total();
    for _ in 0..40 {
        run.step().unwrap();
    }
    let (l, u) = halves(&run);
    println!("ring halves: lower {l0:.4e} -> {l:.4e}, upper {u0:.4e} -> {u:.4e}");
    assert!(l > 1.5 * u, "lower {l:e} upper {u:e}");
    assert!((run.border_liquid().unwrap().total() / total - 1.0).abs() < 1e-12);
    // The tubes follow: the lowest point of the ring is the fattest.
    let tubes = run.border_tubes();
    assert_eq!(tubes.len(), 1);
    let t = &tubes[0];
    assert!(t.closed);
    let low = (0..t.points.len())
        .min_by(|&a, &b| t.points[a].y.total_cmp(&t.points[b].y))
        .unwrap();
    let high = (0..t.points.len())
        .max_by(|&a, &b| t.points[a].y.total_cmp(&t.points[b].y))
        .unwrap();
    assert!(t.radii[low] > 1.5 * t.radii[high], "{:?}", t.radii);
}

#[test]
fn borders_start_at_the_configured_radius() {
    let mut cfg = config(None, 0);
    cfg.border_radius = Some(0.03);
    let run = SimRun::new(double_input(), cfg).unwrap();
    assert_eq!(run.initial_border_radius(), 0.03);
    let tubes = run.border_tubes();
    assert_eq!(tubes.len(), 1);
    for r in &tubes[0].radii {
        assert!((r - 0.03).abs() < 1e-12, "{r}");
    }
    // The liquid is the cross-section times the ring's length.
    let p = &tubes[0].points;
    let length: f64 = (0..p.len())
        .map(|i| p[i].distance(p[(i + 1) % p.len()]))
        .sum();
    let liquid = run.border_liquid().unwrap().total();
    assert!((liquid / (border_cross_section(0.03) * length) - 1.0).abs() < 1e-12);
    // By default a fifth of the remeshing target edge.
    let run = SimRun::new(double_input(), config(None, 0)).unwrap();
    let r0 = 0.2 * run.target_edge();
    assert_eq!(run.initial_border_radius(), r0);
    for r in &run.border_tubes()[0].radii {
        assert!((r / r0 - 1.0).abs() < 1e-12, "{r} vs {r0}");
    }
    let mut cfg = config(None, 0);
    cfg.border_radius = Some(f64::NAN);
    let e = SimRun::new(double_input(), cfg).err().unwrap().to_string();
    assert!(e.contains("border_radius"), "{e}");
}
