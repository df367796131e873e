//! Bad input: a one-line error naming the file and the problem, a non-zero exit, no panic,
//! and no partial output.

mod common;
use common::*;
use std::fs;

fn simulate_fails(scene: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let export = dir.path().join("export");
    let stats = dir.path().join("stats.jsonl");
    let o = run(&[
        "simulate",
        scene,
        "--steps",
        "2",
        "--export",
        export.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, needle);
    assert!(!stats.exists(), "stats written on failure");
    assert!(
        !export.exists() || fs::read_dir(&export).unwrap().next().is_none(),
        "export written on failure"
    );
}

#[test]
fn missing_file() {
    simulate_fails("/nonexistent/bubble.glb", "/nonexistent/bubble.glb");
}

#[test]
fn empty_file() {
    let dir = tempfile::tempdir().unwrap();
    for ext in ["glb", "obj", "dae", "gltf"] {
        let p = dir.path().join(format!("empty.{ext}"));
        fs::write(&p, b"").unwrap();
        simulate_fails(p.to_str().unwrap(), p.to_str().unwrap());
    }
}

#[test]
fn truncated_glb() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = fs::read(model("bunny.glb")).unwrap();
    let p = dir.path().join("truncated.glb");
    fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    simulate_fails(p.to_str().unwrap(), "truncated.glb");
}

#[test]
fn draco_glb() {
    let o = run(&["simulate", &model("bunny_draco.glb"), "--steps", "1"]);
    assert_clean_failure(&o, "bunny_draco.glb");
    assert!(stderr(&o).to_lowercase().contains("draco"));
}

#[test]
fn open_mesh_as_bubble() {
    let o = run(&["simulate", &model("suzanne_open.glb"), "--steps", "1"]);
    assert_clean_failure(&o, "suzanne_open.glb");
    assert!(stderr(&o).contains("closed"), "{}", stderr(&o));
}

#[test]
fn non_manifold_mesh() {
    // Three triangles sharing the edge 0-1.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("fin.obj");
    fs::write(
        &p,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    .unwrap();
    simulate_fails(p.to_str().unwrap(), "fin.obj");
    assert!(stderr(&run(&["simulate", p.to_str().unwrap()])).contains("manifold"));
}

#[test]
fn non_finite_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nan.obj");
    fs::write(
        &p,
        "v 0 0 0\nv 1 0 nan\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n",
    )
    .unwrap();
    simulate_fails(p.to_str().unwrap(), "nan.obj");
    let p = dir.path().join("inf.obj");
    fs::write(
        &p,
        "v 0 0 0\nv 1 0 inf\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n",
    )
    .unwrap();
    simulate_fails(p.to_str().unwrap(), "inf.obj");
}

#[test]
fn malformed_scene() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    fs::write(&p, "[simulation]\nsteps = \"many\"\n").unwrap();
    simulate_fails(p.to_str().unwrap(), "bad.toml");
    fs::write(&p, "[simulation\n").unwrap();
    simulate_fails(p.to_str().unwrap(), "bad.toml");
    fs::write(&p, "[[bubble]]\nmesh = \"icosphere:2\"\ncolour = 3\n").unwrap();
    simulate_fails(p.to_str().unwrap(), "bad.toml");
}

#[test]
fn unknown_options() {
    let o = run(&["simulate", "icosphere:1", "--frobnicate"]);
    assert_clean_failure(&o, "--frobnicate");
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["simulate", "icosphere:1", "--integrator", "magic"]);
    assert_clean_failure(&o, "magic");
    let o = run(&["simulate", "icosphere:1", "--gravity", "1,2"]);
    assert_clean_failure(&o, "gravity");
    let o = run(&["frobnicate"]);
    assert_clean_failure(&o, "frobnicate");
}

#[test]
fn bad_builtin_shape() {
    let o = run(&["simulate", "icosphere:banana", "--steps", "1"]);
    assert_clean_failure(&o, "icosphere:banana");
}
