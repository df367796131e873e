//! `bubble view --autotest SECONDS --screenshot FILE`: a scripted session for the
//! end-to-end test and for measuring frame rates. It plays the simulation, measures raster
//! fps, toggles the wireframe, switches to path tracing and measures again, then saves a
//! screenshot of the whole window and closes.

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
    traced: Counter,
    wire_done: bool,
    trace_on: bool,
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
}

impl Counter {
    fn tick(&mut self) {
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.frames += 1;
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
            traced: Counter::default(),
            wire_done: false,
            trace_on: false,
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

    pub fn drive(&mut self, app: &mut BubbleApp, ctx: &egui::Context) {
        let start = *self.start.get_or_insert_with(|| {
            app.apply(Action::Play(true));
            Instant::now()
        });
        let t = start.elapsed().as_secs_f32() / self.secs;
        if (0.1..0.5).contains(&t) {
            self.raster.tick();
        }
        if t >= 0.3 && !self.wire_done {
            app.settings_mut().wireframe = true;
            self.wire_done = true;
        }
        if t >= 0.5 && !self.trace_on {
            app.settings_mut().path_tracing = true;
            self.trace_on = true;
        }
        if (0.55..1.0).contains(&t) {
            self.traced.tick();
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
        let (tf, ts, tfps) = self.traced.fps();
        let mut report = format!(
            "autotest: raster {rf} frames in {rs:.2} s = {rfps:.1} fps; path-traced {tf} frames in {ts:.2} s = {tfps:.1} fps, {} spp reached; {} vertices, {} faces, {} steps; adapter {}; {}",
            st.spp, st.vertices, st.faces, st.step, st.adapter, self.viewport_note
        );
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

pub fn distinct_colours(rgba: &[u8]) -> usize {
    let mut v: Vec<u32> = rgba
        .chunks_exact(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 0]))
        .collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}
