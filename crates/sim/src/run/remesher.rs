//! Remeshing inside the run: the simulation's compact arrays go through
//! [`crate::remesh::remesh_compact`], with velocity (mass-weighted, as in the
//! original bubble demo) and film thickness (∫h dA conserved) carried as attribute
//! channels.

use super::error::{Context, RunError};
use crate::dynamics::Simulation;
use crate::foam::intersect::find_intersections;
use crate::foam::remesh::{
    remesh_foam_arrays, t1_transitions_arrays, FoamRemeshParams, FoamRemeshReport, T1Event,
    T1Memory, T1Params, T1Report,
};
use crate::geometry::quality::MeshQuality;
use crate::mesh::{restoring_scales, Channel, TransferRule, VertexAttributes};
use crate::remesh::{remesh_compact, RemeshParams, RemeshReport};
use crate::TriangleSoup;

pub(super) struct Remesher {
    pub(super) params: RemeshParams,
    pub(super) last: RemeshReport,
    /// Foams: [`FoamRemeshParams::border_refinement`].
    pub(super) border_refinement: f64,
    /// Foams: the T1 pass after each remeshing ([`crate::foam::remesh::t1_transitions`]),
    /// when on.
    pub(super) t1: Option<T1Params>,
    /// T1 operations since the run last took them (for its topology events).
    pub(super) t1_events: Vec<T1Event>,
    /// What the T1 passes made, from one pass to the next.
    pub(super) t1_memory: T1Memory,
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
            border_refinement: crate::foam::remesh::DEFAULT_BORDER_REFINEMENT,
            t1: None,
            t1_events: Vec::new(),
            t1_memory: T1Memory::default(),
        })
    }

    /// Remeshes the simulation's mesh; returns whether the topology changed.
    pub(super) fn run(
        &mut self,
        sim: &mut Simulation,
        thickness: &mut Vec<f64>,
    ) -> Result<bool, RunError> {
        if sim.face_labels().is_some() {
            let params = FoamRemeshParams {
                iterations: self.params.iterations,
                target_edge: self.params.target_edge,
                border_refinement: self.border_refinement,
                collision_safe: sim.params().collision_safe,
                ..FoamRemeshParams::default()
            };
            let report = remesh_foam_simulation(sim, &params, Some(thickness))?;
            let mut swapped = false;
            if let Some(t1_params) = &self.t1 {
                let target = self.params.target_edge.unwrap_or(report.target_edge);
                let t1 = t1_foam_simulation(
                    sim,
                    target,
                    t1_params,
                    &mut self.t1_memory,
                    Some(thickness),
                )?;
                swapped = !t1.events.is_empty();
                self.t1_events.extend(t1.events);
            }
            return Ok(report.topology_changed || swapped);
        }
        let report = remesh_simulation(sim, &self.params, Some(thickness))?;
        let changed = report.topology_changed;
        self.last = report;
        Ok(changed)
    }
}

/// Remeshes a simulation's surface in place. Velocities are carried mass-weighted
/// (`v = (m0 v0 + m1 v1)/(m0 + m1)`, which conserves the momentum of a merged pair), and
/// the film thickness, when given, with `∫h dA` conserved per component. The simulation
/// is rebuilt only when a vertex moved. Plain meshes only: a foam is
/// [`RunError::FoamRemesh`] (the plain remesher would merge its borders).
pub fn remesh_simulation(
    sim: &mut Simulation,
    params: &RemeshParams,
    thickness: Option<&mut Vec<f64>>,
) -> Result<RemeshReport, RunError> {
    if sim.face_labels().is_some() {
        return Err(RunError::FoamRemesh);
    }
    let mut soup = sim.to_soup();
    let mut component = sim.component_of_vertex().to_vec();
    let mut velocities = sim.velocities().to_vec();
    // Remeshed into a copy, so that a refused pass leaves the caller's as it was.
    let mut new_thickness = thickness.as_deref().cloned();
    let mut attrs = VertexAttributes::new().with(Channel::new(
        "velocity",
        &mut velocities,
        TransferRule::MassWeighted,
    ));
    if let Some(h) = new_thickness.as_mut() {
        attrs = attrs.with(Channel::new("thickness", h, TransferRule::Conserved));
    }
    let mut report = remesh_compact(
        &mut soup.positions,
        &mut soup.triangles,
        &mut component,
        &mut attrs,
        params,
    )
    .map_err(RunError::Remesh)?;
    drop(attrs);
    if report.positions_changed {
        if creates_intersections(sim, &soup) {
            report.pass_refused = true;
            report.positions_changed = false;
            report.topology_changed = false;
            return Ok(report);
        }
        sim.replace_mesh(soup, component, velocities, None)
            .at(|| "after remeshing".into())?;
        if let (Some(h), Some(new)) = (thickness, new_thickness) {
            *h = new;
        }
    }
    Ok(report)
}

