//! `bubble check FILE` end to end: the HGF sample passes, broken labels and crossing
//! triangles fail with one line naming the problem.

mod common;
use common::*;
use std::fs;
use std::path::{Path, PathBuf};

/// The six-bubble sample shipped in the checkout.
fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj")
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn hgf_sample_passes_with_its_border_counts() {
    let o = run(&["check", sample().to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("9972 faces"), "{out}");
    assert!(out.contains("3: 212, 4+: 5"), "{out}");
    assert!(out.contains("border edges: 217 (5 with 4+ faces)"), "{out}");
    assert!(out.contains("validate: ok"), "{out}");
    assert!(out.contains("intersections: none"), "{out}");

    let o = run(&["check", sample().to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(stdout(&o).trim()).expect("one JSON object");
    assert_eq!(j["labelled"], true);
    assert_eq!(j["valid"], true);
    assert_eq!(j["intersections"], 0);
    assert_eq!(j["edges_3"], 212);
    assert_eq!(j["edges_4plus"], 5);
    assert_eq!(j["metrics"]["border_edges"], 217);
    assert_eq!(j["metrics"]["border_edges_4plus"], 5);
    // Seven regions bound faces (the outside and six bubbles), all bubbles positive.
    let vols = j["region_volumes"].as_array().unwrap();
    assert_eq!(vols.len(), 7);
    let sum: f64 = vols.iter().map(|v| v["volume"].as_f64().unwrap()).sum();
    assert!(sum.abs() < 1e-9, "{sum}");
    assert!(vols
        .iter()
        .filter(|v| v["region"] != 0)
        .all(|v| v["volume"].as_f64().unwrap() > 0.0));
}

#[test]
fn a_label_file_with_the_wrong_face_count_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("bad.obj");
    fs::copy(sample(), &obj).unwrap();
    let labels = fs::read_to_string(sample().with_file_name("6bubbles_flabel.txt")).unwrap();
    let mut lines: Vec<&str> = labels.lines().collect();
    lines[1] = "9971";
    fs::write(dir.path().join("bad_flabel.txt"), lines.join("\n")).unwrap();
    let o = run(&["check", obj.to_str().unwrap()]);
    assert_clean_failure(&o, "bad_flabel.txt: line 2: face count 9971 disagrees");
    assert!(stderr(&o).contains("check: "), "{}", stderr(&o));
}

#[test]
fn two_crossing_triangles_fail_naming_the_count() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("cross.obj");
    fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0.25 0.25 -1\nv 0.25 0.25 1\nv 2 2 0.5\nf 1 2 3\nf 4 5 6\n",
    )
    .unwrap();
    let o = run(&["check", obj.to_str().unwrap()]);
    // Open, so the invariants fail too; both problems are on the one line.
    assert_clean_failure(&o, "1 triangle pair intersects (0 and 1)");
    assert!(stderr(&o).contains("cross.obj"), "{}", stderr(&o));
    assert!(stdout(&o).contains("intersections: 1 triangle pairs"));
}

#[test]
fn interpenetrating_closed_bubbles_fail_on_intersections_alone() {
    // Two tetrahedra, each closed and outward, the second shifted into the first:
    // valid as regions (both count as bubble 1), but their faces cross.
    let tet = |d: f64| format!("v {d} 0 0\nv {} 0 0\nv {d} 1 0\nv {d} 0 1\n", d + 1.0);
    let faces = |o: usize| {
        [[1, 3, 2], [1, 2, 4], [2, 3, 4], [3, 1, 4]]
            .iter()
            .map(|t| format!("f {} {} {}\n", t[0] + o, t[1] + o, t[2] + o))
            .collect::<String>()
    };
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("two.obj");
    fs::write(
        &obj,
        format!("{}{}{}{}", tet(0.0), tet(0.3), faces(0), faces(4)),
    )
    .unwrap();
    let o = run(&["check", obj.to_str().unwrap()]);
    let err = stderr(&o);
    assert_clean_failure(&o, "triangle pairs intersect (first: ");
    assert!(!err.contains("validate") && !err.contains("close"), "{err}");
    assert!(stdout(&o).contains("validate: ok"), "{}", stdout(&o));

    // Apart, the same two pass.
    fs::write(
        &obj,
        format!("{}{}{}{}", tet(0.0), tet(3.0), faces(0), faces(4)),
    )
    .unwrap();
    let o = run(&["check", obj.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_built_in_sphere_passes_and_a_missing_file_is_one_line() {
    let o = run(&["check", "icosphere:3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("border edges: 0"), "{}", stdout(&o));
    let o = run(&["check", "no/such/file.obj"]);
    assert_clean_failure(&o, "no/such/file.obj");
}
