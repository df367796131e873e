//! Helpers shared by the simulation tests.
#![allow(dead_code)]

use bubble_sim::dynamics::Simulation;
use bubble_sim::remesh::RemeshParams;
use bubble_sim::run::remesh_simulation;

/// Remeshes the simulation's mesh with the velocities carried along (mass-weighted, as
/// a run's remesher does).
pub fn remesh_sim(sim: &mut Simulation, params: &RemeshParams) {
    remesh_simulation(sim, params, None).expect("remeshing");
}
