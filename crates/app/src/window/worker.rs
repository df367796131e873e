//! The simulation on its own thread, so the UI never waits for a step.
//!
//! The thread drives a [`SimRun`], the same driver as `bubble simulate` and `bubble
//! render`, so the window gets the initial remesh, the film flow and bursting exactly as
//! the command line does. The UI sends [`Command`]s; the worker answers with
//! [`Snapshot`]s, at most one in flight (a bounded channel, newer state replaces unsent
//! state). A snapshot carries the triangles only when the topology changed since the last
//! snapshot the UI received, the `topologyUpdated` flag of Sun, Hu & Lyu's CS184 bubble demo (2025); otherwise only positions
//! (`verticesUpdated`).

use bubble_render::sim_geometry::{FilmParts, FlatFilms};
use bubble_render::tracer::PropMesh;
use bubble_scene::scene::Scene;
use bubble_sim::dynamics::{SimParams, StepReport};
use bubble_sim::foam::FaceLabels;
use bubble_sim::run::{BurstEvent, BurstReason, RunInput, SimRun};
use glam::Vec3;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub enum Command {
    Play(bool),
    /// Take this many steps, then pause.
    Step(u32),
    /// Back to the scene the worker was started (or last loaded) with: every bubble back.
    Reset,
    Params(SimParams),
    /// A new scene, built on the worker thread (an error comes back in the snapshot).
    Load(Box<Recipe>),
    /// A new film thickness field on the current vertices.
    Thickness(Vec<f64>),
    /// Remesh every `every` steps (`None`: never).
    Remesh {
        every: Option<u32>,
        iterations: usize,
        target_edge: Option<f64>,
    },
    /// Pop the bubble with this scene index now (the `b` key and the panel button). In
    /// a foam the wall `ray` (origin, direction) hits first bursts instead (with
    /// `inner`, the first inner wall along it: Shift+B), nothing when it hits none.
    Pop {
        bubble: usize,
        ray: Option<(Vec3, Vec3)>,
        inner: bool,
    },
    /// Move the wires apart along their axes, or together (the `l` key, Shift+L).
    SpreadWires {
        apart: bool,
    },
    /// Blow into the wand films while true (the `i` key held).
    Blow(bool),
}

/// What a simulation is built from: the scene (its remeshing settings, `[film]`,
/// `[bursting]` and `[[burst]]` tables) and its loaded bubbles, kept for resets.
#[derive(Clone, Debug)]
pub struct Recipe {
    pub scene: Scene,
    pub bubbles: RunInput,
}

impl Recipe {
    fn build(&self, params: SimParams) -> Result<SimRun, String> {
        bubble_scene::scene_run::build_run_with(&self.scene, self.bubbles.clone(), params)
            .map_err(|e| format!("{e:#}"))
    }
}

/// The state after some steps. `triangles` is `Some` exactly when the topology changed.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The live bubbles, then the films of popped bubbles whose hole is still opening.
    pub positions: Vec<Vec3>,
    pub triangles: Option<Arc<Vec<[u32; 3]>>>,
    /// Per-vertex film thickness, sent with every topology change and whenever the
    /// film flow changed it.
    pub thickness_nm: Option<Vec<f32>>,
    /// Simulation component of each vertex ([`super::pick::NO_BUBBLE`] for hole films), with every
    /// topology change.
    pub component: Option<Arc<Vec<u32>>>,
    /// Which film each vertex belongs to and each film's refractive index (the live
    /// bubbles', then each opening hole's), with every topology change: what shades each
    /// bubble with its own film.
    pub films: Option<Arc<FilmParts>>,
    /// A foam's region labels of the simulated faces (the first ones; opening holes
    /// have none), with every topology change: `Some(None)` when the run is not a foam,
    /// so exports write it as `bubble simulate` does.
    pub labels: Option<Option<Arc<FaceLabels>>>,
    /// Scene index of each live bubble, by component.
    pub bubble_ids: Vec<usize>,
    /// Pops since the previous snapshot.
    pub events: Vec<BurstEvent>,
    pub step: u64,
    pub time: f64,
    pub playing: bool,
    pub report: Option<StepReport>,
    pub remesh_ms: Option<f64>,
    pub error: Option<String>,
    /// The wires of open films as tubes to draw, whenever they moved (and at the
    /// start).
    pub wires: Option<Arc<Vec<PropMesh>>>,
}

