//! The side panel: pure UI over [`Settings`] and [`Stats`], returning what the user asked
//! for as [`Action`]s. It owns no app state, so the headless UI tests drive it directly.

use super::settings::{FilmChoice, IntegratorChoice, Settings, VolumeChoice};
use bubble_render::film::FilmStack;
use egui::{Color32, Ui};

#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Play(bool),
    StepN,
    Reset,
    /// Simulation parameters changed.
    SimParams,
    /// Film thickness changed (per-vertex field to recompute).
    Thickness,
    /// Film IOR changed (the colour table is rebuilt).
    FilmIor,
    /// Render settings changed (restart path tracing).
    Render,
    Environment,
    /// Open a mesh, environment or scene file.
    Open(String),
    /// Choose a file to open in the system's file dialog.
    Browse,
    ExportFrame {
        exr: bool,
    },
    ExportMesh {
        glb: bool,
    },
    RenderSequence,
    CancelSequence,
    Screenshot,
    /// Pop the bubble nearest the camera (the `b` key pops the one under the cursor).
    PopBubble,
}

/// What the panel displays but does not edit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub playing: bool,
    pub step: u64,
    pub time: f64,
    pub vertices: usize,
    pub faces: usize,
    pub volume_error: f64,
    pub step_ms: f64,
    pub remesh_ms: Option<f64>,
    pub fps: f64,
    pub adapter: String,
    pub spp: u32,
    pub remesh_available: bool,
    /// 0..1 while a sequence renders.
    pub sequence_progress: Option<f32>,
    /// Bubbles left, and pops so far.
    pub bubbles: usize,
    pub bursts: usize,
}

impl Stats {
    /// These stats with `from`'s readings: the numbers that change with every step or
    /// frame, which the window refreshes a few times a second (see `diagnostics::Diagnostics::shown_stats`).
    pub fn with_readings_of(mut self, from: &Stats) -> Stats {
        self.step = from.step;
        self.time = from.time;
        self.vertices = from.vertices;
        self.faces = from.faces;
        self.volume_error = from.volume_error;
        self.step_ms = from.step_ms;
        self.remesh_ms = from.remesh_ms;
        self.fps = from.fps;
        self.spp = from.spp;
        self
    }
}

/// Panel-local text state (the path field).
#[derive(Clone, Debug, Default)]
pub struct PanelState {
    pub open_path: String,
}

pub fn panel(ui: &mut Ui, s: &mut Settings, stats: &Stats, st: &mut PanelState) -> Vec<Action> {
    let mut a = Vec::new();
    egui::ScrollArea::vertical().show(ui, |ui| {
        simulation(ui, s, stats, &mut a);
        remeshing(ui, s, stats, &mut a);
        film(ui, s, &mut a);
        render(ui, s, &mut a);
        files(ui, s, stats, st, &mut a);
        statistics(ui, stats);
    });
    a
}

fn simulation(ui: &mut Ui, s: &mut Settings, stats: &Stats, a: &mut Vec<Action>) {
    egui::CollapsingHeader::new("Simulation")
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                let label = if stats.playing { "Pause" } else { "Play" };
                if ui.button(label).clicked() {
                    a.push(Action::Play(!stats.playing));
                }
                if ui.button(format!("Step {}", s.step_n)).clicked() {
                    a.push(Action::StepN);
                }
                ui.add(
                    egui::DragValue::new(&mut s.step_n)
                        .range(1..=10_000)
                        .prefix("N "),
                );
                if ui.button("Reset").clicked() {
                    a.push(Action::Reset);
                }
            });
            ui.horizontal(|ui| {
                let pop = ui.add_enabled(stats.bubbles > 0, egui::Button::new("Pop bubble (b)"));
                if pop
                    .on_hover_text(
                        "pops the bubble nearest the camera; b pops the one under the cursor",
                    )
                    .clicked()
                {
                    a.push(Action::PopBubble);
                }
                ui.label(format!(
                    "{} bubble{} left, {} popped",
                    stats.bubbles,
                    if stats.bubbles == 1 { "" } else { "s" },
                    stats.bursts
                ));
            });
            let before = (
                s.dt_auto,
                s.dt,
                s.surface_tension,
                s.damping,
                s.gravity,
                s.integrator,
                s.volume_correction,
            );
            ui.horizontal(|ui| {
                ui.checkbox(&mut s.dt_auto, "auto dt");
                ui.add_enabled(
                    !s.dt_auto,
                    egui::DragValue::new(&mut s.dt)
                        .speed(1e-5)
                        .range(1e-7..=1.0)
                        .prefix("dt "),
                );
            });
            ui.add(
                egui::Slider::new(&mut s.surface_tension, 0.01..=10.0)
                    .logarithmic(true)
                    .text("surface tension"),
            );
            ui.add(egui::Slider::new(&mut s.damping, 0.0..=20.0).text("damping"));
            ui.horizontal(|ui| {
                ui.label("gravity");
                for (g, axis) in s.gravity.iter_mut().zip(["x ", "y ", "z "]) {
                    ui.add(egui::DragValue::new(g).speed(0.05).prefix(axis));
                }
            });
            egui::ComboBox::from_label("integrator")
                .selected_text(match s.integrator {
                    IntegratorChoice::SemiImplicit => "semi-implicit",
                    IntegratorChoice::Implicit => "implicit",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(
                        &mut s.integrator,
                        IntegratorChoice::SemiImplicit,
                        "semi-implicit",
                    );
                    ui.selectable_value(&mut s.integrator, IntegratorChoice::Implicit, "implicit");
                });
            egui::ComboBox::from_label("volume correction")
                .selected_text(match s.volume_correction {
                    VolumeChoice::Scale => "scale",
                    VolumeChoice::Normal => "normal",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut s.volume_correction, VolumeChoice::Scale, "scale");
                    ui.selectable_value(&mut s.volume_correction, VolumeChoice::Normal, "normal");
                });
            let after = (
                s.dt_auto,
                s.dt,
                s.surface_tension,
                s.damping,
                s.gravity,
                s.integrator,
                s.volume_correction,
            );
            if before != after {
                a.push(Action::SimParams);
            }
        });
}

