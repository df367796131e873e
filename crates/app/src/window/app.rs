//! The eframe application: wires the window's parts together and runs the frame. Each
//! concept keeps its state in a module of its own: [`SceneMirror`] (the scene and the
//! simulation as last heard), [`Viewport`] (camera, view mode, raster preview, the traced
//! image), [`Exports`] (files written, the background sequence) and [`Diagnostics`]
//! (stats, fps, status bar). Heavy work lives on the simulation and trace threads, whose
//! handles this struct holds; this thread only uploads what changed and draws.

use super::autotest::Autotest;
use super::camera::OrbitCamera;
use super::diagnostics::Diagnostics;
use super::exports::{self, Exports};
use super::file_dialog::FileDialog;
use super::panel::{self, Action, PanelState, Stats};
use super::panel_cache::PanelCache;
use super::scene_state::{self, SceneMirror};
use super::settings::Settings;
use super::trace::{TraceCmd, TraceWorker};
use super::viewport::{self, Rgba, Viewport};
use super::worker::{Command, Recipe, SimWorker};
use super::Options;
use bubble_render::film::FilmLuts;
use bubble_scene::scene::Scene;
use bubble_scene::world;
use std::sync::Arc;

/// eframe storage keys: what a session leaves for the next one.
const SETTINGS_KEY: &str = "bubble-settings";
const CAMERA_KEY: &str = "bubble-camera";

pub struct BubbleApp {
    /// The panel's settings (persisted under [`SETTINGS_KEY`]).
    s: Settings,
    panel: PanelState,
    panel_cache: Option<PanelCache>,
    scene: SceneMirror,
    view: Viewport,
    exports: Exports,
    diag: Diagnostics,
    dialog: FileDialog,
    sim: Option<SimWorker>,
    trace: Option<TraceWorker>,
    autotest: Option<Autotest>,
    ctx: egui::Context,
}

impl BubbleApp {
    pub fn new(cc: &eframe::CreationContext<'_>, opts: &Options) -> Self {
        let stored: Option<Settings> = cc
            .storage
            .and_then(|st| eframe::get_value(st, SETTINGS_KEY));
        let stored_camera: Option<OrbitCamera> =
            cc.storage.and_then(|st| eframe::get_value(st, CAMERA_KEY));
        let fresh = opts.scene.is_some() || stored.is_none() || opts.autotest.is_some();
        let mut s = if opts.autotest.is_some() {
            Settings::default() // a test must not depend on the last session
        } else {
            stored.unwrap_or_default()
        };
        let scene_arg = opts.scene.clone().or_else(|| s.scene.clone());
        let mut error = None;
        let scene = match Scene::from_arg(scene_arg.as_deref()) {
            Ok(sc) => sc,
            Err(e) => {
                error = Some(format!("{e:#}"));
                Scene::builtin_default()
            }
        };
        if fresh {
            s.apply_scene(&scene);
        }
        s.scene = scene_arg;
        let camera = match (fresh, stored_camera) {
            (false, Some(c)) => c,
            _ => viewport::scene_camera(&scene),
        };
        let (view, adapter, view_error) = Viewport::new(cc.wgpu_render_state.as_ref(), camera);
        let mut app = Self {
            s,
            panel: PanelState::default(),
            panel_cache: cc.wgpu_render_state.as_ref().map(PanelCache::new),
            scene: SceneMirror::new(scene.clone()),
            view,
            exports: Exports::default(),
            diag: Diagnostics::new(adapter, view_error.or(error)),
            dialog: FileDialog::default(),
            sim: None,
            trace: None,
            autotest: opts
                .autotest
                .map(|secs| Autotest::new(secs, opts.screenshot.clone())),
            ctx: cc.egui_ctx.clone(),
        };
        app.load_environment();
        app.load_props();
        if let Err(e) = app.load_scene_bubbles(&scene) {
            app.diag.error = Some(e);
            // Keep a usable window: a plain sphere.
            let fallback = Scene::from_mesh("icosphere:3");
            let _ = app.load_scene_bubbles(&fallback);
        }
        app.rebuild_lut();
        app
    }

