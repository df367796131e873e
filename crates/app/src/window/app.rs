//! The eframe application: the panel, the viewport (raster preview or progressive path
//! tracing), input, files and exports. Heavy work lives on the simulation and trace threads;
//! this thread only uploads what changed and draws.

use super::autotest::Autotest;
use super::blit::{self, Blit, Fit, ViewportBlit};
use super::camera::OrbitCamera;
use super::panel::{self, Action, PanelState, Stats};
use super::panel_cache::PanelCache;
use super::pick;
use super::settings::Settings;
use super::trace::{TraceCmd, TraceWorker};
use super::worker::{Command, Recipe, SimWorker};
use super::{png, Options};
use crate::scene::Scene;
use crate::world;
use bubble_render::env::{EnvSpec, Environment};
use bubble_render::film::FilmLut;
use bubble_render::preview::{self, PreviewRenderer, PreviewSettings};
use bubble_render::tracer::{
    BubbleMesh, Camera, GroundPlane, PropMesh, RenderSettings, SceneGeometry,
};
use bubble_sim::TriangleSoup;
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

const SETTINGS_KEY: &str = "bubble-settings";
/// How long after its last change the camera still counts as moving (see
/// [`BubbleApp::raster_scale`]): long enough that a drag's pauses between mouse events do
/// not flip the resolution back and forth.
const MOVING_GRACE: std::time::Duration = std::time::Duration::from_millis(200);
/// How often the panel's step counts, timings and fps change: four times a second is
/// readable, and in between the panel is unchanged, so it is shown from its picture.
const READINGS_EVERY: std::time::Duration = std::time::Duration::from_millis(250);
const CAMERA_KEY: &str = "bubble-camera";
/// The raster target's format: blending happens in linear light; the blit shows the
/// stored sRGB bytes (see `blit`).
const TARGET_FORMAT: egui_wgpu::wgpu::TextureFormat =
    egui_wgpu::wgpu::TextureFormat::Rgba8UnormSrgb;

/// The raster preview on eframe's own device, drawn into a texture of its own (linear-light
/// blending, screenshots read back) that a paint callback then copies into egui's frame.
pub(super) struct Raster {
    renderer: PreviewRenderer,
    device: egui_wgpu::wgpu::Device,
    queue: egui_wgpu::wgpu::Queue,
    target: Option<(egui_wgpu::wgpu::Texture, Blit)>,
    /// What the target shows, while nothing has changed since: `None` after any upload.
    drawn: Option<(Camera, PreviewSettings)>,
    /// Frames actually drawn, as against frames shown (the autotest reports both).
    pub(super) draws: u64,
}

impl Raster {
    pub(super) fn new(
        renderer: PreviewRenderer,
        device: egui_wgpu::wgpu::Device,
        queue: egui_wgpu::wgpu::Queue,
    ) -> Self {
        Self {
            renderer,
            device,
            queue,
            target: None,
            drawn: None,
            draws: 0,
        }
    }

    /// The renderer, to upload to: whatever is uploaded invalidates the last frame.
    pub(super) fn renderer_mut(&mut self) -> &mut PreviewRenderer {
        self.drawn = None;
        &mut self.renderer
    }

    /// Returns what shows a frame at `size` pixels, drawing it only when the scene, the
    /// camera, the settings or the size changed since the last one. The film is most of
    /// a frame's cost on a software rasteriser, and between two simulation states (or
    /// with the simulation paused) the picture is the same.
    ///
    /// `scale` below 1 draws that fraction of the size, shown filtered: while the camera
    /// moves on a software rasteriser, where the environment and the film are redrawn
    /// every frame.
    pub(super) fn draw(
        &mut self,
        blit: &ViewportBlit,
        full: (u32, u32),
        scale: f32,
        camera: &Camera,
        settings: &PreviewSettings,
    ) -> Result<Blit, String> {
        let size = if scale < 1.0 {
            let s = |n: u32| ((n as f32 * scale).round() as u32).max(1);
            (s(full.0), s(full.1))
        } else {
            full
        };
        let stale = self
            .target
            .as_ref()
            .is_none_or(|(t, _)| (t.width(), t.height()) != size);
        if stale {
            let tex = preview::create_target(&self.device, TARGET_FORMAT, size.0, size.1);
            let fit = if size == full {
                Fit::Exact
            } else {
                Fit::Scaled
            };
            let b = blit.bind(&tex, fit);
            self.target = Some((tex, b));
            self.drawn = None;
        }
        let (tex, b) = self.target.as_ref().expect("just made");
        if self.drawn == Some((*camera, *settings)) {
            return Ok(b.clone());
        }
        let view = tex.create_view(&Default::default());
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.renderer
            .render(&mut enc, &view, size, camera, settings)
            .map_err(|e| e.to_string())?;
        self.queue.submit([enc.finish()]);
        self.drawn = Some((*camera, *settings));
        self.draws += 1;
        Ok(b.clone())
    }

