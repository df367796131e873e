//! Bursting end to end: `[[burst]]` schedules, the rupture threshold, the stats' `events`
//! and `bubbles`, exports and renders after a pop, and bad burst input.

mod common;
use common::*;
use std::fs;
use std::path::Path;

fn read_stats(path: &Path) -> Vec<serde_json::Value> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each stats line is JSON"))
        .collect()
}

/// Two bubbles that never touch: icosphere:2 (162 vertices) at x = −1.5 and icosphere:3
/// (642 vertices) at x = +1.5, fixed dt, no remeshing (so vertex counts only change by
/// pops), plus `extra`.
fn two_bubbles(extra: &str) -> String {
    format!(
        "[simulation]\ndt = 0.002\nremesh_every = 0\n\n\
         [[bubble]]\nmesh = \"icosphere:2\"\nscale = [1.1, 0.9, 1.0]\ntranslate = [-1.5, 0, 0]\n\n\
         [[bubble]]\nmesh = \"icosphere:3\"\nscale = [0.8, 0.7, 0.8]\ntranslate = [1.5, 0, 0]\n\n{extra}"
    )
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn simulate(scene: &str, steps: u32, dir: &Path, tag: &str) -> (Vec<serde_json::Value>, String) {
    let stats = dir.join(format!("{tag}.jsonl"));
    let export = dir.join(tag);
    let o = run(&[
        "simulate",
        scene,
        "--steps",
        &steps.to_string(),
        "--stats",
        stats.to_str().unwrap(),
        "--export",
        export.to_str().unwrap(),
        "--export-every",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    (read_stats(&stats), export.display().to_string())
}

/// The `v x y z` lines of an exported OBJ, verbatim.
fn obj_vertices(path: &str) -> Vec<String> {
    fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(str::to_owned)
        .collect()
}

#[test]
fn a_scheduled_burst_removes_exactly_that_bubble_and_leaves_the_other_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let burst = write(
        dir.path(),
        "burst.toml",
        &two_bubbles("[[burst]]\nbubble = 1\nstep = 6\n"),
    );
    let plain = write(dir.path(), "plain.toml", &two_bubbles(""));
    let (lines, frames) = simulate(&burst, 12, dir.path(), "burst");
    let (ref_lines, ref_frames) = simulate(&plain, 6, dir.path(), "plain");
    assert_eq!(lines.len(), 12);

    // Exactly one event, on the line of step 6, naming the scene's bubble 1.
    let with_events: Vec<&serde_json::Value> = lines
        .iter()
        .filter(|l| !l["events"].as_array().unwrap().is_empty())
        .collect();
    assert_eq!(with_events.len(), 1, "{with_events:?}");
    let line = with_events[0];
    assert_eq!(line["step"], 6);
    let e = &line["events"][0];
    assert_eq!(e["event"], "burst");
    assert_eq!(e["bubble"], 1);
    assert_eq!(e["reason"], "scheduled");
    assert_eq!(e["vertices"], 642);
    assert_eq!(e["faces"], 1280);

    // The vertex count drops by exactly that bubble's count, at that step.
    for l in &lines {
        let want = if l["step"].as_u64().unwrap() < 6 {
            162 + 642
        } else {
            162
        };
        assert_eq!(l["vertices"], want, "{l}");
    }

    // Bubble 0 keeps its identity, its target volume (bit for bit) and its constraint.
    let target0 = lines[0]["bubbles"][0]["target_volume"].as_f64().unwrap();
    for l in &lines[5..] {
        let b = l["bubbles"].as_array().unwrap();
        assert_eq!(b.len(), 1, "{l}");
        assert_eq!(b[0]["bubble"], 0);
        assert_eq!(b[0]["target_volume"].as_f64().unwrap(), target0);
        let v = b[0]["volume"].as_f64().unwrap();
        assert!(
            (v - target0).abs() / target0 < 1e-6,
            "volume {v} vs {target0}"
        );
        assert!(l["volume_error"].as_f64().unwrap() < 1e-6);
        assert_eq!(
            l["volume"].as_f64().unwrap(),
            v,
            "the total is the survivor's"
        );
    }

    // Up to the pop both runs are the same computation, so at step 6 the survivor is
    // exactly where it is in the run without a burst, and bubble 1 is gone.
    assert_eq!(ref_lines[4]["vertices"], 804);
    let survivor = obj_vertices(&format!("{frames}/frame_00006.obj"));
    let reference = obj_vertices(&format!("{ref_frames}/frame_00006.obj"));
    assert_eq!(reference.len(), 804);
    assert_eq!(survivor, reference[..162]);
    assert_eq!(
        obj_vertices(&format!("{frames}/frame_00005.obj")).len(),
        804
    );
    assert_eq!(
        obj_vertices(&format!("{frames}/frame_00012.obj")).len(),
        162
    );
}

#[test]
fn when_the_last_bubble_pops_the_run_goes_on_empty() {
    let dir = tempfile::tempdir().unwrap();
    // One bubble, popped by time: 0.01 s at dt = 0.002 is after step 5.
    let scene = write(
        dir.path(),
        "last.toml",
        "[simulation]\ndt = 0.002\nremesh_every = 0\n[[bubble]]\nmesh = \"icosphere:2\"\n\
         [[burst]]\nbubble = 0\ntime = 0.01\n",
    );
    let (lines, frames) = simulate(&scene, 8, dir.path(), "last");
    assert_eq!(lines.len(), 8);
    let popped: Vec<u64> = lines
        .iter()
        .filter(|l| !l["events"].as_array().unwrap().is_empty())
        .map(|l| l["step"].as_u64().unwrap())
        .collect();
    assert_eq!(popped, [5]);
    for (i, l) in lines.iter().enumerate() {
        let t = l["time"].as_f64().unwrap();
        assert!((t - 0.002 * (i + 1) as f64).abs() < 1e-12, "{l}");
        if i >= 4 {
            assert_eq!(l["vertices"], 0);
            assert_eq!(l["faces"], 0);
            assert!(l["bubbles"].as_array().unwrap().is_empty());
        }
    }
    // An empty scene has no mesh to export: the frames stop at the pop.
    let mut names: Vec<String> = fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.last().map(String::as_str), Some("frame_00004.obj"));
}

#[test]
fn a_film_thinner_than_the_threshold_pops() {
    let dir = tempfile::tempdir().unwrap();
    // Uniform evaporation only: 10,000 nm/s × 0.002 s = 20 nm a step. Bubble 0 starts
    // at 310 nm and drops below 100 nm after step 11 (90 nm; 110 after step 10),
    // bubble 1 at 910 nm after step 41.
    // Round spheres, so the film barely stretches and h stays q/A ≈ uniform.
    let text = "[simulation]\ndt = 0.002\nremesh_every = 0\n\n\
         [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\nthickness_nm = 310\n\n\
         [[bubble]]\nmesh = \"icosphere:3\"\nscale = 0.8\ntranslate = [1.5, 0, 0]\nthickness_nm = 910\n\n\
         [film]\ndrainage = 0\nswirl_strength = 0\ndiffusion = 0\nevaporation_rate = 10000\n\n\
         [bursting]\nthreshold_nm = 100\n";
    let scene = write(dir.path(), "thin.toml", text);
    let (lines, _) = simulate(&scene, 45, dir.path(), "thin");
    let events: Vec<(u64, u64, f64)> = lines
        .iter()
        .flat_map(|l| {
            l["events"].as_array().unwrap().iter().map(move |e| {
                assert_eq!(e["reason"], "threshold");
                (
                    l["step"].as_u64().unwrap(),
                    e["bubble"].as_u64().unwrap(),
                    e["min_thickness_nm"].as_f64().unwrap(),
                )
            })
        })
        .collect();
    assert_eq!(events.len(), 2, "{events:?}");
    assert_eq!((events[0].0, events[0].1), (11, 0));
    assert_eq!((events[1].0, events[1].1), (41, 1));
    for (_, _, h) in &events {
        assert!((80.0..100.0).contains(h), "popped at {h} nm");
    }
    // Before its pop each bubble was above the threshold.
    let b0 = &lines[9]["bubbles"][0];
    assert_eq!(b0["bubble"], 0);
    assert!(b0["thickness_min_nm"].as_f64().unwrap() >= 100.0, "{b0}");
    assert_eq!(lines[11]["vertices"], 642);
}

#[test]
fn a_burst_of_a_bubble_that_does_not_exist_is_a_clean_error() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(
        dir.path(),
        "bad.toml",
        &two_bubbles("[[burst]]\nbubble = 5\nstep = 1\n"),
    );
    let stats = dir.path().join("s.jsonl");
    let o = run(&[
        "simulate",
        &scene,
        "--steps",
        "3",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, &scene);
    assert!(stderr(&o).contains("bubble 5 does not exist (the scene has 2 bubbles"));
    assert!(
        fs::read_dir(dir.path()).unwrap().count() == 1,
        "no output files"
    );

    for (extra, needle) in [
        ("[[burst]]\nbubble = 0\n", "exactly one of time or step"),
        (
            "[[burst]]\nbubble = 0\nstep = 1\ntime = 1.0\n",
            "exactly one of time or step",
        ),
        ("[bursting]\nthreshold_nm = 50\n", "needs a [film] table"),
    ] {
        let scene = write(dir.path(), "bad2.toml", &two_bubbles(extra));
        let o = run(&["simulate", &scene, "--steps", "1"]);
        assert_clean_failure(&o, &scene);
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
}

/// A popped bubble is gone from the frames that follow: with the same seed, a frame after
/// the pop matches the same frame of the scene without that bubble, and frame 0 (before
/// the pop) does not.
#[test]
fn render_frames_after_a_pop_no_longer_show_the_bubble() {
    let dir = tempfile::tempdir().unwrap();
    let view = "[camera]\nposition = [0, 0, 6]\n[environment]\nsource = \"sky\"\n\
                [render]\nwidth = 48\nheight = 32\nspp = 4\nsteps_per_frame = 1\n";
    let burst = write(
        dir.path(),
        "burst.toml",
        &two_bubbles(&format!("[[burst]]\nbubble = 1\nstep = 1\n{view}")),
    );
    let text = two_bubbles(view);
    let i = text.find("[[bubble]]\nmesh = \"icosphere:3\"").unwrap();
    let j = text[i..].find("\n\n").unwrap() + i + 2;
    let lone = write(
        dir.path(),
        "lone.toml",
        &format!("{}{}", &text[..i], &text[j..]),
    );
    let render = |scene: &str, out: &str| {
        let out = dir.path().join(out);
        let o = run(&[
            "render",
            scene,
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "3",
        ]);
        (o, out)
    };
    let (o, with_pop) = render(&burst, "pop");
    if !o.status.success() && stderr(&o).contains("no GPU adapter") {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but {}",
            stderr(&o)
        );
        eprintln!("skipping: {}", stderr(&o));
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let (o, without) = render(&lone, "lone");
    assert!(o.status.success(), "{}", stderr(&o));
    let differing = |frame: &str| {
        let a = image::open(with_pop.join(frame)).unwrap().to_rgb8();
        let b = image::open(without.join(frame)).unwrap().to_rgb8();
        a.pixels()
            .zip(b.pixels())
            .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 3))
            .count()
    };
    assert!(
        differing("frame_00000.png") > 20,
        "bubble 1 is visible before the pop"
    );
    assert_eq!(differing("frame_00001.png"), 0);
    assert_eq!(differing("frame_00002.png"), 0);
}

