//! Bursting in foams (issue 15): outer walls bursting to the air, inner walls
//! bursting so two cells coalesce, by hand, on schedule and by the rupture threshold.
//! The check: each bursting case keeps the untouched regions' volumes
//! exactly (targets bit for bit, measured volumes within 1e-6 after the steps).

mod common;

use bubble_sim::dynamics::{Dt, SimParams};
use bubble_sim::foam::burst::burst_outer;
use bubble_sim::foam::intersect::find_intersections;
use bubble_sim::foam::shapes::parse_foam_builtin;
use bubble_sim::foam::LabelledSoup;
use bubble_sim::run::{
    BurstReason, BurstTrigger, BurstingConfig, RemeshConfig, RunConfig, ScheduledBurst,
    ScheduledWallBurst, SimRun, TopologyKind,
};
use bubble_sim::thickness::ThicknessParams;
use common::{fit_sphere, foam_input, wall_areas};
use glam::DVec3;

fn builtin(name: &str) -> LabelledSoup {
    parse_foam_builtin(name).unwrap().unwrap()
}

fn hgf_sample() -> LabelledSoup {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/foams/hgf/6bubbles.obj");
    bubble_sim::io::load_labelled_obj(&path).unwrap()
}

fn config(damping: f64) -> RunConfig {
    RunConfig {
        params: SimParams {
            damping,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: 0,
            ..RemeshConfig::default()
        },
        ..RunConfig::default()
    }
}

fn run(foam: LabelledSoup, config: RunConfig) -> SimRun {
    SimRun::new(foam_input(foam, 500.0), config).unwrap()
}

fn slow_tests() -> bool {
    let on = std::env::var("BUBBLE_SLOW_TESTS").is_ok_and(|v| v == "1");
    if !on {
        eprintln!("skipped: set BUBBLE_SLOW_TESTS=1 to run the slow foam checks");
    }
    on
}

/// Checks every region other than `touched` kept its target bit for bit and its
/// volume within 1e-6 (relative), and the foam is valid (with no intersection when
/// `no_intersection`).
fn check_untouched(run: &SimRun, targets0: &[f64], touched: &[u32], no_intersection: bool) {
    let sim = run.simulation().unwrap();
    let foam = sim.to_labelled_soup().unwrap();
    foam.validate().unwrap();
    if no_intersection {
        assert!(find_intersections(sim.positions(), sim.triangles()).is_empty());
    }
    let mut checked = 0;
    for r in 1..targets0.len() as u32 {
        if touched.contains(&r) || targets0[r as usize] == 0.0 {
            continue;
        }
        let t = sim.region_targets()[r as usize];
        assert_eq!(t.to_bits(), targets0[r as usize].to_bits(), "region {r}");
        let v = sim.region_volumes()[r as usize];
        assert!((v - t).abs() < 1e-6 * t, "region {r}: {v} vs {t}");
        checked += 1;
    }
    assert!(checked > 0);
}

