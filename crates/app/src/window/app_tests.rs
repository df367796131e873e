//! The whole window app headless (egui_kittest, no GPU): the `b` key pops a bubble
//! through the simulation worker, the one under the cursor or else the one nearest the
//! camera.

use super::app::BubbleApp;
use super::Options;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::time::{Duration, Instant};

/// Bubble 0 (radius 1) at x = −1.2; bubble 1 (radius 0.6) at x = +1.2, nearer the camera.
const SCENE: &str = "[simulation]\nremesh_every = 0\n\
    [[bubble]]\nmesh = \"icosphere:2\"\ntranslate = [-1.2, 0, 0]\n\
    [[bubble]]\nmesh = \"icosphere:2\"\nscale = 0.6\ntranslate = [1.2, 0, 1.0]\n\
    [camera]\nposition = [0, 0, 5]\n[environment]\nsource = \"uniform:0.5,0.5,0.5\"\n";

fn harness(dir: &tempfile::TempDir) -> Harness<'static, BubbleApp> {
    let path = dir.path().join("two.toml");
    std::fs::write(&path, SCENE).unwrap();
    let opts = Options {
        scene: Some(path.display().to_string()),
        ..Options::default()
    };
    let app = BubbleApp::new(
        &eframe::CreationContext::_new_kittest(egui::Context::default()),
        &opts,
    );
    let mut h = Harness::builder()
        .with_size(egui::vec2(1000.0, 700.0))
        .build_ui_state(
            |ui, app: &mut BubbleApp| {
                let mut frame = eframe::Frame::_new_kittest();
                eframe::App::ui(app, ui, &mut frame);
            },
            app,
        );
    until(&mut h, |app| app.bubble_ids() == [0, 1]);
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
    h
}

/// Steps the UI until the worker's snapshots make `pred` true.
fn until(h: &mut Harness<'static, BubbleApp>, pred: impl Fn(&BubbleApp) -> bool) {
    let start = Instant::now();
    while !pred(h.state()) {
        assert!(start.elapsed() < Duration::from_secs(30), "timed out");
        std::thread::sleep(Duration::from_millis(5));
        h.step();
    }
}

#[test]
fn b_pops_the_bubble_nearest_the_camera() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(&dir);
    h.remove_cursor();
    h.key_press(egui::Key::B);
    until(&mut h, |app| app.bubble_ids().len() == 1);
    assert_eq!(h.state().bubble_ids(), [0]);
    assert_eq!(h.state().stats().bubbles, 1);
    assert_eq!(h.state().stats().bursts, 1);
    // The live mesh is bubble 0 alone: 162 vertices of icosphere:2.
    assert_eq!(h.state().stats().vertices, 162);
}

#[test]
fn b_pops_the_bubble_under_the_cursor() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(&dir);
    let (rect, camera) = h
        .state()
        .viewport_and_camera()
        .expect("the viewport was laid out");
    // Bubble 0's centre on screen, by the preview's projection.
    let (pv, _) = bubble_render::preview::view_matrices(&camera, rect.width() / rect.height());
    let ndc = pv.project_point3(glam::Vec3::new(-1.2, 0.0, 0.0));
    let pos = rect.min
        + egui::vec2(
            (ndc.x + 1.0) / 2.0 * rect.width(),
            (1.0 - ndc.y) / 2.0 * rect.height(),
        );
    h.hover_at(pos);
    h.step();
    h.key_press(egui::Key::B);
    until(&mut h, |app| app.bubble_ids().len() == 1);
    assert_eq!(h.state().bubble_ids(), [1]);
    // Then the panel button takes the last one, and the window shows the empty scene.
    h.get_by_label("Pop bubble (b)").click();
    until(&mut h, |app| app.bubble_ids().is_empty());
    assert_eq!(h.state().stats().vertices, 0);
    assert!(h.state().error().is_none(), "{:?}", h.state().error());
}

/// The side panel keeps its width frame after frame: a row asking for a little more than
/// the panel had once widened it every frame until the viewport was 13 pixels wide.
#[test]
fn the_viewport_keeps_its_width_over_many_frames() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(&dir);
    let width = |h: &Harness<'static, BubbleApp>| {
        h.state()
            .viewport_and_camera()
            .expect("the viewport was laid out")
            .0
            .width()
    };
    let first = width(&h);
    for _ in 0..300 {
        h.step();
    }
    let last = width(&h);
    assert!(first >= 1000.0 - 470.0, "viewport only {first} wide");
    assert_eq!(first, last, "the viewport shrank from {first} to {last}");
}
