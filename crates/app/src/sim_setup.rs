//! One driver for the dynamics that `simulate`, `render` and the window share: the scene's
//! [simulation] table becomes `SimParams`, bubbles become a `Simulation`, remeshing runs
//! every K steps with velocity and film thickness carried across, and bubbles pop
//! (rupture threshold, `[[burst]]` schedule, or on demand) without disturbing the others.

use crate::scene::{DtValue, Scene};
use crate::world;
use anyhow::{anyhow, bail, Result};
use bubble_sim::dynamics::{Dt, Integrator, SimParams, Simulation, StepReport, VolumeCorrection};
use bubble_sim::geometry::quality::MeshQuality;
use bubble_sim::thickness::{FilmCadence, ThicknessParams, ThicknessSolver, ThicknessStats};
use bubble_sim::TriangleSoup;
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use std::time::Instant;

/// Parameters from a scene's [simulation] table.
pub fn sim_params(scene: &Scene) -> Result<SimParams> {
    let s = &scene.file.simulation;
    let integrator = match s.integrator.as_str() {
        "semi-implicit" => Integrator::SemiImplicit,
        "implicit" => Integrator::Implicit,
        other => bail!(
            "{}: unknown integrator '{other}' (semi-implicit or implicit)",
            scene.name
        ),
    };
    let volume_correction = match s.volume_correction.as_str() {
        "scale" => VolumeCorrection::Scale,
        "normal" => VolumeCorrection::Normal,
        other => bail!(
            "{}: unknown volume correction '{other}' (scale or normal)",
            scene.name
        ),
    };
    let params = SimParams {
        dt: match s.dt {
            DtValue::Fixed(v) => Dt::Fixed(v),
            DtValue::Named(_) => Dt::Auto,
        },
        surface_tension: s.surface_tension,
        damping: s.damping,
        gravity: DVec3::from(s.gravity),
        integrator,
        volume_correction,
        ..SimParams::default()
    };
    params
        .validate()
        .map_err(|e| anyhow!("{}: {e}", scene.name))?;
    Ok(params)
}

/// Why a bubble popped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BurstReason {
    /// Its thinnest point fell below `[bursting] threshold_nm`.
    Threshold,
    /// A `[[burst]]` entry of the scene.
    Scheduled,
    /// The window's `b` key or button, or another caller of [`SimRun::pop`].
    User,
}

impl BurstReason {
    pub fn as_str(self) -> &'static str {
        match self {
            BurstReason::Threshold => "threshold",
            BurstReason::Scheduled => "scheduled",
            BurstReason::User => "user",
        }
    }
}

/// One pop, as the stats line and the window report it.
#[derive(Clone, Debug, PartialEq)]
pub struct BurstEvent {
    /// The bubble's index in the scene (closed surfaces counted from 0 in scene order);
    /// it never changes when other bubbles pop, so logs can follow a bubble.
    pub bubble: usize,
    pub reason: BurstReason,
    /// Steps done and simulated time when it popped.
    pub step: u64,
    pub time: f64,
    pub min_thickness_nm: f64,
    /// Vertices and faces the bubble had.
    pub vertices: usize,
    pub faces: usize,
}

impl BurstEvent {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "event": "burst",
            "bubble": self.bubble,
            "reason": self.reason.as_str(),
            "step": self.step,
            "time": self.time,
            "min_thickness_nm": self.min_thickness_nm,
            "vertices": self.vertices,
            "faces": self.faces,
        })
    }
}

/// Per-bubble figures of a stats line, keyed by the scene index.
#[derive(Clone, Debug, PartialEq)]
pub struct BubbleStat {
    pub bubble: usize,
    pub volume: f64,
    pub target_volume: f64,
    pub min_thickness_nm: f64,
}

/// Everything one step of `bubble simulate` reports.
pub struct StepRecord {
    pub report: StepReport,
    pub vertices: usize,
    pub faces: usize,
    pub quality: MeshQuality,
    pub remesh_ms: f64,
    pub topology_changed: bool,
    pub thickness: ThicknessStats,
    /// Liquid (nm × area) the open films have given their wires since the start.
    pub wire_absorbed_volume: f64,
    pub thickness_ms: f64,
    /// Pops since the previous line (this step's, and user pops made between steps).
    pub events: Vec<BurstEvent>,
    /// The live bubbles after the step.
    pub bubbles: Vec<BubbleStat>,
}

impl StepRecord {
    pub fn to_json(&self) -> serde_json::Value {
        let r = &self.report;
        serde_json::json!({
            "step": r.step,
            "time": r.time,
            "dt": r.dt,
            "vertices": self.vertices,
            "faces": self.faces,
            "volume": r.volume,
            "area": r.area,
            "volume_error": r.volume_error,
            "edge_length_mean": self.quality.edge_length_mean,
            "edge_length_cv": self.quality.edge_length_cv,
            "valence6_fraction": self.quality.valence6_fraction,
            "min_angle_deg": self.quality.min_angle_deg,
            "step_ms": r.step_ms,
            "remesh_ms": self.remesh_ms,
            "topology_changed": self.topology_changed,
            "liquid_volume": self.thickness.liquid_volume,
            "wire_absorbed_volume": self.wire_absorbed_volume,
            "thickness_min_nm": self.thickness.min_nm,
            "thickness_mean_nm": self.thickness.mean_nm,
            "thickness_max_nm": self.thickness.max_nm,
            "black_area_fraction": self.thickness.black_area_fraction,
            "thickness_ms": self.thickness_ms,
            "bubbles": self.bubbles.iter().map(|b| serde_json::json!({
                "bubble": b.bubble,
                "volume": b.volume,
                "target_volume": b.target_volume,
                "thickness_min_nm": b.min_thickness_nm,
            })).collect::<Vec<_>>(),
            "events": self.events.iter().map(BurstEvent::to_json).collect::<Vec<_>>(),
        })
    }
}

