//! Forces, blow-up detection, input validation, replacement and memory budget.

use bubble_sim::dynamics::{Dt, Integrator, SimError, SimParams, Simulation, VolumeCorrection};
use bubble_sim::shapes::{cube, icosphere};
use glam::DVec3;

fn sphere_sim(n: u32, params: SimParams) -> Simulation {
    let soup = icosphere(n);
    let nv = soup.positions.len();
    Simulation::with_params(soup, vec![0; nv], params).unwrap()
}

fn centroid(p: &[DVec3]) -> DVec3 {
    p.iter().copied().sum::<DVec3>() / p.len() as f64
}

#[test]
fn gravity_translates_the_bubble() {
    let g = DVec3::new(0.0, 0.0, -9.81);
    for integrator in [Integrator::SemiImplicit, Integrator::Implicit] {
        let dt = 1e-3;
        let params = SimParams {
            gravity: g,
            damping: 0.0,
            dt: Dt::Fixed(dt),
            integrator,
            ..SimParams::default()
        };
        let mut sim = sphere_sim(3, params);
        let steps = 200;
        for _ in 0..steps {
            sim.step().unwrap();
        }
        let t = steps as f64 * dt;
        // Free fall x = ½ g t² (both Euler variants are first order: allow 1%).
        let drop = centroid(sim.positions()).z;
        let expected = 0.5 * g.z * t * t;
        assert!(
            (drop / expected - 1.0).abs() < 0.01,
            "{integrator:?}: {drop} vs {expected}"
        );
        let v = centroid(sim.velocities()).z;
        assert!((v / (g.z * t) - 1.0).abs() < 0.01, "{integrator:?}: v {v}");
    }
}

#[test]
fn nan_velocity_is_a_blow_up_and_the_state_is_kept() {
    let mut sim = sphere_sim(2, SimParams::default());
    for _ in 0..3 {
        sim.step().unwrap();
    }
    sim.velocities_mut()[7].y = f64::NAN;
    let (p, v, t) = (
        sim.positions().to_vec(),
        sim.velocities().to_vec(),
        sim.time(),
    );
    match sim.step() {
        Err(e @ SimError::BlowUp { step: 4, .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("vertex 7") && !msg.contains('\n'), "{msg}");
        }
        other => panic!("expected a blow-up at step 4, got {other:?}"),
    }
    assert_eq!(sim.step_count(), 3);
    assert_eq!(sim.time(), t);
    assert_eq!(sim.positions(), &p[..]);
    assert!(sim
        .velocities()
        .iter()
        .zip(&v)
        .all(|(a, b)| a == b || (a.is_nan() || b.is_nan())));
}

#[test]
fn inverted_triangle_is_a_blow_up() {
    for correction in [VolumeCorrection::Scale, VolumeCorrection::Normal] {
        let params = SimParams {
            dt: Dt::Fixed(0.01),
            volume_correction: correction,
            ..SimParams::default()
        };
        let mut sim = sphere_sim(2, params);
        // Fling one vertex through the centre: its triangles flip.
        let p0 = sim.positions()[0];
        sim.velocities_mut()[0] = -p0 * 200.0;
        let before = sim.positions().to_vec();
        let err = sim.step().unwrap_err();
        assert!(matches!(err, SimError::BlowUp { step: 1, .. }), "{err}");
        assert!(err.to_string().contains("inverted"), "{err}");
        assert_eq!(sim.positions(), &before[..]);
        assert_eq!(sim.step_count(), 0);
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let soup = icosphere(1);
    let n = soup.positions.len();
    assert!(matches!(
        Simulation::new(soup.clone(), vec![0; n - 1]),
        Err(SimError::LengthMismatch { .. })
    ));
    let mut comps = vec![0; n];
    comps[0] = 1;
    assert!(matches!(
        Simulation::new(soup.clone(), comps),
        Err(SimError::FaceSpansComponents { .. })
    ));
    let mut inward = soup.clone();
    inward.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    assert!(matches!(
        Simulation::new(inward, vec![0; n]),
        Err(SimError::NonPositiveVolume { .. })
    ));
    let mut broken = soup.clone();
    broken.triangles[3][1] = 999;
    assert!(matches!(
        Simulation::new(broken, vec![0; n]),
        Err(SimError::Topology(_))
    ));
    let params = SimParams {
        dt: Dt::Fixed(f64::NAN),
        ..SimParams::default()
    };
    let e = Simulation::with_params(soup.clone(), vec![0; n], params).unwrap_err();
    assert!(matches!(e, SimError::InvalidParams(_)) && !e.to_string().contains('\n'));
    let mut sim = Simulation::new(soup, vec![0; n]).unwrap();
    assert!(sim.set_target_volumes(vec![1.0, 2.0]).is_err());
}

#[test]
fn replace_mesh_keeps_targets_and_continues() {
    let mut sim = sphere_sim(2, SimParams::default());
    let target = sim.target_volumes()[0];
    for _ in 0..5 {
        sim.step().unwrap();
    }
    // "Remesh" to a finer sphere of slightly different volume: the old target is kept.
    let mut finer = icosphere(3);
    finer.transform(1.02, DVec3::ZERO);
    let n = finer.positions.len();
    sim.replace_mesh(finer, vec![0; n], vec![DVec3::ZERO; n], None)
        .unwrap();
    assert_eq!(sim.positions().len(), n);
    assert_eq!(sim.topology().num_vertices(), n);
    let r = sim.step().unwrap();
    assert_eq!(r.step, 6);
    assert!(r.volume_error < 1e-9 && (r.volume / target - 1.0).abs() < 1e-9);
    assert!(sim.replace_mesh(cube(2), vec![0; 3], vec![], None).is_err());
}

#[test]
fn memory_per_vertex() {
    let semi = sphere_sim(5, SimParams::default());
    let n = semi.positions().len() as f64;
    let semi_bpv = semi.heap_bytes() as f64 / n;
    let mut imp = sphere_sim(
        5,
        SimParams {
            integrator: Integrator::Implicit,
            ..SimParams::default()
        },
    );
    imp.step().unwrap();
    let imp_bpv = imp.heap_bytes() as f64 / n;
    eprintln!("bytes per vertex: semi-implicit {semi_bpv:.1}, implicit {imp_bpv:.1}");
    assert!(semi_bpv <= 200.0, "semi-implicit {semi_bpv}");
    assert!(imp_bpv <= 210.0, "implicit {imp_bpv}");
}
