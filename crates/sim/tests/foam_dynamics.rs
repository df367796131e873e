//! Foams in the dynamics: HGF's region volume solve on the six-bubble sample, a
//! labelled single bubble against the manifold path, and a box split by a wall.

use std::path::Path;

use bubble_sim::dynamics::{SimParams, Simulation};
use bubble_sim::io::load_labelled_obj;

fn hgf_sample() -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj");
    let (soup, labels) = load_labelled_obj(&path).unwrap().split();
    let comp = soup.vertex_components();
    Simulation::with_labels(soup, comp, labels, SimParams::default()).unwrap()
}

#[test]
fn explore_hgf() {
    let mut sim = hgf_sample();
    println!(
        "components {} border {} corners {} pinned {}",
        sim.num_components(),
        sim.border_vertices().len(),
        sim.corner_count(),
        sim.pinned().len()
    );
    println!("targets {:?}", sim.region_targets());
    println!("pressures {:?}", sim.region_pressures());
    for k in 0..200 {
        let r = sim.step().unwrap();
        if k % 20 == 0 || k < 5 {
            println!(
                "step {} dt {:.3e} area {:.8} err {:.2e} it {} vol_ms {:.3} step_ms {:.3}",
                r.step, r.dt, r.area, r.volume_error, r.volume_iterations, r.volume_ms, r.step_ms
            );
        }
    }
    println!("pressures {:?}", sim.region_pressures());
}
