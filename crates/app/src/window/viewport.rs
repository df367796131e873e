//! The 3D view: the orbit camera and the mouse input that moves it, the view mode (raster
//! preview, its wireframe, or progressive path tracing), the raster preview renderer with
//! its redraw-on-change rule, and the path tracer's latest image as shown.

use super::blit::{self, Blit, Fit, ViewportBlit};
use super::camera::OrbitCamera;
use super::diagnostics::Diagnostics;
use super::pick;
use super::scene_state::{Absorbed, SceneMirror};
use super::settings::Settings;
use super::trace::{TraceCmd, TraceWorker};
use bubble_render::env::Environment;
use bubble_render::film::FilmLuts;
use bubble_render::preview::{self, PreviewRenderer, PreviewSettings};
use bubble_render::tracer::{Camera, GroundPlane, PropMesh, RenderSettings};
use bubble_scene::scene::Scene;
use glam::DVec3;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long after its last change the camera still counts as moving (see
/// [`Viewport::raster_scale`]): long enough that a drag's pauses between mouse events do
/// not flip the resolution back and forth.
const MOVING_GRACE: Duration = Duration::from_millis(200);
/// The raster target's format: blending happens in linear light; the blit shows the
/// stored sRGB bytes (see `blit`).
const TARGET_FORMAT: egui_wgpu::wgpu::TextureFormat =
    egui_wgpu::wgpu::TextureFormat::Rgba8UnormSrgb;

/// An image read back from the view: width, height, RGBA8 pixels.
pub(super) type Rgba = (u32, u32, Vec<u8>);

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

    fn read_back(&self) -> Option<Rgba> {
        let (tex, _) = self.target.as_ref()?;
        let px = preview::read_rgba8(&self.device, &self.queue, tex).ok()?;
        Some((tex.width(), tex.height(), px))
    }
}

pub(super) struct Viewport {
    pub(super) camera: OrbitCamera,
    /// Where the viewport was last drawn, for picking under the cursor.
    rect: Option<egui::Rect>,
    raster: Option<Raster>,
    /// Draws images into egui's frame; `None` without a wgpu renderer (headless tests).
    pub(super) blit: Option<ViewportBlit>,
    /// The colour tables the raster preview has (the scene mirror's shared set).
    luts: Option<Arc<FilmLuts>>,
    /// Whether eframe draws on a software rasteriser (lavapipe, llvmpipe).
    software: bool,
    /// The camera of the last frame, and until when the view counts as moving.
    last_camera: Option<Camera>,
    moving_until: Instant,
    /// The path tracer's latest image: as a texture to show, and as bytes to save.
    trace_tex: Option<(egui_wgpu::wgpu::Texture, Blit)>,
    trace_rgba: Option<Rgba>,
    /// The view the tracer was last told of; `None` restarts its accumulation.
    trace_sent_view: Option<(Camera, RenderSettings)>,
    /// Geometry the tracer has not seen yet: `Some(true)` for a topology change.
    trace_geometry_pending: Option<bool>,
}

impl Viewport {
    /// The view on eframe's wgpu device, if it has one; also the adapter's name for the
    /// panel, and the error should the raster preview fail to start.
    pub(super) fn new(
        render_state: Option<&egui_wgpu::RenderState>,
        camera: OrbitCamera,
    ) -> (Self, String, Option<String>) {
        let mut error = None;
        let raster = render_state.and_then(|rs| {
            match PreviewRenderer::new(&rs.device, &rs.queue, TARGET_FORMAT) {
                Ok(renderer) => Some(Raster::new(renderer, rs.device.clone(), rs.queue.clone())),
                Err(e) => {
                    error = Some(e.to_string());
                    None
                }
            }
        });
        let blit =
            render_state.map(|rs| ViewportBlit::new(&rs.device, &rs.queue, rs.target_format));
        let adapter = render_state.map_or(String::new(), |rs| {
            let i = rs.adapter.get_info();
            format!("{} ({:?})", i.name, i.backend)
        });
        let software = render_state.is_some_and(|rs| {
            rs.adapter.get_info().device_type == egui_wgpu::wgpu::DeviceType::Cpu
        });
        let view = Self {
            camera,
            rect: None,
            raster,
            blit,
            luts: None,
            software,
            last_camera: None,
            moving_until: Instant::now(),
            trace_tex: None,
            trace_rgba: None,
            trace_sent_view: None,
            trace_geometry_pending: None,
        };
        (view, adapter, error)
    }

    pub(super) fn set_environment(&mut self, env: &Environment) {
        if let Some(r) = &mut self.raster {
            r.renderer_mut().set_environment(env);
        }
    }