pub struct SimWorker {
    tx: Sender<Command>,
    rx: Receiver<Snapshot>,
    handle: Option<JoinHandle<()>>,
}

impl SimWorker {
    /// Builds the simulation here (so a bad scene is an error at once, not a panic on the
    /// thread), then starts the thread; `wake` is called after each snapshot (egui's
    /// request_repaint).
    pub fn spawn(
        recipe: Recipe,
        params: SimParams,
        wake: impl Fn() + Send + 'static,
    ) -> Result<Self, String> {
        let run = recipe.build(params)?;
        let (tx, cmd_rx) = mpsc::channel();
        let (snap_tx, rx) = mpsc::sync_channel(1);
        let pool = background_pool("bubble-sim");
        let handle = std::thread::Builder::new()
            .name("bubble-sim".into())
            .spawn(move || {
                let worker = Worker {
                    seen_version: run.topology_version,
                    seen_wires: None,
                    run,
                    recipe,
                    params,
                    last_remesh_ms: None,
                    playing: false,
                    pending_steps: 0,
                    topology_pending: true,
                    thickness_pending: true,
                    dirty: true,
                    last_report: None,
                    events: Vec::new(),
                    error: None,
                    out: snap_tx,
                    wake: Box::new(wake),
                };
                match pool {
                    Some(pool) => pool.install(|| worker.run(cmd_rx)),
                    None => worker.run(cmd_rx),
                }
            })
            .map_err(|e| e.to_string())?;
        Ok(Self {
            tx,
            rx,
            handle: Some(handle),
        })
    }

    pub fn send(&self, c: Command) {
        let _ = self.tx.send(c);
    }

    /// The newest snapshot, if any arrived (older ones are folded in: a topology change
    /// or a thickness field in any of them is kept, and their events are all kept).
    pub fn latest(&self) -> Option<Snapshot> {
        let mut last: Option<Snapshot> = None;
        while let Ok(s) = self.rx.try_recv() {
            last = Some(match last {
                None => s,
                Some(l) => merge(l, s),
            });
        }
        last
    }
}

/// `newer` with what only `older` carried.
fn merge(older: Snapshot, newer: Snapshot) -> Snapshot {
    let mut events = older.events;
    events.extend(newer.events);
    Snapshot {
        triangles: newer.triangles.or(older.triangles),
        component: newer.component.or(older.component),
        films: newer.films.or(older.films),
        labels: newer.labels.or(older.labels),
        thickness_nm: newer.thickness_nm.or(older.thickness_nm),
        wires: newer.wires.or(older.wires),
        events,
        ..newer
    }
}

impl Drop for SimWorker {
    fn drop(&mut self) {
        // Dropping the only command sender ends the thread's loop.
        self.tx = mpsc::channel().0;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

struct Worker {
    run: SimRun,
    recipe: Recipe,
    params: SimParams,
    /// The run's topology version the UI has (or is about to get) triangles for.
    seen_version: u64,
    /// The run's wire version (and step, while a foam's border tubes follow its
    /// films) the UI has tubes for; `None`: none sent yet. Keyed by the step rather
    /// than resent with every snapshot, so a paused path trace keeps accumulating.
    seen_wires: Option<(u64, u64)>,
    last_remesh_ms: Option<f64>,
    playing: bool,
    pending_steps: u32,
    topology_pending: bool,
    thickness_pending: bool,
    dirty: bool,
    last_report: Option<StepReport>,
    events: Vec<BurstEvent>,
    error: Option<String>,
    out: SyncSender<Snapshot>,
    wake: Box<dyn Fn() + Send>,
}

/// The background threads' nice value (Linux; 0 is normal, 19 the lowest priority).
const BACKGROUND_NICE: i32 = 10;

/// Threads for the simulation (its rayon work included) or the window's CPU path tracer,
/// named `{name}-{i}`, at a lower priority than the UI: on a software rasteriser the
/// renderer needs the same cores, and a step that outlasts a frame (icosphere:5 with
/// remeshing) would otherwise take a core from every frame. The work still gets whatever
/// the renderer leaves, the whole machine when the window idles. `None` (the global pool)
/// if the pool cannot be built.
pub(super) fn background_pool(name: &'static str) -> Option<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .thread_name(move |i| format!("{name}-{i}"))
        .start_handler(|_| lower_priority())
        .build()
        .ok()
}

fn lower_priority() {
    // Linux keeps a nice value per thread: `who = 0` is the calling thread alone.
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority only reads its integer arguments.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, BACKGROUND_NICE);
    }
}

