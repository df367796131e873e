use bubble_sim::dynamics::{Dt, Integrator, SimParams, Simulation, VolumeCorrection};
use bubble_sim::geometry::quality::MeshQuality;
use bubble_sim::shapes::icosphere;
use glam::DVec3;

fn spread(p: &[DVec3]) -> f64 {
    let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let r: Vec<f64> = p.iter().map(|x| (*x - c).length()).collect();
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    let (lo, hi) = r
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    (hi - lo) / mean
}

#[test]
fn probe() {
    for (integ, corr, damping, dtf) in [
        (Integrator::SemiImplicit, VolumeCorrection::Scale, 0.1, 0.5),
        (Integrator::SemiImplicit, VolumeCorrection::Normal, 0.1, 0.5),
        (
            Integrator::SemiImplicit,
            VolumeCorrection::Normal,
            0.1,
            0.25,
        ),
        (Integrator::SemiImplicit, VolumeCorrection::Normal, 1.0, 0.5),
    ] {
        let mut soup = icosphere(4);
        soup.transform(1.5, DVec3::ZERO);
        let n = soup.positions.len();
        let params = SimParams {
            integrator: integ,
            volume_correction: corr,
            damping,
            ..SimParams::default()
        };
        let mut sim = Simulation::with_params(soup, vec![0; n], params).unwrap();
        let dt = sim.stable_dt() * dtf;
        sim.set_params(SimParams {
            dt: Dt::Fixed(dt),
            ..params
        })
        .unwrap();
        eprintln!(
            "=== {integ:?} {corr:?} damping {damping} dt {}",
            sim.next_dt()
        );
        for i in 0..1000 {
            match sim.step() {
                Ok(r) => {
                    if i % 50 == 0 {
                        let q = MeshQuality::measure(sim.positions(), sim.triangles());
                        let ke: f64 = sim.velocities().iter().map(|v| v.length_squared()).sum();
                        eprintln!(
                            "t {:.2} spread {:.4} minangle {:.1} ke {:.2e} vi {}",
                            r.time,
                            spread(sim.positions()),
                            q.min_angle_deg,
                            ke,
                            r.volume_iterations
                        );
                    }
                }
                Err(e) => {
                    eprintln!("{e}");
                    break;
                }
            }
        }
    }
}
