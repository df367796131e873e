//! Volume is held: a sphere stays a sphere, both corrections reach 1e-9, and
//! separate bubbles keep separate volumes.

use bubble_sim::dynamics::{Dt, SimParams, Simulation, VolumeCorrection};
use bubble_sim::shapes::{cube, icosphere};
use bubble_sim::TriangleSoup;
use glam::DVec3;

/// Independent reference: divergence-theorem volume, summed in a plain loop.
fn volume(p: &[DVec3], t: &[[u32; 3]], keep: impl Fn(u32) -> bool) -> f64 {
    t.iter()
        .filter(|t| keep(t[0]))
        .map(|t| {
            let [a, b, c] = t.map(|i| p[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

#[test]
fn sphere_stays_sphere_with_tiny_volume_error() {
    // Uniform scaling (`VolumeCorrection::Scale`) is not a workless constraint force: even on a sphere it
    // slowly pumps energy into tangential sloshing and folds triangles after ~100
    // steps without remeshing, so it is only run for a short while here.
    for (correction, steps) in [
        (VolumeCorrection::Normal, 400),
        (VolumeCorrection::Scale, 50),
    ] {
        let mut soup = icosphere(4);
        soup.transform(1.5, DVec3::new(1.0, 2.0, 3.0));
        let v0 = volume(&soup.positions, &soup.triangles, |_| true);
        let n = soup.positions.len();
        let params = SimParams {
            volume_correction: correction,
            ..SimParams::default()
        };
        let mut sim = Simulation::with_params(soup, vec![0; n], params).unwrap();
        let r0: Vec<f64> = sim
            .positions()
            .iter()
            .map(|p| (*p - DVec3::new(1.0, 2.0, 3.0)).length())
            .collect();
        for _ in 0..steps {
            let r = sim.step().unwrap();
            let v = volume(sim.positions(), sim.triangles(), |_| true);
            assert!(
                ((v - v0) / v0).abs() < 1e-6,
                "{correction:?} step {}: {v} vs {v0}",
                r.step
            );
        }
        // The discrete sphere is already (nearly) in equilibrium: vertices barely move.
        let c = sim.positions().iter().copied().sum::<DVec3>() / n as f64;
        for (p, r0) in sim.positions().iter().zip(&r0) {
            assert!(
                ((*p - c).length() / r0 - 1.0).abs() < 2e-3,
                "{correction:?}"
            );
        }
    }
}

#[test]
fn both_corrections_reach_1e9_from_a_distorted_shape() {
    for correction in [VolumeCorrection::Scale, VolumeCorrection::Normal] {
        let mut soup = cube(6);
        // A lopsided start so the first steps change the volume a lot.
        for p in &mut soup.positions {
            p.x *= 1.0 + 0.3 * p.y.max(0.0);
        }
        let v0 = volume(&soup.positions, &soup.triangles, |_| true);
        let n = soup.positions.len();
        let params = SimParams {
            volume_correction: correction,
            dt: Dt::Fixed(0.02),
            ..SimParams::default()
        };
        let mut sim = Simulation::with_params(soup, vec![0; n], params).unwrap();
        for _ in 0..20 {
            let r = sim.step().unwrap();
            let v = volume(sim.positions(), sim.triangles(), |_| true);
            assert!(
                ((v - v0) / v0).abs() < 1e-9,
                "{correction:?}: independent {v} vs {v0}"
            );
            assert!(
                r.volume_error < 1e-9,
                "{correction:?}: reported {}",
                r.volume_error
            );
            if correction == VolumeCorrection::Normal {
                assert!(
                    r.volume_iterations >= 1,
                    "the uncorrected step cannot already be within 1e-9"
                );
            }
        }
    }
}

#[test]
fn two_bubbles_keep_their_own_volumes() {
    let mut a = icosphere(3);
    a.transform(1.0, DVec3::new(-3.0, 0.0, 0.0));
    let mut b: TriangleSoup = icosphere(2);
    b.transform(0.6, DVec3::new(3.0, 0.0, 0.0));
    let na = a.positions.len() as u32;
    a.append(&b);
    let comp: Vec<u32> = (0..a.positions.len() as u32)
        .map(|v| (v >= na) as u32)
        .collect();
    let va = volume(&a.positions, &a.triangles, |v| v < na);
    let vb = volume(&a.positions, &a.triangles, |v| v >= na);
    let params = SimParams {
        damping: 1.0,
        ..SimParams::default()
    };
    let mut sim = Simulation::with_params(a, comp, params).unwrap();
    assert_eq!(sim.num_components(), 2);
    for _ in 0..100 {
        let r = sim.step().unwrap();
        assert_eq!(r.component_volumes.len(), 2);
    }
    let p = sim.positions();
    let t = sim.triangles();
    assert!((volume(p, t, |v| v < na) / va - 1.0).abs() < 1e-9);
    assert!((volume(p, t, |v| v >= na) / vb - 1.0).abs() < 1e-9);
}