/// Simulation time per displayed frame at most: a fast mesh takes several steps a frame,
/// a slow one one step, and the renderer keeps the rest of the frame.
const STEP_BUDGET_MS: u64 = 10;

impl Worker {
    fn run(mut self, cmds: Receiver<Command>) {
        loop {
            let busy = self.playing || self.pending_steps > 0;
            let cmd = if busy || self.dirty {
                match cmds.try_recv() {
                    Ok(c) => Some(c),
                    Err(TryRecvError::Empty) => None,
                    Err(TryRecvError::Disconnected) => return,
                }
            } else {
                match cmds.recv_timeout(Duration::from_millis(50)) {
                    Ok(c) => Some(c),
                    Err(mpsc::RecvTimeoutError::Timeout) => None,
                    Err(mpsc::RecvTimeoutError::Disconnected) => return,
                }
            };
            if let Some(c) = cmd {
                self.handle(c);
                continue;
            }
            // Backpressure: while the UI still holds the last snapshot the worker waits
            // instead of stepping on. Stepping flat out would take every core from the
            // renderer (on lavapipe the rasteriser runs on the same CPUs), so the
            // simulation advances at most one batch per displayed frame.
            if self.dirty && !self.publish() {
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
            if self.playing || self.pending_steps > 0 {
                self.step_for(Duration::from_millis(STEP_BUDGET_MS));
                self.publish();
            }
        }
    }

    fn handle(&mut self, c: Command) {
        match c {
            Command::Play(p) => {
                self.playing = p;
                self.pending_steps = 0;
            }
            Command::Step(n) => {
                self.playing = false;
                self.pending_steps = n;
            }
            Command::Reset => {
                self.rebuild();
            }
            Command::Params(p) => {
                self.params = p;
                if let Err(e) = self.run.set_params(p) {
                    self.error = Some(format!("{e:#}"));
                }
            }
            Command::Load(recipe) => {
                let old = std::mem::replace(&mut self.recipe, *recipe);
                // A scene that does not build leaves the old one running.
                if !self.rebuild() {
                    self.recipe = old;
                }
            }
            Command::Thickness(t) => {
                self.run.set_thickness(t);
                // Not a topology change: the UI already shows the new field.
                return;
            }
            Command::Remesh {
                every,
                iterations,
                target_edge,
            } => {
                let every = every.map_or(0, |k| k as usize);
                self.run.set_remesh(every, iterations, target_edge);
                // A reset starts from the same choice, initial remesh included.
                let s = &mut self.recipe.scene.file.simulation;
                s.remesh_every = every;
                s.remesh_iterations = iterations;
                s.target_edge = target_edge;
                return;
            }
            Command::Pop { bubble, ray, inner } => {
                let result = match self.wall_under(ray, inner) {
                    Some(Some([a, b])) => self.run.pop_wall(a, b, BurstReason::User).map(|_| ()),
                    Some(None) => Ok(()),
                    None => self.run.pop(bubble, BurstReason::User).map(|_| ()),
                };
                match result {
                    Ok(()) => self.events.extend(self.run.take_events()),
                    Err(e) => self.error = Some(format!("{e:#}")),
                }
            }
            Command::SpreadWires { apart } => {
                self.run.spread_wires(apart);
            }
            Command::Blow(on) => {
                self.run.set_blowing(on);
            }
        }
        self.dirty = true;
    }

    /// In a foam, the wall `ray` hits first (with `inner`, the first inner wall), as
    /// `pop_wall`'s arguments: an outer wall as `[bubble region, 0]`, an inner one with
    /// the smaller id first (the region kept); `Some(None)` when it hits none. `None`
    /// for a plain scene.
    fn wall_under(&self, ray: Option<(Vec3, Vec3)>, inner: bool) -> Option<Option<[u32; 2]>> {
        let labels = self.run.face_labels()?;
        let (origin, dir) = ray?;
        let positions: Vec<Vec3> = self.run.positions().iter().map(|p| p.as_vec3()).collect();
        let accept = |f: usize| !inner || !labels.labels[f].contains(&0);
        let face = super::pick::pick_face(&positions, self.run.triangles(), origin, dir, accept);
        Some(face.map(|f| {
            let [a, b] = labels.labels[f];
            if a == 0 || b == 0 {
                [a.max(b), 0]
            } else {
                [a.min(b), a.max(b)]
            }
        }))
    }

    /// A fresh run from the recipe; false (with the error shown) when it does not build.
    fn rebuild(&mut self) -> bool {
        let ok = match self.recipe.build(self.params) {
            Ok(run) => {
                self.run = run;
                self.seen_version = self.run.topology_version;
                self.seen_wires = None;
                self.error = None;
                true
            }
            Err(e) => {
                self.error = Some(e);
                false
            }
        };
        self.playing = false;
        self.pending_steps = 0;
        self.last_report = None;
        self.last_remesh_ms = None;
        self.events.clear();
        self.topology_pending = true;
        self.thickness_pending = true;
        ok
    }

    /// Steps until the budget is spent, so a fast mesh is not throttled to one step a frame.
    fn step_for(&mut self, budget: Duration) {
        let start = Instant::now();
        loop {
            // A bug in a step must not take the window down: it becomes an error message.
            let step =
                match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.run.advance()))
                {
                    Ok(r) => r.map_err(|e| format!("{e:#}")),
                    Err(p) => {
                        let why = p
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_else(|| "unknown cause".into());
                        Err(format!(
                            "simulation: the step failed internally ({why}); paused"
                        ))
                    }
                };
            match step {
                Ok(rec) => {
                    if rec.remesh_ms > 0.0 {
                        self.last_remesh_ms = Some(rec.remesh_ms);
                    }
                    self.events.extend(self.run.take_events());
                    self.last_report = Some(rec.report);
                    self.thickness_pending |= self.run.has_film_flow();
                }
                Err(e) => {
                    self.error = Some(e);
                    self.playing = false;
                    self.pending_steps = 0;
                    self.dirty = true;
                    return;
                }
            }
            self.dirty = true;
            if self.pending_steps > 0 {
                self.pending_steps -= 1;
                if self.pending_steps == 0 {
                    return;
                }
            } else if !self.playing {
                return;
            }
            if start.elapsed() >= budget {
                return;
            }
        }
    }

    /// Offers the current state to the UI; false when the UI still holds the previous one.
    fn publish(&mut self) -> bool {
        // Remeshing, pops and opening holes all bump the run's version.
        if self.run.topology_version != self.seen_version {
            self.seen_version = self.run.topology_version;
            self.topology_pending = true;
        }
        let run = &self.run;
        // Popped films still opening their hole are drawn after the live bubbles.
        let films = FlatFilms::new(run);
        let positions = films.positions();
        let topology = self.topology_pending;
        let triangles = topology.then(|| Arc::new(films.triangles()));
        let component = topology.then(|| Arc::new(films.component()));
        let film_parts = topology.then(|| Arc::new(films.films()));
        let labels = topology.then(|| {
            run.face_labels()
                .filter(|l| !l.is_single_bubble())
                .map(|l| Arc::new(l.clone()))
        });
        let thickness_nm = (topology || self.thickness_pending).then(|| films.thickness_nm());
        let wires_key = (
            run.wires_version,
            if bubble_scene::world::props_move_every_step(&self.recipe.scene, run) {
                run.steps_done()
            } else {
                0
            },
        );
        let wires_changed = self.seen_wires != Some(wires_key);
        let wires = if wires_changed {
            match bubble_scene::world::dynamic_props(&self.recipe.scene, run) {
                Ok(w) => Some(Arc::new(w)),
                Err(e) => {
                    self.error = Some(format!("{e:#}"));
                    None
                }
            }
        } else {
            None
        };
        let snap = Snapshot {
            wires,
            positions,
            triangles,
            thickness_nm,
            component,
            films: film_parts,
            labels,
            bubble_ids: run.bubble_ids().to_vec(),
            events: self.events.clone(),
            step: run.steps_done(),
            time: run.time(),
            playing: self.playing || self.pending_steps > 0,
            report: self.last_report.clone(),
            remesh_ms: self.last_remesh_ms,
            error: self.error.clone(),
        };
        match self.out.try_send(snap) {
            Ok(()) => {
                self.seen_wires = Some(wires_key);
                self.topology_pending = false;
                self.thickness_pending = false;
                self.events.clear();
                self.dirty = false;
                (self.wake)();
                true
            }
            Err(TrySendError::Full(_)) => false,
            Err(TrySendError::Disconnected(_)) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::pick::NO_BUBBLE;
    use super::*;
    use bubble_scene::scene::parse_scene_text;
    use bubble_sim::TriangleSoup;
    use std::path::PathBuf;

    fn recipe(text: &str) -> Recipe {
        let scene = Scene {
            file: parse_scene_text(text, "test.toml").unwrap(),
            base_dir: PathBuf::from("."),
            name: "test.toml".into(),
        };
        let bubbles = bubble_scene::world::load_bubbles(&scene).unwrap();
        Recipe { scene, bubbles }
    }

    fn wait_for(w: &SimWorker, mut pred: impl FnMut(&Snapshot) -> bool) -> Snapshot {
        let start = Instant::now();
        let mut merged: Option<Snapshot> = None;
        loop {
            if let Some(s) = w.latest() {
                let s = match merged.take() {
                    Some(m) => merge(m, s),
                    None => s,
                };
                if pred(&s) {
                    return s;
                }
                merged = Some(s);
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "worker timed out"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    #[test]
    fn steps_reset_and_topology_flag() {
        let r = recipe("[simulation]\nremesh_every = 0\n[[bubble]]\nmesh = \"icosphere:2\"\n");
        let (n, f) = (
            r.bubbles.soup.positions.len(),
            r.bubbles.soup.triangles.len(),
        );
        let w = SimWorker::spawn(r, SimParams::default(), || {}).unwrap();
        // The first snapshot carries the topology.
        let first = wait_for(&w, |_| true);
        assert_eq!(first.triangles.as_ref().map(|t| t.len()), Some(f));
        assert_eq!(first.thickness_nm.as_ref().map(|t| t.len()), Some(n));
        assert_eq!(first.component.as_ref().map(|c| c.len()), Some(n));
        assert_eq!(first.bubble_ids, [0]);
        assert_eq!(first.step, 0);
        w.send(Command::Step(3));
        let s = w_latest_fresh(&w, |s| s.step == 3 && !s.playing);
        // Moved vertices, same topology, no film flow: no triangles or thickness resent.
        assert!(s.triangles.is_none() && s.thickness_nm.is_none());
        assert!(s.report.is_some());
        w.send(Command::Reset);
        let r = wait_for(&w, |s| s.step == 0);
        assert!(r.triangles.is_some(), "a reset is a topology change");
        w.send(Command::Play(true));
        wait_for(&w, |s| s.step >= 5);
        w.send(Command::Play(false));
        let p = wait_for(&w, |s| !s.playing);
        assert!(p.step >= 5);
    }

    /// Like `wait_for`, without folding in older snapshots.
    fn w_latest_fresh(w: &SimWorker, mut pred: impl FnMut(&Snapshot) -> bool) -> Snapshot {
        let start = Instant::now();
        loop {
            if let Some(s) = w.latest() {
                if pred(&s) {
                    return s;
                }
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "worker timed out"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    #[test]
    fn the_worker_remeshes_first_and_sends_the_flowing_film() {
        let r = recipe(
            "[simulation]\nremesh_every = 5\n[[bubble]]\nmesh = \"cube:4\"\nthickness_variation_nm = 300\n[film]\nswirl_strength = 0.5\n",
        );
        let input = r.bubbles.soup.triangles.clone();
        let w = SimWorker::spawn(r, SimParams::default(), || {}).unwrap();
        let first = wait_for(&w, |_| true);
        // The cube's input triangles were remeshed before the first step.
        assert_ne!(first.triangles.as_deref(), Some(&input));
        let h0 = first.thickness_nm.clone().unwrap();
        w.send(Command::Step(2));
        let s = w_latest_fresh(&w, |s| s.step == 2 && !s.playing);
        let h = s.thickness_nm.expect("the flow changed the film");
        assert_eq!(h.len(), h0.len());
        assert_ne!(h, h0);
    }

    /// The wires arrive as tubes with the first snapshot; `l` pulls the catenoid's
    /// rings apart and the moved tubes follow.
    #[test]
    fn wires_are_sent_as_tubes_and_spread_apart_on_request() {
        let r =
            recipe("[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"rings:1,0.8,24\"\n");
        let w = SimWorker::spawn(r, SimParams::default(), || {}).unwrap();
        let first = wait_for(&w, |s| s.wires.is_some());
        let tubes = first.wires.unwrap();
        assert_eq!(tubes.len(), 2);
        let span = |t: &[PropMesh]| {
            let ys = |m: &PropMesh| {
                m.positions.iter().map(|p| p.y).sum::<f32>() / m.positions.len() as f32
            };
            (ys(&t[0]) - ys(&t[1])).abs()
        };
        let before = span(&tubes);
        assert!((before - 0.8).abs() < 1e-3, "{before}");
        w.send(Command::SpreadWires { apart: true });
        w.send(Command::Step(40));
        let moved = wait_for(&w, |s| s.wires.is_some() && s.step >= 40 && !s.playing);
        let after = span(moved.wires.as_ref().unwrap());
        // Each ring moves 2.5% of its radius outward: the gap grows by 0.05.
        assert!((after - before - 0.05).abs() < 1e-3, "{before} → {after}");
    }

    #[test]
    fn pop_removes_one_bubble_and_reset_brings_it_back() {
        let r = recipe(
            "[simulation]\nremesh_every = 0\n\
             [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\n\
             [[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [1.5, 0, 0]\n",
        );
        let n1 = bubble_sim::shapes::icosphere(1).positions.len();
        let w = SimWorker::spawn(r, SimParams::default(), || {}).unwrap();
        let first = wait_for(&w, |_| true);
        let n = first.positions.len();
        assert_eq!(first.bubble_ids, [0, 1]);
        w.send(Command::Pop {
            bubble: 1,
            ray: None,
            inner: false,
        });
        let s = wait_for(&w, |s| !s.events.is_empty());
        assert_eq!(s.bubble_ids, [0]);
        assert_eq!(s.positions.len(), n - n1);
        assert_eq!(s.events.len(), 1);
        let e = &s.events[0];
        assert_eq!((e.bubble, e.reason, e.vertices), (1, BurstReason::User, n1));
        let tris = s.triangles.as_ref().expect("a pop is a topology change");
        assert!(tris
            .iter()
            .flatten()
            .all(|&v| (v as usize) < s.positions.len()));
        assert!(s.component.as_ref().unwrap().iter().all(|&c| c == 0));
        // Steps after the pop do not report it again.
        w.send(Command::Step(2));
        let s = w_latest_fresh(&w, |s| s.step == 2 && !s.playing);
        assert!(s.events.is_empty());
        w.send(Command::Reset);
        let r = wait_for(&w, |s| s.step == 0 && s.bubble_ids.len() == 2);
        assert_eq!(r.positions.len(), n);
    }

    /// In a foam `b` bursts the wall the ray hits first, Shift+B the first inner wall:
    /// down the axis of `double:1,1` that is the wall between its cells (they coalesce
    /// into one closed surface), and a ray that misses the foam bursts nothing.
    #[test]
    fn b_on_a_foam_bursts_the_wall_under_the_cursor() {
        let r = recipe("[simulation]\nremesh_every = 0\n[[cluster]]\nmesh = \"double:1,1\"\n");
        let w = SimWorker::spawn(r, SimParams::default(), || {}).unwrap();
        let first = wait_for(&w, |_| true);
        let faces = first.triangles.as_ref().unwrap().len();
        let miss = (Vec3::new(9.0, 9.0, 9.0), Vec3::X);
        w.send(Command::Pop {
            bubble: 0,
            ray: Some(miss),
            inner: false,
        });
        w.send(Command::Step(1));
        let s = w_latest_fresh(&w, |s| s.step == 1 && !s.playing);
        assert!(s.triangles.is_none() && s.error.is_none(), "{:?}", s.error);
        w.send(Command::Pop {
            bubble: 0,
            ray: Some((Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)),
            inner: true,
        });
        let s = wait_for(&w, |s| s.triangles.is_some() || s.error.is_some());
        assert!(s.error.is_none(), "{:?}", s.error);
        let tris = s.triangles.unwrap();
        assert!(tris.len() < faces);
        // One closed surface: every edge has two faces.
        let mut edges = std::collections::HashMap::new();
        for t in tris.iter() {
            for i in 0..3 {
                let (u, v) = (t[i], t[(i + 1) % 3]);
                *edges.entry((u.min(v), u.max(v))).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&n| n == 2));
    }

    #[test]
    fn an_opening_hole_is_drawn_after_the_live_bubbles_until_it_is_gone() {
        let r = recipe(
            "[simulation]\nremesh_every = 0\ndt = 0.002\n[bursting]\nhole_duration = 0.004\n\
             [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\n\
             [[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [1.5, 0, 0]\n",
        );
        let n0 = bubble_sim::shapes::icosphere(2).positions.len();
        let w = SimWorker::spawn(r, SimParams::default(), || {}).unwrap();
        wait_for(&w, |_| true);
        w.send(Command::Pop {
            bubble: 1,
            ray: None,
            inner: false,
        });
        let s = wait_for(&w, |s| !s.events.is_empty());
        let comp = s.component.as_ref().unwrap();
        let hole = comp.iter().filter(|&&c| c == NO_BUBBLE).count();
        assert!(hole > 0 && comp[..n0].iter().all(|&c| c == 0));
        assert_eq!(s.positions.len(), n0 + hole);
        assert_eq!(s.thickness_nm.as_ref().unwrap().len(), n0 + hole);
        let tris = s.triangles.as_ref().unwrap();
        assert!(tris
            .iter()
            .flatten()
            .all(|&v| (v as usize) < s.positions.len()));
        // Two steps of 0.002 s close a 0.004 s hole.
        w.send(Command::Step(2));
        let s = wait_for(&w, |s| s.step == 2 && !s.playing);
        assert_eq!(s.positions.len(), n0);
        assert_eq!(s.component.as_ref().unwrap().len(), n0);
    }

    #[test]
    fn a_bad_mesh_is_an_error_not_a_panic() {
        let mut r = recipe("[[bubble]]\nmesh = \"icosphere:1\"\n");
        // A face that names a vertex the mesh does not have.
        r.bubbles.soup = TriangleSoup::new(vec![Vec3::ZERO.as_dvec3(); 3], vec![[0, 1, 7]]);
        r.bubbles.component = vec![0; 3];
        r.bubbles.thickness_nm = vec![0.0; 3];
        match SimWorker::spawn(r, SimParams::default(), || {}) {
            Ok(_) => panic!("a bad mesh started a simulation"),
            Err(e) => assert!(e.contains("test.toml"), "{e}"),
        }
    }
}