    fn wake(&self) -> impl Fn() + Send + 'static {
        let ctx = self.ctx.clone();
        move || ctx.request_repaint()
    }

    /// Starts (or restarts) the simulation on the scene's bubbles.
    fn load_scene_bubbles(&mut self, scene: &Scene) -> Result<(), String> {
        let b = world::load_bubbles(scene).map_err(|e| format!("{e:#}"))?;
        self.take_bubble_ior(&b.ior);
        self.start_sim(self.recipe(scene, b))
    }

    /// The scene with the panel's remeshing choice, which the simulation (its initial
    /// remesh included) follows instead of the file's.
    fn recipe(&self, scene: &Scene, bubbles: bubble_sim::run::RunInput) -> Recipe {
        let mut scene = scene.clone();
        let sim = &mut scene.file.simulation;
        sim.remesh_every = if self.s.remesh {
            self.s.remesh_every as usize
        } else {
            0
        };
        sim.remesh_iterations = self.s.remesh_iterations as usize;
        sim.target_edge = (self.s.target_edge > 0.0).then_some(self.s.target_edge);
        Recipe { scene, bubbles }
    }

    fn start_sim(&mut self, recipe: Recipe) -> Result<(), String> {
        let worker = SimWorker::spawn(recipe, self.s.sim_params(), self.wake())?;
        self.sim = Some(worker);
        self.diag.stats.playing = false;
        self.send_remesh();
        Ok(())
    }

    fn send(&self, c: Command) {
        if let Some(w) = &self.sim {
            w.send(c);
        }
    }

    fn send_remesh(&self) {
        self.send(Command::Remesh {
            every: self.s.remesh.then_some(self.s.remesh_every),
            iterations: self.s.remesh_iterations as usize,
            target_edge: (self.s.target_edge > 0.0).then_some(self.s.target_edge),
        });
    }

    /// Loads the panel's environment into the scene, the raster preview and the tracer.
    fn load_environment(&mut self) {
        match self.scene.load_environment(&self.s.environment) {
            Ok(()) => {
                self.view.set_environment(&self.scene.env);
                if let Some(t) = &self.trace {
                    t.send(TraceCmd::Environment(self.scene.env.clone()));
                    self.view.retrace_geometry();
                }
            }
            Err(e) => self.diag.error = Some(e),
        }
    }

    /// The scene's props and ground, for the raster preview and the path tracer. A prop
    /// that fails to load is reported and the scene shows without props.
    fn load_props(&mut self) {
        if let Err(e) = self.scene.load_props() {
            self.diag.error = Some(e);
        }
        self.upload_props();
    }

    fn upload_props(&mut self) {
        if let Err(e) = self
            .view
            .set_props(&self.scene.all_props(), self.scene.ground)
        {
            self.diag.error = Some(e);
        }
    }

    /// The films' colour tables (built only when their indices changed) for the
    /// raster preview; returned to be sent on to the path tracer.
    fn rebuild_lut(&mut self) -> Option<Arc<FilmLuts>> {
        let res = self
            .scene
            .film_luts()
            .and_then(|luts| self.view.set_films(&self.scene, &luts).map(|()| luts));
        match res {
            Ok(luts) => Some(luts),
            Err(e) => {
                self.diag.error = Some(e);
                None
            }
        }
    }

    /// Newly loaded bubbles: each is shaded with its own film index again, and the
    /// panel shows the first one's.
    fn take_bubble_ior(&mut self, ior: &[f64]) {
        self.scene.set_bubble_ior(ior);
        if let Some(&n) = ior.first() {
            self.s.ior = n;
        }
    }

    /// The films' indices changed (a scene was loaded, the panel's IOR moved): the
    /// raster preview's table, and the path tracer's tables and the geometry it shades
    /// with them.
    fn films_changed(&mut self) {
        let luts = self.rebuild_lut();
        if let (Some(t), Some(luts)) = (&self.trace, luts) {
            t.send(TraceCmd::Films(luts));
            self.view.retrace_geometry();
        }
    }

    /// Takes the newest simulation state and uploads what changed: everything after a
    /// topology change, positions otherwise.
    fn pull_snapshot(&mut self) {
        let Some(snap) = self.sim.as_ref().and_then(|w| w.latest()) else {
            return;
        };
        self.diag.absorb_snapshot(&snap);
        let change = self.scene.absorb(snap, self.s.thickness_nm);
        if change.wires {
            self.upload_props();
        }
        self.diag.stats.vertices = self.scene.positions.len();
        self.diag.stats.faces = self.scene.triangles.len();
        if let Err(e) = self.view.upload_snapshot(&self.scene, &change) {
            self.diag.error = Some(e);
        }
    }

    fn recompute_thickness(&mut self) {
        self.scene.thickness = self
            .s
            .thickness_field(self.scene.positions.iter().map(|p| p.y));
        self.view.set_thickness(&self.scene.thickness);
        if let Some(w) = &self.sim {
            w.send(Command::Thickness(self.scene.simulated_thickness()));
        }
    }

    pub(super) fn apply(&mut self, a: Action) {
        match a {
            Action::Play(p) => {
                self.send(Command::Play(p));
                self.diag.stats.playing = p;
            }
            Action::StepN => self.send(Command::Step(self.s.step_n.max(1))),
            Action::Reset => {
                self.send(Command::Reset);
                self.diag.stats.playing = false;
            }
            Action::SimParams => {
                let p = self.s.sim_params();
                match p.validate() {
                    Ok(()) => self.send(Command::Params(p)),
                    Err(e) => self.diag.error = Some(format!("simulation: {e}")),
                }
                self.send_remesh();
            }
            Action::Thickness => self.recompute_thickness(),
            Action::FilmIor => {
                self.scene.override_ior(self.s.ior);
                self.films_changed();
            }
            Action::Render => self.view.restart_trace(),
            Action::Environment => self.load_environment(),
            Action::Open(path) => self.open(&path),
            Action::Browse => {
                let dir = exports::export_dir(&self.s);
                if let Err(e) = self.dialog.open(dir, self.wake()) {
                    self.diag.error = Some(e);
                }
            }
            Action::ExportFrame { exr } => self.export_frame(exr),
            Action::ExportMesh { glb } => {
                let step = self.diag.stats.step;
                self.exports
                    .mesh(glb, &self.scene, &self.s, step, &mut self.diag);
            }
            Action::RenderSequence => self.exports.start_sequence(&self.s, &mut self.diag),
            Action::CancelSequence => self.exports.cancel_sequence(&mut self.diag),
            Action::Screenshot => self.export_frame(false),
            Action::PopBubble => self.pop_bubble(None, false),
        }
    }

    fn export_frame(&mut self, exr: bool) {
        let step = self.diag.stats.step;
        let (view, tracing) = (&self.view, self.s.path_tracing);
        self.exports
            .frame(exr, || view.image(tracing), &self.s, step, &mut self.diag);
    }

    /// Pops the bubble under `cursor` (a point in the viewport), else the one nearest the
    /// camera. In a foam the wall under the cursor (else at the view's centre) bursts,
    /// with `inner` the first inner wall there (Shift+B).
    fn pop_bubble(&mut self, cursor: Option<egui::Pos2>, inner: bool) {
        let Some(bubble) = self.view.pick_bubble(cursor, &self.scene) else {
            self.diag.status = "no bubble left to pop".into();
            return;
        };
        let ray = Some(self.view.pick_ray(cursor));
        self.send(Command::Pop { bubble, ray, inner });
    }

    /// Opens a dropped or typed file by kind: scene, environment or mesh. A bad file is
    /// reported in the window and nothing else changes.
    fn open(&mut self, path: &str) {
        if scene_state::is_environment(path) {
            let old = std::mem::replace(&mut self.s.environment, path.to_string());
            self.diag.error = None;
            self.load_environment();
            if self.diag.error.is_some() {
                self.s.environment = old;
            } else {
                self.diag.status = format!("environment: {path}");
            }
            return;
        }
        let scene = match Scene::from_arg(Some(path)) {
            Ok(s) => s,
            Err(e) => {
                self.diag.error = Some(format!("{e:#}"));
                return;
            }
        };
        match world::load_bubbles(&scene) {
            Ok(b) => {
                self.take_bubble_ior(&b.ior);
                if path.to_ascii_lowercase().ends_with(".toml") {
                    self.s.apply_scene(&scene);
                    self.view.camera = viewport::scene_camera(&scene);
                    self.scene.scene = scene;
                    self.load_environment();
                } else {
                    self.scene.scene = scene;
                }
                self.s.scene = Some(path.to_string());
                let sim_params = self.s.sim_params();
                let recipe = self.recipe(&self.scene.scene, b);
                if let Some(w) = &self.sim {
                    w.send(Command::Params(sim_params));
                    w.send(Command::Load(Box::new(recipe)));
                } else if let Err(e) = self.start_sim(recipe) {
                    self.diag.error = Some(e);
                    return;
                }
                self.films_changed();
                self.diag.error = None;
                self.diag.status = format!("opened {path}");
                self.load_props();
            }
            Err(e) => self.diag.error = Some(format!("{e:#}")),
        }
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        use egui::Key;
        let pressed = |k: Key| ctx.input(|i| i.key_pressed(k));
        if pressed(Key::Space) {
            self.apply(Action::Play(!self.diag.stats.playing));
        }
        if pressed(Key::S) {
            self.send(Command::Step(1));
        }
        if pressed(Key::R) {
            self.apply(Action::Reset);
        }
        if pressed(Key::M) {
            self.s.wireframe = !self.s.wireframe;
        }
        if pressed(Key::P) {
            self.s.path_tracing = !self.s.path_tracing;
        }
        if pressed(Key::F12) {
            self.apply(Action::Screenshot);
        }
        if pressed(Key::B) {
            let cursor = ctx.input(|i| i.pointer.hover_pos());
            let inner = ctx.input(|i| i.modifiers.shift);
            self.pop_bubble(cursor, inner);
        }
        if pressed(Key::L) {
            let apart = !ctx.input(|i| i.modifiers.shift);
            self.send(Command::SpreadWires { apart });
        }
        // Held `i`: blow into the wand films (released: they are let go).
        if pressed(Key::I) {
            self.send(Command::Blow(true));
        }
        if ctx.input(|i| i.key_released(Key::I)) {
            self.send(Command::Blow(false));
        }
    }

    fn handle_drops(&mut self, ctx: &egui::Context) {
        let dropped: Vec<String> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().display().to_string())
                .filter(|p| !p.is_empty())
                .collect()
        });
        for p in dropped {
            self.open(&p);
        }
    }

    /// Starts the path-tracer thread the first time path tracing is on, told of the film
    /// and the environment; the viewport then sends it the geometry and the view.
    fn ensure_trace(&mut self) {
        if !self.s.path_tracing || self.trace.is_some() {
            return;
        }
        let t = TraceWorker::spawn(self.wake());
        match self.scene.film_luts() {
            Ok(luts) => t.send(TraceCmd::Films(luts)),
            Err(e) => self.diag.error = Some(e),
        }
        t.send(TraceCmd::Environment(self.scene.env.clone()));
        self.trace = Some(t);
        self.view.retrace_geometry();
        self.view.restart_trace();
    }

    pub(super) fn with_outcome(mut self, outcome: super::autotest::Outcome) -> Self {
        self.autotest = self.autotest.take().map(|a| a.with_outcome(outcome));
        self
    }

    pub(super) fn settings_mut(&mut self) -> &mut Settings {
        &mut self.s
    }

    /// Raster frames drawn so far (frames that reused the last picture not counted).
    pub(super) fn raster_draws(&self) -> u64 {
        self.view.raster_draws()
    }

    /// Turns the camera as a horizontal mouse drag of `dx` points would.
    pub(super) fn orbit_camera(&mut self, dx: f32) {
        self.view.camera.orbit(dx, 0.0);
    }

    /// Pictures of the side panel drawn so far (see `panel_cache`).
    pub(super) fn panel_renders(&self) -> u64 {
        self.panel_cache.as_ref().map_or(0, |c| c.renders)
    }

    pub(super) fn stats(&self) -> &Stats {
        &self.diag.stats
    }

    pub(super) fn take_screenshot_rgba(&self) -> Option<Rgba> {
        self.view.image(self.s.path_tracing)
    }

    pub(super) fn error(&self) -> Option<&str> {
        self.diag.error.as_deref()
    }

    /// Scene index of each live bubble, as the UI last heard from the worker.
    #[cfg(test)]
    pub(super) fn bubble_ids(&self) -> &[usize] {
        &self.scene.bubble_ids
    }

    #[cfg(test)]
    pub(super) fn viewport_and_camera(
        &self,
    ) -> Option<(egui::Rect, bubble_render::tracer::Camera)> {
        self.view.rect_and_camera()
    }
}

