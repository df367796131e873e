//! `bubble render` end to end, on lavapipe in CI: the default scene at a tiny size, and the
//! CPU backend (which needs no adapter) against the GPU one.

mod common;
use common::*;
use std::fs;

fn gpu_available_or_skip(o: &std::process::Output) -> bool {
    let err = stderr(o);
    if !o.status.success() && err.contains("no GPU adapter") {
        assert!(std::env::var_os("CI").is_none(), "CI is set but {err}");
        eprintln!("skipping: {err}");
        return false;
    }
    true
}

#[test]
fn default_scene_renders_frames_stats_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let stats = dir.path().join("stats.json");
    let args = [
        "render",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--spp",
        "2",
        "--width",
        "40",
        "--height",
        "30",
        "--format",
        "both",
        "--stats",
        stats.to_str().unwrap(),
    ];
    let o = run(&args);
    if !gpu_available_or_skip(&o) {
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "frame_00000.png",
        "frame_00001.png",
        "frame_00000.exr",
        "frame_00001.exr",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // No temporary files left behind.
    assert_eq!(fs::read_dir(&out).unwrap().count(), 4);
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["frames"], 2);
    assert_eq!(s["width"], 40);
    assert_eq!(s["spp"], 2);
    assert!(s["rays"].as_u64().unwrap() >= 2 * 40 * 30 * 2);
    assert!(s["mrays_per_s"].as_f64().unwrap() > 0.0);
    assert!(!s["adapter"].as_str().unwrap().is_empty());

    // The picture is not blank: a bubble in front of the studio has many colours.
    let img = image::open(out.join("frame_00001.png")).unwrap().to_rgb8();
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 50, "only {} colours", colours.len());

    // --resume renders nothing new when every frame exists.
    let before = fs::metadata(out.join("frame_00001.png"))
        .unwrap()
        .modified()
        .unwrap();
    let mut resume: Vec<&str> = args.to_vec();
    resume.push("--resume");
    let o = run(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    let after = fs::metadata(out.join("frame_00001.png"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after);
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["frames"], 0);
}

