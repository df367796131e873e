//! Labelled foams in HGF's file format (OBJ + `NAME_flabel.txt`): the shipped
//! six-bubble sample, round trips, an analytic two-region foam and every bad-label
//! error.

use std::path::{Path, PathBuf};

use bubble_sim::foam::{FoamError, LabelledSoup};
use bubble_sim::io::{label_path, load_foam, load_labelled_obj, save_labelled_obj, MeshIoError};
use bubble_sim::TriangleSoup;
use glam::DVec3;

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj")
}

#[test]
fn shipped_six_bubble_sample_loads_and_validates() {
    let foam = load_labelled_obj(&sample()).unwrap();
    let text = std::fs::read_to_string(label_path(&sample())).unwrap();
    let declared: u32 = text.lines().next().unwrap().trim().parse().unwrap();
    assert_eq!(foam.regions, declared);
    assert_eq!(foam.soup.triangles.len(), 9972);
    assert_eq!(foam.labels.len(), 9972);
    foam.validate().unwrap();

    let volumes = foam.region_volumes();
    let mut used = vec![false; foam.regions as usize];
    for &[a, b] in &foam.labels {
        used[a as usize] = true;
        used[b as usize] = true;
    }
    let bubbles: Vec<usize> = (1..foam.regions as usize).filter(|&r| used[r]).collect();
    assert_eq!(bubbles.len(), 6, "bubbles {bubbles:?}");
    let inside: f64 = bubbles.iter().map(|&r| volumes[r]).sum();
    for &r in &bubbles {
        assert!(volumes[r] > 0.0, "region {r} volume {}", volumes[r]);
    }
    assert!((volumes[0] + inside).abs() <= 1e-9 * inside);
    let areas = foam.region_areas();
    assert!(bubbles.iter().all(|&r| areas[r] > 0.0));

    let histogram = foam.edge_face_histogram();
    let three = histogram.get(3).copied().unwrap_or(0);
    let four_plus: usize = histogram.iter().skip(4).sum();
    println!(
        "6bubbles: {} regions, {} faces, {} vertices, edges by faces {histogram:?}: {three} with 3, {four_plus} with 4+",
        foam.regions,
        foam.soup.triangles.len(),
        foam.soup.positions.len()
    );
    for &r in &bubbles {
        println!(
            "  region {r}: volume {:.6}, area {:.6}",
            volumes[r], areas[r]
        );
    }
    println!("  outside: volume {:.6}", volumes[0]);
    assert_eq!(histogram.get(1).copied().unwrap_or(0), 0, "no rims");
    assert!(three > 0);
    assert_eq!(
        four_plus, 5,
        "the sample's five edges where four films meet"
    );
}

#[test]
fn save_then_load_is_identical() {
    let foam = load_labelled_obj(&sample()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("copy.obj");
    save_labelled_obj(&out, &foam).unwrap();
    assert!(dir.path().join("copy_flabel.txt").is_file());
    let back = load_labelled_obj(&out).unwrap();
    assert_eq!(back, foam);
    // Only the two files, no temporaries left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    assert_eq!(load_foam(&out).unwrap(), (foam, true));
}

/// Two tetrahedra glued on the triangle (0, 0, 0), (1, 0, 0), (0, 1, 0): region 1 has
/// apex (0, 0, 2), region 2 apex (0, 0, -1), so their volumes are 2/6 and 1/6.
fn double_tetrahedron() -> LabelledSoup {
    let positions = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(0.0, 0.0, -1.0),
    ];
    let triangles = vec![
        [0, 1, 2], // the shared wall, normal +z: from region 2 into region 1
        [0, 1, 3],
        [1, 2, 3],
        [2, 0, 3],
        [0, 4, 1],
        [1, 4, 2],
        [2, 4, 0],
    ];
    let labels = vec![[2, 1], [1, 0], [1, 0], [1, 0], [2, 0], [2, 0], [2, 0]];
    LabelledSoup {
        soup: TriangleSoup::new(positions, triangles),
        labels,
        regions: 3,
    }
}

#[test]
fn double_tetrahedron_has_analytic_volumes_and_a_three_face_border() {
    let foam = double_tetrahedron();
    foam.validate().unwrap();
    let v = foam.region_volumes();
    assert!((v[1] - 2.0 / 6.0).abs() < 1e-15, "{v:?}");
    assert!((v[2] - 1.0 / 6.0).abs() < 1e-15, "{v:?}");
    assert!((v[0] + 0.5).abs() < 1e-15, "{v:?}");
    // Region 2: two right triangles of legs 1 (1/2 each), the slanted face (√3/2) and
    // the wall (1/2); region 1: two of legs 1 and 2 (1 each), the slanted 3/2, the wall.
    let a = foam.region_areas();
    let wall = 0.5;
    let r2 = wall + 0.5 + 0.5 + 3f64.sqrt() / 2.0;
    let r1 = wall + 1.0 + 1.0 + 1.5;
    assert!((a[2] - r2).abs() < 1e-12, "{a:?}");
    assert!((a[1] - r1).abs() < 1e-12, "{a:?}");
    // The wall's three edges are borders; the six apex edges are sheets.
    assert_eq!(foam.edge_face_histogram(), vec![0, 0, 6, 3]);

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tets.obj");
    save_labelled_obj(&out, &foam).unwrap();
    assert_eq!(load_labelled_obj(&out).unwrap(), foam);
}

/// Writes the double tetrahedron with `labels` as its label file and loads it.
fn load_with_labels(labels: &str) -> (MeshIoError, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tets.obj");
    save_labelled_obj(&out, &double_tetrahedron()).unwrap();
    std::fs::write(label_path(&out), labels).unwrap();
    let err = load_labelled_obj(&out).unwrap_err();
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(msg.contains("tets_flabel.txt"), "names the file: {msg}");
    (err, msg)
}

