//! `bubble view --autotest SECONDS --screenshot FILE`: a scripted session for the
//! end-to-end test and for measuring frame rates. It plays the simulation and measures,
//! in turn: the raster view under a still camera, the raster view with the camera
//! orbiting (every frame drawn anew), the wireframe, and path tracing while the
//! simulation runs and then paused (samples accumulating). Then it saves a screenshot of
//! the whole window and closes.

use super::app::BubbleApp;
use super::panel::Action;
use super::png;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// How the session ended, read by `view::run` after the window closes.
pub type Outcome = Arc<Mutex<Option<Result<String, String>>>>;

type Shot = Arc<Mutex<Option<Arc<egui::ColorImage>>>>;

pub struct Autotest {
    secs: f32,
    screenshot: Option<PathBuf>,
    start: Option<Instant>,
    raster: Counter,
    orbit: Counter,
    wire: Counter,
    traced: Counter,
    paused: Counter,
    wire_done: bool,
    trace_on: bool,
    pause_done: bool,
    /// Samples per pixel when the simulation was paused, and at the end of the phase.
    spp_at_pause: u32,
    paused_spp: u32,
    shot_requested: bool,
    shot: Shot,
    pub outcome: Outcome,
    viewport_note: String,
}

#[derive(Default)]
struct Counter {
    frames: u32,
    first: Option<Instant>,
    last: Option<Instant>,
    /// CPU time of the drawing threads at the first and the last frame.
    cpu_first: Option<f64>,
    cpu_last: Option<f64>,
    /// Raster frames actually drawn (not reused) at the first and the last frame.
    draws_first: Option<u64>,
    draws_last: u64,
}

impl Counter {
    fn tick(&mut self, draws: u64) {
        self.draws_first.get_or_insert(draws);
        self.draws_last = draws;
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.frames += 1;
        let cpu = drawing_cpu_ms();
        if self.cpu_first.is_none() {
            self.cpu_first = cpu;
        }
        self.cpu_last = cpu;
    }

    /// Milliseconds of CPU the UI and rasteriser threads spent per frame: unlike the frame
    /// rate, this barely depends on what else the machine is running.
    fn cpu_per_frame(&self) -> Option<f64> {
        let (a, b) = (self.cpu_first?, self.cpu_last?);
        (self.frames > 1).then(|| (b - a) / (self.frames - 1) as f64)
    }

    fn cpu_note(&self) -> String {
        self.cpu_per_frame()
            .map_or(String::new(), |ms| format!(" ({ms:.1} ms CPU a frame)"))
    }

    /// How many of the counted frames drew the 3D view anew: the others showed the last
    /// picture again, nothing having changed.
    fn draws_note(&self) -> String {
        let drawn = self.draws_last - self.draws_first.unwrap_or(self.draws_last);
        format!(", {drawn} drawn anew")
    }
    /// Frames per second over the counted interval (the first frame opens it).
    fn fps(&self) -> (u32, f64, f64) {
        match (self.first, self.last) {
            (Some(a), Some(b)) if self.frames > 1 => {
                let s = (b - a).as_secs_f64();
                (self.frames - 1, s, (self.frames - 1) as f64 / s.max(1e-9))
            }
            _ => (0, 0.0, 0.0),
        }
    }
}

impl Autotest {
    pub fn new(secs: f32, screenshot: Option<PathBuf>) -> Self {
        Self {
            secs: secs.max(1.0),
            screenshot,
            start: None,
            raster: Counter::default(),
            orbit: Counter::default(),
            wire: Counter::default(),
            traced: Counter::default(),
            paused: Counter::default(),
            wire_done: false,
            trace_on: false,
            pause_done: false,
            spp_at_pause: 0,
            paused_spp: 0,
            shot_requested: false,
            shot: Arc::new(Mutex::new(None)),
            outcome: Arc::new(Mutex::new(None)),
            viewport_note: String::new(),
        }
    }

    pub fn with_outcome(mut self, outcome: Outcome) -> Self {
        self.outcome = outcome;
        self
    }

    /// Whether the window should draw frames back to back (to measure frame rates); not
    /// while the paused path tracer accumulates, when it draws as the tracer's batches
    /// arrive, as it does outside the autotest.
    pub fn counts_frames(&self) -> bool {
        !self.pause_done || self.shot_requested
    }