    /// The size of the last picture drawn.
    #[cfg(test)]
    pub(super) fn drawn_size(&self) -> Option<(u32, u32)> {
        self.target.as_ref().map(|(t, _)| (t.width(), t.height()))
    }

    fn read_back(&self) -> Option<(u32, u32, Vec<u8>)> {
        let (tex, _) = self.target.as_ref()?;
        let px = preview::read_rgba8(&self.device, &self.queue, tex).ok()?;
        Some((tex.width(), tex.height(), px))
    }
}

/// A background `bubble render` run and where its frames land.
struct Sequence {
    child: std::process::Child,
    out: PathBuf,
    frames: u32,
    done: u32,
    checked: Instant,
}

pub struct BubbleApp {
    s: Settings,
    panel: PanelState,
    scene: Scene,
    camera: OrbitCamera,
    sim: Option<SimWorker>,
    positions: Vec<Vec3>,
    triangles: Arc<Vec<[u32; 3]>>,
    thickness: Vec<f32>,
    /// Simulation component of each vertex (`pick::NO_BUBBLE` for hole films).
    component: Arc<Vec<u32>>,
    /// Scene index of each live bubble, by component.
    bubble_ids: Vec<usize>,
    /// Where the viewport was last drawn, for picking under the cursor.
    viewport_rect: Option<egui::Rect>,
    /// The scene's opaque props (placed) and ground plane...
    props: Arc<Vec<PropMesh>>,
    /// ...and the tubes of the films' wires, where the simulation has them now.
    wire_props: Arc<Vec<PropMesh>>,
    ground: Option<GroundPlane>,
    raster: Option<Raster>,
    /// Draws images into egui's frame; `None` without a wgpu renderer (headless tests).
    blit: Option<ViewportBlit>,
    panel_cache: Option<PanelCache>,
    /// The stats as the panel shows them, their readings refreshed every
    /// [`READINGS_EVERY`] (see [`Self::refresh_shown_stats`]).
    shown_stats: Stats,
    shown_at: Instant,
    lut_ior: Option<f64>,
    env: Arc<Environment>,
    trace: Option<TraceWorker>,
    trace_tex: Option<(egui_wgpu::wgpu::Texture, Blit)>,
    trace_rgba: Option<(u32, u32, Vec<u8>)>,
    trace_sent_view: Option<(Camera, RenderSettings)>,
    /// Geometry the tracer has not seen yet: `Some(true)` for a topology change.
    trace_geometry_pending: Option<bool>,
    stats: Stats,
    status: String,
    error: Option<String>,
    fps_frames: u32,
    fps_since: Instant,
    /// Whether eframe draws on a software rasteriser (lavapipe, llvmpipe).
    software: bool,
    /// The camera of the last frame, and until when the view counts as moving.
    last_camera: Option<Camera>,
    moving_until: Instant,
    sequence: Option<Sequence>,
    /// The file dialog's answer while it is open (`None` inside: cancelled).
    browse: Option<std::sync::mpsc::Receiver<Option<PathBuf>>>,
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
            _ => scene_camera(&scene),
        };
        let raster = cc.wgpu_render_state.as_ref().and_then(|rs| {
            match PreviewRenderer::new(&rs.device, &rs.queue, TARGET_FORMAT) {
                Ok(renderer) => Some(Raster::new(renderer, rs.device.clone(), rs.queue.clone())),
                Err(e) => {
                    error = Some(e.to_string());
                    None
                }
            }
        });
        let blit = cc
            .wgpu_render_state
            .as_ref()
            .map(|rs| ViewportBlit::new(&rs.device, &rs.queue, rs.target_format));
        let adapter = cc.wgpu_render_state.as_ref().map_or(String::new(), |rs| {
            let i = rs.adapter.get_info();
            format!("{} ({:?})", i.name, i.backend)
        });
        let software = cc.wgpu_render_state.as_ref().is_some_and(|rs| {
            rs.adapter.get_info().device_type == egui_wgpu::wgpu::DeviceType::Cpu
        });
        let mut app = Self {
            s,
            panel: PanelState::default(),
            scene: scene.clone(),
            camera,
            sim: None,
            positions: Vec::new(),
            triangles: Arc::new(Vec::new()),
            thickness: Vec::new(),
            component: Arc::new(Vec::new()),
            bubble_ids: Vec::new(),
            viewport_rect: None,
            props: Arc::new(Vec::new()),
            wire_props: Arc::new(Vec::new()),
            ground: None,
            raster,
            blit,
            panel_cache: cc.wgpu_render_state.as_ref().map(PanelCache::new),
            shown_stats: Stats::default(),
            shown_at: Instant::now(),
            lut_ior: None,
            env: Arc::new(Environment::uniform(Vec3::splat(0.5))),
            trace: None,
            trace_tex: None,
            trace_rgba: None,
            trace_sent_view: None,
            trace_geometry_pending: None,
            stats: Stats {
                adapter,
                ..Stats::default()
            },
            status: String::new(),
            error,
            fps_frames: 0,
            fps_since: Instant::now(),
            software,
            last_camera: None,
            moving_until: Instant::now(),
            sequence: None,
            browse: None,
            autotest: opts
                .autotest
                .map(|secs| Autotest::new(secs, opts.screenshot.clone())),
            ctx: cc.egui_ctx.clone(),
        };
        app.load_environment();
        app.load_props();
        if let Err(e) = app.load_scene_bubbles(&scene) {
            app.error = Some(e);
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
        if let Some(&ior) = b.ior.first() {
            self.s.ior = ior;
        }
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
        self.stats.playing = false;
        self.send_remesh();
        Ok(())
    }

    fn send_remesh(&self) {
        if let Some(w) = &self.sim {
            w.send(Command::Remesh {
                every: self.s.remesh.then_some(self.s.remesh_every),
                iterations: self.s.remesh_iterations as usize,
                target_edge: (self.s.target_edge > 0.0).then_some(self.s.target_edge),
            });
        }
    }

    fn load_environment(&mut self) {
        let rot = self.scene.file.environment.rotation_deg;
        let intensity = self.scene.file.environment.intensity;
        let spec = self.s.environment.clone();
        match EnvSpec::parse(&spec).and_then(|sp| {
            Environment::from_spec(&sp.with_rotation_deg(rot).with_intensity(intensity))
        }) {
            Ok(env) => {
                self.env = Arc::new(env);
                if let Some(r) = &mut self.raster {
                    r.renderer_mut().set_environment(&self.env);
                }
                if let Some(t) = &self.trace {
                    t.send(TraceCmd::Environment(self.env.clone()));
                    self.trace_geometry_pending = Some(true);
                }
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// The scene's props and ground, for the raster preview and the path tracer. A prop
    /// that fails to load is reported and the scene shows without props.
    fn load_props(&mut self) {
        let (props, ground) = match world::load_props(&self.scene) {
            Ok(pg) => pg,
            Err(e) => {
                self.error = Some(format!("{e:#}"));
                (Vec::new(), None)
            }
        };
        self.props = Arc::new(props);
        self.ground = ground;
        self.upload_props();
    }

    /// Scene props, then wire tubes.
    fn all_props(&self) -> Vec<PropMesh> {
        let mut all = self.props.to_vec();
        all.extend(self.wire_props.iter().cloned());
        all
    }

    /// Hands the props and wires to the raster preview and marks the path tracer's
    /// geometry stale.
    fn upload_props(&mut self) {
        let all = self.all_props();
        if let Some(r) = &mut self.raster {
            if let Err(e) = r.renderer_mut().set_props(&all, self.ground) {
                self.error = Some(e.to_string());
            }
        }
        self.trace_geometry_pending = Some(true);
    }

    fn rebuild_lut(&mut self) {
        if self.lut_ior == Some(self.s.ior) {
            return;
        }
        match FilmLut::build(self.s.ior, 1.0) {
            Ok(lut) => {
                if let Some(r) = &mut self.raster {
                    r.renderer_mut().set_film(&lut);
                }
                self.lut_ior = Some(self.s.ior);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Takes the newest simulation state and uploads what changed: everything after a
    /// topology change, positions otherwise.
    fn pull_snapshot(&mut self) {
        let Some(snap) = self.sim.as_ref().and_then(|w| w.latest()) else {
            return;
        };
        self.stats.playing = snap.playing;
        self.stats.step = snap.step;
        self.stats.time = snap.time;
        if let Some(r) = &snap.report {
            self.stats.step_ms = r.step_ms;
            self.stats.volume_error = r.volume_error;
        }
        self.stats.remesh_ms = snap.remesh_ms;
        if let Some(e) = snap.error {
            self.error = Some(e);
        }
        if let Some(w) = snap.wires {
            self.wire_props = w;
            self.upload_props();
        }
        for e in &snap.events {
            self.status = format!(
                "bubble {} popped ({}) at step {}, thinnest film {:.1} nm",
                e.bubble,
                e.reason.as_str(),
                e.step,
                e.min_thickness_nm
            );
        }
        self.stats.bursts += snap.events.len();
        self.bubble_ids = snap.bubble_ids;
        self.stats.bubbles = self.bubble_ids.len();
        self.positions = snap.positions;
        let topology = snap.triangles.is_some();
        if let Some(t) = snap.triangles {
            self.triangles = t;
        }
        if let Some(c) = snap.component {
            self.component = c;
        }
        let new_thickness = snap.thickness_nm.is_some();
        if let Some(t) = snap.thickness_nm {
            self.thickness = t;
        }
        if self.thickness.len() != self.positions.len() {
            self.thickness = vec![self.s.thickness_nm as f32; self.positions.len()];
        }
        self.stats.vertices = self.positions.len();
        self.stats.faces = self.triangles.len();
        if let Some(r) = &mut self.raster {
            let res = if topology {
                r.renderer_mut()
                    .set_mesh(&self.positions, &self.triangles, &self.thickness)
            } else {
                r.renderer_mut()
                    .update_positions(&self.positions)
                    .and_then(|()| {
                        if new_thickness {
                            r.renderer_mut().update_thickness(&self.thickness)
                        } else {
                            Ok(())
                        }
                    })
                    .or_else(|_| {
                        r.renderer_mut()
                            .set_mesh(&self.positions, &self.triangles, &self.thickness)
                    })
            };
            if let Err(e) = res {
                self.error = Some(e.to_string());
            }
        }
        self.trace_geometry_pending = Some(topology || self.trace_geometry_pending == Some(true));
    }

    fn recompute_thickness(&mut self) {
        self.thickness = self.s.thickness_field(self.positions.iter().map(|p| p.y));
        if let Some(r) = &mut self.raster {
            let _ = r.renderer_mut().update_thickness(&self.thickness);
        }
        if let Some(w) = &self.sim {
            // Hole films (after the simulated vertices) are not simulated.
            let live = self
                .component
                .iter()
                .take_while(|&&c| c != pick::NO_BUBBLE)
                .count();
            w.send(Command::Thickness(
                self.thickness[..live.min(self.thickness.len())]
                    .iter()
                    .map(|&t| t as f64)
                    .collect(),
            ));
        }
        self.trace_geometry_pending = Some(true);
    }

    fn scene_geometry(&self) -> SceneGeometry {
        SceneGeometry {
            // Once every bubble popped there is only the environment.
            bubbles: if self.triangles.is_empty() {
                Vec::new()
            } else {
                vec![BubbleMesh {
                    positions: self.positions.clone(),
                    triangles: self.triangles.to_vec(),
                    thickness_nm: self.thickness.clone(),
                }]
            },
            props: self.all_props(),
            ground: self.ground,
        }
    }

    pub(super) fn apply(&mut self, a: Action) {
        match a {
            Action::Play(p) => {
                if let Some(w) = &self.sim {
                    w.send(Command::Play(p));
                }
                self.stats.playing = p;
            }
            Action::StepN => {
                if let Some(w) = &self.sim {
                    w.send(Command::Step(self.s.step_n.max(1)));
                }
            }
            Action::Reset => {
                if let Some(w) = &self.sim {
                    w.send(Command::Reset);
                }
                self.stats.playing = false;
            }
            Action::SimParams => {
                let p = self.s.sim_params();
                match p.validate() {
                    Ok(()) => {
                        if let Some(w) = &self.sim {
                            w.send(Command::Params(p));
                        }
                    }
                    Err(e) => self.error = Some(format!("simulation: {e}")),
                }
                self.send_remesh();
            }
            Action::Thickness => self.recompute_thickness(),
            Action::FilmIor => {
                self.rebuild_lut();
                if let Some(t) = &self.trace {
                    t.send(TraceCmd::FilmIor(self.s.ior));
                }
            }
            Action::Render => self.trace_sent_view = None,
            Action::Environment => self.load_environment(),
            Action::Open(path) => self.open(&path),
            Action::Browse => self.browse(),
            Action::ExportFrame { exr } => self.export_frame(exr),
            Action::ExportMesh { glb } => self.export_mesh(glb),
            Action::RenderSequence => self.start_sequence(),
            Action::CancelSequence => {
                if let Some(mut seq) = self.sequence.take() {
                    let _ = seq.child.kill();
                    let _ = seq.child.wait();
                    self.status = "sequence render cancelled".into();
                }
            }
            Action::Screenshot => self.export_frame(false),
            Action::PopBubble => self.pop_bubble(None),
        }
    }

    /// Pops the bubble under `cursor` (a point in the viewport), else the one nearest the
    /// camera: the one in front, which is what a finger would poke.
    fn pop_bubble(&mut self, cursor: Option<egui::Pos2>) {
        let camera = self.camera.camera();
        let under = cursor
            .zip(self.viewport_rect)
            .filter(|(c, r)| r.contains(*c))
            .and_then(|(c, r)| {
                let (o, d) = pick::cursor_ray(
                    &camera,
                    glam::Vec2::new(r.min.x, r.min.y),
                    glam::Vec2::new(r.width(), r.height()),
                    glam::Vec2::new(c.x, c.y),
                );
                pick::pick_component(&self.positions, &self.triangles, &self.component, o, d)
            });
        let component = under
            .or_else(|| pick::nearest_component(&self.positions, &self.component, camera.position));
        let Some(&bubble) = component.and_then(|c| self.bubble_ids.get(c as usize)) else {
            self.status = "no bubble left to pop".into();
            return;
        };
        if let Some(w) = &self.sim {
            w.send(Command::Pop(bubble));
        }
    }

    /// Opens a dropped or typed file by kind: scene, environment or mesh. A bad file is
    /// reported in the window and nothing else changes.
    fn open(&mut self, path: &str) {
        let lower = path.to_ascii_lowercase();
        let is_env = [".exr", ".hdr"].iter().any(|e| lower.ends_with(e))
            || lower.starts_with("skybox:")
            || lower.starts_with("uniform")
            || lower.starts_with("sky");
        if is_env {
            let old = std::mem::replace(&mut self.s.environment, path.to_string());
            let before = self.error.clone();
            self.error = None;
            self.load_environment();
            if self.error.is_some() {
                self.s.environment = old;
            } else {
                self.error = before.filter(|_| false);
                self.status = format!("environment: {path}");
            }
            return;
        }
        let scene = match Scene::from_arg(Some(path)) {
            Ok(s) => s,
            Err(e) => {
                self.error = Some(format!("{e:#}"));
                return;
            }
        };
        match world::load_bubbles(&scene) {
            Ok(b) => {
                if let Some(&ior) = b.ior.first() {
                    self.s.ior = ior;
                }
                if lower.ends_with(".toml") {
                    self.s.apply_scene(&scene);
                    self.camera = scene_camera(&scene);
                    self.scene = scene;
                    self.load_environment();
                } else {
                    self.scene = scene;
                }
                self.s.scene = Some(path.to_string());
                let sim_params = self.s.sim_params();
                let recipe = self.recipe(&self.scene, b);
                if let Some(w) = &self.sim {
                    w.send(Command::Params(sim_params));
                    w.send(Command::Load(Box::new(recipe)));
                } else if let Err(e) = self.start_sim(recipe) {
                    self.error = Some(e);
                    return;
                }
                self.rebuild_lut();
                self.error = None;
                self.status = format!("opened {path}");
                self.load_props();
            }
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }

    /// Shows the system's file dialog on a thread of its own (it blocks until the user
    /// chooses), so the window keeps drawing; the choice is opened by `poll_browse`.
    fn browse(&mut self) {
        if self.browse.is_some() {
            return;
        }
        // On Linux the dialog is the desktop portal's, reached over the D-Bus session bus;
        // without one (a bare X server, CI) rfd could only answer "cancelled".
        if cfg!(all(unix, not(target_os = "macos")))
            && std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_none()
        {
            self.error = Some(
                "no file dialog here (it needs a desktop portal on the D-Bus session bus): \
                 type the path above, or drop the file on the window"
                    .into(),
            );
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let wake = self.wake();
        let dir = self.export_dir();
        let spawned = std::thread::Builder::new()
            .name("bubble-file-dialog".into())
            .spawn(move || {
                let pick = rfd::FileDialog::new()
                    .set_title("Open a scene, mesh or environment")
                    .set_directory(dir)
                    .add_filter(
                        "scene, mesh or environment",
                        &["toml", "glb", "gltf", "dae", "obj", "exr", "hdr"],
                    )
                    .pick_file();
                let _ = tx.send(pick);
                wake();
            });
        match spawned {
            Ok(_) => self.browse = Some(rx),
            Err(e) => self.error = Some(format!("cannot open the file dialog: {e}")),
        }
    }

    fn poll_browse(&mut self) {
        let Some(rx) = &self.browse else {
            return;
        };
        match rx.try_recv() {
            Ok(pick) => {
                self.browse = None;
                if let Some(p) = pick {
                    self.open(&p.display().to_string());
                }
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => self.browse = None,
        }
    }

    /// Where exports go: beside the scene file, else the working directory.
    fn export_dir(&self) -> PathBuf {
        match self.s.scene.as_deref() {
            Some(p) if Path::new(p).is_file() => Path::new(p)
                .parent()
                .map(Path::to_path_buf)
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or_else(|| PathBuf::from(".")),
            _ => PathBuf::from("."),
        }
    }

    fn export_name(&self, ext: &str) -> PathBuf {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let stem = self
            .s
            .scene
            .as_deref()
            .and_then(|p| Path::new(p).file_stem())
            .and_then(|s| s.to_str())
            .map(|s| s.replace(':', "_"))
            .unwrap_or_else(|| "bubble".into());
        self.export_dir()
            .join(format!("{stem}_{secs}_step{}.{ext}", self.stats.step))
    }

    fn export_frame(&mut self, exr: bool) {
        if exr {
            self.error = Some(
                "EXR export needs bubble_render::image_out, which is not available yet".into(),
            );
            return;
        }
        let img = if self.s.path_tracing {
            self.trace_rgba.clone()
        } else {
            self.raster.as_ref().and_then(Raster::read_back)
        };
        let Some((w, h, px)) = img else {
            self.error = Some("screenshot: nothing has been drawn yet".into());
            return;
        };
        let path = self.export_name("png");
        match png::save_rgba(&path, w, h, &px) {
            Ok(()) => self.status = format!("saved {}", path.display()),
            Err(e) => self.error = Some(format!("{}: {e}", path.display())),
        }
    }

    fn export_mesh(&mut self, glb: bool) {
        let soup = TriangleSoup::new(
            self.positions
                .iter()
                .map(|p| p.as_dvec3())
                .collect::<Vec<DVec3>>(),
            self.triangles.to_vec(),
        );
        let path = self.export_name(if glb { "glb" } else { "obj" });
        let res = if glb {
            bubble_sim::io::save_glb(&path, &soup, None, &[("thickness", &self.thickness)])
        } else {
            bubble_sim::io::save_obj(&path, &soup, None)
        };
        match res {
            Ok(()) => self.status = format!("saved {}", path.display()),
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Runs `bubble render` (this executable) in the background on the current scene.
    fn start_sequence(&mut self) {
        if self.sequence.is_some() {
            return;
        }
        let out = self.export_dir().join(format!(
            "sequence_{}",
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs())
        ));
        let exe = match std::env::current_exe() {
            Ok(e) => e,
            Err(e) => {
                self.error = Some(format!("cannot find the bubble executable: {e}"));
                return;
            }
        };
        let mut cmd = std::process::Command::new(exe);
        cmd.arg("render");
        if let Some(sc) = &self.s.scene {
            cmd.arg(sc);
        }
        cmd.arg("--out")
            .arg(&out)
            .arg("--frames")
            .arg(self.s.sequence_frames.to_string())
            .arg("--spp")
            .arg(self.s.spp_target.to_string())
            .arg("--max-depth")
            .arg(self.s.max_depth.to_string())
            .arg(format!("--exposure={}", self.s.exposure))
            .arg("--env")
            .arg(&self.s.environment)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        match cmd.spawn() {
            Ok(child) => {
                self.status = format!(
                    "rendering {} frames into {}",
                    self.s.sequence_frames,
                    out.display()
                );
                self.sequence = Some(Sequence {
                    child,
                    out,
                    frames: self.s.sequence_frames,
                    done: 0,
                    checked: Instant::now(),
                });
            }
            Err(e) => self.error = Some(format!("could not start `bubble render`: {e}")),
        }
    }

    fn poll_sequence(&mut self) {
        let Some(seq) = &mut self.sequence else {
            self.stats.sequence_progress = None;
            return;
        };
        if seq.checked.elapsed().as_secs_f32() > 0.5 {
            seq.checked = Instant::now();
            seq.done = std::fs::read_dir(&seq.out)
                .map(|d| {
                    d.filter_map(|e| e.ok())
                        .filter(|e| e.file_name().to_string_lossy().starts_with("frame_"))
                        .count() as u32
                })
                .unwrap_or(0);
        }
        self.stats.sequence_progress = Some(seq.done as f32 / seq.frames.max(1) as f32);
        if let Ok(Some(status)) = seq.child.try_wait() {
            if status.success() {
                self.status = format!("sequence written to {}", seq.out.display());
            } else {
                self.error = Some(format!("`bubble render` failed ({status}); see its log"));
            }
            self.sequence = None;
        }
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        use egui::Key;
        let pressed = |k: Key| ctx.input(|i| i.key_pressed(k));
        if pressed(Key::Space) {
            self.apply(Action::Play(!self.stats.playing));
        }
        if pressed(Key::S) {
            if let Some(w) = &self.sim {
                w.send(Command::Step(1));
            }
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
            self.pop_bubble(cursor);
        }
        if pressed(Key::L) {
            let apart = !ctx.input(|i| i.modifiers.shift);
            if let Some(w) = &self.sim {
                w.send(Command::SpreadWires { apart });
            }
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

    fn trace_settings(&self, size: (u32, u32)) -> RenderSettings {
        let k = self.s.trace_scale.clamp(0.05, 1.0);
        RenderSettings {
            width: ((size.0 as f32 * k) as u32).max(8),
            height: ((size.1 as f32 * k) as u32).max(8),
            spp: self.s.spp_target.max(1),
            max_depth: self.s.max_depth.max(1),
            film_model: self.s.colour_model.tracer_model(),
            seed: 0,
            split_bounces: 2,
        }
    }

    /// Path-traced mode: keeps the trace thread told about changes and shows its image.
    fn drive_trace(&mut self, size: (u32, u32)) -> Option<Blit> {
        if self.trace.is_none() {
            let t = TraceWorker::spawn(self.wake());
            t.send(TraceCmd::FilmIor(self.s.ior));
            t.send(TraceCmd::Environment(self.env.clone()));
            self.trace = Some(t);
            self.trace_geometry_pending = Some(true);
            self.trace_sent_view = None;
        }
        let t = self.trace.as_ref().expect("spawned");
        if let Some(topology) = self.trace_geometry_pending.take() {
            t.send(TraceCmd::Geometry {
                scene: Arc::new(self.scene_geometry()),
                topology,
            });
        }
        let view = (self.camera.camera(), self.trace_settings(size));
        if self.trace_sent_view != Some(view) {
            t.send(TraceCmd::View {
                camera: view.0,
                settings: view.1,
            });
            self.trace_sent_view = Some(view);
        }
        if let Some(f) = t.latest() {
            if let Some(e) = f.error {
                self.error = Some(e);
            } else if f.image.width > 0 {
                self.stats.spp = f.spp;
                let scale = 2f32.powf(self.s.exposure);
                let rgba: Vec<u8> = f
                    .image
                    .pixels
                    .iter()
                    .flat_map(|p| {
                        let c = |x: f32| (linear_to_srgb(x * scale) * 255.0 + 0.5) as u8;
                        [c(p[0]), c(p[1]), c(p[2]), 255]
                    })
                    .collect();
                let (w, h) = (f.image.width as u32, f.image.height as u32);
                if let Some(b) = &self.blit {
                    b.upload(&mut self.trace_tex, w, h, &rgba);
                }
                self.trace_rgba = Some((w, h, rgba));
            }
        }
        self.trace_tex.as_ref().map(|(_, b)| b.clone())
    }

    fn viewport(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.viewport_rect = Some(rect);
        let resp = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let d = resp.drag_delta();
        if resp.dragged_by(egui::PointerButton::Primary) {
            self.camera.orbit(d.x, d.y);
        } else if resp.dragged_by(egui::PointerButton::Secondary)
            || resp.dragged_by(egui::PointerButton::Middle)
        {
            self.camera.pan(d.x, d.y, rect.height());
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll);
            }
        }
        let px = blit::viewport_pixels(rect, ui.ctx().pixels_per_point());
        let size = (px.width_px.max(1) as u32, px.height_px.max(1) as u32);
        if let Some(b) = &self.blit {
            b.set_origin(px.left_px, px.top_px);
        }
        let camera = self.camera.camera();
        let scale = self.raster_scale(&camera);
        if scale < 1.0 {
            // Once the camera rests, the whole size is drawn even if nothing else happens.
            let rest = self.moving_until.saturating_duration_since(Instant::now());
            ui.ctx().request_repaint_after(rest);
        }
        let texture = if self.s.path_tracing {
            self.drive_trace(size)
        } else {
            None
        };
        let texture = match texture {
            Some(t) => Some(t),
            None => self
                .raster
                .as_mut()
                .zip(self.blit.as_ref())
                .and_then(|(r, b)| {
                    r.draw(
                        b,
                        size,
                        scale,
                        &camera,
                        &PreviewSettings {
                            wireframe: self.s.wireframe,
                            exposure: self.s.exposure,
                        },
                    )
                    .ok()
                }),
        };
        match texture {
            Some(b) => {
                ui.painter().add(blit::shape(rect, b));
            }
            None => {
                ui.painter()
                    .rect_filled(rect, 0.0, egui::Color32::from_gray(30));
            }
        }
        let mode = if self.s.path_tracing {
            format!(
                "path traced, {} / {} spp",
                self.stats.spp, self.s.spp_target
            )
        } else {
            "raster".to_string()
        };
        ui.painter().text(
            rect.left_top() + egui::vec2(8.0, 6.0),
            egui::Align2::LEFT_TOP,
            format!("{mode}  ·  {:.0} fps", self.stats.fps),
            egui::FontId::monospace(12.0),
            egui::Color32::from_gray(230),
        );
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(e) = self.error.clone() {
                ui.colored_label(
                    egui::Color32::from_rgb(255, 110, 100),
                    format!("error: {e}"),
                );
                if ui.small_button("dismiss").clicked() {
                    self.error = None;
                }
            } else {
                ui.label(&self.status);
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.label(
                    "Space play · s step · r reset · b pop · m wireframe · p path tracing · F12 screenshot",
                );
            });
        });
    }

    /// What the panel shows this frame: everything as it is now, except that the readings
    /// (steps, timings, fps) move on only every [`READINGS_EVERY`].
    fn refresh_shown_stats(&mut self) {
        if self.shown_at.elapsed() >= READINGS_EVERY {
            self.shown_stats = self.stats.clone();
            self.shown_at = Instant::now();
        } else {
            self.shown_stats = self.stats.clone().with_readings_of(&self.shown_stats);
        }
    }

    fn count_fps(&mut self) {
        self.fps_frames += 1;
        let el = self.fps_since.elapsed().as_secs_f64();
        if el >= 0.5 {
            self.stats.fps = self.fps_frames as f64 / el;
            self.fps_frames = 0;
            self.fps_since = Instant::now();
        }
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
        self.raster.as_ref().map_or(0, |r| r.draws)
    }

    /// The fraction of the viewport's size the raster view is drawn at this frame: half
    /// while the camera moves (and for a moment after) on a software rasteriser, where a
    /// moving view redraws the environment and the film every frame (46.7 ms at
    /// 1280×720, 17.7 ms at 640×360, `cargo bench -p bubble-render --bench preview --
    /// orbiting`); the whole size once it rests. A real GPU always draws the whole size.
    fn raster_scale(&mut self, camera: &Camera) -> f32 {
        let now = Instant::now();
        if self.last_camera.is_some_and(|c| c != *camera) {
            self.moving_until = now + MOVING_GRACE;
        }
        self.last_camera = Some(*camera);
        if self.software && now < self.moving_until {
            0.5
        } else {
            1.0
        }
    }

    /// Turns the camera as a horizontal mouse drag of `dx` points would.
    pub(super) fn orbit_camera(&mut self, dx: f32) {
        self.camera.orbit(dx, 0.0);
    }

    /// Pictures of the side panel drawn so far (see `panel_cache`).
    pub(super) fn panel_renders(&self) -> u64 {
        self.panel_cache.as_ref().map_or(0, |c| c.renders)
    }

    pub(super) fn stats(&self) -> &Stats {
        &self.stats
    }

    pub(super) fn take_screenshot_rgba(&self) -> Option<(u32, u32, Vec<u8>)> {
        if self.s.path_tracing {
            self.trace_rgba.clone()
        } else {
            self.raster.as_ref().and_then(Raster::read_back)
        }
    }

    pub(super) fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Scene index of each live bubble, as the UI last heard from the worker.
    #[cfg(test)]
    pub(super) fn bubble_ids(&self) -> &[usize] {
        &self.bubble_ids
    }

    #[cfg(test)]
    pub(super) fn viewport_and_camera(
        &self,
    ) -> Option<(egui::Rect, bubble_render::tracer::Camera)> {
        self.viewport_rect.map(|r| (r, self.camera.camera()))
    }
}

fn scene_camera(scene: &Scene) -> OrbitCamera {
    let c = &scene.file.camera;
    OrbitCamera::looking_at(
        DVec3::from(c.position).as_vec3(),
        DVec3::from(c.target).as_vec3(),
        c.fov_deg as f32,
    )
}

pub fn linear_to_srgb(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

impl eframe::App for BubbleApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.count_fps();
        self.pull_snapshot();
        self.handle_keys(&ctx);
        self.handle_drops(&ctx);
        self.poll_sequence();
        self.poll_browse();
        if let Some(mut at) = self.autotest.take() {
            at.drive(self, &ctx);
            self.autotest = Some(at);
        }
        self.stats.remesh_available = true;
        // The panels' background is the frame's clear colour (`clear_color`), not a filled
        // rectangle: on a software rasteriser every pixel egui shades costs as much as the
        // whole 3D view (an egui fill of the 300-pixel side panel alone held a 1280×720
        // window to ~30 fps on lavapipe).
        let panel_frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
        egui::Panel::bottom("status")
            .frame(panel_frame)
            .show(ui, |ui| self.status_bar(ui));
        let mut actions = Vec::new();
        self.refresh_shown_stats();
        let mark = PanelCache::begin(ui);
        egui::Panel::right("panel")
            .frame(panel_frame)
            .default_size(300.0)
            // Whatever the contents ask for, the viewport keeps most of the window.
            .size_range(220.0..=460.0)
            .show(ui, |ui| {
                actions = panel::panel(ui, &mut self.s, &self.shown_stats, &mut self.panel);
            });
        if let (Some(cache), Some(blit)) = (&mut self.panel_cache, &self.blit) {
            cache.finish(&ctx, mark, blit);
        }
        for a in actions {
            self.apply(a);
        }
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.viewport(ui));
        // Keep frames coming while something moves; idle otherwise. The path tracer wakes
        // the window with each batch it finishes: drawing frames in between would only
        // take cores from it (on a software rasteriser they are the same cores).
        let scripted = self.autotest.as_ref().is_some_and(Autotest::counts_frames);
        if self.stats.playing || scripted || self.sequence.is_some() {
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
        eframe::set_value(storage, CAMERA_KEY, &self.camera);
    }
}
