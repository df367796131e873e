//! A cube relaxes to the sphere of the same volume, with both integrators, and the
//! stable-step estimate is a real limit (beyond it the semi-implicit step blows up,
//! the implicit one does not).

use bubble_sim::dynamics::{Dt, Integrator, SimError, SimParams, Simulation, VolumeCorrection};
use bubble_sim::shapes::cube;
use glam::DVec3;
use std::f64::consts::PI;

/// Spread (max − min)/mean and mean of the vertex distances from the centroid.
fn radius_stats(p: &[DVec3]) -> (f64, f64) {
    let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let r: Vec<f64> = p.iter().map(|x| (*x - c).length()).collect();
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    let (lo, hi) = r
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    ((hi - lo) / mean, mean)
}

/// The cube `[-1,1]³` scaled by `s` has volume `8 s³` exactly, so the sphere it must
/// relax to has radius `(3 · 8 s³ / 4π)^⅓` independently of any mesh measurement.
fn relax(params: SimParams, dt_factor: Option<f64>, seconds: f64) -> Vec<DVec3> {
    let s = 1.5;
    let mut soup = cube(8);
    soup.transform(s, DVec3::new(0.5, -1.0, 2.0));
    let n = soup.positions.len();
    let mut sim = Simulation::with_params(soup, vec![0; n], params).unwrap();
    if let Some(f) = dt_factor {
        let dt = sim.stable_dt() * f;
        let mut p = params;
        p.dt = Dt::Fixed(dt);
        sim.set_params(p).unwrap();
    }
    while sim.time() < seconds {
        let r = sim.step().unwrap_or_else(|e| panic!("{e}"));
        assert!(
            r.volume_error < 1e-9,
            "step {}: volume error {}",
            r.step,
            r.volume_error
        );
        assert!(
            sim.positions().iter().all(|p| p.length() < 100.0),
            "unbounded"
        );
    }
    let (spread, mean) = radius_stats(sim.positions());
    let expected = (3.0 * 8.0 * s * s * s / (4.0 * PI)).cbrt();
    assert!(spread < 0.01, "radius spread/mean {spread}");
    assert!(
        (mean / expected - 1.0).abs() < 0.01,
        "mean radius {mean} vs {expected}"
    );
    sim.positions().to_vec()
}

// Damping 1/s: heavier damping over-damps the soft tangential modes (they relax at
// ω²/γ), lighter lets the collapsing cube corners overshoot and fold triangles.
#[test]
fn cube_relaxes_to_sphere_semi_implicit() {
    let params = SimParams {
        damping: 1.0,
        ..SimParams::default()
    };
    relax(params, None, 40.0);
}

#[test]
fn cube_relaxes_to_sphere_implicit_at_20x_the_stable_step() {
    let params = SimParams {
        damping: 1.0,
        integrator: Integrator::Implicit,
        ..SimParams::default()
    };
    relax(params, Some(20.0), 100.0);
}

/// Uniform scaling (`VolumeCorrection::Scale`) acts like a force growing with the distance from the
/// centroid; on a cube it lets the corners fold over (documented, and the reason
/// `Normal` is the default). Kept as a test so a change in behaviour is noticed.
#[test]
fn scale_correction_folds_a_cube_without_remeshing() {
    let mut soup = cube(8);
    soup.transform(1.5, DVec3::ZERO);
    let n = soup.positions.len();
    let params = SimParams {
        damping: 1.0,
        volume_correction: VolumeCorrection::Scale,
        ..SimParams::default()
    };
    let mut sim = Simulation::with_params(soup, vec![0; n], params).unwrap();
    // With `Dt::Auto` a fold shows either as a blow-up or as the step shrinking by orders
    // of magnitude while the retries dodge the inversion.
    let mut first_dt = None;
    let mut folded = false;
    for _ in 0..400 {
        match sim.step() {
            Err(e) => {
                assert!(matches!(e, SimError::BlowUp { .. }), "{e:?}");
                folded = true;
                break;
            }
            Ok(r) => {
                let dt0 = *first_dt.get_or_insert(r.dt);
                if r.dt < 1e-3 * dt0 {
                    folded = true;
                    break;
                }
            }
        }
    }
    assert!(folded, "scale correction unexpectedly relaxed the cube");
}

#[test]
fn semi_implicit_blows_up_beyond_its_limit() {
    let mut soup = cube(8);
    soup.transform(1.5, DVec3::ZERO);
    let n = soup.positions.len();
    let params = SimParams {
        damping: 0.0,
        ..SimParams::default()
    };
    let mut sim = Simulation::with_params(soup, vec![0; n], params).unwrap();
    let dt = sim.stable_dt() * 3.0;
    sim.set_params(SimParams {
        dt: Dt::Fixed(dt),
        ..params
    })
    .unwrap();
    let mut failed = None;
    for _ in 0..500 {
        if let Err(e) = sim.step() {
            failed = Some(e);
            break;
        }
    }
    assert!(
        matches!(failed, Some(SimError::BlowUp { .. })),
        "no blow-up at 3× the limit: {failed:?}"
    );
}