/// A foam's `[[burst]] wall = [a, b]` (issue 15): the stats line of its step carries
/// the `coalesce` event and the foam has one region fewer from then on; a wall the
/// foam lacks, or an entry naming both a bubble and a wall, is a one-line error naming
/// the scene file.
#[test]
fn a_foam_wall_bursts_on_schedule_and_bad_walls_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let foam = "[simulation]\nremesh_every = 0\n[[cluster]]\nmesh = \"triple:1\"\n";
    let scene = write(
        dir.path(),
        "wall.toml",
        &format!("{foam}[[burst]]\nwall = [1, 2]\nstep = 2\n"),
    );
    let stats = dir.path().join("wall.jsonl");
    let o = run(&[
        "simulate",
        &scene,
        "--steps",
        "3",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = read_stats(&stats);
    let regions = |l: &serde_json::Value| l["regions"].as_array().unwrap().len();
    assert_eq!(lines.iter().map(regions).collect::<Vec<_>>(), [3, 2, 2]);
    assert!(lines[0]["events"].as_array().unwrap().is_empty());
    let e = &lines[1]["events"].as_array().unwrap()[..];
    assert_eq!(e.len(), 1, "{e:?}");
    assert_eq!(e[0]["event"], "coalesce");
    assert_eq!(e[0]["reason"], "scheduled");
    assert_eq!(e[0]["regions"], serde_json::json!([1, 2]));
    assert_eq!(e[0]["step"], 2);
    assert!(e[0]["liquid_removed"].as_f64().unwrap() > 0.0);
    assert!(e[0]["faces_removed"].as_u64().unwrap() > 0);
    assert!(lines[2]["events"].as_array().unwrap().is_empty());

    for (entry, needle) in [
        (
            "wall = [1, 9]\nstep = 2",
            "[[burst]] wall = [1, 9]: region 9 does not exist",
        ),
        (
            "wall = [1, 2]\nbubble = 0\nstep = 2",
            "exactly one of bubble or wall",
        ),
    ] {
        let bad = write(
            dir.path(),
            "bad.toml",
            &format!("{foam}[[burst]]\n{entry}\n"),
        );
        let o = run(&["simulate", &bad, "--steps", "1"]);
        assert_clean_failure(&o, needle);
        assert!(stderr(&o).contains("bad.toml"), "{}", stderr(&o));
    }
}
