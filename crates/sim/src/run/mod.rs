//! One driver for a simulation run, shared by `bubble simulate`, `bubble render`, the
//! window and any other front end: the dynamics step, remeshing every K steps with
//! velocity and film thickness carried across, the film flow on its own cadence, wires
//! moving, and bubbles popping (rupture threshold, schedule, or on demand) without
//! disturbing the others.
//!
//! A run is built from plain values ([`RunInput`]: the meshes as flat arrays,
//! [`RunConfig`]: the parameters), so no scene file is needed to drive one.

mod blowing;
mod borders;
mod bursting;
mod config;
mod error;
mod flow;
mod foam_burst;
mod hole;
pub mod meniscus;
mod merging;
mod pinch;
mod record;
mod remesher;
mod topology_events;
mod wires;

#[cfg(test)]
mod foam_tests;
#[cfg(test)]
mod t1_tests;
#[cfg(test)]
mod tests;

pub use blowing::BlowConfig;
pub use borders::{BorderStats, BorderTube};
pub use bursting::{BurstEvent, BurstReason};
pub use config::{
    BurstTrigger, BurstingConfig, RemeshConfig, RunConfig, RunInput, ScheduledBurst,
    ScheduledWallBurst,
};
pub use error::RunError;
pub use hole::HoleFilm;
pub use record::{BubbleStat, RegionStat, StepOutcome, StepRecord};
pub use remesher::{remesh_foam_simulation, remesh_simulation, t1_foam_simulation};
pub use topology_events::{TopologyEvent, TopologyKind, TopologyReason};
pub use wires::NUDGE_PER_STEP;

use crate::dynamics::{SimParams, Simulation, StepReport};
use crate::foam::measure::FoamMetrics;
use crate::foam::remesh::{FoamRemeshParams, T1Params};
use crate::foam::{FaceLabels, LabelledSoup};
use crate::geometry::quality::MeshQuality;
use crate::thickness::ThicknessStats;
use crate::wire::Wire;
use crate::TriangleSoup;
use bursting::Schedule;
use error::Context;
use flow::Flow;
use glam::DVec3;
use hole::Hole;
use remesher::Remesher;
use std::path::Path;
use std::time::Instant;

/// Step counter and clock that keep running once every bubble has popped (there is no
/// `Simulation` then: it cannot hold an empty mesh).
#[derive(Clone, Copy, Debug)]
struct Clock {
    step: u64,
    time: f64,
    dt: f64,
}

/// A running simulation of a scene's bubbles and wire films.
pub struct SimRun {
    /// `None` once every bubble has popped.
    sim: Option<Simulation>,
    /// Per-vertex film thickness in nm, carried through remeshing.
    pub thickness_nm: Vec<f64>,
    /// Scene index of each live bubble, by simulation component.
    bubble_ids: Vec<usize>,
    /// Film refractive index of each live bubble, by simulation component.
    ior: Vec<f64>,
    clock: Clock,
    remesh_every: usize,
    remesh: Remesher,
    /// The loaded mesh's mean edge length: the remeshing target when none is given.
    auto_edge: f64,
    /// Bumped whenever the triangle list changed, so renderers know to rebuild.
    pub topology_version: u64,
    /// The film flow, when the configuration has one; the solver's edge lists follow
    /// the mesh through remeshing.
    flow: Option<Flow>,
    threshold_nm: Option<f64>,
    hole_duration: f64,
    schedule: Schedule,
    /// Foams: the scheduled wall bursts (`[[burst]] wall = [a, b]`).
    wall_schedule: foam_burst::WallSchedule,
    /// Pops not yet reported in a stats line.
    pending: Vec<BurstEvent>,
    /// Topology changes not yet reported in a stats line.
    pending_topology: Vec<TopologyEvent>,
    holes: Vec<Hole>,
    /// Scripted velocity of each wire (scene units/s), by wire.
    wire_velocity: Vec<DVec3>,
    /// Displacement asked for (by the window's keys) and not yet applied, by wire.
    wire_nudge: Vec<DVec3>,
    /// Which wire film each wire belongs to.
    wire_film: Vec<usize>,
    /// Bumped whenever a wire moved, so renderers redraw it.
    pub wires_version: u64,
    /// Advance the film at the next step whatever the cadence says.
    film_due: bool,
    /// A foam's Plateau border liquid (`None` without labels).
    borders: Option<crate::thickness::BorderLiquid>,
    /// The radius the borders started with.
    border_radius0: f64,
    /// Films of different bubbles closer than this merge ([`RunConfig::merge`]).
    merge: Option<crate::foam::merge::MergeParams>,
    /// Region pairs merged lately, with the step of their last merge: the walls
    /// whose sheets may zip further.
    zipping: Vec<([u32; 2], u64)>,
    /// Open films pinch once their neck is shorter than this many target edges (0: never).
    pinch_loop_edges: f64,
    /// Scene index the next film made by a pinch gets (after every scene entry).
    next_bubble_id: usize,
    /// Steps left that remesh whatever `remesh_every` says (after a pinch).
    remesh_soon: u32,
    /// One per wire film: blowing into it (a scene's `blow`, the window's `i`).
    blowers: Vec<blowing::Blower>,
    /// Film liquid (nm × units²) that left with removed films so far: pops and the
    /// topology events' `liquid_removed`.
    liquid_removed: f64,
}

