//! The Stanford bunny relaxing under `Dt::Auto` with remeshing between steps: its
//! ears are sharp enough that a merely stable step folds the film (it used to
//! blow up at step 5), so this exercises the displacement limit and the retries.

use bubble_sim::dynamics::{Dt, SimParams, Simulation};
use bubble_sim::geometry::quality::MeshQuality;
use bubble_sim::mesh::{BuildOptions, HalfedgeMesh};
use bubble_sim::remesh::RemeshParams;
use std::path::Path;

const BUNNY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/assets/models/bunny.glb"
);

#[test]
fn bunny_relaxes_with_auto_dt_and_remeshing() {
    let path = Path::new(BUNNY);
    if !path.exists() {
        // CI lays shared/ beside the checkout: there a missing bunny is a broken setup,
        // not a reason to pass without testing anything.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but the shared bunny is missing: {BUNNY}"
        );
        eprintln!("skipping: {BUNNY} not found (set CI to make this a failure)");
        return;
    }
    let soup = bubble_sim::io::load_mesh(path).expect("bunny loads");
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).expect("bunny builds");
    let (soup, component) = built.mesh.to_compact();
    let target_edge = MeshQuality::measure(&soup.positions, &soup.triangles).edge_length_mean;
    let params = SimParams {
        dt: Dt::Auto,
        damping: 3.0,
        ..SimParams::default()
    };
    let mut sim = Simulation::with_params(soup, component, params).expect("valid bunny");
    let v0 = sim.volumes()[0];
    let a0 = sim.areas()[0];
    let remesh = RemeshParams {
        target_edge: Some(target_edge),
        ..RemeshParams::default()
    };
    for step in 1..=300 {
        let report = sim
            .step()
            .unwrap_or_else(|e| panic!("step {step} failed: {e}"));
        assert!(report.dt > 0.0 && report.dt.is_finite());
        assert!(
            report.volume_error < 1e-3,
            "step {step}: volume error {}",
            report.volume_error
        );
        if step % 10 == 0 {
            bubble_sim::run::remesh_simulation(&mut sim, &remesh, None)
                .unwrap_or_else(|e| panic!("remeshing after step {step}: {e}"));
        }
    }
    let v = sim.volumes()[0];
    assert!(((v - v0) / v0).abs() < 1e-3, "volume {v0} -> {v}");
    // Surface tension must actually have done work: the area goes down.
    assert!(sim.areas()[0] < a0, "area {a0} -> {}", sim.areas()[0]);
}