    pub fn drive(&mut self, app: &mut BubbleApp, ctx: &egui::Context) {
        let start = *self.start.get_or_insert_with(|| {
            app.apply(Action::Play(true));
            Instant::now()
        });
        let t = start.elapsed().as_secs_f32() / self.secs;
        // Plain raster and wireframe are counted apart: the wireframe's lines cost a
        // software rasteriser about as much as the film itself.
        if (0.1..0.24).contains(&t) {
            self.raster.tick(app.raster_draws());
        }
        if (0.25..0.4).contains(&t) {
            // Half a degree a frame: the view changes every frame, as under the mouse.
            app.orbit_camera(2.0);
            self.orbit.tick(app.raster_draws());
        }
        if (0.42..0.54).contains(&t) {
            self.wire.tick(app.raster_draws());
        }
        if t >= 0.41 && !self.wire_done {
            app.settings_mut().wireframe = true;
            self.wire_done = true;
        }
        if t >= 0.55 && !self.trace_on {
            app.settings_mut().path_tracing = true;
            self.trace_on = true;
        }
        if (0.58..0.78).contains(&t) {
            self.traced.tick(app.raster_draws());
        }
        if t >= 0.78 && !self.pause_done {
            app.apply(Action::Play(false));
            self.spp_at_pause = app.stats().spp;
            self.pause_done = true;
        }
        if (0.8..1.0).contains(&t) {
            self.paused.tick(app.raster_draws());
            self.paused_spp = app.stats().spp;
        }
        if t >= 1.0 && !self.shot_requested {
            self.shot_requested = true;
            if let Some((w, h, px)) = app.take_screenshot_rgba() {
                let distinct = distinct_colours(&px);
                self.viewport_note = format!("viewport {w}x{h}, {distinct} distinct colours");
            }
            let slot = self.shot.clone();
            let c = ctx.clone();
            ctx.request_screenshot(move |img| {
                *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(img);
                c.request_repaint();
            });
        }
        let shot = self.shot.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(img) = shot {
            let result = self.finish(app, &img);
            *self.outcome.lock().unwrap_or_else(|e| e.into_inner()) = Some(result);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if t > 1.0 + 30.0 / self.secs {
            *self.outcome.lock().unwrap_or_else(|e| e.into_inner()) =
                Some(Err("autotest: no screenshot arrived within 30 s".into()));
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn finish(&self, app: &BubbleApp, img: &egui::ColorImage) -> Result<String, String> {
        let [w, h] = img.size;
        let rgba: Vec<u8> = img.pixels.iter().flat_map(|c| c.to_array()).collect();
        let st = app.stats();
        let (rf, rs, rfps) = self.raster.fps();
        let (of, os, ofps) = self.orbit.fps();
        let (wf, ws, wfps) = self.wire.fps();
        let (tf, ts, tfps) = self.traced.fps();
        let (pf, ps, _) = self.paused.fps();
        let mut report = format!(
            "autotest: raster {rf} frames in {rs:.2} s = {rfps:.1} fps{}{}; orbiting {of} frames in {os:.2} s = {ofps:.1} fps{}{}; wireframe {wf} frames in {ws:.2} s = {wfps:.1} fps{}{}; path-traced {tf} frames in {ts:.2} s = {tfps:.1} fps, {} spp when paused; paused {pf} frames in {ps:.2} s, {} spp reached; {} vertices, {} faces, {} steps; adapter {}; {}",
            self.raster.cpu_note(),
            self.raster.draws_note(),
            self.orbit.cpu_note(),
            self.orbit.draws_note(),
            self.wire.cpu_note(),
            self.wire.draws_note(),
            self.spp_at_pause,
            self.paused_spp,
            st.vertices,
            st.faces,
            st.step,
            st.adapter,
            self.viewport_note
        );
        report.push_str(&format!(
            "; {} pictures of the panel drawn",
            app.panel_renders()
        ));
        if let Some(e) = app.error() {
            report.push_str(&format!("; window error: {e}"));
        }
        if let Some(path) = &self.screenshot {
            png::save_rgba(path, w as u32, h as u32, &rgba)
                .map_err(|e| format!("{}: cannot write screenshot: {e}", path.display()))?;
            report.push_str(&format!(
                "; screenshot {}x{} saved to {}",
                w,
                h,
                path.display()
            ));
        }
        Ok(report)
    }
}

/// CPU time (ms) used so far by this process's threads other than the simulation's and
/// the path tracer's: the UI thread and the software rasteriser's workers (which the
/// path tracer's device also starts, so this is only meaningful before path tracing).
/// Linux only (`/proc`); `None` elsewhere.
fn drawing_cpu_ms() -> Option<f64> {
    const TICK_MS: f64 = 10.0; // USER_HZ is 100 on every Linux platform
    let tasks = std::fs::read_dir("/proc/self/task").ok()?;
    let mut ticks = 0u64;
    for t in tasks.flatten() {
        let Ok(stat) = std::fs::read_to_string(t.path().join("stat")) else {
            continue;
        };
        // "tid (comm) state ..." where comm may hold spaces or parentheses.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let comm = &stat[open + 1..close];
        if comm.starts_with("bubble-sim") || comm.starts_with("bubble-trace") {
            continue;
        }
        // After the comm: state is field 3, utime and stime fields 14 and 15.
        let fields: Vec<&str> = stat[close + 1..].split_whitespace().collect();
        let field = |n: usize| fields.get(n - 3).and_then(|f| f.parse::<u64>().ok());
        ticks += field(14)? + field(15)?;
    }
    Some(ticks as f64 * TICK_MS)
}

pub fn distinct_colours(rgba: &[u8]) -> usize {
    let mut v: Vec<u32> = rgba
        .chunks_exact(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 0]))
        .collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}