impl eframe::App for BubbleApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.diag.count_fps();
        self.pull_snapshot();
        self.handle_keys(&ctx);
        self.handle_drops(&ctx);
        self.exports.poll_sequence(&mut self.diag);
        if let Some(p) = self.dialog.poll() {
            self.open(&p.display().to_string());
        }
        if let Some(mut at) = self.autotest.take() {
            at.drive(self, &ctx);
            self.autotest = Some(at);
        }
        self.diag.stats.remesh_available = true;
        // The panels' background is the frame's clear colour (`clear_color`), not a filled
        // rectangle: on a software rasteriser every pixel egui shades costs as much as the
        // whole 3D view (an egui fill of the 300-pixel side panel alone held a 1280×720
        // window to ~30 fps on lavapipe).
        let panel_frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
        egui::Panel::bottom("status")
            .frame(panel_frame)
            .show(ui, |ui| self.diag.status_bar(ui));
        let mut actions = Vec::new();
        self.diag.refresh_shown_stats();
        let mark = PanelCache::begin(ui);
        egui::Panel::right("panel")
            .frame(panel_frame)
            .default_size(300.0)
            // Whatever the contents ask for, the viewport keeps most of the window.
            .size_range(220.0..=460.0)
            .show(ui, |ui| {
                actions = panel::panel(ui, &mut self.s, &self.diag.shown_stats, &mut self.panel);
            });
        if let (Some(cache), Some(blit)) = (&mut self.panel_cache, &self.view.blit) {
            cache.finish(&ctx, mark, blit);
        }
        for a in actions {
            self.apply(a);
        }
        self.ensure_trace();
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                self.view.show(
                    ui,
                    &self.s,
                    &self.scene,
                    self.trace.as_ref(),
                    &mut self.diag,
                )
            });
        // Keep frames coming while something moves; idle otherwise. The path tracer wakes
        // the window with each batch it finishes: drawing frames in between would only
        // take cores from it (on a software rasteriser they are the same cores).
        let scripted = self.autotest.as_ref().is_some_and(Autotest::counts_frames);
        if self.diag.stats.playing || scripted || self.exports.sequence_running() {
            ctx.request_repaint();
        } else if self.autotest.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    /// The panels' fill (see `ui`): the viewport covers the rest of the frame.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.s);
        eframe::set_value(storage, CAMERA_KEY, &self.view.camera);
    }
}
