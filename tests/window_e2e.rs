//! End to end: the real window under X (Xvfb in CI) on the software Vulkan driver. Starts
//! `bubble view --autotest`, which plays the simulation, toggles the wireframe and path
//! tracing, saves a screenshot of the window and exits; the screenshot must show a picture.
//!
//! Without a display the test is skipped, unless CI is set: there it fails, so the window
//! is really tested (scripts/test.sh starts Xvfb when DISPLAY is unset).

use std::path::Path;
use std::process::Command;

/// Decodes the window's PNG screenshots, which are stored (uncompressed) deflate blocks of
/// unfiltered RGBA rows; anything else is an error.
fn decode_stored_png(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>), String> {
    if bytes.len() < 8 || &bytes[..8] != b"\x89PNG\r\n\x1a\n" {
        return Err("not a PNG".into());
    }
    let (mut pos, mut w, mut h, mut idat) = (8, 0, 0, Vec::new());
    while pos + 8 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[pos..pos + 4].try_into().unwrap()) as usize;
        let kind = &bytes[pos + 4..pos + 8];
        let data = bytes.get(pos + 8..pos + 8 + len).ok_or("truncated chunk")?;
        match kind {
            b"IHDR" => {
                w = u32::from_be_bytes(data[0..4].try_into().unwrap());
                h = u32::from_be_bytes(data[4..8].try_into().unwrap());
                if data[8] != 8 || data[9] != 6 {
                    return Err("not 8-bit RGBA".into());
                }
            }
            b"IDAT" => idat.extend_from_slice(data),
            _ => {}
        }
        pos += 12 + len;
    }
    let mut raw = Vec::new();
    let mut p = 2; // zlib header
    loop {
        let last = *idat.get(p).ok_or("truncated deflate")? & 1;
        if idat[p] >> 1 != 0 {
            return Err("not a stored deflate block".into());
        }
        let n = u16::from_le_bytes([idat[p + 1], idat[p + 2]]) as usize;
        raw.extend_from_slice(idat.get(p + 5..p + 5 + n).ok_or("truncated block")?);
        p += 5 + n;
        if last == 1 {
            break;
        }
    }
    let stride = w as usize * 4 + 1;
    if raw.len() != stride * h as usize {
        return Err(format!("{} bytes for {w}x{h}", raw.len()));
    }
    let px = raw.chunks(stride).flat_map(|r| r[1..].to_vec()).collect();
    Ok((w, h, px))
}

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
    let bytes = std::fs::read(path).expect("screenshot written");
    let (w, h, px) = decode_stored_png(&bytes).unwrap();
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
