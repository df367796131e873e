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
        "--exposure",
        "0.5",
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

    // The EXR holds the radiance the PNG shows: exposed (+0.5 EV), tonemapped and
    // sRGB-encoded as the PNG writer does, it gives the PNG's bytes up to the EXR's half
    // floats (one level at most where a value sits on a rounding edge).
    for f in 0..2 {
        let exr = out.join(format!("frame_{f:05}.exr"));
        let png = out.join(format!("frame_{f:05}.png"));
        exr_matches_png(&exr, &png, 0.5);
    }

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

/// Decodes `exr` (linear RGBA half floats), maps it to 8-bit sRGB as `bubble render`'s PNG
/// writer does (`exposure_ev` stops, the default ACES tonemap, the sRGB curve) and compares
/// it with `png`: at most one level apart, and on all but a few pixels identical.
fn exr_matches_png(exr: &std::path::Path, png: &std::path::Path, exposure_ev: f32) {
    use bubble_render::image_out::{tonemap_to_srgb8, HdrImage, Tonemap};
    let hdr = image::open(exr)
        .unwrap_or_else(|e| panic!("{}: {e}", exr.display()))
        .to_rgba32f();
    let ldr = image::open(png).unwrap().to_rgb8();
    assert_eq!(hdr.dimensions(), ldr.dimensions(), "EXR and PNG sizes");
    let (w, h) = hdr.dimensions();
    let img = HdrImage {
        width: w as usize,
        height: h as usize,
        pixels: hdr.pixels().map(|p| p.0).collect(),
    };
    assert!(
        img.pixels.iter().all(|p| p[3] == 1.0),
        "{}: alpha is not 1",
        exr.display()
    );
    let mean = img.pixels.iter().map(|p| p[0] + p[1] + p[2]).sum::<f32>() / (3 * w * h) as f32;
    assert!(mean > 0.01, "{}: black ({mean})", exr.display());
    let want = tonemap_to_srgb8(&img, exposure_ev, Tonemap::default());
    let got = ldr.into_raw();
    let diffs: Vec<u8> = want.iter().zip(&got).map(|(a, b)| a.abs_diff(*b)).collect();
    let worst = diffs.iter().copied().max().unwrap();
    let off = diffs.iter().filter(|&&d| d > 0).count();
    eprintln!(
        "{}: worst {worst}/255, {off} of {} channels differ",
        exr.display(),
        diffs.len()
    );
    assert!(worst <= 1, "EXR and PNG differ by {worst}/255");
    assert!(
        off * 50 < diffs.len(),
        "EXR and PNG differ on {off} of {} channels",
        diffs.len()
    );
}

/// A squashed bubble falling under gravity (0.46 and 1.0 down at frames 1 and 2 of 20
/// steps each, still in view): it moves visibly from frame to frame, where a bubble
/// only relaxing settles within the first frame.
const FALLING: &str = "[simulation]\nremesh_every = 0\ngravity = [0, -3, 0]\n\n\
    [[bubble]]\nmesh = \"icosphere:3\"\nscale = [1.3, 0.8, 1.0]\nthickness_nm = 450\n\
    thickness_variation_nm = 250\n\n[camera]\nposition = [0.0, 0.3, 3.6]\n\n\
    [render]\nspp = 16\nwidth = 32\nheight = 24\n";

/// Mean absolute difference of the 4×4 block means of two 8-bit images, in levels.
fn block_distance(a: &std::path::Path, b: &std::path::Path) -> f64 {
    let (a, b) = (png_blocks(a), png_blocks(b));
    a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64
}

#[test]
fn frame_range_replays_a_visibly_moving_bubble() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("falling.toml");
    fs::write(&scene, FALLING).unwrap();
    let render = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut a = vec![
            "render",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = run(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        out
    };
    let whole = render("whole", &["--frames", "3", "--steps-per-frame", "20"]);
    let ranged = render(
        "ranged",
        &["--frame-range", "2..3", "--steps-per-frame", "20"],
    );
    // The same frames with the simulation held still: frame i keeps its own random
    // stream, so this measures what the noise alone changes between frames.
    let still = render("still", &["--frames", "3", "--steps-per-frame", "0"]);
    let frame = |dir: &std::path::Path, i: usize| dir.join(format!("frame_{i:05}.png"));
    assert!(!ranged.join("frame_00000.png").exists());
    assert!(!ranged.join("frame_00001.png").exists());
    // Frame 2 replayed from the start is byte-identical to frame 2 of the full run.
    assert_eq!(
        fs::read(frame(&whole, 2)).unwrap(),
        fs::read(frame(&ranged, 2)).unwrap(),
        "the ranged replay differs from the whole run"
    );
    // ... and it shows a bubble that moved: frames differ by far more than noise.
    let noise = block_distance(&frame(&still, 0), &frame(&still, 2));
    for (i, j) in [(0, 1), (1, 2), (0, 2)] {
        let d = block_distance(&frame(&whole, i), &frame(&whole, j));
        eprintln!("frames {i} and {j}: {d:.2} levels apart (noise {noise:.2})");
        assert!(
            d > 3.0 * noise && d > 1.0,
            "frames {i} and {j} differ by {d:.2} levels, noise alone by {noise:.2}: the bubble does not move"
        );
    }
}

