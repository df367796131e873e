//! Headless UI tests of the panel with egui_kittest: clicks and edits become the right
//! actions and settings, without a window or a GPU.

use super::panel::{panel, reflectance_spectrum, Action, PanelState, Stats};
use super::settings::Settings;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

struct State {
    settings: Settings,
    stats: Stats,
    panel: PanelState,
    actions: Vec<Action>,
}

fn harness(stats: Stats) -> Harness<'static, State> {
    let state = State {
        settings: Settings::default(),
        stats,
        panel: PanelState::default(),
        actions: Vec::new(),
    };
    Harness::builder()
        .with_size(egui::vec2(420.0, 1400.0))
        .build_ui_state(
            |ui, st: &mut State| {
                let a = panel(ui, &mut st.settings, &st.stats, &mut st.panel);
                st.actions.extend(a);
            },
            state,
        )
}

#[test]
fn play_button_asks_to_play_and_reads_pause_while_playing() {
    let mut h = harness(Stats::default());
    h.get_by_label("Play").click();
    h.run();
    assert!(
        h.state().actions.contains(&Action::Play(true)),
        "{:?}",
        h.state().actions
    );

    let mut h = harness(Stats {
        playing: true,
        ..Stats::default()
    });
    h.get_by_label("Pause").click();
    h.run();
    assert!(h.state().actions.contains(&Action::Play(false)));
    assert!(h.query_by_label("Play").is_none());
}

#[test]
fn step_and_reset_buttons() {
    let mut h = harness(Stats::default());
    h.get_by_label("Step 10").click();
    h.run();
    h.get_by_label("Reset").click();
    h.run();
    let a = &h.state().actions;
    assert!(
        a.contains(&Action::StepN) && a.contains(&Action::Reset),
        "{a:?}"
    );
}

#[test]
fn pop_button_asks_to_pop_and_is_disabled_without_bubbles() {
    let mut h = harness(Stats {
        bubbles: 2,
        ..Stats::default()
    });
    h.get_by_label("2 bubbles left, 0 popped");
    h.get_by_label("Pop bubble (b)").click();
    h.run();
    assert_eq!(h.state().actions, [Action::PopBubble]);

    let mut h = harness(Stats {
        bubbles: 0,
        bursts: 2,
        ..Stats::default()
    });
    h.get_by_label("Pop bubble (b)").click();
    h.run();
    assert!(h.state().actions.is_empty(), "{:?}", h.state().actions);
}

#[test]
fn toggles_edit_the_settings_and_simulation_edits_are_reported() {
    let mut h = harness(Stats::default());
    h.get_by_label("wireframe (m)").click();
    h.run();
    assert!(h.state().settings.wireframe);
    h.get_by_label("path tracing (p)").click();
    h.run();
    assert!(h.state().settings.path_tracing);
    assert!(h.state().actions.contains(&Action::Render));
    // Unticking auto dt changes the simulation parameters.
    h.get_by_label("auto dt").click();
    h.run();
    assert!(!h.state().settings.dt_auto);
    assert!(h.state().actions.contains(&Action::SimParams));
}

#[test]
fn export_buttons_and_open_field() {
    let mut h = harness(Stats::default());
    for (label, want) in [
        ("Frame PNG", Action::ExportFrame { exr: false }),
        ("Frame EXR", Action::ExportFrame { exr: true }),
        ("Mesh .glb", Action::ExportMesh { glb: true }),
        ("Mesh .obj", Action::ExportMesh { glb: false }),
        ("Render sequence", Action::RenderSequence),
    ] {
        h.get_by_label(label).click();
        h.run();
        assert!(h.state().actions.contains(&want), "{label}");
    }
    // Open with an empty path does nothing; with a path it asks to open it.
    h.get_by_label("Open").click();
    h.run();
    assert!(!h
        .state()
        .actions
        .iter()
        .any(|a| matches!(a, Action::Open(_))));
    h.state_mut().panel.open_path = "icosphere:2".into();
    h.run();
    h.get_by_label("Open").click();
    h.run();
    assert!(h
        .state()
        .actions
        .contains(&Action::Open("icosphere:2".into())));
    h.get_by_label("Browse…").click();
    h.run();
    assert!(h.state().actions.contains(&Action::Browse));
}

#[test]
fn progress_bar_replaces_the_sequence_button_while_rendering() {
    let mut h = harness(Stats {
        sequence_progress: Some(0.25),
        ..Stats::default()
    });
    assert!(h.query_by_label("Render sequence").is_none());
    h.get_by_label("Cancel").click();
    h.run();
    assert!(h.state().actions.contains(&Action::CancelSequence));
}

#[test]
fn spectrum_is_the_film_reflectance() {
    // A quarter-wave film (n d = λ/4 at 550 nm) reflects most near 550 nm; the
    // single-interface value at normal incidence bounds it: 4 r² / (1 + r²)² with
    // r = (n − 1)/(n + 1).
    let n = 1.33;
    let d = 550.0 / (4.0 * n);
    let spec = reflectance_spectrum(n, d);
    assert_eq!(spec.len(), 81);
    let (peak_l, peak_r) = spec
        .iter()
        .copied()
        .fold((0.0, 0.0), |b, p| if p.1 > b.1 { p } else { b });
    assert!((peak_l - 550.0f64).abs() <= 10.0, "peak at {peak_l}");
    let r = (n - 1.0) / (n + 1.0);
    let max = 4.0 * r * r / (1.0 + r * r).powi(2);
    assert!((peak_r - max).abs() < 2e-3, "{peak_r} vs {max}");
}