/// [`remesh_simulation`] for foams: the feature-preserving foam remesher
/// ([`crate::foam::remesh`]: Plateau borders kept as curves, corners fixed, labels
/// carried per face), with velocity and thickness carried alike. The component of
/// each vertex rides along as a mass-weighted channel: every operation combines
/// vertices of one connected piece only, so it stays an exact integer.
pub fn remesh_foam_simulation(
    sim: &mut Simulation,
    params: &FoamRemeshParams,
    mut thickness: Option<&mut Vec<f64>>,
) -> Result<FoamRemeshReport, RunError> {
    let (mut labels, mut soup, mut velocities, mut component) = foam_edit_input(sim)?;
    let mut new_thickness = thickness.as_deref().cloned();
    let mut attrs = foam_edit_channels(&mut velocities, &mut component, new_thickness.as_mut());
    let mut report = remesh_foam_arrays(
        &mut soup.positions,
        &mut soup.triangles,
        &mut labels.labels,
        labels.regions,
        &mut attrs,
        params,
    )
    .map_err(RunError::FoamRemesher)?;
    drop(attrs);
    if (report.positions_changed || report.topology_changed) && creates_intersections(sim, &soup) {
        report.pass_refused = true;
        report.positions_changed = false;
        report.topology_changed = false;
        return Ok(report);
    }
    if let (Some(h), Some(new)) = (thickness.as_deref_mut(), new_thickness) {
        *h = new;
    }
    if report.positions_changed || report.topology_changed {
        // The remesher keeps each volume within its budget, not exactly.
        install_foam_edit(
            sim,
            soup,
            &component,
            labels,
            velocities,
            thickness,
            "remeshing the foam",
        )?;
    }
    Ok(report)
}

/// What a foam edit (the remesher, a T1 pass) works on: the simulation's labels,
/// surface and velocities, and each vertex's component as a real number (carried
/// mass-weighted, so rounding recovers it; see [`install_foam_edit`]).
type FoamEditInput = (
    crate::foam::FaceLabels,
    TriangleSoup,
    Vec<glam::DVec3>,
    Vec<f64>,
);

fn foam_edit_input(sim: &Simulation) -> Result<FoamEditInput, RunError> {
    let labels = sim.face_labels().ok_or(RunError::FoamRemesh)?.clone();
    let component = sim
        .component_of_vertex()
        .iter()
        .map(|&c| c as f64)
        .collect();
    Ok((labels, sim.to_soup(), sim.velocities().to_vec(), component))
}

/// The channels a foam edit carries: velocity and component mass-weighted, the film
/// thickness (where there is one) conserved.
fn foam_edit_channels<'a>(
    velocities: &'a mut Vec<glam::DVec3>,
    component: &'a mut Vec<f64>,
    thickness: Option<&'a mut Vec<f64>>,
) -> VertexAttributes<'a> {
    let attrs = VertexAttributes::new()
        .with(Channel::new(
            "velocity",
            velocities,
            TransferRule::MassWeighted,
        ))
        .with(Channel::new(
            "component",
            component,
            TransferRule::MassWeighted,
        ));
    match thickness {
        Some(h) => attrs.with(Channel::new("thickness", h, TransferRule::Conserved)),
        None => attrs,
    }
}

