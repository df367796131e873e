//! Initial film thickness from a file (`thickness_file`): a run resumes the film a
//! previous run exported (.glb with `_THICKNESS`), a CSV of samples sets it by
//! nearest sample, and bad files are one-line errors.

mod common;
use common::*;
use std::fs;
use std::path::Path;

fn stats(path: &Path) -> Vec<serde_json::Value> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn simulate(scene: &Path, steps: &str, stats_file: &Path, export: Option<&Path>) {
    let mut args = vec![
        "simulate",
        scene.to_str().unwrap(),
        "--steps",
        steps,
        "--stats",
        stats_file.to_str().unwrap(),
    ];
    if let Some(e) = export {
        args.extend(["--export", e.to_str().unwrap(), "--export-format", "glb"]);
    }
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_run_resumes_the_film_an_earlier_run_exported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Drain a noisy film for a while and export it.
    fs::write(
        d.join("first.toml"),
        "[simulation]\ndt = 0.002\nremesh_every = 0\n\n[[bubble]]\nmesh = \"icosphere:3\"\n\
         thickness_nm = 600\nthickness_noise_nm = 200\n\n[film]\ndrainage = 0.5\nswirl_strength = 0.2\n\
         gravity = [0, -9.81, 0]\n",
    )
    .unwrap();
    simulate(
        &d.join("first.toml"),
        "30",
        &d.join("first.jsonl"),
        Some(&d.join("out")),
    );
    let first = stats(&d.join("first.jsonl"));
    let last = first.last().unwrap();
    // Resume from the exported mesh and its film.
    fs::write(
        d.join("second.toml"),
        "[simulation]\ndt = 0.002\nremesh_every = 0\n\n[[bubble]]\nmesh = \"out/frame_00030.glb\"\n\
         thickness_file = \"out/frame_00030.glb\"\n\n[film]\ndrainage = 0\nswirl_strength = 0\ndiffusion = 0\n",
    )
    .unwrap();
    simulate(&d.join("second.toml"), "1", &d.join("second.jsonl"), None);
    let second = &stats(&d.join("second.jsonl"))[0];
    // The film is the exported one (stored as f32), not the default 500 nm.
    for key in ["thickness_min_nm", "thickness_mean_nm", "thickness_max_nm"] {
        let (a, b) = (last[key].as_f64().unwrap(), second[key].as_f64().unwrap());
        assert!(
            (a - b).abs() < 1e-3 * a.max(1.0),
            "{key}: exported {a}, resumed {b}"
        );
    }
    assert!(
        second["thickness_max_nm"].as_f64().unwrap() - second["thickness_min_nm"].as_f64().unwrap()
            > 50.0
    );
}

#[test]
fn csv_samples_set_the_film_by_nearest_sample() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two samples: the upper half of the sphere takes 100 nm, the lower 900 nm.
    fs::write(
        d.join("h.csv"),
        "x,y,z,thickness_nm\n0,5,0,100\n0,-5,0,900 # bottom\n",
    )
    .unwrap();
    fs::write(
        d.join("s.toml"),
        "[simulation]\ndt = 0.002\nremesh_every = 0\n\n[[bubble]]\nmesh = \"icosphere:3\"\n\
         thickness_file = \"h.csv\"\n\n[film]\ndrainage = 0\nswirl_strength = 0\ndiffusion = 0\n",
    )
    .unwrap();
    simulate(&d.join("s.toml"), "1", &d.join("s.jsonl"), None);
    let s = &stats(&d.join("s.jsonl"))[0];
    // (One step of a relaxing sphere stretches the film by a few ppm.)
    let near = |key: &str, v: f64| {
        let got = s[key].as_f64().unwrap();
        assert!((got - v).abs() < 1e-3 * v, "{key}: {got} vs {v}");
    };
    near("thickness_min_nm", 100.0);
    near("thickness_max_nm", 900.0);
    let mean = s["thickness_mean_nm"].as_f64().unwrap();
    assert!((mean - 500.0).abs() < 30.0, "mean {mean}");
}

#[test]
fn bad_thickness_files_are_clean_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let case = |file: &str, contents: Option<&[u8]>, needle: &str| {
        if let Some(c) = contents {
            fs::write(d.join(file), c).unwrap();
        }
        let scene = d.join("bad.toml");
        fs::write(
            &scene,
            format!("[[bubble]]\nmesh = \"icosphere:2\"\nthickness_file = \"{file}\"\n"),
        )
        .unwrap();
        let o = run(&["simulate", scene.to_str().unwrap(), "--steps", "1"]);
        assert_clean_failure(&o, needle);
        assert!(stderr(&o).contains(file), "{}", stderr(&o));
    };
    case("missing.csv", None, "missing.csv");
    case(
        "rows.csv",
        Some(b"0,0,0,100\n1,2,oops,3\n"),
        "line 2: expected x,y,z,thickness_nm",
    );
    case(
        "neg.csv",
        Some(b"0,0,0,-5\n"),
        "sample 0 has thickness -5 nm",
    );
    case("h.json", Some(b"{}"), "a thickness_file is a .glb/.gltf");
    // A mesh without the attribute (bubble simulate's OBJ-free glb of the cube).
    let plain = model("cube.glb");
    fs::copy(&plain, d.join("plain.glb")).unwrap();
    case("plain.glb", None, "no _THICKNESS vertex attribute");
}