/// When a `[[burst]]` entry fires.
#[derive(Clone, Copy, Debug)]
enum Trigger {
    Step(u64),
    Time(f64),
}

#[derive(Clone, Debug)]
struct Scheduled {
    bubble: usize,
    at: Trigger,
    done: bool,
}

/// Step counter and clock that keep running once every bubble has popped (there is no
/// `Simulation` then: it cannot hold an empty mesh).
#[derive(Clone, Copy, Debug)]
struct Clock {
    step: u64,
    time: f64,
    dt: f64,
}

/// A popped bubble's film as the renderers show it while the rupture hole opens: frozen
/// where it popped, losing every face within a geodesic radius of the rupture point
/// that grows linearly to the whole film over `duration`.
#[derive(Clone, Debug)]
struct Hole {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    thickness: Vec<f64>,
    /// Geodesic (edge-path) distance of each vertex from the rupture point.
    dist: Vec<f64>,
    reach: f64,
    start: f64,
    duration: f64,
}

impl Hole {
    fn new(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        thickness: Vec<f64>,
        seed: usize,
        start: f64,
        duration: f64,
    ) -> Self {
        let dist = edge_path_distances(&positions, &triangles, seed);
        let reach = dist
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        Self {
            positions,
            triangles,
            thickness,
            dist,
            reach,
            start,
            duration,
        }
    }

    fn open(&self, time: f64) -> bool {
        time < self.start + self.duration
    }

    /// The faces still there at `time`, as a compact mesh (None once nothing is left).
    fn remaining(&self, time: f64) -> Option<HoleFilm> {
        let r = self.reach * ((time - self.start) / self.duration).clamp(0.0, 1.0);
        let mut remap = vec![u32::MAX; self.positions.len()];
        let (mut pos, mut tris, mut h) = (Vec::new(), Vec::new(), Vec::new());
        for t in &self.triangles {
            if t.iter().any(|&v| self.dist[v as usize] <= r) {
                continue;
            }
            tris.push(t.map(|v| {
                let v = v as usize;
                if remap[v] == u32::MAX {
                    remap[v] = pos.len() as u32;
                    pos.push(self.positions[v]);
                    h.push(self.thickness[v]);
                }
                remap[v]
            }));
        }
        (!tris.is_empty()).then_some(HoleFilm {
            positions: pos,
            triangles: tris,
            thickness_nm: h,
        })
    }
}

/// What is left of a popped bubble's film while its hole opens.
#[derive(Clone, Debug, PartialEq)]
pub struct HoleFilm {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub thickness_nm: Vec<f64>,
}

/// Dijkstra over the mesh edges from `seed`.
fn edge_path_distances(positions: &[DVec3], triangles: &[[u32; 3]], seed: usize) -> Vec<f64> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = positions.len();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
    }
    // Non-negative f64 distances order like their bit patterns.
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    if seed < n {
        dist[seed] = 0.0;
        heap.push(Reverse((0u64, seed as u32)));
    }
    while let Some(Reverse((d, v))) = heap.pop() {
        let d = f64::from_bits(d);
        if d > dist[v as usize] {
            continue;
        }
        for &w in &adj[v as usize] {
            let nd = d + positions[v as usize].distance(positions[w as usize]);
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                heap.push(Reverse((nd.to_bits(), w)));
            }
        }
    }
    dist
}

/// The film flow of a run: its solver, advanced every few steps (see
/// [`FilmCadence`]) and always before anything measures the liquid on the current
/// areas (a remesh, a pop).
struct Flow {
    params: ThicknessParams,
    solver: ThicknessSolver,
    cadence: FilmCadence,
    /// Liquid the open films' rims have given their wires so far.
    absorbed: f64,
}

impl Flow {
    /// Advances the film over `interval` seconds ending now, then sizes the next
    /// interval for steps of `dt`.
    fn advance(
        &mut self,
        thickness_nm: &mut [f64],
        sim: &Simulation,
        interval: f64,
        dt: f64,
    ) -> std::result::Result<(), bubble_sim::thickness::ThicknessError> {
        let p = &self.params;
        let gravity = p.gravity.map_or(sim.params().gravity, glam::DVec3::from);
        let info = self.solver.step(
            thickness_nm,
            sim.positions(),
            sim.triangles(),
            sim.topology(),
            gravity,
            interval,
            sim.time(),
            p,
        )?;
        self.cadence.advanced(&info, interval, dt, p);
        self.absorbed += info.absorbed_volume;
        Ok(())
    }

