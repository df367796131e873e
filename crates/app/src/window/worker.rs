//! The simulation on its own thread, so the UI never waits for a step.
//!
//! The UI sends [`Command`]s; the worker answers with [`Snapshot`]s, at most one in flight
//! (a bounded channel, newer state replaces unsent state). A snapshot carries the triangles
//! only when the topology changed since the last snapshot the UI received, the seed's
//! `topologyUpdated` flag; otherwise only positions (`verticesUpdated`).

use crate::remeshing::Remesher;
use bubble_sim::dynamics::{SimParams, Simulation, StepReport};
use bubble_sim::geometry::quality::MeshQuality;
use bubble_sim::remesh::RemeshParams;
use bubble_sim::TriangleSoup;
use glam::Vec3;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub enum Command {
    Play(bool),
    /// Take this many steps, then pause.
    Step(u32),
    /// Back to the mesh the worker was started (or last loaded) with.
    Reset,
    Params(SimParams),
    Load {
        soup: TriangleSoup,
        component: Vec<u32>,
        thickness_nm: Vec<f64>,
    },
    /// A new film thickness field on the current vertices.
    Thickness(Vec<f64>),
    /// Remesh every `every` steps (`None`: never).
    Remesh {
        every: Option<u32>,
        iterations: usize,
        target_edge: Option<f64>,
    },
}

/// The state after some steps. `triangles` is `Some` exactly when the topology changed.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub positions: Vec<Vec3>,
    pub triangles: Option<Arc<Vec<[u32; 3]>>>,
    /// Per-vertex film thickness, sent with every topology change.
    pub thickness_nm: Option<Vec<f32>>,
    pub step: u64,
    pub time: f64,
    pub playing: bool,
    pub report: Option<StepReport>,
    pub remesh_ms: Option<f64>,
    pub error: Option<String>,
}

pub struct SimWorker {
    tx: Sender<Command>,
    rx: Receiver<Snapshot>,
    handle: Option<JoinHandle<()>>,
}