const GOOD: &str = "3\n7\n2 1\n1 0\n1 0\n1 0\n2 0\n2 0\n2 0\n";

#[test]
fn good_labels_with_trailing_blank_lines_load() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tets.obj");
    save_labelled_obj(&out, &double_tetrahedron()).unwrap();
    std::fs::write(label_path(&out), format!("{GOOD}\n\n")).unwrap();
    assert_eq!(load_labelled_obj(&out).unwrap(), double_tetrahedron());
}

#[test]
fn non_integer_label() {
    let (err, msg) = load_with_labels(&GOOD.replace("2 1\n", "2 x\n"));
    assert!(matches!(err, MeshIoError::Labels { line: 3, .. }), "{msg}");
    assert!(msg.contains("\"x\" is not a non-negative integer"), "{msg}");
    let (err, msg) = load_with_labels(&GOOD.replacen("3\n", "3.5\n", 1));
    assert!(matches!(err, MeshIoError::Labels { line: 1, .. }), "{msg}");
}

#[test]
fn wrong_number_of_fields() {
    let (err, msg) = load_with_labels(&GOOD.replace("2 1\n", "2 1 0\n"));
    assert!(matches!(err, MeshIoError::Labels { line: 3, .. }), "{msg}");
    assert!(msg.contains("expected 2 field(s)"), "{msg}");
}

#[test]
fn short_file() {
    let short: String = GOOD.lines().take(6).map(|l| format!("{l}\n")).collect();
    let (err, msg) = load_with_labels(&short);
    assert!(matches!(err, MeshIoError::Labels { line: 7, .. }), "{msg}");
    assert!(msg.contains("file ends after 4 of 7 face labels"), "{msg}");
    let (err, msg) = load_with_labels("");
    assert!(matches!(err, MeshIoError::Labels { line: 1, .. }), "{msg}");
}

#[test]
fn extra_lines() {
    let (err, msg) = load_with_labels(&format!("{GOOD}1 0\n"));
    assert!(matches!(err, MeshIoError::Labels { line: 10, .. }), "{msg}");
}

#[test]
fn face_count_mismatch() {
    let (err, msg) = load_with_labels(&GOOD.replacen("\n7\n", "\n8\n", 1));
    assert!(matches!(err, MeshIoError::Labels { line: 2, .. }), "{msg}");
    assert!(
        msg.contains("face count 8 disagrees with the 7 triangles"),
        "{msg}"
    );
}

#[test]
fn out_of_range_region() {
    let (err, msg) = load_with_labels(&GOOD.replace("2 1\n", "3 1\n"));
    assert!(matches!(err, MeshIoError::Labels { line: 3, .. }), "{msg}");
    assert!(msg.contains("region 3 is out of range"), "{msg}");
}

#[test]
fn same_region_on_both_sides() {
    let (err, msg) = load_with_labels(&GOOD.replace("2 1\n", "1 1\n"));
    assert!(matches!(err, MeshIoError::Labels { line: 3, .. }), "{msg}");
}

#[test]
fn relabelled_face_leaves_a_region_open() {
    // Face 1 (line 4) moves from region 1 to region 2: both are now open.
    let labels = GOOD.replacen("1 0\n", "2 0\n", 1);
    let (err, msg) = load_with_labels(&labels);
    match &err {
        MeshIoError::Foam {
            source: FoamError::NotClosed { region, .. },
            line: Some(_),
            ..
        } => assert_eq!(*region, 1, "{msg}"),
        other => panic!("expected an open region, got {other}"),
    }
    assert!(msg.contains("region 1 does not close"), "{msg}");
    println!("{msg}");
}

#[test]
fn relabelled_face_in_the_sample_is_caught() {
    let mut foam = load_labelled_obj(&sample()).unwrap();
    let face = foam.labels.iter().position(|&l| l == [3, 0]).unwrap();
    foam.labels[face] = [5, 0];
    let e = foam.validate().unwrap_err();
    assert!(matches!(e, FoamError::NotClosed { .. }), "{e}");
}

#[test]
fn inside_out_foam_has_negative_volumes() {
    let mut foam = double_tetrahedron();
    for t in &mut foam.soup.triangles {
        t.swap(1, 2);
    }
    let e = foam.validate().unwrap_err();
    assert!(matches!(e, FoamError::NonPositiveVolume { .. }), "{e}");
}

#[test]
fn missing_label_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tets.obj");
    save_labelled_obj(&out, &double_tetrahedron()).unwrap();
    std::fs::remove_file(label_path(&out)).unwrap();
    let err = load_labelled_obj(&out).unwrap_err();
    assert!(matches!(err, MeshIoError::LabelsMissing { .. }), "{err}");
    assert!(
        err.to_string().contains("tets_flabel.txt: no such file"),
        "{err}"
    );
    let (single, labelled) = load_foam(&out).unwrap();
    assert!(!labelled);
    assert_eq!(single.regions, 2);
    assert!(single.labels.iter().all(|&l| l == [1, 0]));
    // Not a single closed bubble (it has an inner wall), which validate() tells.
    assert!(single.validate().is_err());
}

#[test]
fn saving_refuses_bad_labels() {
    let mut foam = double_tetrahedron();
    foam.labels[0] = [2, 2];
    let dir = tempfile::tempdir().unwrap();
    let err = save_labelled_obj(&dir.path().join("bad.obj"), &foam).unwrap_err();
    assert!(matches!(err, MeshIoError::InvalidOutput { .. }), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
