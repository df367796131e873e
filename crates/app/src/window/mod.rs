//! The interactive window (`bubble` / `bubble view`): eframe + egui + wgpu.
//!
//! * [`app`]: the eframe app: holds the parts below and the worker threads, runs the frame.
//! * [`scene_state`]: the scene and the mirror of the simulation's latest snapshot.
//! * [`viewport`]: camera and mouse input, view mode, raster preview, the traced image.
//! * [`exports`]: PNG frames, mesh files, the background sequence render.
//! * [`diagnostics`]: the panel's stats and their cadence, fps, the status bar.
//! * [`file_dialog`]: the system's file dialog on a thread of its own.
//! * [`worker`]: the simulation thread; [`trace`]: the path-tracer thread.
//! * [`panel`]: the egui side panel over [`settings::Settings`] (persisted).
//! * [`camera`]: orbit/pan/zoom. [`autotest`]: the scripted session the e2e test runs.
//! * [`blit`]: puts the viewport's image into egui's frame (a paint callback).
//! * [`panel_cache`]: shows the side panel from a picture of it while it is unchanged.

mod app;
mod autotest;
mod blit;
pub mod camera;
mod diagnostics;
mod exports;
mod file_dialog;
pub mod panel;
mod panel_cache;
mod pick;
mod png;
mod scene_state;
pub mod settings;
mod trace;
mod viewport;
pub mod worker;

use anyhow::{anyhow, Result};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

#[derive(Clone, Debug, Default)]
pub struct Options {
    pub scene: Option<String>,
    /// Run the scripted session for this many seconds, then close.
    pub autotest: Option<f32>,
    pub screenshot: Option<PathBuf>,
    /// Initial inner size in points.
    pub size: Option<[f32; 2]>,
}

/// Opens the window and blocks until it is closed.
pub fn run(opts: Options) -> Result<()> {
    let size = opts.size.unwrap_or([1600.0, 900.0]);
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Bubble")
            .with_app_id("bubble")
            .with_inner_size(size)
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        // Autotests must not read or leave behind the user's saved state.
        persistence_path: opts
            .autotest
            .map(|_| std::env::temp_dir().join(format!("bubble-autotest-{}", std::process::id()))),
        ..Default::default()
    };
    let outcome: autotest::Outcome = Arc::new(Mutex::new(None));
    let oc = outcome.clone();
    let autotest = opts.autotest.is_some();
    eframe::run_native(
        "bubble",
        native,
        Box::new(move |cc| {
            let app = app::BubbleApp::new(cc, &opts);
            Ok(Box::new(app.with_outcome(oc)))
        }),
    )
    .map_err(|e| anyhow!("the window failed: {e}"))?;
    if autotest {
        let result = outcome
            .lock()
            .map_err(|_| anyhow!("autotest: state poisoned"))?
            .take();
        match result {
            Some(Ok(report)) => println!("{report}"),
            Some(Err(e)) => return Err(anyhow!(e)),
            None => {
                return Err(anyhow!(
                    "autotest: the window closed before the test finished"
                ))
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod app_tests;
#[cfg(test)]
mod exports_tests;
#[cfg(test)]
mod panel_cache_tests;
#[cfg(test)]
mod panel_tests;
#[cfg(test)]
mod scene_state_tests;
#[cfg(test)]
mod trace_tests;
#[cfg(test)]
mod viewport_tests;
