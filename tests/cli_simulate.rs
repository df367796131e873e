//! `bubble simulate` end to end: the real binary on the shared models.

mod common;
use common::*;
use glam::DVec3;
use std::fs;

fn read_stats(path: &std::path::Path) -> Vec<serde_json::Value> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each stats line is JSON"))
        .collect()
}

/// Radius spread of a closed mesh about its centroid: (max − min)/mean and the mean.
fn radius_spread(positions: &[DVec3]) -> (f64, f64) {
    let c = positions.iter().copied().sum::<DVec3>() / positions.len() as f64;
    let r: Vec<f64> = positions.iter().map(|p| p.distance(c)).collect();
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    let (lo, hi) = r.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    ((hi - lo) / mean, mean)
}

#[test]
fn cube_relaxes_to_a_sphere_of_the_same_volume() {
    let dir = tempfile::tempdir().unwrap();
    let stats = dir.path().join("stats.jsonl");
    let export = dir.path().join("frames");
    let o = run(&[
        "simulate",
        &model("cube.glb"),
        "--steps",
        "1500",
        "--damping",
        "4",
        "--remesh-every",
        "0",
        "--stats",
        stats.to_str().unwrap(),
        "--export",
        export.to_str().unwrap(),
        "--export-every",
        "500",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = read_stats(&stats);
    assert_eq!(lines.len(), 1500);
    let keys = [
        "step",
        "time",
        "vertices",
        "faces",
        "volume",
        "area",
        "volume_error",
        "edge_length_mean",
        "edge_length_cv",
        "valence6_fraction",
        "min_angle_deg",
        "step_ms",
        "remesh_ms",
        "topology_changed",
    ];
    for k in keys {
        assert!(lines[0].get(k).is_some(), "stats lack {k}");
    }
    let last = lines.last().unwrap();
    assert_eq!(last["step"], 1500);
    assert!(last["volume_error"].as_f64().unwrap() < 1e-6);
    // Exports every 500 steps, always the final state.
    let mut names: Vec<String> = fs::read_dir(&export)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["frame_00500.obj", "frame_01000.obj", "frame_01500.obj"]
    );
    // The shared cube.glb is the cube [-0.8, 0.8]³ (its glTF accessor bounds): the run
    // must keep that volume and end the sphere that holds it. Measuring the exported
    // mesh's own volume instead would accept a run that lost volume.
    let cube_volume = 1.6f64.powi(3);
    for l in [&lines[0], last] {
        let v = l["volume"].as_f64().unwrap();
        assert!(
            (v - cube_volume).abs() / cube_volume < 1e-6,
            "volume {v} at step {}, the cube holds {cube_volume}",
            l["step"]
        );
    }
    let soup = bubble_sim::io::load_mesh(&export.join("frame_01500.obj")).unwrap();
    let (spread, mean) = radius_spread(&soup.positions);
    let expected = (3.0 * cube_volume / (4.0 * std::f64::consts::PI)).cbrt();
    assert!(spread < 0.01, "radius spread {spread}");
    assert!(
        (mean - expected).abs() / expected < 0.01,
        "radius {mean} vs {expected}"
    );
}

/// Vertex centroid: what the `scale` volume correction scales about, so the correction
/// does not move it.
fn centroid(positions: &[DVec3]) -> DVec3 {
    positions.iter().copied().sum::<DVec3>() / positions.len() as f64
}

#[test]
fn stats_to_stdout_and_glb_export() {
    const STEPS: usize = 20;
    const G: f64 = 2.0;
    let dir = tempfile::tempdir().unwrap();
    let o = run(&[
        "simulate",
        "icosphere:2",
        "--steps",
        &STEPS.to_string(),
        "--stats",
        "-",
        "--export",
        dir.path().to_str().unwrap(),
        "--export-every",
        &STEPS.to_string(),
        "--export-format",
        "glb",
        "--integrator",
        "implicit",
        "--volume-correction",
        "scale",
        "--damping",
        "0",
        "--remesh-every",
        "0",
        "--gravity",
        &format!("0,-{G},0"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("each stats line is JSON"))
        .collect();
    assert_eq!(lines.len(), STEPS);
    let p = dir.path().join(format!("frame_{STEPS:05}.glb"));
    let soup = bubble_sim::io::load_mesh(&p).unwrap();
    assert_eq!(soup.triangles.len(), 320);

    // Free fall of the whole bubble: surface tension is internal (its forces sum to zero)
    // and scaling keeps the centroid, so the centroid falls as a point under g, ½gt².
    // The implicit integrator updates v then x (backward Euler), which over n steps of dt
    // falls g dt² n(n+1)/2: ½gt² (1 + 1/n), summed here step by step as dt may vary.
    let start = centroid(&bubble_sim::shapes::icosphere(2).positions);
    let fall = start - centroid(&soup.positions);
    let t = lines.last().unwrap()["time"].as_f64().unwrap();
    let (mut v, mut x) = (0.0, 0.0);
    for l in &lines {
        let dt = l["dt"].as_f64().unwrap();
        v += G * dt;
        x += v * dt;
    }
    let half_g_t2 = 0.5 * G * t * t;
    eprintln!(
        "fell {} in {t} s: ½gt² = {half_g_t2}, backward Euler {x}",
        fall.y
    );
    assert!(t > 0.0, "no time passed");
    assert!(
        (fall.y - x).abs() < 0.01 * x,
        "centroid fell {} in {t} s; backward Euler under g = {G} falls {x}",
        fall.y
    );
    assert!(
        (fall.y - half_g_t2).abs() < (1.5 / STEPS as f64) * half_g_t2,
        "centroid fell {} in {t} s, ½gt² = {half_g_t2}",
        fall.y
    );
    assert!(
        fall.x.abs() < 1e-3 * fall.y && fall.z.abs() < 1e-3 * fall.y,
        "the bubble drifted sideways: {fall}"
    );
}

#[test]
fn scene_file_with_two_bubbles() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("two.toml");
    fs::write(
        &scene,
        "[simulation]\nsteps = 20\nremesh_every = 5\n\n[[bubble]]\nmesh = \"icosphere:3\"\ntranslate = [-1.5, 0, 0]\n\n[[bubble]]\nmesh = \"cube:6\"\nscale = 0.7\ntranslate = [1.5, 0, 0]\nior = 1.45\n",
    )
    .unwrap();
    let stats = dir.path().join("s.jsonl");
    let export = dir.path().join("frames");
    let o = run(&[
        "simulate",
        scene.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--export",
        export.to_str().unwrap(),
        "--export-every",
        "20",
        "--export-format",
        "glb",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The exported film keeps each bubble's own refractive index: the icosphere
    // (left) the default 1.33, the cube (right) its 1.45.
    let (soup, ior) =
        bubble_sim::io::load_mesh_with_attribute(&export.join("frame_00020.glb"), "film_ior")
            .unwrap();
    for (p, n) in soup.positions.iter().zip(&ior) {
        let want = if p.x < 0.0 { 1.33_f32 } else { 1.45_f32 };
        assert_eq!(*n as f32, want, "vertex at {p}");
    }
    assert!(soup.positions.iter().any(|p| p.x > 0.0) && soup.positions.iter().any(|p| p.x < 0.0));
    let lines = read_stats(&stats);
    assert_eq!(lines.len(), 20);
    assert!(lines
        .iter()
        .all(|l| l["volume_error"].as_f64().unwrap() < 1e-6));
    // Both bubbles live through the run, each keeping its own volume: the unit
    // icosphere's, and the cube [-1, 1]³ scaled by 0.7, 1.4³. One bubble dropped would
    // leave one entry and a total volume off by the other's.
    let ico = bubble_sim::shapes::icosphere(3);
    let ico_volume: f64 = ico
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| ico.positions[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    let cube_volume = 1.4f64.powi(3);
    for l in &lines {
        let step = l["step"].as_u64().unwrap();
        let bubbles = l["bubbles"].as_array().expect("a bubbles array");
        assert_eq!(bubbles.len(), 2, "step {step}: {bubbles:?}");
        for (i, (b, want)) in bubbles.iter().zip([ico_volume, cube_volume]).enumerate() {
            assert_eq!(b["bubble"], i);
            let target = b["target_volume"].as_f64().unwrap();
            assert!(
                (target - want).abs() / want < 1e-9,
                "step {step}: bubble {i} aims at {target}, not {want}"
            );
            // A bubble's volume is measured after the step's remeshing, before the next
            // step corrects it: off by up to half a percent every 5th step.
            let v = b["volume"].as_f64().unwrap();
            let tol = if step % 5 == 0 { 1e-2 } else { 1e-6 };
            assert!(
                (v - want).abs() / want < tol,
                "step {step}: bubble {i} holds {v}, not {want}"
            );
        }
        let total = l["volume"].as_f64().unwrap();
        assert!(
            (total - ico_volume - cube_volume).abs() / total < 1e-6,
            "step {step}: total volume {total}, the bubbles hold {}",
            ico_volume + cube_volume
        );
    }
}

#[test]
fn bunny_relaxes_to_a_sphere_with_remeshing() {
    let dir = tempfile::tempdir().unwrap();
    let stats = dir.path().join("stats.jsonl");
    let o = run(&[
        "simulate",
        &model("bunny.glb"),
        "--steps",
        "5000",
        "--damping",
        "3",
        "--remesh-every",
        "10",
        "--stats",
        stats.to_str().unwrap(),
        "--export",
        dir.path().to_str().unwrap(),
        "--export-every",
        "5000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = read_stats(&stats);
    let v0 = lines[0]["volume"].as_f64().unwrap();
    for l in &lines {
        let v = l["volume"].as_f64().unwrap();
        assert!(
            (v - v0).abs() / v0 < 1e-3,
            "volume drifted to {v} from {v0}"
        );
    }
    // Slivers the flow makes between remeshings are cleaned up by the next one.
    let last = lines.last().unwrap();
    assert!(last["min_angle_deg"].as_f64().unwrap() > 20.0, "{last}");
    assert!(lines.iter().any(|l| l["topology_changed"] == true));
    let soup = bubble_sim::io::load_mesh(&dir.path().join("frame_05000.obj")).unwrap();
    // Watertight and manifold: the strict builder accepts it as a closed bubble.
    let built =
        bubble_sim::mesh::HalfedgeMesh::from_soup(&soup, &bubble_sim::mesh::BuildOptions::closed())
            .expect("final mesh is a closed manifold");
    built.mesh.validate().unwrap();
    let (spread, _) = radius_spread(&soup.positions);
    assert!(spread < 0.01, "radius spread {spread}");
}

/// Living films: the liquid volume ∫h dA is conserved to 1e-9 over 1,000 steps of flow
/// (drainage, swirl, smoothing) with remeshing every 10 steps, and h stays ≥ 0.
#[test]
fn liquid_volume_is_conserved_through_flow_and_remeshing() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("film.toml");
    fs::write(
        &scene,
        "[simulation]\nsteps = 1000\nremesh_every = 10\ngravity = [0, -9.8, 0]\n\n\
         [[bubble]]\nmesh = \"cube:8\"\nscale = [1.2, 0.9, 1.0]\nthickness_nm = 600\nthickness_variation_nm = 300\n\n\
         [film]\ndrainage = 0.01\nswirl_strength = 0.2\nswirl_scale = 0.5\ndiffusion = 0.001\n",
    )
    .unwrap();
    let stats = dir.path().join("s.jsonl");
    let o = run(&[
        "simulate",
        scene.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = read_stats(&stats);
    assert_eq!(lines.len(), 1000);
    assert!(
        lines
            .iter()
            .filter(|l| l["topology_changed"] == true)
            .count()
            > 0
    );
    let q0 = lines[0]["liquid_volume"].as_f64().unwrap();
    for l in &lines {
        let q = l["liquid_volume"].as_f64().unwrap();
        assert!(
            (q - q0).abs() / q0 < 1e-9,
            "liquid volume {q} vs {q0} at {}",
            l["step"]
        );
        assert!(l["thickness_min_nm"].as_f64().unwrap() >= 0.0);
    }
    let last = lines.last().unwrap();
    assert!(
        last["thickness_max_nm"].as_f64().unwrap() > last["thickness_min_nm"].as_f64().unwrap()
    );
}