impl SimRun {
    /// Builds the simulation of `input`. Whenever remeshing is on, the film starts from
    /// a remeshed surface: input meshes are rarely isotropic (a scanned bunny has 3°
    /// slivers and valence-6 fraction 0.3), and the flow folds such triangles within a
    /// few steps.
    ///
    /// A foam ([`RunInput::labels`]) is simulated with its region volumes
    /// ([`Simulation::with_labels`]) and is not remeshed yet (the foam remesher is
    /// not wired in); its film flow runs as on any mesh (the edge transport sums
    /// over every face of an edge, so Plateau borders pass liquid between their
    /// films). In a foam, pops burst walls ([`Self::pop_wall`]; bubble `k` is region
    /// `k + 1`, see `foam_burst.rs`).
    pub fn new(input: RunInput, config: RunConfig) -> Result<Self, RunError> {
        let n_bubbles = input.ior.len();
        // Merging: separate closed bubbles become one labelled foam (bubble k is
        // region k + 1, as the foam's pops number them) so a merge can give them a
        // wall.
        let mut input = input;
        if let Some(m) = &config.merge {
            m.validate().map_err(RunError::Params)?;
            if input.labels.is_none() && input.wires.is_empty() {
                input.labels = merging::labels_for_merging(&input.soup, &input.component);
            }
        }
        let schedule = match &input.labels {
            Some(labels) => {
                if let Some((b, why)) = config
                    .bursts
                    .iter()
                    .find_map(|b| foam_burst::bubble_problem(labels, b.bubble).map(|w| (b, w)))
                {
                    return Err(RunError::NoSuchWall {
                        what: format!("bubble = {}", b.bubble),
                        why,
                    });
                }
                Schedule::new(&config.bursts, labels.regions.saturating_sub(1) as usize)?
            }
            None => Schedule::new(&config.bursts, n_bubbles)?,
        };
        let wall_schedule =
            foam_burst::WallSchedule::new(&config.wall_bursts, input.labels.as_ref())?;
        let velocities = std::mem::take(&mut input.velocities);
        if !velocities.is_empty() && velocities.len() != input.soup.positions.len() {
            return Err(RunError::Params(format!(
                "{} initial velocities for {} vertices",
                velocities.len(),
                input.soup.positions.len()
            )));
        }
        if velocities.iter().any(|v| !v.is_finite()) {
            return Err(RunError::Params("initial velocities must be finite".into()));
        }
        let auto_edge =
            MeshQuality::measure(&input.soup.positions, &input.soup.triangles).edge_length_mean;
        let mut remesh = Remesher::new(
            config.remesh.iterations,
            config.remesh.target_edge,
            &input.soup,
        )?;
        // Wire films: split rim edges land on the wire, rim vertices never move.
        remesh.params.wires = input.wires.clone();
        remesh.border_refinement = config.remesh.border_refinement;
        if let Some(threshold) = config.remesh.t1_threshold {
            if !(threshold.is_finite() && threshold >= 0.0) {
                return Err(RunError::T1Threshold(threshold));
            }
            remesh.t1 = Some(T1Params { threshold });
        }
        FoamRemeshParams {
            border_refinement: remesh.border_refinement,
            ..FoamRemeshParams::default()
        }
        .validate()
        .map_err(RunError::FoamRemesher)?;
        let mut thickness_nm = input.thickness_nm;
        // Contact guards films that can meet. A lone plain surface can only fold onto
        // itself, which the remesher cleans up, and clamping its vertices there only
        // makes slivers (a scanned bunny stalled at dt ≈ 1e-7 with it on).
        let mut params = config.params;
        let components = input.component.iter().max().map_or(0, |&c| c as usize + 1);
        if input.labels.is_none() && components <= 1 {
            params.collision_safe = false;
        }
        let mut sim = match input.labels {
            Some(labels) => Simulation::with_labels(input.soup, input.component, labels, params)?,
            None => Simulation::with_params(input.soup, input.component, params)?,
        };
        if !velocities.is_empty() {
            for (v, &u) in sim.velocities_mut().iter_mut().zip(&velocities) {
                *v = u;
            }
            for &p in sim.pinned().to_vec().iter() {
                sim.velocities_mut()[p as usize] = DVec3::ZERO;
            }
        }
        if config.remesh.every > 0 {
            remesh.run(&mut sim, &mut thickness_nm)?;
        }
        let flow = match config.film {
            Some(p) => Some(Flow::new(p, &sim)?),
            None => None,
        };
        let border_radius0 = config
            .border_radius
            .unwrap_or_else(|| 0.2 * remesh.params.target_edge.unwrap_or(auto_edge));
        if !(border_radius0.is_finite() && border_radius0 >= 0.0) {
            return Err(RunError::BorderRadius(border_radius0));
        }
        let borders = sim.face_labels().map(|_| {
            crate::thickness::BorderLiquid::new(sim.positions(), sim.triangles(), border_radius0)
        });
        let clock = Clock {
            step: 0,
            time: 0.0,
            dt: sim.next_dt(),
        };
        let wire_velocity = wires::wire_velocities(&input.wire_film, &config.wire_velocity);
        let pinch_loop_edges = config
            .pinch_loop_edges
            .unwrap_or(crate::pinch::DEFAULT_PINCH_LOOP_EDGES);
        if !(pinch_loop_edges.is_finite() && pinch_loop_edges >= 0.0) {
            return Err(RunError::Params(format!(
                "pinch_loop_edges must be finite and >= 0, got {pinch_loop_edges}"
            )));
        }
        for (f, blow) in config.blow.iter().enumerate() {
            let Some(b) = blow else { continue };
            b.validate()
                .map_err(|e| RunError::Params(format!("wire film {f}: {e}")))?;
            let wires = input.wire_film.iter().filter(|&&g| g == f).count();
            if wires != 1 {
                return Err(RunError::Params(format!(
                    "wire film {f}: blow needs a film on one ring (a wand), this one spans {wires} wires"
                )));
            }
            if config.params.volume_correction != crate::dynamics::VolumeCorrection::Normal {
                return Err(RunError::Params(format!(
                    "wire film {f}: blow needs volume_correction = normal"
                )));
            }
        }
        let blowers = blowing::blowers(&input.wire_film, &config.blow);
        Ok(Self {
            blowers,
            liquid_removed: 0.0,
            pinch_loop_edges,
            next_bubble_id: n_bubbles,
            remesh_soon: 0,
            wire_nudge: vec![DVec3::ZERO; wire_velocity.len()],
            wire_velocity,
            wire_film: input.wire_film,
            wires_version: 0,
            film_due: false,
            borders,
            border_radius0,
            flow,
            sim: Some(sim),
            thickness_nm,
            bubble_ids: (0..n_bubbles).collect(),
            ior: input.ior,
            clock,
            remesh_every: config.remesh.every,
            remesh,
            auto_edge,
            topology_version: 0,
            threshold_nm: config.bursting.threshold_nm,
            hole_duration: config.bursting.hole_duration,
            schedule,
            wall_schedule,
            pending: Vec::new(),
            pending_topology: Vec::new(),
            holes: Vec::new(),
            merge: config.merge,
            zipping: Vec::new(),
        })
    }

