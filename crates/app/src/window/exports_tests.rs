//! The window's mesh export (`exports::write_mesh`) against `bubble simulate
//! --export-format glb` (`SimRun::export_to`, what the CLI calls per frame): the same
//! two bubbles of film index 1.33 and 1.45, read back with the gltf crate, carry each
//! its own index in both files (not the first bubble's for all); and a double bubble
//! comes out of both as the same labelled foam.

use super::exports::write_mesh;
use super::scene_state::SceneMirror;
use super::worker::{Recipe, SimWorker};
use bubble_scene::scene::{parse_scene_text, Scene};
use bubble_scene::scene_run::{build_run, run_config};
use std::path::Path;
use std::time::{Duration, Instant};

const TWO: &str = "[simulation]\nremesh_every = 0\ndt = 0.002\n\
    [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\nior = 1.33\n\
    [[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [1.5, 0, 0]\nior = 1.45\n";

/// The `_FILM_IOR` values of the vertices left (x < 0) and right of the origin, and
/// the `_THICKNESS` count, over every primitive of a glb, read with the gltf crate.
fn film_ior_by_side(path: &Path) -> (Vec<f32>, Vec<f32>, usize) {
    let (doc, buffers, _) = gltf::import(path).unwrap();
    let (mut left, mut right, mut thickness) = (Vec::new(), Vec::new(), 0);
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let field = |name: &str| {
                let (_, acc) = prim
                    .attributes()
                    .find(|(s, _)| s.to_string() == name)
                    .unwrap_or_else(|| panic!("{}: no {name}", path.display()));
                gltf::accessor::Iter::<f32>::new(acc, |b| Some(&buffers[b.index()]))
                    .unwrap()
                    .collect::<Vec<f32>>()
            };
            let ior = field("_FILM_IOR");
            thickness += field("_THICKNESS").len();
            assert_eq!(ior.len(), positions.len());
            for (p, n) in positions.iter().zip(ior) {
                if p[0] < 0.0 {
                    left.push(n);
                } else {
                    right.push(n);
                }
            }
        }
    }
    (left, right, thickness)
}

fn scene_of(text: &str, name: &str) -> Scene {
    Scene {
        file: parse_scene_text(text, name).unwrap(),
        base_dir: ".".into(),
        name: name.into(),
    }
}

/// The scene's first frame as the CLI exports it (`cli.glb`) and as the window's
/// "Mesh .glb" does from the simulation thread's first snapshot with a topology
/// (`window.glb`), with the window's mirror for further exports.
fn export_both(scene: Scene, dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, SceneMirror) {
    let mut run = build_run(&scene).unwrap();
    run.step().unwrap();
    let cli = dir.join("cli.glb");
    assert!(run.export_to(&cli).unwrap());

    let bubbles = bubble_scene::world::load_bubbles(&scene).unwrap();
    let mut window = SceneMirror::new(scene.clone());
    window.set_bubble_ior(&bubbles.ior);
    let params = run_config(&scene).unwrap().params;
    let w = SimWorker::spawn(Recipe { scene, bubbles }, params, || {}).unwrap();
    let start = Instant::now();
    loop {
        if let Some(s) = w.latest() {
            let topology = s.triangles.is_some();
            window.absorb(s, 500.0);
            if topology {
                break;
            }
        }
        assert!(start.elapsed() < Duration::from_secs(30), "no snapshot");
        std::thread::sleep(Duration::from_millis(5));
    }
    let win = dir.join("window.glb");
    write_mesh(&win, &window).unwrap();
    (cli, win, window)
}

#[test]
fn the_window_exports_a_foam_with_its_region_labels_as_bubble_simulate_does() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_of(
        "[simulation]\nremesh_every = 0\ndt = 0.002\n[[cluster]]\nmesh = \"double:1,1\"\n",
        "double.toml",
    );
    let (cli, win, _) = export_both(scene, dir.path());
    let read = |p: &Path| {
        bubble_sim::io::load_labelled_gltf(p)
            .unwrap()
            .unwrap_or_else(|| panic!("{}: no region labels", p.display()))
    };
    let (a, b) = (read(&cli), read(&win));
    assert_eq!(a.regions, 3);
    assert_eq!(b.labels, a.labels);
    assert_eq!(b.soup.triangles.len(), a.soup.triangles.len());
    // The shared wall is there.
    assert!(b.labels.iter().any(|&l| l == [1, 2] || l == [2, 1]));
}

#[test]
fn the_window_exports_each_bubbles_film_index_as_bubble_simulate_does() {
    let dir = tempfile::tempdir().unwrap();
    let (cli, win, mut window) = export_both(scene_of(TWO, "two.toml"), dir.path());

    for path in [&cli, &win] {
        let (left, right, thickness) = film_ior_by_side(path);
        // icosphere:2 and icosphere:1: 162 and 42 vertices.
        assert_eq!((left.len(), right.len()), (162, 42), "{}", path.display());
        assert_eq!(thickness, left.len() + right.len());
        assert!(left.iter().all(|&n| n == 1.33_f32), "{}", path.display());
        assert!(right.iter().all(|&n| n == 1.45_f32), "{}", path.display());
    }

    // Moved, the panel's index is every film's, in the export as on screen.
    window.override_ior(1.5);
    write_mesh(&win, &window).unwrap();
    let (left, right, _) = film_ior_by_side(&win);
    assert!(left.iter().chain(&right).all(|&n| n == 1.5_f32));
}
