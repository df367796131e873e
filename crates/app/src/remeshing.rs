//! Remeshing inside the simulation loop: the simulation's compact arrays go through
//! `bubble_sim::remesh`, with velocity (mass-weighted, as the seed) and film thickness
//! (∫h dA conserved) carried as attribute channels.

use crate::scene::Scene;
use anyhow::{anyhow, Result};
use bubble_sim::dynamics::Simulation;
use bubble_sim::geometry::quality::MeshQuality;
use bubble_sim::mesh::{Channel, TransferRule, VertexAttributes};
use bubble_sim::remesh::{remesh_compact, RemeshParams, RemeshReport};
use bubble_sim::TriangleSoup;

pub struct Remesher {
    pub params: RemeshParams,
    pub last: RemeshReport,
}

impl Remesher {
    /// The target edge is fixed at the start (the seed's rule: the initial mean edge
    /// length), so a bubble that grows or shrinks keeps its resolution per unit area
    /// instead of drifting with the current mean.
    pub fn new(scene: &Scene, soup: &TriangleSoup) -> Result<Self> {
        let s = &scene.file.simulation;
        let target = match s.target_edge {
            Some(t) if t.is_finite() && t > 0.0 => t,
            Some(t) => {
                return Err(anyhow!(
                    "{}: target_edge must be positive, got {t}",
                    scene.name
                ))
            }
            None => MeshQuality::measure(&soup.positions, &soup.triangles).edge_length_mean,
        };
        Ok(Self {
            params: RemeshParams {
                iterations: s.remesh_iterations,
                target_edge: Some(target),
                ..RemeshParams::default()
            },
            last: RemeshReport::default(),
        })
    }

    /// Remeshes the simulation's mesh; returns whether the topology changed.
    pub fn run(&mut self, sim: &mut Simulation, thickness: &mut Vec<f64>) -> Result<bool> {
        let mut soup = sim.to_soup();
        let mut component = sim.component_of_vertex().to_vec();
        let mut velocities = sim.velocities().to_vec();
        let report = remesh_compact(
            &mut soup.positions,
            &mut soup.triangles,
            &mut component,
            &mut VertexAttributes::new()
                .with(Channel::new(
                    "velocity",
                    &mut velocities,
                    TransferRule::MassWeighted,
                ))
                .with(Channel::new(
                    "thickness",
                    thickness,
                    TransferRule::Conserved,
                )),
            &self.params,
        )
        .map_err(|e| anyhow!("remeshing failed: {e}"))?;
        if report.positions_changed {
            sim.replace_mesh(soup, component, velocities, None)
                .map_err(|e| anyhow!("after remeshing: {e}"))?;
        }
        let changed = report.topology_changed;
        self.last = report;
        Ok(changed)
    }
}