    pub fn steps_done(&self) -> u64 {
        self.sim
            .as_ref()
            .map_or(self.clock.step, |s| s.step_count())
    }

    pub fn time(&self) -> f64 {
        self.sim.as_ref().map_or(self.clock.time, |s| s.time())
    }

    pub fn positions(&self) -> &[DVec3] {
        self.sim.as_ref().map_or(&[], |s| s.positions())
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        self.sim.as_ref().map_or(&[], |s| s.triangles())
    }

    /// The simulation, while any bubble is left.
    pub fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// Simulation component of each vertex; component `c` is bubble `bubble_ids()[c]`.
    pub fn component_of_vertex(&self) -> &[u32] {
        self.sim.as_ref().map_or(&[], |s| s.component_of_vertex())
    }

    /// The face labels when the run is a foam (face `f` of [`Self::triangles`]).
    pub fn face_labels(&self) -> Option<&FaceLabels> {
        self.sim.as_ref().and_then(|s| s.face_labels())
    }

    /// Scene index of each live bubble, by component.
    pub fn bubble_ids(&self) -> &[usize] {
        &self.bubble_ids
    }

    /// Film refractive index of each live bubble, by component.
    pub fn bubble_ior(&self) -> &[f64] {
        &self.ior
    }

    pub fn set_params(&mut self, params: SimParams) -> Result<(), RunError> {
        params.validate().map_err(RunError::Params)?;
        if let Some(sim) = &mut self.sim {
            let mut params = params;
            // A lone plain surface stays unguarded (see `SimRun::new`).
            if sim.face_labels().is_none() && sim.num_components() <= 1 {
                params.collision_safe = false;
            }
            sim.set_params(params)?;
        }
        Ok(())
    }

