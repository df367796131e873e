//! The window's mirror of the simulation (`scene_state`): what a snapshot keeps and
//! replaces, the film sent back to the worker, and which paths open as environments.

use super::pick::NO_BUBBLE;
use super::scene_state::{is_environment, SceneMirror};
use super::worker::Snapshot;
use bubble_scene::scene::Scene;
use glam::Vec3;
use std::sync::Arc;

fn snapshot(positions: Vec<Vec3>) -> Snapshot {
    Snapshot {
        positions,
        triangles: None,
        thickness_nm: None,
        component: None,
        bubble_ids: vec![0],
        events: Vec::new(),
        step: 1,
        time: 0.0,
        playing: true,
        report: None,
        remesh_ms: None,
        error: None,
        wires: None,
    }
}

#[test]
fn a_snapshot_without_topology_keeps_the_triangles_and_refills_a_stale_film() {
    let mut m = SceneMirror::new(Scene::from_mesh("icosphere:1"));
    let mut first = snapshot(vec![Vec3::ZERO; 3]);
    first.triangles = Some(Arc::new(vec![[0, 1, 2]]));
    first.component = Some(Arc::new(vec![0, 0, 0]));
    first.thickness_nm = Some(vec![400.0; 3]);
    let c = m.absorb(first, 500.0);
    assert!(c.topology && c.new_thickness && !c.wires);
    assert_eq!(m.thickness, [400.0; 3]);
    // Positions only: the triangles and the film stay.
    let c = m.absorb(snapshot(vec![Vec3::ONE; 3]), 500.0);
    assert!(!c.topology && !c.new_thickness);
    assert_eq!(*m.triangles, [[0, 1, 2]]);
    assert_eq!(m.thickness, [400.0; 3]);
    // A vertex count the film no longer fits: the panel's thickness everywhere.
    m.absorb(snapshot(vec![Vec3::ONE; 4]), 500.0);
    assert_eq!(m.thickness, [500.0; 4]);
}

#[test]
fn only_simulated_vertices_send_their_film_back() {
    let mut m = SceneMirror::new(Scene::from_mesh("icosphere:1"));
    let mut s = snapshot(vec![Vec3::ZERO; 4]);
    s.component = Some(Arc::new(vec![0, 0, NO_BUBBLE, NO_BUBBLE]));
    s.thickness_nm = Some(vec![100.0, 200.0, 300.0, 400.0]);
    m.absorb(s, 500.0);
    assert_eq!(m.simulated_thickness(), [100.0, 200.0]);
}

#[test]
fn environments_are_told_from_scenes_and_meshes_by_name() {
    for env in [
        "studio.HDR",
        "a/b.exr",
        "skybox:dir",
        "uniform:0.5,0.5,0.5",
        "sky",
    ] {
        assert!(is_environment(env), "{env}");
    }
    for other in ["scene.toml", "bunny.obj", "icosphere:3", "film.glb"] {
        assert!(!is_environment(other), "{other}");
    }
}
