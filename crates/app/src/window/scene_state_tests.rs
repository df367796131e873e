//! The window's mirror of the simulation (`scene_state`): what a snapshot keeps and
//! replaces, the film sent back to the worker, each bubble's film index and table as
//! `bubble render` gives them, and which paths open as environments.

use super::pick::NO_BUBBLE;
use super::scene_state::{is_environment, SceneMirror};
use super::worker::{Command, Recipe, SimWorker, Snapshot};
use bubble_render::film::FilmLuts;
use bubble_render::sim_geometry::bubble_meshes;
use bubble_render::tracer::BubbleMesh;
use bubble_scene::scene::{parse_scene_text, Scene};
use bubble_scene::scene_run::{build_run, run_config};
use bubble_sim::run::{BurstReason, SimRun};
use glam::Vec3;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn snapshot(positions: Vec<Vec3>) -> Snapshot {
    Snapshot {
        positions,
        triangles: None,
        thickness_nm: None,
        component: None,
        films: None,
        labels: None,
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

/// Takes the worker's snapshots into `m`, as the window does each frame, until one
/// satisfies `done`.
fn absorb_until(w: &SimWorker, m: &mut SceneMirror, mut done: impl FnMut(&Snapshot) -> bool) {
    let start = Instant::now();
    loop {
        if let Some(s) = w.latest() {
            let stop = done(&s);
            m.absorb(s, 500.0);
            if stop {
                return;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "worker timed out"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The table each mesh's film is shaded with: the one built for its index.
fn film_index(tables: &FilmLuts, meshes: &[BubbleMesh]) -> Vec<usize> {
    let iors = tables.film_iors();
    meshes
        .iter()
        .map(|m| {
            iors.iter()
                .position(|&n| n == m.ior)
                .unwrap_or_else(|| panic!("no table for film index {}", m.ior))
        })
        .collect()
}

/// The meshes the window traces are `bubble render`'s for the same run state: the
/// same vertices, triangles, film and film index, mesh by mesh.
fn assert_same_meshes(window: &SceneMirror, render: &SimRun) {
    let got = window.geometry().bubbles;
    let want = bubble_meshes(render);
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g.ior, w.ior, "mesh {i}");
        assert_eq!(g.positions, w.positions, "mesh {i}");
        assert_eq!(g.triangles, w.triangles, "mesh {i}");
        assert_eq!(g.thickness_nm, w.thickness_nm, "mesh {i}");
    }
}

/// Two bubbles of film index 1.33 and 1.45, as the window's simulation thread sends
/// them and as `bubble render` builds them from the same scene: the same colour tables
/// (one per index, texel for texel) and the same meshes, each shaded with the table of
/// its own index, not the first bubble's; also once the first bubble popped (its
/// opening hole keeps 1.33 after the live 1.45). Moved, the panel's index is every
/// film's; a scene loaded again gives each bubble its own back.
#[test]
fn each_bubble_is_traced_with_its_own_film_table_as_bubble_render_does() {
    const TWO: &str = "[simulation]\nremesh_every = 0\ndt = 0.002\n\
        [bursting]\nhole_duration = 10\n\
        [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.5, 0, 0]\nior = 1.33\n\
        [[bubble]]\nmesh = \"icosphere:1\"\ntranslate = [1.5, 0, 0]\nior = 1.45\n";
    let scene = Scene {
        file: parse_scene_text(TWO, "two.toml").unwrap(),
        base_dir: ".".into(),
        name: "two.toml".into(),
    };
    // What `bubble render` traces (cmd/render.rs through FrameRenderer::open/render).
    let mut render = build_run(&scene).unwrap();
    let render_tables = FilmLuts::build(render.bubble_ior(), 1.0).unwrap();
    assert_eq!(render_tables.film_iors(), [1.33, 1.45]);
    // What the window traces: its mirror of the worker's snapshots.
    let bubbles = bubble_scene::world::load_bubbles(&scene).unwrap();
    let mut window = SceneMirror::new(scene.clone());
    window.set_bubble_ior(&bubbles.ior);
    let params = run_config(&scene).unwrap().params;
    let w = SimWorker::spawn(Recipe { scene, bubbles }, params, || {}).unwrap();
    absorb_until(&w, &mut window, |s| s.triangles.is_some());
    let tables = FilmLuts::build(&window.film_iors(), 1.0).unwrap();
    assert_eq!(tables.film_iors(), render_tables.film_iors());
    for (a, b) in tables.luts().iter().zip(render_tables.luts()) {
        assert_eq!(a.dims(), b.dims());
        assert!(a.reflect_texels() == b.reflect_texels());
        assert!(a.transmit_texels() == b.transmit_texels());
    }
    assert_same_meshes(&window, &render);
    assert_eq!(film_index(&tables, &window.geometry().bubbles), [0, 1]);

    w.send(Command::Pop {
        bubble: 0,
        ray: None,
        inner: false,
    });
    absorb_until(&w, &mut window, |s| !s.events.is_empty());
    render.pop(0, BurstReason::User).unwrap().unwrap();
    assert_same_meshes(&window, &render);
    assert_eq!(
        film_index(&tables, &window.geometry().bubbles),
        [1, 0],
        "the live 1.45 bubble, then the 1.33 one's opening hole"
    );

    window.override_ior(1.5);
    assert_eq!(window.film_iors(), [1.5]);
    assert!(window.geometry().bubbles.iter().all(|b| b.ior == 1.5));
    window.set_bubble_ior(&[1.33, 1.45]);
    assert_eq!(window.film_iors(), [1.33, 1.45]);
    assert_same_meshes(&window, &render);
}

/// The colour tables are built once per set of film indices and that one set is what
/// both the raster preview and the path tracer are handed; a new set only when the
/// indices change (the panel moved, a scene loaded).
#[test]
fn the_film_tables_are_built_once_per_set_of_indices() {
    let mut m = SceneMirror::new(Scene::from_mesh("icosphere:1"));
    m.set_bubble_ior(&[1.33, 1.45]);
    let first = m.film_luts().unwrap();
    assert_eq!(first.film_iors(), [1.33, 1.45]);
    assert!(
        Arc::ptr_eq(&first, &m.film_luts().unwrap()),
        "built again for the same indices"
    );
    m.override_ior(1.5);
    let moved = m.film_luts().unwrap();
    assert_eq!(moved.film_iors(), [1.5]);
    m.set_bubble_ior(&[1.33, 1.45]);
    let again = m.film_luts().unwrap();
    assert!(!Arc::ptr_eq(&moved, &again));
    assert_eq!(again.film_iors(), [1.33, 1.45]);
}