/// triple:1, bubble 0 (region 1) pops: its outer films go, its walls with 2 and 3
/// become their outer walls and bulge out (they were flat; now only region 2's
/// pressure pushes on them), and 2 and 3 keep their volumes.
#[test]
fn triple_outer_burst_keeps_the_neighbours_and_the_wall_springs_back() {
    let foam = builtin("triple:1");
    // The run's surgery is this one: it tells where the old wall's vertices went.
    let mut t0 = foam.region_volumes();
    t0[0] = 0.0;
    let burst = burst_outer(&foam, 1, &t0).unwrap();
    let wall_vertices: Vec<u32> = {
        let mut on_wall = vec![false; foam.soup.positions.len()];
        let mut elsewhere = vec![false; foam.soup.positions.len()];
        for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
            let mark = if l.contains(&1) && l.contains(&2) {
                &mut on_wall
            } else {
                &mut elsewhere
            };
            for &v in t {
                mark[v as usize] = true;
            }
        }
        // The wall's inner vertices, in the numbering after the burst.
        (0..on_wall.len() as u32)
            .filter(|&v| on_wall[v as usize] && !elsewhere[v as usize])
            .map(|v| burst.vertices.new_id(v).unwrap())
            .collect()
    };
    assert!(wall_vertices.len() > 10);
    let centre2 = {
        let (p, _) = wall_areas(&foam, 2, 0);
        p.iter().copied().sum::<DVec3>() / p.len() as f64
    };
    let mut run = run(foam, config(1.0));
    let targets0 = run.simulation().unwrap().region_targets().to_vec();
    assert!(run.pop(0, BurstReason::User).unwrap().is_none());
    let events = run.take_topology_events();
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].kind, TopologyKind::Burst);
    assert_eq!(events[0].regions, [1]);
    assert_eq!(events[0].faces_removed, burst.wall_faces);
    assert!(events[0].liquid_removed > 0.0);
    assert_eq!(run.positions(), &burst.foam.soup.positions[..]);
    let distance = |run: &SimRun| {
        let p = run.positions();
        wall_vertices
            .iter()
            .map(|&v| (p[v as usize] - centre2).length())
            .sum::<f64>()
            / wall_vertices.len() as f64
    };
    let d0 = distance(&run);
    for _ in 0..50 {
        run.step().unwrap();
    }
    let d1 = distance(&run);
    eprintln!("old wall [1, 2]: mean distance from region 2's centre {d0:.5} -> {d1:.5}");
    assert!(d1 > d0 + 1e-3, "the old wall moved from {d0} to {d1}");
    check_untouched(&run, &targets0, &[1], true);
    assert!(!run.simulation().unwrap().is_closed_region(1));
}

/// double:1,1, the wall [1, 2] bursts: one region with the summed volume, in the
/// stats line as a coalesce of [1, 2].
#[test]
fn double_inner_burst_coalesces_with_the_summed_volume() {
    let mut run = run(builtin("double:1,1"), config(1.0));
    let t = run.simulation().unwrap().region_targets().to_vec();
    let e = run.pop_wall(1, 2, BurstReason::User).unwrap().unwrap();
    assert_eq!(
        (e.kind, &e.regions[..]),
        (TopologyKind::Coalesce, &[1, 2][..])
    );
    let sim = run.simulation().unwrap();
    assert_eq!(sim.region_targets()[1], t[1] + t[2]);
    assert!(!sim.is_closed_region(2));
    // Gone now: nothing to burst.
    assert!(run.pop_wall(1, 2, BurstReason::User).unwrap().is_none());
    let rec = run.step().unwrap();
    let json = rec.to_json();
    let ev = &json["events"][0];
    assert_eq!(ev["event"], "coalesce");
    assert_eq!(ev["reason"], "user");
    assert_eq!(ev["regions"], serde_json::json!([1, 2]));
    assert_eq!(rec.regions.len(), 1);
    assert!((rec.regions[0].volume / (t[1] + t[2]) - 1.0).abs() < 1e-6);
    // Bad walls are errors, naming the wall.
    let err = run
        .pop_wall(1, 1, BurstReason::User)
        .unwrap_err()
        .to_string();
    assert!(err.contains("wall = [1, 1]"), "{err}");
    let err = run
        .pop_wall(1, 7, BurstReason::User)
        .unwrap_err()
        .to_string();
    assert!(err.contains("region 7 does not exist"), "{err}");
}

