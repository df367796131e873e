//! End to end: the real window under X (Xvfb in CI) on the software Vulkan driver. Starts
//! `bubble view --autotest`, which plays the simulation, toggles the wireframe and path
//! tracing, saves a screenshot of the window and exits; the screenshot must show a picture.
//!
//! Without a display the test is skipped, unless CI is set: there it fails, so the window
//! is really tested (scripts/test.sh starts Xvfb when DISPLAY is unset).

use std::path::Path;
use std::process::Command;

#[test]
fn window_plays_toggles_and_saves_a_non_blank_screenshot() {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        if std::env::var_os("CI").is_some() {
            panic!("CI is set but there is no DISPLAY: run under Xvfb (scripts/test.sh does)");
        }
        eprintln!("skipping the window test: no DISPLAY (run scripts/test.sh, which starts Xvfb)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("shot.png");
    let runtime = dir.path().join("xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_bubble"))
        .args([
            "view",
            "icosphere:3",
            "--autotest",
            "6",
            "--size",
            "960x600",
            "--screenshot",
        ])
        .arg(&shot)
        .env(
            "XDG_RUNTIME_DIR",
            std::env::var_os("XDG_RUNTIME_DIR").unwrap_or(runtime.into_os_string()),
        )
        .output()
        .expect("run bubble view");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "bubble view failed: {stdout}\n{stderr}"
    );
    println!("{stdout}");
    assert!(stdout.contains("autotest: raster"), "{stdout}");
    assert!(!stdout.contains("window error"), "{stdout}");
    check_report(&stdout);
    check_screenshot(&shot);
}

/// The figure just after `prefix` in the autotest report (crates/app/src/window/
/// autotest.rs, `Autotest::finish`), e.g. `after(r, "path-traced ")` for its frame count.
fn after(report: &str, prefix: &str) -> f64 {
    let at = report
        .find(prefix)
        .unwrap_or_else(|| panic!("report lacks {prefix:?}: {report}"));
    let token = report[at + prefix.len()..]
        .split_whitespace()
        .next()
        .unwrap_or("");
    token
        .trim_end_matches([',', ';'])
        .parse()
        .unwrap_or_else(|_| panic!("no number after {prefix:?}: {report}"))
}

/// The figure just before `suffix`, e.g. `before(r, " steps;")`.
fn before(report: &str, suffix: &str) -> f64 {
    let at = report
        .find(suffix)
        .unwrap_or_else(|| panic!("report lacks {suffix:?}: {report}"));
    let token = report[..at].split_whitespace().last().unwrap_or("");
    token
        .parse()
        .unwrap_or_else(|_| panic!("no number before {suffix:?}: {report}"))
}

/// The session really ran: the simulation stepped, the window drew frames, the path
/// tracer drew frames and accumulated samples (and did not lose them once paused), and
/// the mesh is the closed bubble it started as. Figures that a loaded machine can push
/// to zero (the short raster phases, the samples reached by the moment of the pause)
/// are not required one by one.
fn check_report(report: &str) {
    let report = report
        .lines()
        .find(|l| l.contains("autotest: raster"))
        .expect("an autotest line");
    let steps = before(report, " steps;");
    assert!(steps > 0.0, "the simulation did not step: {report}");
    let raster_frames: f64 = ["autotest: raster ", "; orbiting ", "; wireframe "]
        .iter()
        .map(|phase| after(report, phase))
        .sum();
    assert!(raster_frames > 0.0, "no raster frames: {report}");
    let traced = after(report, "; path-traced ");
    assert!(traced > 0.0, "no path-traced frames: {report}");
    assert!(
        after(report, "; paused ") > 0.0,
        "no paused frames: {report}"
    );
    let spp_paused = before(report, " spp when paused");
    let spp_reached = before(report, " spp reached");
    assert!(
        spp_reached > 0.0,
        "the path tracer traced no samples: {report}"
    );
    assert!(
        spp_reached >= spp_paused,
        "samples were lost once paused: {report}"
    );
    let (v, f) = (before(report, " vertices,"), before(report, " faces,"));
    assert!(v > 100.0, "{report}");
    assert_eq!(
        f,
        2.0 * v - 4.0,
        "not a closed sphere (F = 2V − 4): {report}"
    );
    assert!(before(report, " distinct colours") > 50.0, "{report}");
}

fn check_screenshot(path: &Path) {
    let img = image::open(path)
        .expect("screenshot is a readable PNG")
        .to_rgba8();
    let (w, h) = img.dimensions();
    let px = img.into_raw();
    assert!(w >= 600 && h >= 400, "{w}x{h}");
    // The viewport (left of the panel) must hold a picture, not a flat fill: many colours,
    // and not all black or all one grey.
    let mut colours: Vec<u32> = Vec::new();
    let mut sum = 0u64;
    for y in h / 8..h * 7 / 8 {
        for x in w / 16..w / 2 {
            let i = ((y * w + x) * 4) as usize;
            colours.push(u32::from_le_bytes([px[i], px[i + 1], px[i + 2], 0]));
            sum += px[i] as u64 + px[i + 1] as u64 + px[i + 2] as u64;
        }
    }
    let n = colours.len() as u64;
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 50,
        "viewport has only {} colours",
        colours.len()
    );
    let mean = sum / (3 * n);
    assert!((5..250).contains(&mean), "viewport mean {mean}");
}