    /// Hands the props and wires to the raster preview and marks the path tracer's
    /// geometry stale.
    pub(super) fn set_props(
        &mut self,
        props: &[PropMesh],
        ground: Option<GroundPlane>,
    ) -> Result<(), String> {
        let res = match &mut self.raster {
            Some(r) => r
                .renderer_mut()
                .set_props(props, ground)
                .map_err(|e| e.to_string()),
            None => Ok(()),
        };
        self.trace_geometry_pending = Some(true);
        res
    }

    /// Hands the raster preview the scene's film colour tables (unless it has this set
    /// already; the path tracer is sent the same one) and tells it each vertex's film,
    /// so the preview too shows each bubble in its own film's colours.
    pub(super) fn set_films(
        &mut self,
        mesh: &SceneMirror,
        luts: &Arc<FilmLuts>,
    ) -> Result<(), String> {
        if !self.luts.as_ref().is_some_and(|l| Arc::ptr_eq(l, luts)) {
            if let Some(r) = &mut self.raster {
                r.renderer_mut().set_films(luts);
            }
            self.luts = Some(luts.clone());
        }
        match &mut self.raster {
            Some(r) => r
                .renderer_mut()
                .set_vertex_film_ior(&mesh.vertex_film_ior())
                .map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    /// Uploads what a snapshot changed: the whole mesh after a topology change, the
    /// positions (and a new film) otherwise.
    pub(super) fn upload_snapshot(
        &mut self,
        mesh: &SceneMirror,
        change: &Absorbed,
    ) -> Result<(), String> {
        let res = match &mut self.raster {
            None => Ok(()),
            Some(r) if change.topology => r
                .renderer_mut()
                .set_mesh(&mesh.positions, &mesh.triangles, &mesh.thickness)
                .and_then(|()| {
                    r.renderer_mut()
                        .set_vertex_film_ior(&mesh.vertex_film_ior())
                })
                .map_err(|e| e.to_string()),
            Some(r) => r
                .renderer_mut()
                .update_positions(&mesh.positions)
                .and_then(|()| {
                    if change.new_thickness {
                        r.renderer_mut().update_thickness(&mesh.thickness)
                    } else {
                        Ok(())
                    }
                })
                .or_else(|_| {
                    r.renderer_mut()
                        .set_mesh(&mesh.positions, &mesh.triangles, &mesh.thickness)?;
                    r.renderer_mut()
                        .set_vertex_film_ior(&mesh.vertex_film_ior())
                })
                .map_err(|e| e.to_string()),
        };
        self.trace_geometry_pending =
            Some(change.topology || self.trace_geometry_pending == Some(true));
        res
    }

    /// Shows a film thickness field the panel asked for; errors are ignored, as the next
    /// snapshot uploads the mesh again.
    pub(super) fn set_thickness(&mut self, thickness: &[f32]) {
        if let Some(r) = &mut self.raster {
            let _ = r.renderer_mut().update_thickness(thickness);
        }
        self.trace_geometry_pending = Some(true);
    }

    /// The path tracer needs the whole scene again (a new tracer, a new environment).
    pub(super) fn retrace_geometry(&mut self) {
        self.trace_geometry_pending = Some(true);
    }

    /// The path tracer starts over from its first sample at the next frame.
    pub(super) fn restart_trace(&mut self) {
        self.trace_sent_view = None;
    }

    /// Raster frames drawn so far (frames that reused the last picture not counted).
    pub(super) fn raster_draws(&self) -> u64 {
        self.raster.as_ref().map_or(0, |r| r.draws)
    }

    /// The picture now shown: the path tracer's latest image, or the raster preview's.
    pub(super) fn image(&self, path_tracing: bool) -> Option<Rgba> {
        if path_tracing {
            self.trace_rgba.clone()
        } else {
            self.raster.as_ref().and_then(Raster::read_back)
        }
    }

    /// The scene index of the bubble under `cursor` (a point in the viewport), else of the
    /// one nearest the camera: the one in front, which is what a finger would poke.
    /// The ray through `cursor` when it is over the view, else the camera's line of
    /// sight: what a foam's `b` bursts the first wall along.
    pub(super) fn pick_ray(&self, cursor: Option<egui::Pos2>) -> (glam::Vec3, glam::Vec3) {
        let camera = self.camera.camera();
        cursor
            .zip(self.rect)
            .filter(|(c, r)| r.contains(*c))
            .map(|(c, r)| {
                pick::cursor_ray(
                    &camera,
                    glam::Vec2::new(r.min.x, r.min.y),
                    glam::Vec2::new(r.width(), r.height()),
                    glam::Vec2::new(c.x, c.y),
                )
            })
            .unwrap_or((
                camera.position,
                (camera.target - camera.position).normalize_or_zero(),
            ))
    }

    pub(super) fn pick_bubble(
        &self,
        cursor: Option<egui::Pos2>,
        mesh: &SceneMirror,
    ) -> Option<usize> {
        let camera = self.camera.camera();
        let under = cursor
            .zip(self.rect)
            .filter(|(c, r)| r.contains(*c))
            .and_then(|(c, r)| {
                let (o, d) = pick::cursor_ray(
                    &camera,
                    glam::Vec2::new(r.min.x, r.min.y),
                    glam::Vec2::new(r.width(), r.height()),
                    glam::Vec2::new(c.x, c.y),
                );
                pick::pick_component(&mesh.positions, &mesh.triangles, &mesh.component, o, d)
            });
        let component = under
            .or_else(|| pick::nearest_component(&mesh.positions, &mesh.component, camera.position));
        component.and_then(|c| mesh.bubble_ids.get(c as usize).copied())
    }

    /// Lays out the view in `ui`, moves the camera by the mouse, and draws: the path
    /// tracer's image when path tracing (once it has one; `trace` is its thread), the
    /// raster preview otherwise.
    pub(super) fn show(
        &mut self,
        ui: &mut egui::Ui,
        s: &Settings,
        mesh: &SceneMirror,
        trace: Option<&TraceWorker>,
        diag: &mut Diagnostics,
    ) {
        let rect = ui.available_rect_before_wrap();
        self.rect = Some(rect);
        let resp = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        self.steer(ui, &resp, rect);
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
        let texture = match trace.filter(|_| s.path_tracing) {
            Some(t) => self.drive_trace(t, size, s, mesh, diag),
            None => None,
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
                            wireframe: s.wireframe,
                            exposure: s.exposure,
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
        let mode = if s.path_tracing {
            format!("path traced, {} / {} spp", diag.stats.spp, s.spp_target)
        } else {
            "raster".to_string()
        };
        ui.painter().text(
            rect.left_top() + egui::vec2(8.0, 6.0),
            egui::Align2::LEFT_TOP,
            format!("{mode}  ·  {:.0} fps", diag.stats.fps),
            egui::FontId::monospace(12.0),
            egui::Color32::from_gray(230),
        );
    }

    /// Orbit with the primary button, pan with the others, zoom with the wheel.
    fn steer(&mut self, ui: &egui::Ui, resp: &egui::Response, rect: egui::Rect) {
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

    /// Path-traced mode: keeps the trace thread told about changes and shows its image.
    fn drive_trace(
        &mut self,
        t: &TraceWorker,
        size: (u32, u32),
        s: &Settings,
        mesh: &SceneMirror,
        diag: &mut Diagnostics,
    ) -> Option<Blit> {
        if let Some(topology) = self.trace_geometry_pending.take() {
            t.send(TraceCmd::Geometry {
                scene: Arc::new(mesh.geometry()),
                topology,
            });
        }
        let view = (self.camera.camera(), trace_settings(s, size));
        if self.trace_sent_view != Some(view) {
            t.send(TraceCmd::View {
                camera: view.0,
                settings: view.1,
            });
            self.trace_sent_view = Some(view);
        }
        if let Some(f) = t.latest() {
            if let Some(e) = f.error {
                diag.error = Some(e);
            } else if f.image.width > 0 {
                diag.stats.spp = f.spp;
                let scale = 2f32.powf(s.exposure);
                // The tracer's image is in the working space (AP1): Rec.709 for display.
                let shown = bubble_render::image_out::to_output(
                    &f.image,
                    bubble_render::image_out::OutputSpace::Rec709,
                );
                let rgba: Vec<u8> = shown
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

    #[cfg(test)]
    pub(super) fn rect_and_camera(&self) -> Option<(egui::Rect, Camera)> {
        self.rect.map(|r| (r, self.camera.camera()))
    }
}

/// The tracer's image at the panel's fraction of the viewport's pixels.
fn trace_settings(s: &Settings, size: (u32, u32)) -> RenderSettings {
    let k = s.trace_scale.clamp(0.05, 1.0);
    RenderSettings {
        width: ((size.0 as f32 * k) as u32).max(8),
        height: ((size.1 as f32 * k) as u32).max(8),
        spp: s.spp_target.max(1),
        max_depth: s.max_depth.max(1),
        film_model: s.colour_model.tracer_model(),
        seed: 0,
        split_bounces: 2,
    }
}

/// The scene file's camera, as the orbit camera starts.
pub(super) fn scene_camera(scene: &Scene) -> OrbitCamera {
    let c = &scene.file.camera;
    OrbitCamera::looking_at(
        DVec3::from(c.position).as_vec3(),
        DVec3::from(c.target).as_vec3(),
        c.fov_deg as f32,
    )
}

/// The sRGB curve over the tracer's linear values, clipped to [0, 1] first.
fn linear_to_srgb(x: f32) -> f32 {
    bubble_render::image_out::linear_to_srgb(x.clamp(0.0, 1.0))
}
