//! The run driver on foams: HGF's six-bubble sample as a labelled [`RunInput`].

use super::*;
use crate::dynamics::Dt;
use crate::thickness::ThicknessParams;

fn sample_input() -> RunInput {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/foams/hgf/6bubbles.obj");
    let (soup, labels) = crate::io::load_labelled_obj(&path).unwrap().split();
    let n = soup.positions.len();
    RunInput {
        component: soup.vertex_components(),
        thickness_nm: (0..n).map(|i| 400.0 + (i % 17) as f64 * 10.0).collect(),
        ior: vec![1.33],
        soup,
        labels: Some(labels),
        ..RunInput::default()
    }
}

fn config() -> RunConfig {
    RunConfig {
        params: SimParams {
            dt: Dt::Fixed(2e-3),
            damping: 1.0,
            ..SimParams::default()
        },
        ..RunConfig::default()
    }
}

/// The film flow runs on the non-manifold soup: its edge lists take any number of
/// faces per edge, so liquid crosses Plateau borders, and the films' ∫h dA plus the
/// borders' liquid stays what it was (there is no rim to give liquid to).
#[test]
fn a_foam_runs_with_its_film_flow_and_reports_every_bubble() {
    let mut cfg = config();
    cfg.film = Some(ThicknessParams {
        gravity: Some([0.0, -9.8, 0.0]),
        drainage: 0.05,
        max_steps_per_update: 1,
        ..ThicknessParams::default()
    });
    // Remeshing every 5 steps, with the foam remesher: the liquid is carried across.
    // The sample keeps a few sub-degree triangles by its corners (they need part 2's
    // T1), so the step must adapt to them.
    cfg.remesh.every = 5;
    cfg.params.dt = Dt::Auto;
    let scale = cfg.film.as_ref().unwrap().nm_to_units();
    let mut run = SimRun::new(sample_input(), cfg).unwrap();
    let liquid = run.thickness_stats().unwrap().liquid_volume;
    // Films plus borders (units³): the borders may take film liquid.
    let total = liquid * scale + run.border_liquid().unwrap().total();
    let h0 = run.thickness_nm.clone();
    for _ in 0..30 {
        let rec = run.step().unwrap();
        assert!(rec.report.volume_error < 1e-9);
        assert_eq!(rec.regions.len(), 6);
        // The step holds every volume to 1e-9, and so does the projection after a
        // remesh.
        for g in &rec.regions {
            assert!((g.volume / g.target - 1.0).abs() < 1e-9, "{g:?}");
            assert!(g.pressure > 0.0, "{g:?}");
        }
        // One component: its bubble stat sums the regions.
        assert_eq!(rec.bubbles.len(), 1);
        let total: f64 = rec.regions.iter().map(|g| g.volume).sum();
        assert!((rec.bubbles[0].volume / total - 1.0).abs() < 1e-12);
        let json = rec.to_json();
        assert_eq!(json["regions"].as_array().unwrap().len(), 6);
        assert!(json["regions"][0]["pressure"].as_f64().unwrap() > 0.0);
    }
    let after = run.thickness_stats().unwrap();
    println!(
        "6bubbles film flow, 30 steps: liquid {liquid:.9e} -> {:.9e}, h {:.1}..{:.1} nm",
        after.liquid_volume, after.min_nm, after.max_nm
    );
    let after_total = after.liquid_volume * scale + run.border_liquid().unwrap().total();
    assert!((after_total / total - 1.0).abs() < 1e-9);
    assert!(run.thickness_nm.iter().all(|h| h.is_finite() && *h >= 0.0));
    assert_ne!(run.thickness_nm, h0, "the film flowed");
    assert_eq!(
        run.face_labels().unwrap().labels.len(),
        run.triangles().len()
    );
}

#[test]
fn single_bubble_stats_have_no_regions() {
    let soup = crate::shapes::icosphere(2);
    let n = soup.positions.len();
    let input = RunInput {
        component: vec![0; n],
        thickness_nm: vec![500.0; n],
        ior: vec![1.33],
        soup,
        ..RunInput::default()
    };
    let mut run = SimRun::new(input, config()).unwrap();
    let rec = run.step().unwrap();
    assert!(rec.regions.is_empty() && run.face_labels().is_none());
    assert!(rec.to_json().get("regions").is_none());
    assert!(rec.borders.is_none() && run.border_tubes().is_empty());
    assert!(rec.to_json().get("border_liquid").is_none());
}

#[test]
fn a_plain_remesh_of_a_foam_is_refused() {
    let mut run = SimRun::new(sample_input(), config()).unwrap();
    let sim = run.sim.as_mut().unwrap();
    assert!(matches!(
        remesh_simulation(sim, &crate::remesh::RemeshParams::default(), None),
        Err(RunError::FoamRemesh)
    ));
}

#[test]
fn a_foam_exports_its_labels_beside_the_obj() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = SimRun::new(sample_input(), config()).unwrap();
    run.step().unwrap();
    assert!(run.export(dir.path(), "obj").unwrap());
    let obj = dir.path().join("frame_00001.obj");
    let back = crate::io::load_labelled_obj(&obj).unwrap();
    assert_eq!(&back.labels, &run.face_labels().unwrap().labels);
    assert_eq!(back.soup.positions.len(), run.positions().len());
}

/// `advance` skips only the measuring: a foam run (film flow and remeshing on)
/// advanced without stats lines is bit for bit the run stepped with them, and its
/// one stats line at the end is the line the stepped run wrote for that step
/// (timings aside).
#[test]
fn advancing_without_stats_is_stepping_with_them() {
    let make = || {
        let mut cfg = config();
        cfg.film = Some(ThicknessParams {
            drainage: 0.05,
            ..ThicknessParams::default()
        });
        cfg.remesh.every = 4;
        cfg.params.dt = Dt::Auto;
        SimRun::new(sample_input(), cfg).unwrap()
    };
    let (mut stepped, mut advanced) = (make(), make());
    for _ in 0..9 {
        stepped.step().unwrap();
        advanced.advance().unwrap();
    }
    assert_eq!(stepped.positions(), advanced.positions());
    assert_eq!(stepped.triangles(), advanced.triangles());
    assert_eq!(stepped.thickness_nm, advanced.thickness_nm);
    let outcome = stepped.advance().unwrap();
    let mut a = stepped.record(outcome).to_json();
    let outcome = advanced.advance().unwrap();
    let mut b = advanced.record(outcome).to_json();
    for json in [&mut a, &mut b] {
        for key in ["step_ms", "remesh_ms", "thickness_ms"] {
            json[key] = 0.0.into();
        }
    }
    assert!(a.get("border_vertex_angle_max_dev_deg").is_some());
    assert_eq!(a, b);
}