fn remeshing(ui: &mut Ui, s: &mut Settings, stats: &Stats, _a: &mut [Action]) {
    egui::CollapsingHeader::new("Remeshing").show(ui, |ui| {
        if !stats.remesh_available {
            ui.label("(remeshing is not available in this build yet)");
        }
        ui.add_enabled_ui(stats.remesh_available, |ui| {
            ui.checkbox(&mut s.remesh, "remesh");
            ui.add(egui::Slider::new(&mut s.remesh_every, 1..=200).text("every K steps"));
            ui.add(egui::Slider::new(&mut s.remesh_iterations, 1..=20).text("iterations"));
            ui.add(
                egui::DragValue::new(&mut s.target_edge)
                    .speed(0.001)
                    .range(0.0..=10.0)
                    .prefix("target edge (0 = auto) "),
            );
        });
    });
}

fn film(ui: &mut Ui, s: &mut Settings, a: &mut Vec<Action>) {
    egui::CollapsingHeader::new("Film")
        .default_open(true)
        .show(ui, |ui| {
            let t = (s.thickness_nm, s.thickness_variation_nm);
            ui.add(egui::Slider::new(&mut s.thickness_nm, 0.0..=2000.0).text("thickness nm"));
            ui.add(
                egui::Slider::new(&mut s.thickness_variation_nm, 0.0..=1000.0).text("variation nm"),
            );
            if t != (s.thickness_nm, s.thickness_variation_nm) {
                a.push(Action::Thickness);
            }
            if ui
                .add(egui::Slider::new(&mut s.ior, 1.0..=2.0).text("IOR"))
                .changed()
            {
                a.push(Action::FilmIor);
            }
            let m = s.colour_model;
            egui::ComboBox::from_label("colour model")
                .selected_text(s.colour_model.label())
                .show_ui(ui, |ui| {
                    for c in [FilmChoice::Lut, FilmChoice::Rgb3, FilmChoice::Spectral] {
                        ui.selectable_value(&mut s.colour_model, c, c.label());
                    }
                });
            if m != s.colour_model {
                a.push(Action::Render);
            }
            spectrum_plot(ui, s.ior, s.thickness_nm);
        });
}

/// Normal-incidence reflectance R(λ) of the film at the mean thickness, 380–780 nm.
pub fn reflectance_spectrum(ior: f64, thickness_nm: f64) -> Vec<(f64, f64)> {
    let Ok(stack) = FilmStack::new(1.0, ior, 1.0) else {
        return Vec::new();
    };
    (0..=80)
        .map(|i| {
            let l = 380.0 + 5.0 * i as f64;
            (l, stack.evaluate(thickness_nm, 1.0, l).r())
        })
        .collect()
}

fn spectrum_plot(ui: &mut Ui, ior: f64, thickness_nm: f64) {
    let spec = reflectance_spectrum(ior, thickness_nm);
    let peak = spec.iter().map(|p| p.1).fold(0.0f64, f64::max);
    ui.label(format!("reflectance at normal incidence (max {:.3})", peak));
    let (resp, painter) = ui.allocate_painter(
        egui::vec2(ui.available_width().min(260.0), 70.0),
        egui::Sense::hover(),
    );
    let r = resp.rect;
    painter.rect_filled(r, 2.0, Color32::from_gray(20));
    let top = (peak * 1.1).max(0.02);
    let pts: Vec<egui::Pos2> = spec
        .iter()
        .map(|&(l, v)| {
            egui::pos2(
                r.left() + ((l - 380.0) / 400.0) as f32 * r.width(),
                r.bottom() - (v / top) as f32 * r.height(),
            )
        })
        .collect();
    painter.add(egui::Shape::line(
        pts,
        egui::Stroke::new(1.5, Color32::LIGHT_BLUE),
    ));
    painter.text(
        r.left_bottom() + egui::vec2(2.0, -2.0),
        egui::Align2::LEFT_BOTTOM,
        "380",
        egui::FontId::proportional(9.0),
        Color32::GRAY,
    );
    painter.text(
        r.right_bottom() + egui::vec2(-2.0, -2.0),
        egui::Align2::RIGHT_BOTTOM,
        "780 nm",
        egui::FontId::proportional(9.0),
        Color32::GRAY,
    );
}

