//! `--export-format usd`: one `.usda` whose samples follow the run (points, faces and
//! topology changing with remeshing, the thickness primvar, foams' region pairs), read
//! back by our own parse and, where Pixar's `usd-core` is installed, by USD itself
//! (`tests/usd/check_sequence.py`). `BUBBLE_USD_TESTS=1` makes usd-core required.

mod common;
use common::*;
use std::path::Path;

fn stats(o: &std::process::Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

/// Per sample of `attribute`'s time samples: the number of top-level items.
fn sample_sizes(text: &str, attribute: &str) -> Vec<(u32, usize)> {
    let block = text
        .split(&format!("{attribute}.timeSamples = {{\n"))
        .nth(1)
        .unwrap_or_else(|| panic!("no {attribute} samples"));
    block
        .lines()
        .take_while(|l| l.trim() != "}")
        .map(|l| {
            let (code, rest) = l.trim().split_once(": ").expect("code: value");
            let body = rest.trim_end_matches(',');
            let body = body.trim_start_matches('[').trim_end_matches(']');
            let items = if body.contains('(') {
                body.matches('(').count()
            } else {
                body.split(',').filter(|s| !s.trim().is_empty()).count()
            };
            (code.parse().unwrap(), items)
        })
        .collect()
}

/// What usd-core reads, or None where it is not installed (and not required).
fn usd_core(path: &Path) -> Option<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/usd/check_sequence.py");
    let required = std::env::var("BUBBLE_USD_TESTS").is_ok_and(|v| v == "1");
    let has = std::process::Command::new("python3")
        .args(["-c", "import pxr"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has {
        assert!(
            !required,
            "BUBBLE_USD_TESTS=1 but python3 cannot import pxr (pip install usd-core)"
        );
        eprintln!("usd-core not installed: checked the .usda by our own parse only");
        return None;
    }
    let o = std::process::Command::new("python3")
        .arg(script)
        .arg(path)
        .output()
        .expect("python3 runs");
    assert!(
        o.status.success(),
        "usd-core: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    Some(serde_json::from_slice(&o.stdout).expect("JSON from the check script"))
}

#[test]
fn a_remeshed_run_is_one_layer_with_a_sample_per_export() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("seq");
    let o = run(&[
        "simulate",
        "icosphere:3",
        "--steps",
        "12",
        "--remesh-every",
        "5",
        "--target-edge",
        "0.12",
        "--export",
        out.to_str().unwrap(),
        "--export-every",
        "4",
        "--export-format",
        "usd",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = stats(&o);
    let files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, ["sequence.usda"], "one layer and no leftover parts");
    let path = out.join("sequence.usda");
    let text = std::fs::read_to_string(&path).unwrap();
    // Steps 4, 8 and 12, with the stats' vertex and face counts of those steps
    // (the remesh at step 5 and 10 changes them).
    let expect: Vec<(u64, usize, usize)> = [4, 8, 12]
        .iter()
        .map(|&s| {
            let l = &lines[s as usize - 1];
            assert_eq!(l["step"].as_u64(), Some(s));
            (
                s,
                l["vertices"].as_u64().unwrap() as usize,
                l["faces"].as_u64().unwrap() as usize,
            )
        })
        .collect();
    assert_ne!(
        expect[0].1, expect[2].1,
        "remeshing changed the vertex count"
    );
    let points = sample_sizes(&text, "point3f[] points");
    let counts = sample_sizes(&text, "int[] faceVertexCounts");
    let indices = sample_sizes(&text, "int[] faceVertexIndices");
    let thickness = sample_sizes(&text, "float[] primvars:thickness");
    let film_ior = sample_sizes(&text, "float[] primvars:film_ior");
    let normals = sample_sizes(&text, "normal3f[] normals");
    let steps = sample_sizes(&text, "custom int bubble:step");
    assert_eq!(points.len(), 3);
    for (k, &(step, v, f)) in expect.iter().enumerate() {
        let code = k as u32 + 1;
        assert_eq!(points[k], (code, v));
        assert_eq!(normals[k], (code, v));
        assert_eq!(thickness[k], (code, v));
        assert_eq!(film_ior[k], (code, v));
        assert_eq!(counts[k], (code, f));
        assert_eq!(indices[k], (code, 3 * f));
        assert_eq!(steps[k].0, code);
        assert!(text.contains(&format!("            {code}: {step},\n")));
    }
    assert!(text.contains("endTimeCode = 3\n") && text.contains("upAxis = \"Y\""));
    assert!(!text.contains("bubble:regions"));
    if let Some(usd) = usd_core(&path) {
        assert_eq!(usd["up"], "Y");
        assert_eq!(usd["start"], 1.0);
        assert_eq!(usd["end"], 3.0);
        assert_eq!(usd["thickness_interpolation"], "vertex");
        assert_eq!(usd["normals_interpolation"], "vertex");
        let samples = usd["samples"].as_array().unwrap();
        assert_eq!(samples.len(), 3);
        for (s, &(step, v, f)) in samples.iter().zip(&expect) {
            assert_eq!(s["points"].as_u64(), Some(v as u64));
            assert_eq!(s["faces"].as_u64(), Some(f as u64));
            assert_eq!(s["indices"].as_u64(), Some(3 * f as u64));
            assert_eq!(s["max_index"].as_u64(), Some(v as u64 - 1));
            assert_eq!(s["thickness"].as_u64(), Some(v as u64));
            assert!(s["thickness_min"].as_f64().unwrap() > 0.0);
            assert_eq!(s["step"].as_u64(), Some(step));
        }
    }
}

#[test]
fn a_foam_layer_has_region_pairs_and_per_sheet_normals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("foam");
    let o = run(&[
        "simulate",
        "double:1,2",
        "--steps",
        "4",
        "--export",
        out.to_str().unwrap(),
        "--export-every",
        "2",
        "--export-format",
        "usd",
        "--stats",
        "-",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let faces = stats(&o)[3]["faces"].as_u64().unwrap() as usize;
    let path = out.join("sequence.usda");
    let text = std::fs::read_to_string(&path).unwrap();
    let regions = sample_sizes(&text, "int2[] primvars:bubble:regions");
    assert_eq!(regions.len(), 2);
    assert_eq!(regions[1], (2, faces));
    assert_eq!(
        sample_sizes(&text, "normal3f[] normals")[1],
        (2, 3 * faces),
        "face-varying normals"
    );
    assert!(text.contains("(1, 2)") && text.contains("(2, 0)") && text.contains("(1, 0)"));
    if let Some(usd) = usd_core(&path) {
        assert_eq!(usd["normals_interpolation"], "faceVarying");
        assert_eq!(usd["regions_interpolation"], "uniform");
        let last = &usd["samples"][1];
        assert_eq!(last["regions"].as_u64(), Some(faces as u64));
        assert_eq!(last["normals"].as_u64(), Some(3 * faces as u64));
    }
}

/// The numbers of sample `code` of `attribute` (tuples flattened).
fn sample_values(text: &str, attribute: &str, code: u32) -> Vec<f64> {
    let block = text
        .split(&format!("{attribute}.timeSamples = {{\n"))
        .nth(1)
        .unwrap_or_else(|| panic!("no {attribute} samples"));
    let line = block
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("{code}: ")))
        .unwrap_or_else(|| panic!("no sample {code} of {attribute}"));
    line.trim()
        .split_once(": ")
        .unwrap()
        .1
        .split(['[', ']', '(', ')', ','])
        .filter_map(|x| x.trim().parse().ok())
        .collect()
}

#[test]
fn each_bubble_keeps_its_film_index() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("two.toml");
    std::fs::write(
        &scene,
        "[simulation]\nsteps = 2\n\n[[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [-1.5, 0, 0]\n\n\
         [[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [1.5, 0, 0]\nior = 1.45\n",
    )
    .unwrap();
    let out = dir.path().join("seq");
    let o = run(&[
        "simulate",
        scene.to_str().unwrap(),
        "--export",
        out.to_str().unwrap(),
        "--export-every",
        "2",
        "--export-format",
        "usd",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("sequence.usda")).unwrap();
    let points = sample_values(&text, "point3f[] points", 1);
    let ior = sample_values(&text, "float[] primvars:film_ior", 1);
    assert_eq!(points.len(), 3 * ior.len());
    let (mut left, mut right) = (0, 0);
    for (p, &n) in points.chunks(3).zip(&ior) {
        let want = if p[0] < 0.0 { 1.33 } else { 1.45 };
        assert_eq!(n as f32, want as f32, "vertex at {p:?}");
        *if p[0] < 0.0 { &mut left } else { &mut right } += 1;
    }
    assert!(left > 0 && right > 0, "{left} and {right} vertices");
}