/// The split a batch scheduler makes (`deploy/frame_range.sh`, which the Slurm array
/// script and the Kubernetes Indexed Job both call): three parts rendered into one
/// folder give the same bytes, PNG and EXR, as one whole run.
#[test]
fn three_frame_range_parts_equal_one_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("falling.toml");
    fs::write(&scene, FALLING).unwrap();
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/frame_range.sh");
    let render = |out: &std::path::Path, extra: &[&str]| {
        let mut a = vec![
            "render",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "--steps-per-frame",
            "4",
            "--spp",
            "4",
            "--format",
            "both",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = run(&a);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    render(&whole, &["--frames", "7"]);
    let mut ranges = Vec::new();
    for i in 0..3 {
        let o = std::process::Command::new("sh")
            .arg(&script)
            .args([i.to_string(), "3".into(), "7".into()])
            .output()
            .expect("sh runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let range = String::from_utf8(o.stdout).unwrap().trim().to_string();
        render(&parts, &["--frame-range", &range]);
        ranges.push(range);
    }
    assert_eq!(ranges, ["0..2", "2..4", "4..7"]);
    let list = |d: &std::path::Path| {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let names = list(&whole);
    assert_eq!(names.len(), 14, "{names:?}");
    assert_eq!(list(&parts), names);
    for name in &names {
        assert_eq!(
            fs::read(whole.join(name)).unwrap(),
            fs::read(parts.join(name)).unwrap(),
            "{name} differs between the split and the whole run"
        );
    }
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

/// The EXR's `chromaticities` attribute: (red, green, blue, white) xy.
fn chromaticities(path: &std::path::Path) -> [f32; 8] {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let c = meta.headers[0]
        .shared_attributes
        .chromaticities
        .expect("the EXR names its primaries");
    [
        c.red.0, c.red.1, c.green.0, c.green.1, c.blue.0, c.blue.1, c.white.0, c.white.1,
    ]
}

/// `--colorspace` picks the EXR's primaries and says so in its `chromaticities`; the scene's
/// `[render] colorspace` and `view` do the same, `--view agx` changes the PNG, and a bad
/// value is a one-line error.
#[test]
fn colorspace_and_view_write_what_they_say() {
    const REC709: [f32; 8] = [0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290];
    const AP1: [f32; 8] = [0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767];
    let dir = tempfile::tempdir().unwrap();
    let cpu = |name: &str, extra: &[&str]| {
        let (o, png, _) = render_backend(dir.path(), name, "cpu", extra);
        assert!(o.status.success(), "{}", stderr(&o));
        (png.with_extension("exr"), png)
    };
    let (exr, png) = cpu("std", &["--format", "both"]);
    assert_eq!(chromaticities(&exr), REC709);
    let (cg, _) = cpu("cg", &["--format", "exr", "--colorspace", "acescg"]);
    assert_eq!(chromaticities(&cg), AP1);
    let (_, agx) = cpu("agx", &["--format", "png", "--view", "agx"]);
    assert_ne!(std::fs::read(&png).unwrap(), std::fs::read(&agx).unwrap());

    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "[[bubble]]\nmesh = \"icosphere:2\"\n\n[render]\nspp = 2\nwidth = 16\nheight = 12\n\
         colorspace = \"acescg\"\nview = \"agx\"\n",
    )
    .unwrap();
    let out = dir.path().join("scene_out");
    let o = run(&[
        "render",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--frames",
        "1",
        "--format",
        "both",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(chromaticities(&out.join("frame_00000.exr")), AP1);

    let o = run(&["render", "icosphere:1", "--colorspace", "p3"]);
    assert_clean_failure(&o, "p3");
    std::fs::write(&scene, "[render]\ncolorspace = \"p3\"\n").unwrap();
    let o = run(&["render", scene.to_str().unwrap()]);
    assert_clean_failure(&o, "p3");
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
        // The default log filter is part of what is tested.
        .env_remove("RUST_LOG")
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
    for backend in ["gpu", "auto"] {
        let (o, png, stats) = render_backend_env(dir.path(), backend, backend, &[], &NO_VULKAN);
        // One line: no adapter, and how to install one (the loader's own search messages
        // are kept out of the default log filter).
        let err = stderr(&o);
        assert!(!o.status.success(), "--backend {backend} succeeded: {err}");
        assert!(
            !err.contains("panicked"),
            "--backend {backend} panicked: {err}"
        );
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(
            lines.len() == 1
                && lines[0].contains("no GPU adapter found")
                && lines[0].contains("apt-get install mesa-vulkan-drivers"),
            "--backend {backend}: not the one-line install hint: {err}"
        );
        assert!(!png.exists(), "--backend {backend} wrote {}", png.display());
        assert!(!stats.exists(), "--backend {backend} wrote its stats");
        let out = png.parent().unwrap();
        assert!(
            !out.exists() || fs::read_dir(out).unwrap().next().is_none(),
            "--backend {backend} left files in {}",
            out.display()
        );
    }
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