#[test]
fn same_seed_same_bytes_and_frame_range() {
    let dir = tempfile::tempdir().unwrap();
    let render = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut a = vec![
            "render",
            "icosphere:2",
            "--out",
            out.to_str().unwrap(),
            "--spp",
            "1",
            "--width",
            "24",
            "--height",
            "18",
            "--steps-per-frame",
            "2",
        ];
        a.extend_from_slice(extra);
        (run(&a), out)
    };
    let (o, a) = render("a", &["--frames", "3"]);
    if !gpu_available_or_skip(&o) {
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let (o, b) = render("b", &["--frame-range", "2..3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!b.join("frame_00000.png").exists());
    // Frame 2 replayed from the start is byte-identical to frame 2 of the full run.
    assert_eq!(
        fs::read(a.join("frame_00002.png")).unwrap(),
        fs::read(b.join("frame_00002.png")).unwrap()
    );
}

#[test]
fn bad_environment_is_a_clean_error_before_any_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run(&[
        "render",
        "icosphere:1",
        "--out",
        out.to_str().unwrap(),
        "--env",
        "/nope/sky.exr",
    ]);
    assert_clean_failure(&o, "/nope/sky.exr");
    assert!(!out.exists());
    let o = run(&[
        "render",
        "icosphere:1",
        "--out",
        out.to_str().unwrap(),
        "--frame-range",
        "3..1",
    ]);
    assert_clean_failure(&o, "3..1");
}

/// Renders frame 0 of `icosphere:2` at 32×24 with the given backend and extra options;
/// returns the run, the PNG's path and the stats file's path.
fn render_backend(
    dir: &std::path::Path,
    name: &str,
    backend: &str,
    extra: &[&str],
) -> (std::process::Output, std::path::PathBuf, std::path::PathBuf) {
    render_backend_env(dir, name, backend, extra, &[])
}

fn render_backend_env(
    dir: &std::path::Path,
    name: &str,
    backend: &str,
    extra: &[&str],
    env: &[(&str, &str)],
) -> (std::process::Output, std::path::PathBuf, std::path::PathBuf) {
    let out = dir.join(name);
    let stats = dir.join(format!("{name}.json"));
    let mut a = vec![
        "render",
        "icosphere:2",
        "--backend",
        backend,
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "1",
        "--spp",
        "16",
        "--width",
        "32",
        "--height",
        "24",
        "--stats",
        stats.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    let o = bubble()
        .args(&a)
        .envs(env.iter().copied())
        .output()
        .expect("the bubble binary runs");
    (o, out.join("frame_00000.png"), stats)
}

/// Points the Vulkan loader at no driver at all: no adapter, as on a machine without Mesa.
const NO_VULKAN: [(&str, &str); 2] = [
    ("VK_ICD_FILENAMES", "/nonexistent/icd.json"),
    ("VK_DRIVER_FILES", "/nonexistent/icd.json"),
];

/// Channel means over 4×4 blocks of an 8-bit image: per-pixel paths of the two tracers
/// part ways on last-bit float differences, block means do not.
fn png_blocks(path: &std::path::Path) -> Vec<f64> {
    let img = image::open(path).unwrap().to_rgb8();
    let (bw, bh) = (img.width() / 4, img.height() / 4);
    let mut out = vec![0.0; (bw * bh * 3) as usize];
    for (x, y, p) in img.enumerate_pixels() {
        let b = ((y / 4) * bw + x / 4) as usize * 3;
        for c in 0..3 {
            out[b + c] += p.0[c] as f64 / 16.0;
        }
    }
    out
}

#[test]
fn cpu_backend_is_deterministic_needs_no_adapter_and_reports_itself() {
    let dir = tempfile::tempdir().unwrap();
    let (o, a, stats) = render_backend(dir.path(), "a", "cpu", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    // with no Vulkan driver at all: the CPU backend renders the same bytes, the GPU one
    // (and auto) stop with the install hint and write nothing
    let (o, b, _) = render_backend_env(dir.path(), "b", "cpu", &[], &NO_VULKAN);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        fs::read(&a).unwrap(),
        fs::read(&b).unwrap(),
        "same seed, other bytes"
    );
    let (o, c, _) = render_backend(dir.path(), "c", "cpu", &["--seed", "7"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(
        fs::read(&a).unwrap(),
        fs::read(&c).unwrap(),
        "the seed is ignored"
    );
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["backend"], "cpu");
    assert!(
        s["adapter"].as_str().unwrap().starts_with("cpu (rayon, "),
        "{}",
        s["adapter"]
    );
    assert!(s["rays"].as_u64().unwrap() >= 32 * 24 * 16);
    assert!(s["mrays_per_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn cpu_and_gpu_backends_render_the_same_image_within_noise() {
    let dir = tempfile::tempdir().unwrap();
    let (o, gpu, stats) = render_backend(dir.path(), "gpu", "gpu", &[]);
    if !gpu_available_or_skip(&o) {
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["backend"], "gpu");
    let (o, cpu, _) = render_backend(dir.path(), "cpu", "cpu", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (g, c) = (png_blocks(&gpu), png_blocks(&cpu));
    let worst = g
        .iter()
        .zip(&c)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let mean = g.iter().zip(&c).map(|(a, b)| (a - b).abs()).sum::<f64>() / g.len() as f64;
    eprintln!("cpu vs gpu: worst block {worst:.2}/255, mean {mean:.3}/255");
    // Same seed, same random streams: only float round-off separates the two (about
    // 0.1/255 here), while a different seed moves blocks by several levels.
    let (o, other, _) = render_backend(dir.path(), "other", "cpu", &["--seed", "7"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let noise = c
        .iter()
        .zip(&png_blocks(&other))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!("cpu seed 0 vs seed 7: worst block {noise:.2}/255");
    assert!(
        worst < 1.0 && worst < noise,
        "worst block differs by {worst}/255 (noise {noise})"
    );
}