    /// Remesh every `every` steps (0: never) with `iterations` passes towards
    /// `target_edge` (None: the loaded mesh's mean edge length).
    pub fn set_remesh(&mut self, every: usize, iterations: usize, target_edge: Option<f64>) {
        self.remesh_every = every;
        self.remesh.params.iterations = iterations;
        self.remesh.params.target_edge = Some(target_edge.unwrap_or(self.auto_edge));
    }

    /// The remeshing target edge length in use.
    pub fn target_edge(&self) -> f64 {
        self.remesh.params.target_edge.unwrap_or(self.auto_edge)
    }

    /// Replaces the film thickness field; false (and nothing changes) when its length is
    /// not the vertex count.
    pub fn set_thickness(&mut self, thickness_nm: Vec<f64>) -> bool {
        if thickness_nm.len() != self.positions().len() {
            return false;
        }
        self.thickness_nm = thickness_nm;
        true
    }

    /// Thinnest film of each live bubble, by component.
    pub fn min_thickness_per_bubble(&self) -> Vec<f64> {
        let mut m = vec![f64::INFINITY; self.bubble_ids.len()];
        for (&c, &h) in self.component_of_vertex().iter().zip(&self.thickness_nm) {
            let slot = &mut m[c as usize];
            *slot = slot.min(h);
        }
        m
    }

    /// One dynamics step, the film flow, remeshing when it is due, then the pops that
    /// are due (threshold first, then the schedule), with its stats line
    /// ([`Self::advance`] then [`Self::record`]).
    pub fn step(&mut self) -> Result<StepRecord, RunError> {
        let outcome = self.advance()?;
        Ok(self.record(outcome))
    }

