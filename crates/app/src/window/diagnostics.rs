//! What the window tells the user about itself: the panel's stats (fps, step timings,
//! counts) with the cadence at which their readings change, and the status bar's last
//! message or error.

use super::panel::Stats;
use super::worker::Snapshot;
use std::time::{Duration, Instant};

/// How often the panel's step counts, timings and fps change: four times a second is
/// readable, and in between the panel is unchanged, so it is shown from its picture
/// (see `panel_cache`).
const READINGS_EVERY: Duration = Duration::from_millis(250);

/// How often the frame rate is recomputed from the frames counted since the last time.
const FPS_EVERY_S: f64 = 0.5;

pub(super) struct Diagnostics {
    /// The stats as they are now, filled in by the worker's snapshots and the tracer.
    pub(super) stats: Stats,
    /// The stats as the panel shows them, their readings refreshed every
    /// [`READINGS_EVERY`] (see [`Self::refresh_shown_stats`]).
    pub(super) shown_stats: Stats,
    shown_at: Instant,
    /// The status bar's last message, shown while there is no error.
    pub(super) status: String,
    pub(super) error: Option<String>,
    fps_frames: u32,
    fps_since: Instant,
}

impl Diagnostics {
    /// `adapter` names eframe's GPU for the panel; `error` is one met before the window
    /// opened (a bad scene argument, a renderer that failed).
    pub(super) fn new(adapter: String, error: Option<String>) -> Self {
        Self {
            stats: Stats {
                adapter,
                ..Stats::default()
            },
            shown_stats: Stats::default(),
            shown_at: Instant::now(),
            status: String::new(),
            error,
            fps_frames: 0,
            fps_since: Instant::now(),
        }
    }

    /// Takes a snapshot's readings, counts and pops (the last pop in the status bar) and
    /// its error.
    pub(super) fn absorb_snapshot(&mut self, snap: &Snapshot) {
        self.stats.playing = snap.playing;
        self.stats.step = snap.step;
        self.stats.time = snap.time;
        if let Some(r) = &snap.report {
            self.stats.step_ms = r.step_ms;
            self.stats.volume_error = r.volume_error;
        }
        self.stats.remesh_ms = snap.remesh_ms;
        if let Some(e) = &snap.error {
            self.error = Some(e.clone());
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
        self.stats.bubbles = snap.bubble_ids.len();
    }

    /// Counts one frame; every [`FPS_EVERY_S`] the frames counted become the fps reading.
    pub(super) fn count_fps(&mut self) {
        self.fps_frames += 1;
        let el = self.fps_since.elapsed().as_secs_f64();
        if el >= FPS_EVERY_S {
            self.stats.fps = self.fps_frames as f64 / el;
            self.fps_frames = 0;
            self.fps_since = Instant::now();
        }
    }

    /// What the panel shows this frame: everything as it is now, except that the readings
    /// (steps, timings, fps) move on only every [`READINGS_EVERY`].
    pub(super) fn refresh_shown_stats(&mut self) {
        if self.shown_at.elapsed() >= READINGS_EVERY {
            self.shown_stats = self.stats.clone();
            self.shown_at = Instant::now();
        } else {
            self.shown_stats = self.stats.clone().with_readings_of(&self.shown_stats);
        }
    }

    /// The bottom bar: the error (dismissable) or else the last message, and the keys.
    pub(super) fn status_bar(&mut self, ui: &mut egui::Ui) {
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
}