/// Installs a foam edited by the remesher or a T1 pass (`component` carried as a
/// mass-weighted channel, so rounding recovers it), then projects the region volumes
/// back onto their targets; the projection stretches the films a little, so `∫h dA`
/// per component is restored to what the edit left.
fn install_foam_edit(
    sim: &mut Simulation,
    soup: TriangleSoup,
    component: &[f64],
    labels: crate::foam::FaceLabels,
    velocities: Vec<glam::DVec3>,
    thickness: Option<&mut Vec<f64>>,
    what: &str,
) -> Result<(), RunError> {
    let component = component.iter().map(|&c| c.round() as u32).collect();
    sim.replace_foam_mesh(soup, component, labels, velocities, None)
        .at(|| format!("after {what}"))?;
    let before = thickness.as_deref().map(|h| liquid_per_component(sim, h));
    sim.project_region_volumes()
        .at(|| format!("volumes after {what}"))?;
    if let (Some(h), Some(before)) = (thickness, before) {
        let scale = restoring_scales(&before, &liquid_per_component(sim, h));
        for (h, &c) in h.iter_mut().zip(sim.component_of_vertex()) {
            *h *= scale[c as usize];
        }
    }
    Ok(())
}

/// Whether `soup`, a remeshing of the simulation's surface, has faces that meet
/// where the current surface has none (with `SimParams::collision_safe`; the exact
/// test of [`find_intersections`]). Such a pass is refused whole: the run keeps its
/// mesh and remeshes again at the next cadence, from a state that has moved on. A
/// surface that already has such faces (given so) is remeshed as before.
fn creates_intersections(sim: &Simulation, soup: &TriangleSoup) -> bool {
    sim.params().collision_safe
        && !find_intersections(&soup.positions, &soup.triangles).is_empty()
        && find_intersections(sim.positions(), sim.triangles()).is_empty()
}

/// The T1 pass ([`crate::foam::remesh::t1_transitions`]) on a foam simulation, after
/// its remeshing: short borders swap, invalid junctions split. Velocity, component and
/// thickness are carried as in [`remesh_foam_simulation`]; when anything changed the
/// simulation is rebuilt and its region volumes projected back onto their targets
/// (which the T1 leaves as they were), keeping `∫h dA` as the pass left it. `memory`
/// carries what earlier passes of the run made (see [`T1Memory`]).
pub fn t1_foam_simulation(
    sim: &mut Simulation,
    target_edge: f64,
    params: &T1Params,
    memory: &mut T1Memory,
    mut thickness: Option<&mut Vec<f64>>,
) -> Result<T1Report, RunError> {
    let (mut labels, mut soup, mut velocities, mut component) = foam_edit_input(sim)?;
    let mut attrs = foam_edit_channels(&mut velocities, &mut component, thickness.as_deref_mut());
    let report = t1_transitions_arrays(
        &mut soup.positions,
        &mut soup.triangles,
        &mut labels.labels,
        labels.regions,
        &mut attrs,
        target_edge,
        params,
        memory,
    )
    .map_err(RunError::FoamRemesher)?;
    drop(attrs);
    if !report.events.is_empty() {
        install_foam_edit(
            sim,
            soup,
            &component,
            labels,
            velocities,
            thickness,
            "a T1 transition",
        )?;
    }
    Ok(report)
}

/// `Σ h·A` per component, `A` the lumped vertex areas the thickness stats use.
fn liquid_per_component(sim: &Simulation, thickness: &[f64]) -> Vec<f64> {
    let areas = crate::geometry::lumped_mass(sim.positions(), sim.triangles(), sim.topology());
    let mut liquid = vec![0.0; sim.num_components()];
    for ((&h, &a), &c) in thickness.iter().zip(&areas).zip(sim.component_of_vertex()) {
        liquid[c as usize] += h * a;
    }
    liquid
}
