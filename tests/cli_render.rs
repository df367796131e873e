//! `bubble render` end to end, on lavapipe in CI: the default scene at a tiny size.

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
