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
    check_screenshot(&shot);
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