impl SimWorker {
    /// Starts the thread; `wake` is called after each snapshot (egui's request_repaint).
    pub fn spawn(
        soup: TriangleSoup,
        component: Vec<u32>,
        thickness_nm: Vec<f64>,
        params: SimParams,
        wake: impl Fn() + Send + 'static,
    ) -> Result<Self, String> {
        if thickness_nm.len() != soup.positions.len() {
            return Err(format!(
                "{} thickness values for {} vertices",
                thickness_nm.len(),
                soup.positions.len()
            ));
        }
        let sim = Simulation::with_params(soup.clone(), component.clone(), params)
            .map_err(|e| e.to_string())?;
        let auto_edge = mean_edge(&soup);
        let (tx, cmd_rx) = mpsc::channel();
        let (snap_tx, rx) = mpsc::sync_channel(1);
        let handle = std::thread::Builder::new()
            .name("bubble-sim".into())
            .spawn(move || {
                Worker {
                    sim,
                    initial: (soup, component, thickness_nm.clone()),
                    thickness: thickness_nm,
                    remesher: Remesher::with_params(RemeshParams::default()),
                    auto_edge,
                    user_edge: None,
                    remesh_every: None,
                    last_remesh_ms: None,
                    params,
                    playing: false,
                    pending_steps: 0,
                    topology_pending: true,
                    dirty: true,
                    last_report: None,
                    error: None,
                    out: snap_tx,
                    wake: Box::new(wake),
                }
                .run(cmd_rx)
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

    /// The newest snapshot, if any arrived (older ones are folded in: a topology change in
    /// any of them is kept).
    pub fn latest(&self) -> Option<Snapshot> {
        let mut last: Option<Snapshot> = None;
        while let Ok(s) = self.rx.try_recv() {
            let (tris, thick) = match last {
                Some(l) if s.triangles.is_none() => (l.triangles, l.thickness_nm),
                _ => (s.triangles.clone(), s.thickness_nm.clone()),
            };
            last = Some(Snapshot {
                triangles: tris,
                thickness_nm: thick,
                ..s
            });
        }
        last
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

fn mean_edge(soup: &TriangleSoup) -> f64 {
    MeshQuality::measure(&soup.positions, &soup.triangles).edge_length_mean
}

struct Worker {
    sim: Simulation,
    initial: (TriangleSoup, Vec<u32>, Vec<f64>),
    thickness: Vec<f64>,
    remesher: Remesher,
    /// The loaded mesh's mean edge length: the seed's default target, fixed at load so
    /// a growing bubble keeps its resolution per unit area.
    auto_edge: f64,
    user_edge: Option<f64>,
    remesh_every: Option<u32>,
    last_remesh_ms: Option<f64>,
    params: SimParams,
    playing: bool,
    pending_steps: u32,
    topology_pending: bool,
    dirty: bool,
    last_report: Option<StepReport>,
    error: Option<String>,
    out: SyncSender<Snapshot>,
    wake: Box<dyn Fn() + Send>,
}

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
            if self.playing || self.pending_steps > 0 {
                self.step_for(Duration::from_millis(12));
            }
            if self.dirty && !self.publish() && !busy {
                // The UI has not taken the last snapshot yet: don't spin.
                std::thread::sleep(Duration::from_millis(2));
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
                let (soup, comp, t) = self.initial.clone();
                self.rebuild(soup, comp, t);
            }
            Command::Params(p) => {
                self.params = p;
                if let Err(e) = self.sim.set_params(p) {
                    self.error = Some(e.to_string());
                }
            }
            Command::Load {
                soup,
                component,
                thickness_nm,
            } => {
                self.initial = (soup.clone(), component.clone(), thickness_nm.clone());
                self.rebuild(soup, component, thickness_nm);
            }
            Command::Thickness(t) => {
                if t.len() == self.sim.positions().len() {
                    self.thickness = t;
                }
                // Not a topology change: the UI already shows the new field.
                return;
            }
            Command::Remesh {
                every,
                iterations,
                target_edge,
            } => {
                self.remesh_every = every.filter(|&k| k > 0);
                self.remesher.params.iterations = iterations;
                self.remesher.params.target_edge = target_edge;
                return;
            }
        }
        self.dirty = true;
    }

    fn rebuild(&mut self, soup: TriangleSoup, comp: Vec<u32>, thickness: Vec<f64>) {
        self.auto_edge = mean_edge(&soup);
        self.remesher.params.target_edge = Some(self.user_edge.unwrap_or(self.auto_edge));
        match Simulation::with_params(soup, comp, self.params) {
            Ok(sim) => {
                self.sim = sim;
                self.thickness = thickness;
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        self.playing = false;
        self.pending_steps = 0;
        self.last_report = None;
        self.topology_pending = true;
    }

    /// Steps until the budget is spent, so a fast mesh is not throttled to one step a frame.
    fn step_for(&mut self, budget: Duration) {
        let start = Instant::now();
        loop {
            // A bug in a step must not take the window down: it becomes an error message.
            let step =
                match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.sim.step())) {
                    Ok(r) => r.map_err(|e| e.to_string()),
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
                Ok(r) => {
                    self.last_report = Some(r);
                    self.maybe_remesh();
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

    fn maybe_remesh(&mut self) {
        let Some(k) = self.remesh_every else { return };
        if !self.sim.step_count().is_multiple_of(k as u64) {
            return;
        }
        let start = Instant::now();
        match self.remesher.run(&mut self.sim, &mut self.thickness) {
            Ok(changed) => self.topology_pending |= changed,
            Err(e) => self.error = Some(format!("remeshing: {e:#}")),
        }
        self.last_remesh_ms = Some(start.elapsed().as_secs_f64() * 1e3);
    }

    /// Offers the current state to the UI; false when the UI still holds the previous one.
    fn publish(&mut self) -> bool {
        let snap = Snapshot {
            positions: self.sim.positions().iter().map(|p| p.as_vec3()).collect(),
            triangles: self
                .topology_pending
                .then(|| Arc::new(self.sim.triangles().to_vec())),
            thickness_nm: self
                .topology_pending
                .then(|| self.thickness.iter().map(|&t| t as f32).collect()),
            step: self.sim.step_count(),
            time: self.sim.time(),
            playing: self.playing || self.pending_steps > 0,
            report: self.last_report.clone(),
            remesh_ms: self.last_remesh_ms,
            error: self.error.clone(),
        };
        match self.out.try_send(snap) {
            Ok(()) => {
                self.topology_pending = false;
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
    use super::*;
    use bubble_sim::shapes::icosphere;

    fn wait_for(w: &SimWorker, mut pred: impl FnMut(&Snapshot) -> bool) -> Snapshot {
        let start = Instant::now();
        let mut merged: Option<Snapshot> = None;
        loop {
            if let Some(s) = w.latest() {
                let tris = s.triangles.clone().or(merged.and_then(|m| m.triangles));
                let s = Snapshot {
                    triangles: tris,
                    ..s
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
        let soup = icosphere(2);
        let n = soup.positions.len();
        let w = SimWorker::spawn(
            soup.clone(),
            vec![0; n],
            vec![500.0; n],
            SimParams::default(),
            || {},
        )
        .unwrap();
        // The first snapshot carries the topology.
        let first = wait_for(&w, |_| true);
        assert_eq!(
            first.triangles.as_ref().map(|t| t.len()),
            Some(soup.triangles.len())
        );
        assert_eq!(first.thickness_nm.as_ref().map(|t| t.len()), Some(n));
        assert_eq!(first.step, 0);
        w.send(Command::Step(3));
        let s = wait_for(&w, |s| s.step == 3 && !s.playing);
        // Moved vertices, same topology: no triangles resent.
        assert!(s.triangles.is_none());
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

    #[test]
    fn a_bad_mesh_is_an_error_not_a_panic() {
        let soup = TriangleSoup::new(vec![Vec3::ZERO.as_dvec3(); 3], vec![[0, 1, 2]]);
        assert!(
            SimWorker::spawn(soup, vec![0; 3], vec![0.0; 3], SimParams::default(), || {}).is_err()
        );
    }
}
