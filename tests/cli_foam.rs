//! Foams end to end: built-ins and HGF's labelled OBJ through `simulate` (volumes per
//! region, pressures, Plateau figures in the stats, labelled exports), `[[cluster]]`
//! scenes, a CPU render with the borders drawn, and bad labels as one-line errors.

mod common;
use common::*;
use std::fs;
use std::path::{Path, PathBuf};

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj")
}

fn stats(o: &std::process::Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

#[test]
fn double_bubble_simulates_with_regions_pressures_and_border_figures() {
    let o = run(&["simulate", "double:1,2", "--steps", "12", "--stats", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = stats(&o);
    assert_eq!(lines.len(), 12);
    for l in &lines {
        let regions = l["regions"].as_array().expect("regions");
        assert_eq!(regions.len(), 2);
        for r in regions {
            let (v, t) = (r["volume"].as_f64().unwrap(), r["target"].as_f64().unwrap());
            // Also at step 10, after the remesh (whose volumes are projected back).
            assert!((v / t - 1.0).abs() < 1e-9, "{r}");
        }
        // Δp = 2σ/r: 2 for the small bubble, 1 for the large one (σ = 1).
        let p: Vec<f64> = regions
            .iter()
            .map(|r| r["pressure"].as_f64().unwrap())
            .collect();
        assert!(
            (p[0] - 2.0).abs() < 0.05 && (p[1] - 1.0).abs() < 0.05,
            "{p:?}"
        );
        assert!(l["border_edges"].as_u64().unwrap() > 20);
        assert_eq!(l["border_vertices"], 0);
        assert!(
            l["border_angle_mean_dev_deg"].as_f64().unwrap() < 5.0,
            "{l}"
        );
        assert!(l["volume_error"].as_f64().unwrap() < 1e-9);
        // The border holds liquid; without a [film] nothing moves it, and the
        // remesh at step 10 carries it across.
        let border = l["border_liquid"].as_f64().unwrap();
        let first = lines[0]["border_liquid"].as_f64().unwrap();
        assert!(border > 0.0, "{l}");
        assert!((border / first - 1.0).abs() < 1e-9, "{border} vs {first}");
        assert!(l["total_liquid"].as_f64().unwrap() > border);
        assert!(l["border_radius_min"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn labelled_obj_is_picked_up_and_exported_with_its_labels() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let o = run(&[
        "simulate",
        sample().to_str().unwrap(),
        "--steps",
        "3",
        "--remesh-every",
        "0",
        "--export",
        out.to_str().unwrap(),
        "--export-every",
        "3",
        "--export-format",
        "obj",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = stats(&o);
    assert_eq!(lines[0]["regions"].as_array().unwrap().len(), 6);
    assert_eq!(lines[0]["border_edges_4plus"], 5);
    let obj = out.join("frame_00003.obj");
    let labels = out.join("frame_00003_flabel.txt");
    assert!(obj.exists() && labels.exists());
    // The export is a valid foam again: `bubble check` passes on it.
    let o = run(&["check", obj.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = fs::read_to_string(&labels).unwrap();
    let mut it = text.lines();
    assert_eq!(it.next(), Some("11"));
    assert_eq!(it.next(), Some("9972"));
}

#[test]
fn cluster_scenes_render_with_their_borders() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("foam.toml");
    fs::write(
        &scene,
        "[simulation]\nremesh_every = 0\n[[cluster]]\nmesh = \"triple:1\"\n\
         [[cluster]]\nmesh = \"double:0.5,0.5\"\ntranslate = [3.0, 0.0, 0.0]\n\
         [camera]\nposition = [1.5, 0.5, 7.0]\ntarget = [1.5, 0.0, 0.0]\n\
         [environment]\nsource = \"uniform:0.8,0.8,0.8\"\n\
         [render]\nwidth = 48\nheight = 32\nspp = 4\nframes = 2\nsteps_per_frame = 1\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run(&[
        "render",
        scene.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("frame_00001.png").exists());
    // Two foams, five bubbles: regions are numbered across entries.
    let o = run(&[
        "simulate",
        scene.to_str().unwrap(),
        "--steps",
        "1",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let l = &stats(&o)[0];
    let ids: Vec<u64> = l["regions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["region"].as_u64().unwrap())
        .collect();
    assert_eq!(ids, vec![1, 2, 3, 4, 5]);
    assert_eq!(l["bubbles"].as_array().unwrap().len(), 2);
}

#[test]
fn bad_foams_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("foam.obj");
    fs::copy(sample(), &obj).unwrap();
    fs::write(dir.path().join("foam_flabel.txt"), "11\n9971\n1 0\n").unwrap();
    let o = run(&["simulate", obj.to_str().unwrap(), "--steps", "1"]);
    assert_clean_failure(&o, "foam_flabel.txt");
    let o = run(&["simulate", "double:1", "--steps", "1"]);
    assert_clean_failure(&o, "double:1");
    let o = run(&["simulate", "cluster:0", "--steps", "1"]);
    assert_clean_failure(&o, "cluster:0");
}

#[test]
fn remesh_keeps_a_foam_labelled_and_valid() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fine.obj");
    let o = run(&[
        "remesh",
        "double:1,1",
        out.to_str().unwrap(),
        "--target-edge",
        "0.15",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    assert!(j["volume_change"].as_f64().unwrap() < 1e-2, "{j}");
    assert!(dir.path().join("fine_flabel.txt").exists());
    let o = run(&["check", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn triple_collide() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/scenes/triple_collide.toml")
        .display()
        .to_string()
}

/// The merge events of a stats run, in order, as (step, regions, reason).
fn merges(lines: &[serde_json::Value]) -> Vec<(u64, Vec<u64>, String)> {
    lines
        .iter()
        .flat_map(|l| l["events"].as_array().unwrap().clone())
        .filter(|e| e["event"] == "merge")
        .map(|e| {
            let regions = e["regions"].as_array().unwrap();
            (
                e["step"].as_u64().unwrap(),
                regions.iter().map(|r| r.as_u64().unwrap()).collect(),
                e["reason"].as_str().unwrap().to_owned(),
            )
        })
        .collect()
}

/// The shipped three-bubble throw (issue 15): the two bubbles on the X axis merge
/// first (a contact, then the zipping of their sheets), the third joins both lobes
/// across their border in one merge, and from then on the foam has the triple
/// bubble's two corners where four borders meet.
#[test]
fn triple_collide_scene_merges_two_bubbles_and_then_the_third() {
    let o = run(&[
        "simulate",
        &triple_collide(),
        "--steps",
        "125",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = stats(&o);
    assert_eq!(lines.len(), 125);
    let m = merges(&lines);
    eprintln!("merges {m:?}");
    let (first, rest) = m.split_first().expect("a merge");
    assert_eq!((&first.1[..], &first.2[..]), (&[1, 2][..], "contact"));
    let (third, zips) = rest.split_last().expect("the third bubble's merge");
    assert!(zips.iter().all(|z| z.1 == [1, 2] && z.2 == "zip"), "{m:?}");
    assert_eq!((&third.1[..], &third.2[..]), (&[1, 2, 3][..], "contact"));
    for l in &lines {
        let step = l["step"].as_u64().unwrap();
        assert_eq!(l["regions"].as_array().unwrap().len(), 3);
        assert!(l["volume_error"].as_f64().unwrap() < 1e-6, "{l}");
        let corners = l["border_vertices"].as_u64().unwrap();
        assert_eq!(corners, if step < third.0 { 0 } else { 2 }, "step {step}");
    }
    let bubbles = |l: &serde_json::Value| l["bubbles"].as_array().unwrap().len();
    assert_eq!(bubbles(&lines[0]), 3);
    assert_eq!(bubbles(&lines[124]), 1, "one foam at the end");
}

/// ...and the scene's full run ends as the triple bubble: three walls meeting at
/// 120° along the border (the stats' border angle figures).
#[test]
fn triple_collide_scene_relaxes_to_the_triple_bubble() {
    if std::env::var("BUBBLE_SLOW_TESTS").map_or(true, |v| v != "1") {
        eprintln!("skipped: set BUBBLE_SLOW_TESTS=1");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let o = run(&[
        "simulate",
        &triple_collide(),
        "--export",
        out.to_str().unwrap(),
        "--export-every",
        "1000",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = stats(&o);
    let last = lines.last().unwrap();
    let (mean, max) = (
        last["border_angle_mean_dev_deg"].as_f64().unwrap(),
        last["border_angle_max_dev_deg"].as_f64().unwrap(),
    );
    eprintln!(
        "triple_collide: {} steps, t = {:.2}: border angles off 120° mean {mean:.2}° max {max:.2}°",
        lines.len(),
        last["time"].as_f64().unwrap()
    );
    assert_eq!(last["border_vertices"], 2);
    assert!(mean < 2.5 && max < 9.0, "{last}");
    // The walls: every pair of the three bubbles shares one.
    let mut labels: Vec<PathBuf> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with("_flabel.txt"))
        .collect();
    labels.sort();
    let frame = labels.pop().expect("a labelled export");
    let text = fs::read_to_string(frame).unwrap();
    let pairs: std::collections::BTreeSet<(u32, u32)> = text
        .lines()
        .skip(2)
        .map(|l| {
            let v: Vec<u32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0].min(v[1]), v[0].max(v[1]))
        })
        .collect();
    for wall in [(1, 2), (1, 3), (2, 3)] {
        assert!(pairs.contains(&wall), "no wall {wall:?}: {pairs:?}");
    }
}