fn render(ui: &mut Ui, s: &mut Settings, a: &mut Vec<Action>) {
    egui::CollapsingHeader::new("Render")
        .default_open(true)
        .show(ui, |ui| {
            ui.checkbox(&mut s.wireframe, "wireframe (m)");
            let pt = s.path_tracing;
            ui.checkbox(&mut s.path_tracing, "path tracing (p)");
            let before = (
                s.spp_target,
                s.max_depth,
                s.trace_scale,
                pt != s.path_tracing,
            );
            ui.add(
                egui::Slider::new(&mut s.spp_target, 1..=4096)
                    .logarithmic(true)
                    .text("spp target"),
            );
            ui.add(egui::Slider::new(&mut s.max_depth, 1..=64).text("max depth"));
            ui.add(egui::Slider::new(&mut s.trace_scale, 0.1..=1.0).text("trace resolution"));
            ui.add(egui::Slider::new(&mut s.exposure, -8.0..=8.0).text("exposure (stops)"));
            if before != (s.spp_target, s.max_depth, s.trace_scale, false) {
                a.push(Action::Render);
            }
            ui.horizontal(|ui| {
                let l = ui.label("environment");
                let field = egui::TextEdit::singleline(&mut s.environment)
                    .desired_width(ui.available_width());
                let r = ui.add(field).labelled_by(l.id);
                if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                    a.push(Action::Environment);
                }
            });
            ui.horizontal(|ui| {
                for preset in ["sky", "uniform:1,1,1"] {
                    if ui.small_button(preset).clicked() {
                        s.environment = preset.into();
                        a.push(Action::Environment);
                    }
                }
            });
        });
}

fn files(ui: &mut Ui, s: &mut Settings, stats: &Stats, st: &mut PanelState, a: &mut Vec<Action>) {
    egui::CollapsingHeader::new("Files & export")
        .default_open(true)
        .show(ui, |ui| {
            let l = ui.label("open (mesh, .exr/.hdr environment, .toml scene) or drop a file:");
            // Buttons first, from the right, and the field takes what is left: a field
            // sized by guesswork widened a resizable panel a little every frame until it
            // covered the viewport.
            let row = egui::vec2(ui.available_width(), ui.spacing().interact_size.y);
            let rtl = egui::Layout::right_to_left(egui::Align::Center);
            ui.allocate_ui_with_layout(row, rtl, |ui| {
                if ui.button("Browse…").clicked() {
                    a.push(Action::Browse);
                }
                let open = ui.button("Open").clicked();
                let field = egui::TextEdit::singleline(&mut st.open_path)
                    .desired_width(ui.available_width());
                let r = ui.add(field).labelled_by(l.id);
                let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (open || enter) && !st.open_path.trim().is_empty() {
                    a.push(Action::Open(st.open_path.trim().to_string()));
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Frame PNG").clicked() {
                    a.push(Action::ExportFrame { exr: false });
                }
                if ui.button("Frame EXR").clicked() {
                    a.push(Action::ExportFrame { exr: true });
                }
                if ui.button("Mesh .glb").clicked() {
                    a.push(Action::ExportMesh { glb: true });
                }
                if ui.button("Mesh .obj").clicked() {
                    a.push(Action::ExportMesh { glb: false });
                }
            });
            ui.horizontal(|ui| match stats.sequence_progress {
                Some(p) => {
                    ui.add(
                        egui::ProgressBar::new(p)
                            .show_percentage()
                            .desired_width(150.0),
                    );
                    if ui.button("Cancel").clicked() {
                        a.push(Action::CancelSequence);
                    }
                }
                None => {
                    ui.add(
                        egui::DragValue::new(&mut s.sequence_frames)
                            .range(1..=100_000)
                            .suffix(" frames"),
                    );
                    if ui.button("Render sequence").clicked() {
                        a.push(Action::RenderSequence);
                    }
                }
            });
        });
}

fn statistics(ui: &mut Ui, st: &Stats) {
    egui::CollapsingHeader::new("Stats")
        .default_open(true)
        .show(ui, |ui| {
            egui::Grid::new("stats").num_columns(2).show(ui, |ui| {
                let mut row = |k: &str, v: String| {
                    ui.label(k);
                    ui.label(v);
                    ui.end_row();
                };
                row("step", format!("{} (t = {:.4} s)", st.step, st.time));
                row("vertices", st.vertices.to_string());
                row("faces", st.faces.to_string());
                row("volume error", format!("{:.2e}", st.volume_error));
                row("step ms", format!("{:.2}", st.step_ms));
                row(
                    "remesh ms",
                    st.remesh_ms.map_or("–".into(), |m| format!("{m:.2}")),
                );
                row("fps", format!("{:.1}", st.fps));
                row("spp", st.spp.to_string());
                row("adapter", st.adapter.clone());
            });
        });
}