/// ...and relaxes to the sphere of that volume: radius (3V/4π)^(1/3) within 1%.
#[test]
fn double_inner_burst_relaxes_to_a_sphere() {
    if !slow_tests() {
        return;
    }
    let mut cfg = config(2.0);
    cfg.remesh.every = 10;
    let mut run = run(builtin("double:1,1"), cfg);
    run.pop_wall(1, 2, BurstReason::User).unwrap().unwrap();
    let v = run.simulation().unwrap().region_targets()[1];
    let r = (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt();
    for _ in 0..1500 {
        run.step().unwrap();
    }
    let foam = run.simulation().unwrap().to_labelled_soup().unwrap();
    let (_, fitted, rms) = fit_sphere(&wall_areas(&foam, 1, 0));
    eprintln!("coalesced sphere: R = {fitted:.5} vs {r:.5}, rms {rms:.2e}");
    assert!((fitted / r - 1.0).abs() < 0.01, "R = {fitted} vs {r}");
    assert!(rms < 0.01 * r);
}

/// HGF's six bubbles: an outer burst of one bubble, then an inner burst of one wall;
/// every untouched region keeps its target bit for bit and its volume within 1e-6
/// after 20 steps each.
#[test]
fn hgf_sample_outer_and_inner_bursts_keep_the_others() {
    bursts_keep_the_others(hgf_sample(), 20, true);
}

/// cluster:8 likewise. Its films touch without bursting too (24 intersecting face
/// pairs after 40 steps of this run without any burst: the contact handling is
/// another part of issue 15), so here only the surgery is checked to add none.
#[test]
fn cluster_8_outer_and_inner_bursts_keep_the_others() {
    if !slow_tests() {
        return;
    }
    bursts_keep_the_others(builtin("cluster:8"), 20, false);
}

/// `steps_intersect_free`: the dynamics keeps this foam free of intersections, so
/// check after the steps too (right after each surgery it is always checked).
fn bursts_keep_the_others(foam: LabelledSoup, steps: usize, steps_intersect_free: bool) {
    let crossings = |run: &SimRun| find_intersections(run.positions(), run.triangles()).len();
    let mut cfg = config(1.0);
    cfg.params.dt = Dt::Auto;
    let mut run = run(foam, cfg);
    let targets0 = run.simulation().unwrap().region_targets().to_vec();
    let labels = run.face_labels().unwrap().clone();
    // The first bubble with an outer wall, then the first inner wall not touching it.
    let outer = labels
        .labels
        .iter()
        .find(|l| l.contains(&0))
        .map(|l| l[0].max(l[1]))
        .unwrap();
    let before = crossings(&run);
    let e = run.pop_wall(outer, 0, BurstReason::User).unwrap().unwrap();
    assert!(crossings(&run) <= before);
    assert_eq!(
        (e.kind, &e.regions[..]),
        (TopologyKind::Burst, &[outer][..])
    );
    for _ in 0..steps {
        run.step().unwrap();
    }
    check_untouched(&run, &targets0, &[outer], steps_intersect_free);
    let [a, b] = *run
        .face_labels()
        .unwrap()
        .labels
        .iter()
        .find(|l| l[0] > 0 && l[1] > 0)
        .unwrap();
    let before = crossings(&run);
    let e = run.pop_wall(a, b, BurstReason::User).unwrap().unwrap();
    assert!(crossings(&run) <= before);
    assert_eq!(e.kind, TopologyKind::Coalesce);
    assert_eq!(
        run.simulation().unwrap().region_targets()[a as usize],
        targets0[a as usize] + targets0[b as usize]
    );
    for _ in 0..steps {
        run.step().unwrap();
    }
    check_untouched(&run, &targets0, &[outer, a, b], steps_intersect_free);
    let sim = run.simulation().unwrap();
    let v = sim.region_volumes()[a as usize];
    let t = targets0[a as usize] + targets0[b as usize];
    let worst = (1..targets0.len())
        .filter(|&r| targets0[r] > 0.0 && ![outer, a, b].contains(&(r as u32)))
        .map(|r| (sim.region_volumes()[r] / targets0[r] - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "outer burst of {outer}, coalesce of [{a}, {b}]: untouched volumes within {worst:.1e}, coalesced {:.1e}",
        (v / t - 1.0).abs()
    );
    assert!((v - t).abs() < 1e-6 * t, "coalesced {v} vs {t}");
}

/// The rupture threshold in a foam bursts the wall holding the thinnest film: here
/// double:1,1's wall, so the cells coalesce; its film opens as a hole in renders.
#[test]
fn the_threshold_bursts_the_thinnest_wall_and_its_film_opens_as_a_hole() {
    let foam = builtin("double:1,1");
    // The wall's inner vertices are thin; its border keeps the thick films' 500 nm
    // (a thin border vertex would burst the outer films next).
    let wall: Vec<bool> = {
        let n = foam.soup.positions.len();
        let (mut w, mut other) = (vec![false; n], vec![false; n]);
        for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
            let mark = if l.contains(&1) && l.contains(&2) {
                &mut w
            } else {
                &mut other
            };
            for &v in t {
                mark[v as usize] = true;
            }
        }
        w.iter().zip(&other).map(|(&w, &o)| w && !o).collect()
    };
    let mut input = foam_input(foam, 500.0);
    for (h, &w) in input.thickness_nm.iter_mut().zip(&wall) {
        if w {
            *h = 100.0;
        }
    }
    // A film index other than the renderers' 1.33 default, which the hole must keep.
    input.ior = vec![1.41];
    let mut cfg = config(1.0);
    cfg.film = Some(ThicknessParams::default());
    cfg.bursting = BurstingConfig {
        threshold_nm: Some(200.0),
        hole_duration: 0.05,
    };
    let mut run = SimRun::new(input, cfg).unwrap();
    let liquid0 = run.thickness_stats().unwrap().liquid_volume;
    let rec = run.step().unwrap();
    assert_eq!(rec.topology_events.len(), 1, "{:?}", rec.topology_events);
    let e = &rec.topology_events[0];
    assert_eq!(
        (e.kind, &e.regions[..]),
        (TopologyKind::Coalesce, &[1, 2][..])
    );
    assert_eq!(e.reason.as_str(), "threshold");
    // The films' liquid after = before − what left with the wall (the flow conserves
    // the rest; no border is left to take any).
    let liquid1 = run.thickness_stats().unwrap().liquid_volume;
    assert!(
        (liquid0 - e.liquid_removed - liquid1).abs() < 1e-6 * liquid0,
        "{liquid0} − {} vs {liquid1}",
        e.liquid_removed
    );
    assert!(run.min_thickness_per_bubble()[0] >= 200.0);
    let holes = run.hole_meshes();
    assert_eq!(holes.len(), 1);
    assert!(holes[0].triangles.len() < e.faces_removed);
    assert_eq!(holes[0].ior, 1.41, "the hole is shaded as the foam's film");
    assert!(run.topology_version > 0);
    // Nothing thin left: no further burst.
    assert!(run.step().unwrap().topology_events.is_empty());
}

/// `[[burst]]` in a foam: `bubble = k` is region k + 1's outer wall, `wall = [a, b]`
/// names the regions; both fire once at their step, and bad entries are refused
/// before the run starts.
#[test]
fn scheduled_foam_bursts_fire_once_and_bad_entries_are_refused() {
    let mut cfg = config(1.0);
    cfg.bursts = vec![ScheduledBurst {
        bubble: 2,
        at: BurstTrigger::Step(2),
    }];
    cfg.wall_bursts = vec![ScheduledWallBurst {
        wall: [1, 2],
        at: BurstTrigger::Step(3),
    }];
    let mut run = run(builtin("triple:1"), cfg.clone());
    assert!(run.step().unwrap().topology_events.is_empty());
    let e = run.step().unwrap().topology_events;
    assert_eq!(
        (e.len(), e[0].kind, &e[0].regions[..]),
        (1, TopologyKind::Burst, &[3][..])
    );
    let e = run.step().unwrap().topology_events;
    assert_eq!(
        (e.len(), e[0].kind, &e[0].regions[..]),
        (1, TopologyKind::Coalesce, &[1, 2][..])
    );
    assert!(run.step().unwrap().topology_events.is_empty());
    let labels = run.face_labels().unwrap();
    assert!(labels
        .labels
        .iter()
        .all(|l| l.contains(&0) && l.contains(&1)));

    let refused = |c: RunConfig| {
        SimRun::new(foam_input(builtin("double:1,1"), 500.0), c)
            .err()
            .unwrap()
            .to_string()
    };
    let mut c = cfg.clone();
    c.bursts.clear();
    c.wall_bursts[0].wall = [1, 3];
    assert_eq!(
        refused(c.clone()),
        "[[burst]] wall = [1, 3]: region 3 does not exist (the foam has regions 0..3, 0 the air)"
    );
    c.wall_bursts[0].wall = [2, 2];
    assert!(refused(c).contains("two different regions"));
    let mut c = cfg;
    c.wall_bursts.clear();
    c.bursts[0].bubble = 2;
    assert!(refused(c).contains("bubble 2 does not exist"));
}
