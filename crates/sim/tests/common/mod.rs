//! Helpers shared by the simulation tests.
#![allow(dead_code)]

use bubble_sim::dynamics::Simulation;
use bubble_sim::mesh::{Channel, TransferRule, VertexAttributes};
use bubble_sim::remesh::{remesh_compact, RemeshParams};

/// Remeshes the simulation's mesh with the velocities carried along (mass-weighted, as
/// the app's remesher does).
pub fn remesh_sim(sim: &mut Simulation, params: &RemeshParams) {
    let mut soup = sim.to_soup();
    let mut component = sim.component_of_vertex().to_vec();
    let mut velocities = sim.velocities().to_vec();
    let report = remesh_compact(
        &mut soup.positions,
        &mut soup.triangles,
        &mut component,
        &mut VertexAttributes::new().with(Channel::new(
            "velocity",
            &mut velocities,
            TransferRule::MassWeighted,
        )),
        params,
    )
    .expect("remeshing");
    if report.positions_changed {
        sim.replace_mesh(soup, component, velocities, None)
            .expect("remeshed mesh");
    }
}
