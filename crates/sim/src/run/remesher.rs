//! Remeshing inside the run: the simulation's compact arrays go through
//! [`crate::remesh::remesh_compact`], with velocity (mass-weighted, as in the
//! original bubble demo) and film thickness (∫h dA conserved) carried as attribute
//! channels.

use super::error::{Context, RunError};
use crate::dynamics::Simulation;
use crate::geometry::quality::MeshQuality;
use crate::mesh::{Channel, TransferRule, VertexAttributes};
use crate::remesh::{remesh_compact, RemeshParams, RemeshReport};
use crate::TriangleSoup;

pub(super) struct Remesher {
    pub(super) params: RemeshParams,
    pub(super) last: RemeshReport,
}

impl Remesher {
    /// The target edge is fixed at the start (the initial mean edge length unless
    /// given), so a bubble that grows or shrinks keeps its resolution per unit area
    /// instead of drifting with the current mean.
    pub(super) fn new(
        iterations: usize,
        target_edge: Option<f64>,
        soup: &TriangleSoup,
    ) -> Result<Self, RunError> {
        let target = match target_edge {
            Some(t) if t.is_finite() && t > 0.0 => t,
            Some(t) => return Err(RunError::TargetEdge(t)),
            None => MeshQuality::measure(&soup.positions, &soup.triangles).edge_length_mean,
        };
        Ok(Self {
            params: RemeshParams {
                iterations,
                target_edge: Some(target),
                ..RemeshParams::default()
            },
            last: RemeshReport::default(),
        })
    }

    /// Remeshes the simulation's mesh; returns whether the topology changed.
    pub(super) fn run(
        &mut self,
        sim: &mut Simulation,
        thickness: &mut Vec<f64>,
    ) -> Result<bool, RunError> {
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
        .map_err(RunError::Remesh)?;
        if report.positions_changed {
            sim.replace_mesh(soup, component, velocities, None)
                .at(|| "after remeshing".into())?;
        }
        let changed = report.topology_changed;
        self.last = report;
        Ok(changed)
    }
}
