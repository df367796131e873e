//! Pinch-off of a catenoid (issue 15): rings pulled apart past the critical ratio
//! h/R = 1.3255 (Plateau's limit, `t tanh t = 1`) snap into two flat discs of area πR²
//! each; rings held below it never pinch. Figures are printed for the README
//! (`cargo test -p bubble-sim --test pinch -- --nocapture`).

use bubble_sim::dynamics::{Dt, SimParams};
use bubble_sim::run::{RemeshConfig, RunConfig, RunInput, SimRun, TopologyKind};
use bubble_sim::shapes::{rings, rings_wires};
use glam::DVec3;
use std::f64::consts::PI;

/// The separation past which no catenoid spans two rings of radius R, over R.
const CRITICAL: f64 = 1.3255;

fn slow() -> bool {
    std::env::var_os("BUBBLE_SLOW_TESTS").is_some_and(|v| v == "1")
}

/// The rings film of radius 1 and gap `h`, `n` vertices per ring, as the scene
/// `[[wire_film]] mesh = "rings:1,h,n"` loads it (damping 2 as in catenoid.toml).
fn rings_run(h: f64, n: u32, pull: f64, pinch_loop_edges: Option<f64>) -> SimRun {
    let soup = rings(1.0, h, n);
    let nv = soup.positions.len();
    let input = RunInput {
        component: vec![0; nv],
        thickness_nm: vec![500.0; nv],
        ior: vec![1.33],
        wires: rings_wires(1.0, h),
        wire_film: vec![0, 0],
        soup,
        ..RunInput::default()
    };
    let config = RunConfig {
        params: SimParams {
            dt: Dt::Auto,
            damping: 2.0,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: 10,
            ..RemeshConfig::default()
        },
        wire_velocity: vec![vec![
            DVec3::new(0.0, -pull, 0.0),
            DVec3::new(0.0, pull, 0.0),
        ]],
        pinch_loop_edges,
        ..RunConfig::default()
    };
    SimRun::new(input, config).unwrap()
}

/// Largest distance of a component's vertices from their least-squares plane, and
/// the plane's normal (smallest eigenvector of the covariance, by power iteration on
/// `tr(C) I − C`).
fn plane_fit(points: &[DVec3]) -> (f64, DVec3) {
    let c = points.iter().sum::<DVec3>() / points.len() as f64;
    let mut m = [[0.0; 3]; 3];
    for p in points {
        let d = (*p - c).to_array();
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += d[i] * d[j];
            }
        }
    }
    let tr = m[0][0] + m[1][1] + m[2][2];
    let mut n = DVec3::new(0.3, 0.9, 0.1).normalize();
    for _ in 0..500 {
        let a = n.to_array();
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = tr * a[i] - (0..3).map(|j| m[i][j] * a[j]).sum::<f64>();
        }
        n = DVec3::from(b).normalize();
    }
    let dev = points
        .iter()
        .map(|p| (*p - c).dot(n).abs())
        .fold(0.0, f64::max);
    (dev, n)
}