    /// [`Self::step`] without measuring anything for a stats line: for front ends
    /// that print none (`bubble render`, the window, `simulate` without `--stats`).
    /// A foam's stats (the pressure fit, Plateau's angles, mesh quality) cost
    /// several times the step itself. Pops are kept for the next [`Self::record`]
    /// (or [`Self::take_events`]). Measuring changes nothing, so a run stepped this
    /// way goes exactly as one stepped with [`Self::step`].
    pub fn advance(&mut self) -> Result<StepOutcome, RunError> {
        self.blow_before_step()?;
        let Some(sim) = self.sim.as_mut() else {
            return Ok(self.step_empty());
        };
        let mut report = sim.step()?;
        blowing::after_step(&mut self.blowers, report.dt);
        if wires::move_wires(
            sim,
            &mut self.remesh.params,
            &self.wire_velocity,
            &mut self.wire_nudge,
            report.dt,
        )? {
            self.wires_version += 1;
        }
        // Merging: after the dynamics, before the film flow and remeshing.
        let merged = self.merge_due()?;
        let Some(sim) = self.sim.as_mut() else {
            return Ok(self.step_empty());
        };
        let edge = self.remesh.params.target_edge.unwrap_or(self.auto_edge);
        let soon = pinch::remesh_soon(
            &mut self.remesh_soon,
            sim,
            report.dt,
            self.remesh_every,
            edge,
        );
        // A merge leaves slivers where the strips join the new border: remesh now.
        let remesh_due = soon
            || (self.remesh_every > 0 && (merged || report.step % self.remesh_every as u64 == 0));
        let t = Instant::now();
        if let Some(flow) = &mut self.flow {
            // The remesher measures the liquid on the current areas: no interval may
            // be pending then.
            let force = remesh_due || std::mem::take(&mut self.film_due);
            if let Some(interval) = flow.cadence.tick(report.dt, force) {
                let step = report.step;
                flow.advance(
                    &mut self.thickness_nm,
                    self.borders.as_mut(),
                    sim,
                    interval,
                    report.dt,
                )
                .at(|| format!("film thickness flow at step {step}"))?;
                blowing::feed(
                    &mut self.blowers,
                    sim,
                    flow,
                    &mut self.thickness_nm,
                    &self.wire_film,
                    &self.remesh.params.wires,
                );
            }
        }
        let thickness_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut remesh_ms = 0.0;
        let mut topology_changed = merged;
        if remesh_due {
            let t = Instant::now();
            let before = self
                .borders
                .as_ref()
                .map(|b| b.snapshot(sim.positions(), sim.component_of_vertex()));
            topology_changed = self.remesh.run(sim, &mut self.thickness_nm)?;
            if let (Some(before), Some(old)) = (before, self.borders.take()) {
                self.borders = Some(borders::after_remesh(&before, old, sim, topology_changed));
            }
            remesh_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        // Remeshing may move vertices even when the connectivity stays.
        if remesh_ms > 0.0 {
            if topology_changed {
                self.topology_version += 1;
            }
            if let Some(flow) = &mut self.flow {
                flow.solver
                    .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                    .at(|| "after remeshing".into())?;
            }
        }
        // T1 transitions the remeshing made (foams).
        for t1 in std::mem::take(&mut self.remesh.t1_events) {
            self.push_topology_event(TopologyEvent {
                kind: TopologyKind::T1,
                reason: TopologyReason::ShortBorder,
                regions: t1.regions,
                step: report.step,
                time: report.time,
                liquid_removed: 0.0,
                faces_removed: t1.faces_removed,
                faces_added: t1.faces_added,
            });
        }
        self.clock = Clock {
            step: report.step,
            time: report.time,
            dt: report.dt,
        };
        if self.pinch_due()? {
            topology_changed = true;
            self.refresh_report(&mut report);
        }
        let popped = self.pops_due(report.step, report.time, report.dt)?;
        if popped {
            topology_changed = true;
            self.refresh_report(&mut report);
        }
        self.advance_holes();
        Ok(StepOutcome {
            report,
            remesh_ms,
            topology_changed,
            thickness_ms,
        })
    }

    /// Makes the next step advance the film even if the cadence would wait, so
    /// that step's thickness (and stats) belong to its surface exactly: for a step
    /// that is exported or shown.
    pub fn advance_film_next_step(&mut self) {
        self.film_due = true;
    }

    /// The wires the open films span, where they are now.
    pub fn wires(&self) -> &[Wire] {
        &self.remesh.params.wires
    }

    /// Which wire film each of [`Self::wires`] belongs to.
    pub fn wire_films(&self) -> &[usize] {
        &self.wire_film
    }

    /// Moves wire `wire` by `by` over the next steps (at most [`NUDGE_PER_STEP`] of an
    /// edge per step); false when there is no such wire.
    pub fn nudge_wire(&mut self, wire: usize, by: DVec3) -> bool {
        match self.wire_nudge.get_mut(wire) {
            Some(n) if by.is_finite() => {
                *n += by;
                true
            }
            _ => false,
        }
    }

    /// Sets wire `wire`'s scripted velocity (units/s); false when there is no such
    /// wire or `velocity` is not finite. Stops rings that were pulled apart, say.
    pub fn set_wire_velocity(&mut self, wire: usize, velocity: DVec3) -> bool {
        match self.wire_velocity.get_mut(wire) {
            Some(v) if velocity.is_finite() => {
                *v = velocity;
                true
            }
            _ => false,
        }
    }

    /// The window's `l` key (Shift+L: `apart` false): every wire moves along its
    /// axis by 2.5% of its size, away from the other wires' centres (a lone wire:
    /// along its axis), or towards them. Pulls a catenoid's rings apart. False when
    /// there are no wires.
    pub fn spread_wires(&mut self, apart: bool) -> bool {
        let nudges = wires::spread(self.wires(), apart);
        for (i, &by) in nudges.iter().enumerate() {
            self.nudge_wire(i, by);
        }
        !nudges.is_empty()
    }

    /// Rupture and schedule; true when anything popped.
    fn pops_due(&mut self, step: u64, time: f64, dt: f64) -> Result<bool, RunError> {
        if self.face_labels().is_some() {
            return self.foam_bursts_due(step, time, dt);
        }
        let before = self.pending.len();
        if let (Some(th), true) = (self.threshold_nm, self.flow.is_some()) {
            let thin: Vec<usize> = self
                .min_thickness_per_bubble()
                .iter()
                .zip(&self.bubble_ids)
                .filter(|(m, _)| **m < th)
                .map(|(_, &id)| id)
                .collect();
            for id in thin {
                self.pop(id, BurstReason::Threshold)?;
            }
        }
        for id in self.schedule.due(step, time, dt) {
            self.pop(id, BurstReason::Scheduled)?;
        }
        Ok(self.pending.len() > before)
    }

    /// [`Self::pops_due`] for a foam: threshold, scheduled bubbles, scheduled walls.
    fn foam_bursts_due(&mut self, step: u64, time: f64, dt: f64) -> Result<bool, RunError> {
        let version = self.topology_version;
        if let (Some(th), true) = (self.threshold_nm, self.flow.is_some()) {
            self.foam_threshold_bursts(th)?;
        }
        for id in self.schedule.due(step, time, dt) {
            self.pop_foam_bubble(id, BurstReason::Scheduled)?;
        }
        self.scheduled_wall_bursts(step, time, dt)?;
        Ok(self.topology_version != version)
    }

    /// The step's volume figures describe the mesh before the pops; make them describe
    /// the bubbles that are left.
    fn refresh_report(&self, report: &mut StepReport) {
        match &self.sim {
            Some(sim) => {
                report.component_volumes = sim.volumes().to_vec();
                report.volume = sim.volumes().iter().sum();
                report.area = sim.areas().iter().sum();
                report.volume_error = sim
                    .volumes()
                    .iter()
                    .zip(sim.target_volumes())
                    // Open films (no enclosed volume) have no target to miss.
                    .filter(|(_, t)| **t > 0.0)
                    .map(|(v, t)| (v - t).abs() / t)
                    .fold(0.0, f64::max);
            }
            None => {
                report.component_volumes.clear();
                report.volume = 0.0;
                report.area = 0.0;
                report.volume_error = 0.0;
            }
        }
    }

    /// An open hole changes the rendered triangles every step.
    fn advance_holes(&mut self) {
        if self.holes.is_empty() {
            return;
        }
        let t = self.time();
        self.holes.retain(|h| h.open(t));
        self.topology_version += 1;
    }

    /// After the last pop the scene is the empty environment; time goes on so renders
    /// and stats keep their cadence.
    fn step_empty(&mut self) -> StepOutcome {
        let start = Instant::now();
        self.clock.step += 1;
        self.clock.time += self.clock.dt;
        self.advance_holes();
        let report = StepReport {
            step: self.clock.step,
            time: self.clock.time,
            dt: self.clock.dt,
            step_ms: start.elapsed().as_secs_f64() * 1e3,
            ..StepReport::default()
        };
        StepOutcome {
            report,
            remesh_ms: 0.0,
            topology_changed: false,
            thickness_ms: 0.0,
        }
    }

    /// The stats line of the step that gave `outcome` (the last one: the state is
    /// measured now), with the pops since the previous line.
    pub fn record(&mut self, outcome: StepOutcome) -> StepRecord {
        let StepOutcome {
            report,
            remesh_ms,
            topology_changed,
            thickness_ms,
        } = outcome;
        let thickness = self.thickness_stats().unwrap_or_default();
        let borders = self.border_stats(thickness.liquid_volume);
        let mins = self.min_thickness_per_bubble();
        let regions = match &self.sim {
            Some(sim) if sim.face_labels().is_some() => {
                let pressures = sim.region_pressures();
                (0..sim.region_volumes().len() as u32)
                    .filter(|&r| sim.is_closed_region(r))
                    .map(|r| RegionStat {
                        region: r,
                        volume: sim.region_volumes()[r as usize],
                        target: sim.region_targets()[r as usize],
                        pressure: pressures[r as usize],
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        let bubbles = match &self.sim {
            Some(sim) => self
                .bubble_ids
                .iter()
                .enumerate()
                .map(|(c, &id)| BubbleStat {
                    bubble: id,
                    volume: sim.volumes()[c],
                    target_volume: sim.target_volumes()[c],
                    min_thickness_nm: mins[c],
                })
                .collect(),
            None => Vec::new(),
        };
        StepRecord {
            report,
            vertices: self.positions().len(),
            faces: self.triangles().len(),
            quality: if self.sim.is_some() {
                MeshQuality::measure(self.positions(), self.triangles())
            } else {
                MeshQuality::default()
            },
            remesh_ms,
            topology_changed,
            thickness,
            wire_absorbed_volume: self.flow.as_ref().map_or(0.0, |f| f.absorbed),
            liquid_supplied: self.flow.as_ref().map_or(0.0, |f| f.supplied),
            evaporated_volume: self.flow.as_ref().map_or(0.0, |f| f.evaporated),
            liquid_removed: self.liquid_removed,
            thickness_ms,
            events: std::mem::take(&mut self.pending),
            topology_events: std::mem::take(&mut self.pending_topology),
            foam: self
                .face_labels()
                .map(|_| FoamMetrics::measure(self.positions(), self.triangles())),
            bubbles,
            regions,
            borders,
        }
    }

    /// Removes bubble `bubble` (its scene index) from the scene: its vertices, faces,
    /// velocities, film thickness, target volume and IOR go, the others are renumbered
    /// and keep their values bit for bit. Returns the event (also reported with the next
    /// stats line), or `None` when that bubble is not (or no longer) there.
    ///
    /// In a foam bubble `bubble` is region `bubble + 1` and its outer wall bursts
    /// ([`Self::pop_wall`]): that is reported as a [`TopologyEvent`] (`burst`), not as
    /// a pop, so this returns `None`; an inner cell (no wall to the air) is an error.
    pub fn pop(
        &mut self,
        bubble: usize,
        reason: BurstReason,
    ) -> Result<Option<BurstEvent>, RunError> {
        if self.face_labels().is_some() {
            self.pop_foam_bubble(bubble, reason)?;
            return Ok(None);
        }
        let Some(c) = self.bubble_ids.iter().position(|&b| b == bubble) else {
            return Ok(None);
        };
        // The survivors keep their liquid, measured on the areas they have now.
        self.flush_film()?;
        let Some(sim) = self.sim.as_mut() else {
            return Ok(None);
        };
        let (step, time) = (sim.step_count(), sim.time());
        // Its liquid on the areas the stats measure (the flow's, else the lumped ones).
        let areas = match &self.flow {
            Some(flow) => flow.solver.areas().to_vec(),
            None => crate::geometry::lumped_mass(sim.positions(), sim.triangles(), sim.topology()),
        };
        let liquid_removed: f64 = areas
            .iter()
            .zip(&self.thickness_nm)
            .zip(sim.component_of_vertex())
            .filter(|(_, &cv)| cv == c as u32)
            .map(|((a, h), _)| a * h)
            .sum();
        let removed = sim
            .remove_component(c as u32)
            .at(|| format!("popping bubble {bubble}"))?;
        let (s_h, g_h) = removed.split(&self.thickness_nm);
        let (seed, min_h) =
            g_h.iter().enumerate().fold(
                (0, f64::INFINITY),
                |b, (i, &h)| if h < b.1 { (i, h) } else { b },
            );
        let event = BurstEvent {
            bubble,
            reason,
            step,
            time,
            min_thickness_nm: min_h,
            vertices: removed.positions.len(),
            faces: removed.triangles.len(),
            liquid_removed,
        };
        self.liquid_removed += liquid_removed;
        if removed.was_last {
            self.sim = None;
        } else if let Some(flow) = &mut self.flow {
            flow.solver
                .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                .at(|| format!("popping bubble {bubble}"))?;
        }
        self.thickness_nm = s_h;
        self.bubble_ids.remove(c);
        let ior = self.ior.remove(c);
        if self.hole_duration > 0.0 {
            self.holes.push(Hole::new(
                removed.positions,
                removed.triangles,
                g_h,
                ior,
                seed,
                event.time,
                self.hole_duration,
            ));
        }
        self.topology_version += 1;
        self.pending.push(event.clone());
        Ok(Some(event))
    }

    /// Pops not yet reported, taken out (so the next stats line will not repeat them).
    pub fn take_events(&mut self) -> Vec<BurstEvent> {
        std::mem::take(&mut self.pending)
    }

    /// Topology changes not yet reported, taken out (as [`Self::take_events`]).
    pub fn take_topology_events(&mut self) -> Vec<TopologyEvent> {
        std::mem::take(&mut self.pending_topology)
    }

    /// Queues a topology change for the next stats line.
    fn push_topology_event(&mut self, event: TopologyEvent) {
        self.liquid_removed += event.liquid_removed;
        self.pending_topology.push(event);
    }

    /// Whether the film thickness changes by itself (the run has a film flow).
    pub fn has_film_flow(&self) -> bool {
        self.flow.is_some() && self.sim.is_some()
    }

    /// The films of popped bubbles whose rupture hole is still opening (render only:
    /// they are not simulated), as positions, triangles and thickness in nm.
    pub fn hole_meshes(&self) -> Vec<HoleFilm> {
        let t = self.time();
        self.holes.iter().filter_map(|h| h.remaining(t)).collect()
    }

    /// Liquid volume ∫h dA (nm × scene area) and min/mean/max thickness, on the current
    /// barycentric areas (the ones the flow and the remesher conserve against).
    pub fn thickness_stats(&self) -> Result<ThicknessStats, RunError> {
        let Some(sim) = &self.sim else {
            return Ok(ThicknessStats::default());
        };
        let stats = match &self.flow {
            // The areas of the last update: the liquid the flow holds, exactly, also
            // while an interval is pending (and no extra pass over the mesh).
            Some(flow) => flow
                .solver
                .stats(&self.thickness_nm, sim.component_of_vertex()),
            None => crate::thickness::thickness_stats(
                &self.thickness_nm,
                &crate::geometry::lumped_mass(sim.positions(), sim.triangles(), sim.topology()),
                sim.component_of_vertex(),
            ),
        };
        stats.at(|| "thickness stats".into())
    }

    /// Brings the film up to the current surface, so that [`Self::thickness_nm`]
    /// belongs to this state (the flow otherwise advances every few steps, see
    /// `FilmCadence`): for reading or exporting the film between steps. Like an
    /// exported step, this changes how the later film steps are cut, not what they
    /// conserve.
    pub fn flush_film(&mut self) -> Result<(), RunError> {
        if let (Some(sim), Some(flow)) = (&self.sim, &mut self.flow) {
            flow.flush(
                &mut self.thickness_nm,
                self.borders.as_mut(),
                sim,
                self.clock.dt,
            )?;
        }
        Ok(())
    }

    /// Whether exports carry region labels: a foam, not a single labelled bubble.
    pub fn is_foam(&self) -> bool {
        self.sim
            .as_ref()
            .and_then(|s| s.face_labels())
            .is_some_and(|l| !l.is_single_bubble())
    }

    /// Appends the current state to a USD sequence as its next time sample (create
    /// it with `foam = self.is_foam()`). Like [`export`](Self::export), returns false
    /// and writes nothing once every bubble has popped.
    pub fn export_usd(&mut self, seq: &mut crate::io::usd::UsdSequence) -> Result<bool, RunError> {
        self.flush_film()?;
        let Some(sim) = &self.sim else {
            return Ok(false);
        };
        let labels = sim
            .face_labels()
            .filter(|l| !l.is_single_bubble())
            .map(|l| l.labels.as_slice());
        let film_ior =
            crate::io::vertex_film_ior(seq.path(), sim.component_of_vertex(), &self.ior)?;
        seq.push(&crate::io::usd::UsdFrame {
            positions: sim.positions(),
            triangles: sim.triangles(),
            thickness_nm: &self.thickness_nm,
            film_ior: &film_ior,
            labels,
            time: sim.time(),
            step: sim.step_count(),
        })?;
        Ok(true)
    }

    pub fn soup(&self) -> TriangleSoup {
        TriangleSoup::new(self.positions().to_vec(), self.triangles().to_vec())
    }

    /// Writes the current state as `DIR/frame_NNNNN.{obj,glb}` (N = steps done), with
    /// vertex normals, and in .glb the film ([`crate::io::save_film_glb`]: thickness
    /// as `_THICKNESS`, the refractive index of each vertex's bubble as `_FILM_IOR`).
    /// A foam is written with its labels instead: an OBJ with `frame_NNNNN_flabel.txt`
    /// (HGF's format), or a labelled glTF (per-sheet normals, the same film fields).
    /// Once every bubble has popped there is no mesh to write: returns false, writes
    /// nothing.
    pub fn export(&mut self, dir: &Path, format: &str) -> Result<bool, RunError> {
        let path = dir.join(format!("frame_{:05}.{format}", self.steps_done()));
        self.export_to(&path)
    }

    /// Writes the current state to `path`, the format by its extension: `.obj` (a
    /// foam's labels beside it), `.glb`, or `.usda` (a one-sample USD layer; see
    /// [`export_usd`](Self::export_usd) for sequences). As [`export`](Self::export)
    /// otherwise.
    pub fn export_to(&mut self, path: &Path) -> Result<bool, RunError> {
        let ext = crate::io::extension_lower(path);
        if !matches!(ext.as_str(), "obj" | "glb" | "usda") {
            return Err(crate::io::MeshIoError::UnknownExtension {
                path: path.to_path_buf(),
                ext: format!("{ext} (exports are .obj, .glb or .usda)"),
            }
            .into());
        }
        if ext == "usda" {
            if self.sim.is_none() {
                return Ok(false);
            }
            let mut seq = crate::io::usd::UsdSequence::create(path, self.is_foam())?;
            self.export_usd(&mut seq)?;
            seq.finish()?;
            return Ok(true);
        }
        // The exported film belongs to the exported surface (a run resumed from it
        // with `thickness_file` starts where this one stopped).
        self.flush_film()?;
        let Some(sim) = &self.sim else {
            return Ok(false);
        };
        let path = path.to_path_buf();
        let format = ext.as_str();
        let labels = sim.face_labels().filter(|l| !l.is_single_bubble());
        if format == "glb" {
            // A foam gets one primitive per region pair with per-sheet normals.
            let normals = labels.is_none().then(|| {
                crate::geometry::vertex_normals(sim.positions(), sim.triangles(), sim.topology())
            });
            let h: Vec<f32> = self.thickness_nm.iter().map(|&h| h as f32).collect();
            let film = crate::io::FilmFields {
                thickness_nm: &h,
                film_of_vertex: sim.component_of_vertex(),
                ior: &self.ior,
            };
            crate::io::save_film_glb(&path, &self.soup(), labels, normals.as_deref(), &film)?;
            return Ok(true);
        }
        if let Some(labels) = labels {
            // HGF's pair: the OBJ and `frame_NNNNN_flabel.txt` beside it.
            let foam = LabelledSoup::from_parts(self.soup(), labels.clone());
            crate::io::save_labelled_obj(&path, &foam)?;
            return Ok(true);
        }
        let normals =
            crate::geometry::vertex_normals(sim.positions(), sim.triangles(), sim.topology());
        crate::io::save_mesh(&path, &self.soup(), Some(&normals))?;
        Ok(true)
    }
}
