//! Helpers shared by the simulation tests.
#![allow(dead_code)]

use bubble_sim::dynamics::Simulation;
use bubble_sim::mesh::{AttributeChannel, AttributeData, TransferRule};
use bubble_sim::remesh::{remesh_compact, RemeshParams};

/// Remeshes the simulation's mesh with the velocities carried along (mass-weighted, as
/// the app's remesher does).
pub fn remesh_sim(sim: &mut Simulation, params: &RemeshParams) {
    let mut soup = sim.to_soup();
    let mut component = sim.component_of_vertex().to_vec();
    let mut channels = [AttributeChannel::vector(
        "velocity",
        sim.velocities().to_vec(),
        TransferRule::MassWeighted,
    )];
    let report = remesh_compact(
        &mut soup.positions,
        &mut soup.triangles,
        &mut component,
        &mut channels,
        params,
    )
    .expect("remeshing");
    let [vel] = channels;
    let AttributeData::Vector(velocities) = vel.data else {
        panic!("velocity is a vector channel")
    };
    if report.positions_changed {
        sim.replace_mesh(soup, component, velocities, None)
            .expect("remeshed mesh");
    }
}