/// Pulls the rings apart at `pull` each until the film pinches, stops them, relaxes
/// `relax_steps` and checks the two discs.
fn pulled_rings_pinch_into_two_discs(n: u32, pull: f64, relax_steps: usize) {
    let mut run = rings_run(1.2, n, pull, None);
    let (mut pinched, mut dt_before) = (None, Vec::new());
    for _ in 0..4000 {
        let rec = run.step().unwrap_or_else(|e| panic!("step failed: {e}"));
        let gap = run.wires()[1].frame().0.y - run.wires()[0].frame().0.y;
        if let Some(e) = rec
            .topology_events
            .iter()
            .find(|e| e.kind == TopologyKind::Pinch)
        {
            eprintln!(
                "n {n}: pinch at step {} t {:.3} h/R {gap:.4}: {} faces removed, {} added, liquid {:.3e}; dt over the last 20 steps {:.4e}..{:.4e}",
                e.step,
                e.time,
                e.faces_removed,
                e.faces_added,
                e.liquid_removed,
                dt_before.iter().cloned().fold(f64::INFINITY, f64::min),
                dt_before.iter().cloned().fold(0.0, f64::max),
            );
            assert!(gap > CRITICAL, "pinched at h/R {gap} below the limit");
            assert_eq!(e.regions, [0, 1]);
            assert_eq!(e.reason.as_str(), "neck");
            pinched = Some(rec.report.dt);
            break;
        }
        dt_before.push(rec.report.dt);
        if dt_before.len() > 20 {
            dt_before.remove(0);
        }
        assert!(gap < 2.0, "no pinch by h/R {gap}");
    }
    assert!(pinched.is_some(), "never pinched");
    run.set_wire_velocity(0, DVec3::ZERO);
    run.set_wire_velocity(1, DVec3::ZERO);
    let mut dts = Vec::new();
    for _ in 0..relax_steps {
        dts.push(run.step().unwrap().report.dt);
    }
    let sim = run.simulation().unwrap();
    assert_eq!(sim.num_components(), 2);
    assert!(sim.open_components().iter().all(|&o| o));
    let dt_min = dts.iter().cloned().fold(f64::INFINITY, f64::min);
    let dt_end = *dts.last().unwrap();
    for c in 0..2u32 {
        let pts: Vec<DVec3> = sim
            .positions()
            .iter()
            .zip(sim.component_of_vertex())
            .filter(|(_, &cv)| cv == c)
            .map(|(p, _)| *p)
            .collect();
        let (dev, normal) = plane_fit(&pts);
        let area = sim.areas()[c as usize];
        eprintln!(
            "n {n}: disc {c}: {} vertices, off its plane by {dev:.2e} R (normal {normal:.4}), area {area:.5} = πR² × {:.5}",
            pts.len(),
            area / PI
        );
        assert!(dev < 0.01, "disc {c} is {dev} off its plane");
        assert!((area / PI - 1.0).abs() < 0.03, "disc {c} area {area}");
        assert!(normal.y.abs() > 0.999, "disc {c} normal {normal}");
    }
    eprintln!(
        "n {n}: dt after the pinch: min {dt_min:.4e}, at the end {dt_end:.4e} (steps {})",
        run.steps_done()
    );
    assert!(dt_min > 0.1 * dt_end, "the step collapsed to {dt_min}");
}

#[test]
fn pulled_rings_pinch_into_two_flat_discs() {
    pulled_rings_pinch_into_two_discs(32, 0.1, 300);
}

/// The catenoid scene's resolution (rings:1,1.2,96).
#[test]
fn pulled_rings_pinch_into_two_flat_discs_fine() {
    if !slow() {
        eprintln!("skipped: set BUBBLE_SLOW_TESTS=1");
        return;
    }
    pulled_rings_pinch_into_two_discs(96, 0.1, 800);
}

/// h/R = 1.0 has a stable catenoid (neck 0.848 R): no pinch however long it relaxes.
#[test]
fn rings_below_the_limit_never_pinch() {
    let mut run = rings_run(1.0, 32, 0.0, None);
    for _ in 0..600 {
        let rec = run.step().unwrap();
        assert!(rec.topology_events.is_empty(), "{:?}", rec.topology_events);
    }
    assert_eq!(run.simulation().unwrap().num_components(), 1);
}

/// Why the pinch is needed: without it the same pull drives the neck down until the
/// step collapses (or the film blows up), as before issue 15.
#[test]
fn without_the_pinch_the_step_collapses() {
    if !slow() {
        eprintln!("skipped: set BUBBLE_SLOW_TESTS=1");
        return;
    }
    let mut run = rings_run(1.2, 32, 0.1, Some(0.0));
    let (mut first, mut min, mut t_min) = (0.0, f64::INFINITY, 0.0);
    let mut outcome = String::from("ran 400 steps");
    for k in 0..400 {
        match run.step() {
            Ok(rec) => {
                if k == 0 {
                    first = rec.report.dt;
                }
                if rec.report.dt < min {
                    (min, t_min) = (rec.report.dt, rec.report.time);
                }
            }
            Err(e) => {
                outcome = format!("failed at step {k}: {e}");
                break;
            }
        }
    }
    eprintln!("no pinch: dt {first:.4e} at the start, min {min:.4e} at t {t_min:.3}; {outcome}");
    assert!(min < 0.05 * first);
}
