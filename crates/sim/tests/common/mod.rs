//! Helpers shared by the simulation tests.
#![allow(dead_code)]

use bubble_sim::dynamics::Simulation;
use bubble_sim::foam::LabelledSoup;
use bubble_sim::remesh::RemeshParams;
use bubble_sim::run::{remesh_simulation, RunInput};

/// Remeshes the simulation's mesh with the velocities carried along (mass-weighted, as
/// a run's remesher does).
pub fn remesh_sim(sim: &mut Simulation, params: &RemeshParams) {
    remesh_simulation(sim, params, None).expect("remeshing");
}

/// A run's input of one foam with films of `thickness_nm` everywhere and IOR 1.33.
pub fn foam_input(foam: LabelledSoup, thickness_nm: f64) -> RunInput {
    let (soup, labels) = foam.split();
    let n = soup.positions.len();
    RunInput {
        component: soup.vertex_components(),
        thickness_nm: vec![thickness_nm; n],
        ior: vec![1.33],
        soup,
        labels: Some(labels),
        ..RunInput::default()
    }
}