    /// Applies the interval still pending, so the thickness belongs to the current
    /// surface (`dt`: the dynamics' step size).
    fn flush(&mut self, thickness_nm: &mut [f64], sim: &Simulation, dt: f64) -> Result<()> {
        if let Some(interval) = self.cadence.take_pending() {
            self.advance(thickness_nm, sim, interval, dt)
                .map_err(|e| anyhow!("film thickness flow: {e}"))?;
        }
        Ok(())
    }
}

/// A running simulation of a scene's bubbles.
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
    remesh: crate::remeshing::Remesher,
    /// The loaded mesh's mean edge length: the remeshing target when none is given.
    auto_edge: f64,
    /// Bumped whenever the triangle list changed, so renderers know to rebuild.
    pub topology_version: u64,
    /// The film flow, when the scene asks for one; the solver's edge lists follow
    /// the mesh through remeshing.
    flow: Option<Flow>,
    threshold_nm: Option<f64>,
    hole_duration: f64,
    schedule: Vec<Scheduled>,
    /// Pops not yet reported in a stats line.
    pending: Vec<BurstEvent>,
    holes: Vec<Hole>,
    /// Scripted velocity of each wire (scene units/s), by wire.
    wire_velocity: Vec<DVec3>,
    /// Displacement asked for (by the window's keys) and not yet applied, by wire.
    wire_nudge: Vec<DVec3>,
    /// Which `[[wire_film]]` each wire belongs to.
    wire_film: Vec<usize>,
    /// Bumped whenever a wire moved, so renderers redraw it.
    pub wires_version: u64,
    /// Advance the film at the next step whatever the cadence says.
    film_due: bool,
}

/// Largest part of a nudge applied in one step, in target edge lengths: the film
/// needs a step to follow its wire, and a jump of a whole edge can fold the
/// triangles along it first.
const NUDGE_PER_STEP: f64 = 0.05;

