//! Open films on wires through the real binary: the built-in rings relax to the
//! catenoid, rims stay on their wires, scene files with `[[wire_film]]` load meshes with
//! boundaries, and closed meshes given as wire films are clean errors.

mod common;

use common::{assert_clean_failure, run};
use std::path::Path;

fn obj_vertices(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// The stable catenoid's `a` for rings of radius `r` at `y = ±h`: the larger root of
/// `r = a cosh(h/a)`, by bisection between the turning point and `r`.
fn catenoid_a(r: f64, h: f64) -> f64 {
    let (mut lo, mut hi) = (0.5 * r, r);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if m * (h / m).cosh() > r {
            hi = m;
        } else {
            lo = m;
        }
    }
    lo
}

#[test]
fn rings_relax_to_the_catenoid_with_the_rims_on_the_wires() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let o = run(&[
        "simulate",
        "rings:1,1,48",
        "--steps",
        "600",
        "--export",
        out.to_str().unwrap(),
        "--export-every",
        "600",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v = obj_vertices(&out.join("frame_00600.obj"));
    let a = catenoid_a(1.0, 0.5);
    let radius = |p: &[f64; 3]| p[0].hypot(p[2]);
    // Every vertex lies on the catenoid r(y) = a cosh(y/a) ...
    let worst = v
        .iter()
        .map(|p| (radius(p) - a * (p[1] / a).cosh()).abs() / a)
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "profile off the catenoid by {worst:.4} of a");
    // ... the neck within 1% of a ...
    let neck = v
        .iter()
        .filter(|p| p[1].abs() < 0.05)
        .map(radius)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (neck - a).abs() / a < 0.01,
        "neck {neck} vs a = {a} ({:.3}%)",
        100.0 * (neck - a).abs() / a
    );
    eprintln!(
        "catenoid: a = {a:.6}, neck {neck:.6} ({:.3}% off), profile within {:.3}% of a",
        100.0 * (neck - a).abs() / a,
        100.0 * worst
    );
    // ... and the rims exactly on the rings (y = ±0.5, radius 1), however often
    // remeshing split their edges.
    let rim: Vec<_> = v
        .iter()
        .filter(|p| (p[1].abs() - 0.5).abs() < 1e-9)
        .collect();
    assert!(rim.len() >= 96, "only {} rim vertices", rim.len());
    for p in rim {
        assert!(
            (radius(p) - 1.0).abs() < 1e-9,
            "rim vertex off its ring: {p:?}"
        );
    }
}

#[test]
fn a_scene_spans_a_film_on_a_mesh_rim_and_refuses_closed_wire_films() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("suzanne.toml");
    std::fs::write(
        &scene,
        format!(
            "[simulation]\nremesh_every = 5\n[[wire_film]]\nmesh = {:?}\n",
            common::model("suzanne_open.glb")
        ),
    )
    .unwrap();
    let stats = dir.path().join("s.jsonl");
    let o = run(&[
        "simulate",
        scene.to_str().unwrap(),
        "--steps",
        "20",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let lines = std::fs::read_to_string(&stats).unwrap();
    let last: serde_json::Value = serde_json::from_str(lines.lines().last().unwrap()).unwrap();
    assert_eq!(last["step"], 20);
    assert_eq!(
        last["volume_error"], 0.0,
        "open films have no volume constraint"
    );

    let closed = dir.path().join("closed.toml");
    std::fs::write(&closed, "[[wire_film]]\nmesh = \"icosphere:2\"\n").unwrap();
    let o = run(&["simulate", closed.to_str().unwrap(), "--steps", "1"]);
    assert_clean_failure(&o, "closed");
}