impl SimRun {
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        let params = sim_params(scene)?;
        let bubbles = world::load_bubbles(scene)?;
        Self::from_bubbles(scene, bubbles, params)
    }

    /// Like [`SimRun::from_scene`] with the bubbles already loaded and the parameters
    /// given (the window edits both); the rest (remeshing, film, bursting) comes from
    /// the scene.
    pub fn from_bubbles(scene: &Scene, bubbles: world::Bubbles, params: SimParams) -> Result<Self> {
        let n_bubbles = bubbles.ior.len();
        let mut schedule = Vec::new();
        for (i, b) in scene.file.bursts.iter().enumerate() {
            if b.bubble >= n_bubbles {
                bail!(
                    "{}: [[burst]] {i}: bubble {} does not exist (the scene has {n_bubbles} bubble{}, numbered from 0)",
                    scene.name,
                    b.bubble,
                    if n_bubbles == 1 { "" } else { "s" }
                );
            }
            let at = match (b.step, b.time) {
                (Some(s), _) => Trigger::Step(s),
                (None, Some(t)) => Trigger::Time(t),
                (None, None) => bail!("{}: [[burst]] {i}: no time or step", scene.name),
            };
            schedule.push(Scheduled {
                bubble: b.bubble,
                at,
                done: false,
            });
        }
        let auto_edge =
            MeshQuality::measure(&bubbles.soup.positions, &bubbles.soup.triangles).edge_length_mean;
        let mut remesh = crate::remeshing::Remesher::new(scene, &bubbles.soup)?;
        // Wire films: split rim edges land on the wire, rim vertices never move.
        remesh.params.wires = bubbles.wires.clone();
        let mut thickness_nm = bubbles.thickness_nm;
        let mut sim = Simulation::with_params(bubbles.soup, bubbles.component, params)
            .map_err(|e| anyhow!("{}: {e}", scene.name))?;
        // Input meshes are rarely isotropic (a scanned bunny has 3° slivers and valence-6
        // fraction 0.3); the flow folds such triangles within a few steps, so the film
        // starts from a remeshed surface whenever remeshing is on.
        if scene.file.simulation.remesh_every > 0 {
            remesh.run(&mut sim, &mut thickness_nm)?;
        }
        let flow = match &scene.file.film {
            Some(p) => Some(Flow {
                params: p.clone(),
                solver: ThicknessSolver::new(sim.positions(), sim.triangles(), sim.topology())
                    .map_err(|e| anyhow!("{}: {e}", scene.name))?,
                cadence: FilmCadence::default(),
                absorbed: 0.0,
            }),
            None => None,
        };
        let clock = Clock {
            step: 0,
            time: 0.0,
            dt: sim.next_dt(),
        };
        let bursting = scene.file.bursting.as_ref();
        let wire_velocity = bubbles
            .wire_film
            .iter()
            .enumerate()
            .map(|(w, &f)| {
                let v = &scene.file.wire_films[f].wire_velocity;
                // The film's wires are numbered from its first one.
                let first = bubbles.wire_film.iter().position(|&g| g == f).unwrap_or(0);
                match v.len() {
                    0 => DVec3::ZERO,
                    1 => DVec3::from(v[0]),
                    _ => DVec3::from(v[w - first]),
                }
            })
            .collect::<Vec<_>>();
        Ok(Self {
            wire_nudge: vec![DVec3::ZERO; wire_velocity.len()],
            wire_velocity,
            wire_film: bubbles.wire_film,
            wires_version: 0,
            film_due: false,
            flow,
            sim: Some(sim),
            thickness_nm,
            bubble_ids: (0..n_bubbles).collect(),
            ior: bubbles.ior,
            clock,
            remesh_every: scene.file.simulation.remesh_every,
            remesh,
            auto_edge,
            topology_version: 0,
            threshold_nm: bursting.and_then(|b| b.threshold_nm),
            hole_duration: bursting.map_or(0.0, |b| b.hole_duration),
            schedule,
            pending: Vec::new(),
            holes: Vec::new(),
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

    /// Simulation component of each vertex; component `c` is bubble `bubble_ids()[c]`.
    pub fn component_of_vertex(&self) -> &[u32] {
        self.sim.as_ref().map_or(&[], |s| s.component_of_vertex())
    }

    /// Scene index of each live bubble, by component.
    pub fn bubble_ids(&self) -> &[usize] {
        &self.bubble_ids
    }

    /// Film refractive index of each live bubble, by component.
    pub fn bubble_ior(&self) -> &[f64] {
        &self.ior
    }

    pub fn set_params(&mut self, params: SimParams) -> Result<()> {
        params.validate().map_err(|e| anyhow!("{e}"))?;
        if let Some(sim) = &mut self.sim {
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
    /// are due (threshold first, then the schedule).
    pub fn step(&mut self) -> Result<StepRecord> {
        let Some(sim) = self.sim.as_mut() else {
            return Ok(self.step_empty());
        };
        let mut report = sim.step()?;
        Self::move_wires(
            sim,
            &mut self.remesh.params,
            &self.wire_velocity,
            &mut self.wire_nudge,
            report.dt,
            &mut self.wires_version,
        )?;
        let remesh_due = self.remesh_every > 0 && report.step % self.remesh_every as u64 == 0;
        let t = Instant::now();
        if let Some(flow) = &mut self.flow {
            // The remesher measures the liquid on the current areas: no interval may
            // be pending then.
            let force = remesh_due || std::mem::take(&mut self.film_due);
            if let Some(interval) = flow.cadence.tick(report.dt, force) {
                flow.advance(&mut self.thickness_nm, sim, interval, report.dt)
                    .map_err(|e| anyhow!("film thickness flow at step {}: {e}", report.step))?;
            }
        }
        let thickness_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut remesh_ms = 0.0;
        let mut topology_changed = false;
        if remesh_due {
            let t = Instant::now();
            topology_changed = self.remesh.run(sim, &mut self.thickness_nm)?;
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
                    .map_err(|e| anyhow!("after remeshing: {e}"))?;
            }
        }
        self.clock = Clock {
            step: report.step,
            time: report.time,
            dt: report.dt,
        };
        let popped = self.pops_due(report.step, report.time, report.dt)?;
        if popped {
            topology_changed = true;
            self.refresh_report(&mut report);
        }
        self.advance_holes();
        Ok(self.record(report, remesh_ms, topology_changed, thickness_ms))
    }

    /// Makes the next step advance the film even if the cadence would wait, so
    /// that step's thickness (and stats) belong to its surface exactly: for a step
    /// that is exported or shown.
    pub fn advance_film_next_step(&mut self) {
        self.film_due = true;
    }

    /// The wires the open films span, where they are now.
    pub fn wires(&self) -> &[bubble_sim::wire::Wire] {
        &self.remesh.params.wires
    }

    /// Which `[[wire_film]]` entry each of [`Self::wires`] belongs to.
    pub fn wire_films(&self) -> &[usize] {
        &self.wire_film
    }

    /// Moves wire `wire` by `by` over the next steps (a few hundredths of an edge
    /// per step); false when there is no such wire.
    pub fn nudge_wire(&mut self, wire: usize, by: DVec3) -> bool {
        match self.wire_nudge.get_mut(wire) {
            Some(n) if by.is_finite() => {
                *n += by;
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
        let frames: Vec<_> = self.wires().iter().map(|w| w.frame()).collect();
        for (i, &(center, axis, size)) in frames.iter().enumerate() {
            let others: Vec<DVec3> = frames
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, f)| f.0)
                .collect();
            let mut dir = axis;
            if !others.is_empty() {
                let mid = others.iter().sum::<DVec3>() / others.len() as f64;
                if axis.dot(center - mid) < 0.0 {
                    dir = -axis;
                }
            }
            if !apart {
                dir = -dir;
            }
            self.nudge_wire(i, dir * (0.025 * size));
        }
        !frames.is_empty()
    }

    /// This step's share of each wire's motion (its velocity over `dt` plus part of
    /// any nudge): the wire and the film vertices pinned to it move together.
    fn move_wires(
        sim: &mut Simulation,
        remesh: &mut bubble_sim::remesh::RemeshParams,
        velocity: &[DVec3],
        nudge: &mut [DVec3],
        dt: f64,
        version: &mut u64,
    ) -> Result<()> {
        let max_nudge = NUDGE_PER_STEP * remesh.target_edge.unwrap_or(0.0);
        let moves: Vec<DVec3> = velocity
            .iter()
            .zip(nudge.iter_mut())
            .map(|(&v, n)| {
                let part = if n.length() <= max_nudge {
                    *n
                } else {
                    *n * (max_nudge / n.length())
                };
                *n -= part;
                v * dt + part
            })
            .collect();
        if moves.iter().all(|m| *m == DVec3::ZERO) {
            return Ok(());
        }
        let wires = &remesh.wires;
        sim.move_pinned(|_, p| {
            let nearest = wires
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.distance(p).total_cmp(&b.1.distance(p)));
            match nearest {
                Some((w, _)) => p + moves[w],
                None => p,
            }
        })
        .map_err(|e| anyhow!("moving the wires: {e}"))?;
        for (w, m) in remesh.wires.iter_mut().zip(&moves) {
            if *m != DVec3::ZERO {
                *w = w.transformed(|p| p + *m);
            }
        }
        *version += 1;
        Ok(())
    }

    /// Rupture and schedule; true when anything popped.
    fn pops_due(&mut self, step: u64, time: f64, dt: f64) -> Result<bool> {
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
        for i in 0..self.schedule.len() {
            let s = &self.schedule[i];
            // Accumulated time may land a hair short of a round `time`.
            let due = match s.at {
                Trigger::Step(n) => step >= n,
                Trigger::Time(t) => time >= t - 1e-6 * dt,
            };
            if due && !s.done {
                self.schedule[i].done = true;
                let id = self.schedule[i].bubble;
                self.pop(id, BurstReason::Scheduled)?;
            }
        }
        Ok(self.pending.len() > before)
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
    fn step_empty(&mut self) -> StepRecord {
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
        self.record(report, 0.0, false, 0.0)
    }

    fn record(
        &mut self,
        report: StepReport,
        remesh_ms: f64,
        topology_changed: bool,
        thickness_ms: f64,
    ) -> StepRecord {
        let thickness = self.thickness_stats().unwrap_or_default();
        let mins = self.min_thickness_per_bubble();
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
            thickness_ms,
            events: std::mem::take(&mut self.pending),
            bubbles,
        }
    }

    /// Removes bubble `bubble` (its scene index) from the scene: its vertices, faces,
    /// velocities, film thickness, target volume and IOR go, the others are renumbered
    /// and keep their values bit for bit. Returns the event (also reported with the next
    /// stats line), or `None` when that bubble is not (or no longer) there.
    pub fn pop(&mut self, bubble: usize, reason: BurstReason) -> Result<Option<BurstEvent>> {
        let Some(c) = self.bubble_ids.iter().position(|&b| b == bubble) else {
            return Ok(None);
        };
        let Some(sim) = self.sim.as_mut() else {
            return Ok(None);
        };
        // The survivors keep their liquid, measured on the areas they have now.
        if let Some(flow) = &mut self.flow {
            flow.flush(&mut self.thickness_nm, sim, self.clock.dt)?;
        }
        let c = c as u32;
        let comp = sim.component_of_vertex();
        let (pos, vel) = (sim.positions(), sim.velocities());
        let n = pos.len();
        // New index of each vertex among the survivors, or among the popped ones.
        let mut remap = vec![0u32; n];
        let (mut keep, mut gone) = (0u32, 0u32);
        for (v, &cv) in comp.iter().enumerate() {
            if cv == c {
                remap[v] = gone;
                gone += 1;
            } else {
                remap[v] = keep;
                keep += 1;
            }
        }
        let mut s_pos = Vec::with_capacity(keep as usize);
        let mut s_vel = Vec::with_capacity(keep as usize);
        let mut s_h = Vec::with_capacity(keep as usize);
        let mut s_comp = Vec::with_capacity(keep as usize);
        let (mut g_pos, mut g_h) = (Vec::new(), Vec::new());
        for v in 0..n {
            if comp[v] == c {
                g_pos.push(pos[v]);
                g_h.push(self.thickness_nm[v]);
            } else {
                s_pos.push(pos[v]);
                s_vel.push(vel[v]);
                s_h.push(self.thickness_nm[v]);
                s_comp.push(if comp[v] > c { comp[v] - 1 } else { comp[v] });
            }
        }
        let (mut s_tris, mut g_tris) = (Vec::new(), Vec::new());
        for t in sim.triangles() {
            let local = t.map(|v| remap[v as usize]);
            if comp[t[0] as usize] == c {
                g_tris.push(local);
            } else {
                s_tris.push(local);
            }
        }
        let (seed, min_h) =
            g_h.iter().enumerate().fold(
                (0, f64::INFINITY),
                |b, (i, &h)| if h < b.1 { (i, h) } else { b },
            );
        let event = BurstEvent {
            bubble,
            reason,
            step: sim.step_count(),
            time: sim.time(),
            min_thickness_nm: min_h,
            vertices: g_pos.len(),
            faces: g_tris.len(),
        };
        let mut targets = sim.target_volumes().to_vec();
        targets.remove(c as usize);
        if s_pos.is_empty() {
            self.sim = None;
        } else {
            sim.replace_mesh(
                TriangleSoup::new(s_pos, s_tris),
                s_comp,
                s_vel,
                Some(targets),
            )
            .map_err(|e| anyhow!("popping bubble {bubble}: {e}"))?;
            if let Some(flow) = &mut self.flow {
                flow.solver
                    .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                    .map_err(|e| anyhow!("popping bubble {bubble}: {e}"))?;
            }
        }
        self.thickness_nm = s_h;
        self.bubble_ids.remove(c as usize);
        self.ior.remove(c as usize);
        if self.hole_duration > 0.0 {
            self.holes.push(Hole::new(
                g_pos,
                g_tris,
                g_h,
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

    /// Whether the film thickness changes by itself (the scene has a `[film]` table).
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
    pub fn thickness_stats(&self) -> Result<ThicknessStats> {
        let Some(sim) = &self.sim else {
            return Ok(ThicknessStats::default());
        };
        let stats = match &self.flow {
            // The areas of the last update: the liquid the flow holds, exactly, also
            // while an interval is pending (and no extra pass over the mesh).
            Some(flow) => flow
                .solver
                .stats(&self.thickness_nm, sim.component_of_vertex()),
            None => bubble_sim::thickness::thickness_stats(
                &self.thickness_nm,
                &bubble_sim::geometry::lumped_mass(
                    sim.positions(),
                    sim.triangles(),
                    sim.topology(),
                ),
                sim.component_of_vertex(),
            ),
        };
        stats.map_err(|e| anyhow!("thickness stats: {e}"))
    }

    pub fn soup(&self) -> TriangleSoup {
        TriangleSoup::new(self.positions().to_vec(), self.triangles().to_vec())
    }

    /// Writes the current state as `DIR/frame_NNNNN.{obj,glb}` (N = steps done), with
    /// vertex normals, and in .glb the film thickness as a `_THICKNESS` attribute. Once
    /// every bubble has popped there is no mesh to write: returns false, writes nothing.
    pub fn export(&mut self, dir: &Path, format: &str) -> Result<bool> {
        let Some(sim) = &self.sim else {
            return Ok(false);
        };
        // The exported film belongs to the exported surface (a run resumed from it
        // with `thickness_file` starts where this one stopped).
        if let Some(flow) = &mut self.flow {
            flow.flush(&mut self.thickness_nm, sim, self.clock.dt)?;
        }
        let path = dir.join(format!("frame_{:05}.{format}", self.steps_done()));
        let normals =
            bubble_sim::geometry::vertex_normals(sim.positions(), sim.triangles(), sim.topology());
        let soup = self.soup();
        if format == "glb" {
            let h: Vec<f32> = self.thickness_nm.iter().map(|&h| h as f32).collect();
            bubble_sim::io::save_glb(&path, &soup, Some(&normals), &[("thickness", &h)])?;
        } else {
            bubble_sim::io::save_mesh(&path, &soup, Some(&normals))?;
        }
        Ok(true)
    }
}

/// A progress bar on stderr (hidden when stats go to stdout, or stderr is not a terminal).
pub fn progress_bar(len: u64, what: &str, hidden: bool) -> ProgressBar {
    let pb = if hidden {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene_text;
    use std::path::PathBuf;

    fn scene(text: &str) -> Scene {
        Scene {
            file: parse_scene_text(text, "test.toml").unwrap(),
            base_dir: PathBuf::from("."),
            name: "test.toml".into(),
        }
    }

    const TWO: &str = "[simulation]\ndt = 0.002\nremesh_every = 0\n\n\
        [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\nthickness_nm = 400\nior = 1.30\n\n\
        [[bubble]]\nmesh = \"icosphere:3\"\nscale = 0.8\ntranslate = [1.5, 0, 0]\nthickness_nm = 600\nior = 1.40\n\n\
        [[bubble]]\nmesh = \"icosphere:1\"\nscale = 0.5\ntranslate = [0, 2, 0]\nthickness_nm = 700\nior = 1.50\n";

    /// Vertex range of component `c` (vertices are ordered by component).
    fn range(run: &SimRun, c: u32) -> std::ops::Range<usize> {
        let comp = run.component_of_vertex();
        let a = comp.iter().position(|&x| x == c).unwrap();
        let b = comp.iter().rposition(|&x| x == c).unwrap() + 1;
        a..b
    }

    /// Scripted wires: the rings of a catenoid pulled apart at ±v carry their rim
    /// vertices exactly (and stay circles), and a nudge lands in full over a few
    /// steps, never more than a small part of an edge per step.
    #[test]
    fn scripted_and_nudged_wires_carry_the_film_rim() {
        let text = "[simulation]\ndt = 0.001\nremesh_every = 5\n\n\
            [[wire_film]]\nmesh = \"rings:1,0.6,24\"\nwire_velocity = [[0, -0.1, 0], [0, 0.1, 0]]\n";
        let mut run = SimRun::from_scene(&scene(text)).unwrap();
        let y = |run: &SimRun| -> Vec<f64> {
            run.wires()
                .iter()
                .map(|w| match w {
                    bubble_sim::wire::Wire::Circle { center, .. } => center.y,
                    other => panic!("a translated ring stays a circle: {other:?}"),
                })
                .collect()
        };
        let y0 = y(&run);
        let steps = 20;
        for _ in 0..steps {
            run.step().unwrap();
        }
        let t = run.time();
        let y1 = y(&run);
        // Which ring is lower is the shape's business; each moved by its velocity.
        let lower = if y0[0] < y0[1] { 0 } else { 1 };
        assert!(
            (y1[lower] - (y0[lower] - 0.1 * t)).abs() < 1e-12,
            "{y0:?} → {y1:?}"
        );
        assert!((y1[1 - lower] - (y0[1 - lower] + 0.1 * t)).abs() < 1e-12);
        assert!(run.wires_version >= steps);
        let sim = run.sim.as_ref().unwrap();
        for &v in sim.pinned() {
            let p = sim.positions()[v as usize];
            let d = run
                .wires()
                .iter()
                .map(|w| w.distance(p))
                .fold(f64::MAX, f64::min);
            assert!(d < 1e-9, "rim vertex {v} is {d} off its wire");
        }

        // A nudge of a tenth of a unit: applied in parts of at most 5% of an edge.
        let mut still = SimRun::from_scene(&scene(
            "[simulation]\ndt = 0.001\nremesh_every = 0\n\n[[wire_film]]\nmesh = \"wand:1,24\"\n",
        ))
        .unwrap();
        assert!(!still.nudge_wire(1, DVec3::X));
        assert!(still.nudge_wire(0, DVec3::new(0.0, 0.0, 0.1)));
        let edge = still.remesh.params.target_edge.unwrap();
        let z = |run: &SimRun| match &run.wires()[0] {
            bubble_sim::wire::Wire::Circle { center, .. } => center.z,
            _ => unreachable!(),
        };
        let mut last = z(&still);
        let mut n = 0;
        while (z(&still) - 0.1).abs() > 1e-12 {
            still.step().unwrap();
            let now = z(&still);
            assert!(
                now - last <= NUDGE_PER_STEP * edge * (1.0 + 1e-9),
                "{}",
                now - last
            );
            last = now;
            n += 1;
            assert!(n < 10_000, "the nudge never completed");
        }
        assert!(
            n > 1,
            "a nudge of 0.1 should take several steps at edge {edge}"
        );
    }

    #[test]
    fn a_popped_bubble_leaves_the_others_untouched() {
        let mut run = SimRun::from_scene(&scene(TWO)).unwrap();
        for _ in 0..5 {
            run.step().unwrap();
        }
        let sim = run.sim.as_ref().unwrap();
        let keep = [range(&run, 0), range(&run, 2)];
        let gone = range(&run, 1);
        let snapshot = |run: &SimRun, r: &std::ops::Range<usize>| {
            let s = run.sim.as_ref().unwrap();
            (
                s.positions()[r.clone()].to_vec(),
                s.velocities()[r.clone()].to_vec(),
                run.thickness_nm[r.clone()].to_vec(),
            )
        };
        let before: Vec<_> = keep.iter().map(|r| snapshot(&run, r)).collect();
        let targets = sim.target_volumes().to_vec();
        let old_tris = sim.triangles().to_vec();
        let faces_gone = sim
            .triangles()
            .iter()
            .filter(|t| sim.component_of_vertex()[t[0] as usize] == 1)
            .count();
        let (n, f, version) = (
            run.positions().len(),
            run.triangles().len(),
            run.topology_version,
        );

        let e = run
            .pop(1, BurstReason::User)
            .unwrap()
            .expect("bubble 1 is there");
        assert_eq!((e.bubble, e.reason, e.step), (1, BurstReason::User, 5));
        assert_eq!(e.vertices, gone.len());
        assert_eq!(e.faces, faces_gone);
        assert_eq!(run.positions().len(), n - gone.len());
        assert_eq!(run.triangles().len(), f - faces_gone);
        assert!(run.topology_version > version);
        assert_eq!(run.bubble_ids(), &[0, 2]);
        assert_eq!(run.bubble_ior(), &[1.30, 1.50]);
        let sim = run.sim.as_ref().unwrap();
        assert_eq!(sim.num_components(), 2);
        assert_eq!(sim.target_volumes(), &[targets[0], targets[2]]);
        // The survivors, renumbered 0 and 1, are bit-for-bit what they were.
        for (c, b) in before.iter().enumerate() {
            let r = range(&run, c as u32);
            assert_eq!(&snapshot(&run, &r), b, "bubble {}", run.bubble_ids()[c]);
        }
        // Their faces are the old ones, the third bubble's shifted by the removed block.
        let shift = gone.len() as u32;
        let expect: Vec<[u32; 3]> = old_tris
            .iter()
            .filter(|t| !gone.contains(&(t[0] as usize)))
            .map(|t| t.map(|v| if v as usize >= gone.end { v - shift } else { v }))
            .collect();
        assert_eq!(run.triangles(), &expect[..]);
        // Popping it again does nothing; an unknown bubble neither.
        assert!(run.pop(1, BurstReason::User).unwrap().is_none());
        assert!(run.pop(9, BurstReason::User).unwrap().is_none());
        // The next line reports the pop once, and the survivors keep their volumes.
        let rec = run.step().unwrap();
        assert_eq!(rec.events, vec![e]);
        assert!(
            rec.report.volume_error < 1e-9,
            "{}",
            rec.report.volume_error
        );
        assert_eq!(
            rec.bubbles.iter().map(|b| b.bubble).collect::<Vec<_>>(),
            [0, 2]
        );
        assert!(run.step().unwrap().events.is_empty());
    }

    #[test]
    fn the_survivors_move_as_if_the_popped_bubble_never_was() {
        // Fixed dt, no gravity, per-component volume correction: the bubbles do not
        // interact, so after a pop the others evolve as in a scene without that bubble
        // (up to the summation order of the parallel reductions).
        let mut a = SimRun::from_scene(&scene(TWO)).unwrap();
        let i = TWO.find("[[bubble]]\nmesh = \"icosphere:3\"").unwrap();
        let j = TWO[i..].find("\n\n").unwrap() + i + 2;
        let without = format!("{}{}", &TWO[..i], &TWO[j..]);
        let mut b = SimRun::from_scene(&scene(&without)).unwrap();
        for k in 0..13 {
            if k == 3 {
                a.pop(1, BurstReason::User).unwrap().unwrap();
            }
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_eq!(a.positions().len(), b.positions().len());
        let worst = a
            .positions()
            .iter()
            .zip(b.positions())
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "survivors differ by {worst}");
        assert_eq!(
            a.sim.as_ref().unwrap().target_volumes(),
            b.sim.as_ref().unwrap().target_volumes()
        );
    }

    #[test]
    fn popping_every_bubble_leaves_an_empty_scene_that_keeps_time() {
        let mut run = SimRun::from_scene(&scene(TWO)).unwrap();
        run.step().unwrap();
        let dt = run.time();
        for id in [2, 0, 1] {
            run.pop(id, BurstReason::User).unwrap().unwrap();
        }
        assert!(run.sim.as_ref().is_none());
        assert!(run.positions().is_empty() && run.thickness_nm.is_empty());
        let rec = run.step().unwrap();
        assert_eq!(rec.events.len(), 3);
        assert_eq!((rec.report.step, rec.vertices, rec.faces), (2, 0, 0));
        assert!((run.time() - 2.0 * dt).abs() < 1e-15);
        assert!(rec.to_json()["bubbles"].as_array().unwrap().is_empty());
        let dir = tempfile::tempdir().unwrap();
        assert!(!run.export(dir.path(), "obj").unwrap());
    }

    #[test]
    fn threshold_and_schedule_pop_at_the_right_step() {
        let text = format!(
            "{TWO}\n[film]\ndrainage = 0\nswirl_strength = 0\ndiffusion = 0\nevaporation_rate = 20000\n\n\
             [bursting]\nthreshold_nm = 450\n\n[[burst]]\nbubble = 2\nstep = 3\n"
        );
        let mut run = SimRun::from_scene(&scene(&text)).unwrap();
        // Uniform evaporation of 20000 nm/s × 0.002 s = 40 nm a step: bubble 0 (400 nm)
        // drops below 450 nm after the first step; bubble 1 (600 nm) after the fourth (440 nm);
        // bubble 2 is scheduled after step 3.
        let mut seen = Vec::new();
        for _ in 0..6 {
            let rec = run.step().unwrap();
            for e in &rec.events {
                seen.push((rec.report.step, e.bubble, e.reason));
                assert!(e.reason != BurstReason::Threshold || e.min_thickness_nm < 450.0);
            }
        }
        assert_eq!(
            seen,
            [
                (1, 0, BurstReason::Threshold),
                (3, 2, BurstReason::Scheduled),
                (4, 1, BurstReason::Threshold)
            ]
        );
        assert!(run.sim.as_ref().is_none());
    }

    #[test]
    fn scheduled_bubble_must_exist() {
        let text = format!("{TWO}\n[[burst]]\nbubble = 3\ntime = 0.1\n");
        let msg = format!("{:#}", SimRun::from_scene(&scene(&text)).err().unwrap());
        assert_eq!(
            msg,
            "test.toml: [[burst]] 0: bubble 3 does not exist (the scene has 3 bubbles, numbered from 0)"
        );
    }

    #[test]
    fn the_hole_opens_from_the_thinnest_point_and_closes_after_its_duration() {
        let text = format!("{TWO}\n[bursting]\nhole_duration = 0.01\n");
        let mut run = SimRun::from_scene(&scene(&text)).unwrap();
        run.step().unwrap();
        let e = run.pop(1, BurstReason::User).unwrap().unwrap();
        let holes = run.hole_meshes();
        assert_eq!(holes.len(), 1);
        // Right at the pop only the faces around the rupture point are gone.
        assert!(holes[0].triangles.len() < e.faces && holes[0].triangles.len() > e.faces * 9 / 10);
        let mut last = holes[0].triangles.len();
        let v = run.topology_version;
        run.step().unwrap();
        assert!(
            run.topology_version > v,
            "an opening hole is a topology change"
        );
        while let Some(h) = run.hole_meshes().first().map(|h| h.triangles.len()) {
            assert!(h < last, "the hole grows");
            last = h;
            run.step().unwrap();
        }
        assert!(run.time() >= e.time + 0.01 - 1e-12);
        assert!(run.time() < e.time + 0.01 + 0.0021);
    }
}
