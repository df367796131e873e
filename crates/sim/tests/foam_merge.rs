//! Bubbles thrown at each other (issue 15, "Checks"): initial velocities, two
//! separate bubbles merging into one foam with a wall, and the double bubble they
//! relax to. `cargo test -p bubble-sim --test foam_merge -- --nocapture` prints the
//! figures; the long relaxations run with `BUBBLE_SLOW_TESTS=1`.

mod common;

use bubble_sim::dynamics::SimParams;
use bubble_sim::foam::intersect::find_intersections;
use bubble_sim::foam::merge::MergeParams;
use bubble_sim::foam::LabelledSoup;
use bubble_sim::run::{RemeshConfig, RunConfig, RunInput, SimRun, StepRecord};
use bubble_sim::TriangleSoup;
use common::{fit_sphere, wall_areas};
use glam::{DMat3, DVec3};

/// Unit icosphere (`sub` subdivisions) scaled by `r` around `centre`.
fn sphere(sub: u32, r: f64, centre: DVec3) -> TriangleSoup {
    let mut s = bubble_sim::shapes::icosphere(sub);
    for p in &mut s.positions {
        *p = *p * r + centre;
    }
    s
}

/// Two plain bubbles (no labels: the run makes them a foam because it merges),
/// radius `r1` at the origin and `r2` along +x with `gap` between them, moving
/// towards each other at `speed` each.
fn thrown(sub: u32, r1: f64, r2: f64, gap: f64, speed: f64) -> RunInput {
    let a = sphere(sub, r1, DVec3::ZERO);
    let b = sphere(sub, r2, DVec3::X * (r1 + r2 + gap));
    let (na, nb) = (a.positions.len(), b.positions.len());
    let mut soup = a;
    soup.append(&b);
    let mut velocities = vec![DVec3::X * speed; na];
    velocities.extend(vec![-DVec3::X * speed; nb]);
    RunInput {
        component: [vec![0; na], vec![1; nb]].concat(),
        thickness_nm: vec![500.0; na + nb],
        ior: vec![1.33, 1.40],
        soup,
        velocities,
        ..RunInput::default()
    }
}

fn config(damping: f64, merge: bool) -> RunConfig {
    RunConfig {
        params: SimParams {
            damping,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: 10,
            ..RemeshConfig::default()
        },
        merge: merge.then(MergeParams::default),
        ..RunConfig::default()
    }
}

fn labelled(run: &SimRun) -> LabelledSoup {
    run.simulation().unwrap().to_labelled_soup().unwrap()
}

fn centroid(p: &[DVec3]) -> DVec3 {
    p.iter().copied().sum::<DVec3>() / p.len() as f64
}

fn slow_tests() -> bool {
    let on = std::env::var("BUBBLE_SLOW_TESTS").is_ok_and(|v| v == "1");
    if !on {
        eprintln!("skipped: set BUBBLE_SLOW_TESTS=1 to run the slow merge checks");
    }
    on
}

/// Largest relative error of a record's region volumes against their targets.
fn volume_error(rec: &StepRecord) -> f64 {
    rec.regions
        .iter()
        .map(|g| (g.volume / g.target - 1.0).abs())
        .fold(0.0, f64::max)
}

/// The merge events of a record's stats line.
fn merges(rec: &StepRecord) -> Vec<serde_json::Value> {
    rec.to_json()["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["event"] == "merge")
        .cloned()
        .collect()
}

#[test]
fn a_thrown_bubble_drifts_at_its_velocity() {
    let v = DVec3::new(0.4, -0.1, 0.2);
    let soup = sphere(3, 1.0, DVec3::ZERO);
    let n = soup.positions.len();
    let input = RunInput {
        component: vec![0; n],
        thickness_nm: vec![500.0; n],
        ior: vec![1.33],
        velocities: vec![v; n],
        soup,
        ..RunInput::default()
    };
    let mut run = SimRun::new(input, config(0.0, false)).unwrap();
    let c0 = centroid(run.positions());
    for _ in 0..50 {
        run.step().unwrap();
    }
    let moved = centroid(run.positions()) - c0;
    let expected = v * run.time();
    eprintln!(
        "drift {moved} over t = {:.4} vs v·t = {expected}",
        run.time()
    );
    assert!(
        (moved - expected).length() < 0.02 * expected.length(),
        "moved {moved}, v·t = {expected}"
    );
    // Damped, it covers v(1 − e^(−ct))/c.
    let c = 2.0;
    let soup = sphere(3, 1.0, DVec3::ZERO);
    let input = RunInput {
        component: vec![0; n],
        thickness_nm: vec![500.0; n],
        ior: vec![1.33],
        velocities: vec![v; n],
        soup,
        ..RunInput::default()
    };
    let mut run = SimRun::new(input, config(c, false)).unwrap();
    // Each step decays the velocity by e^(−c·dt) and then moves by it: the discrete
    // form of v(1 − e^(−ct))/c.
    let mut expected = DVec3::ZERO;
    for _ in 0..50 {
        let rec = run.step().unwrap();
        expected += v * rec.report.dt * (-c * rec.report.time).exp();
    }
    let moved = centroid(run.positions()) - c0;
    eprintln!(
        "damped drift {moved} vs {expected} (continuous {})",
        v * (1.0 - (-c * run.time()).exp()) / c
    );
    assert!(
        (moved - expected).length() < 0.01 * expected.length(),
        "damped: moved {moved}, expected {expected}"
    );
    // Wrong lengths are refused.
    let soup = sphere(1, 1.0, DVec3::ZERO);
    let input = RunInput {
        component: vec![0; soup.positions.len()],
        thickness_nm: vec![500.0; soup.positions.len()],
        ior: vec![1.33],
        velocities: vec![v; 3],
        soup,
        ..RunInput::default()
    };
    let e = SimRun::new(input, config(0.0, false)).err().unwrap();
    assert_eq!(e.to_string(), "3 initial velocities for 42 vertices");
}

#[test]
fn separate_bubbles_are_one_foam_only_when_merging() {
    let run = SimRun::new(thrown(2, 1.0, 1.0, 1.0, 0.0), config(1.0, true)).unwrap();
    let labels = run.face_labels().unwrap();
    assert_eq!(labels.regions, 3);
    assert_eq!(run.bubble_ids(), [0, 1]);
    let run = SimRun::new(thrown(2, 1.0, 1.0, 1.0, 0.0), config(1.0, false)).unwrap();
    assert!(run.face_labels().is_none());
    // Pops of a merging run burst the bubble's outer wall, as in any foam.
    let mut c = config(1.0, true);
    c.bursts.push(bubble_sim::run::ScheduledBurst {
        bubble: 0,
        at: bubble_sim::run::BurstTrigger::Step(5),
    });
    let mut run = SimRun::new(thrown(2, 1.0, 1.0, 1.0, 0.0), c).unwrap();
    assert!(run.face_labels().is_some());
    let events: Vec<String> = (0..5)
        .flat_map(|_| {
            run.step().unwrap().to_json()["events"]
                .as_array()
                .unwrap()
                .clone()
        })
        .map(|e| e["event"].as_str().unwrap().to_owned())
        .collect();
    assert_eq!(events, ["burst"]);
    let sim = run.simulation().unwrap();
    assert!(!sim.is_closed_region(1) && sim.is_closed_region(2));
}

/// The pair, radius 1 and 1.5, thrown together: returns the run after the
/// merge and `after` more steps, checking every step for crossings and (after the
/// merge) for volumes within 1e-6 of the unchanged targets.
fn throw_and_merge(
    sub: u32,
    r2: f64,
    after: usize,
    every_check: usize,
    border_refinement: f64,
) -> (SimRun, serde_json::Value, f64) {
    // Closing at 0.5 with the automatic step (≈ 0.055 here): 0.027 a step, inside
    // the merge distance (0.3 of the edge, ≈ 0.05), so no step carries the films
    // through each other before a check sees them.
    let mut config = config(1.0, true);
    config.remesh.border_refinement = border_refinement;
    let mut run = SimRun::new(thrown(sub, 1.0, r2, 0.3, 0.25), config).unwrap();
    let targets0 = run.simulation().unwrap().region_targets().to_vec();
    let mut event = None;
    let mut worst = 0.0f64;
    let mut steps_after = 0;
    let mut zips = 0;
    for _ in 0..2000 {
        let rec = run.step().unwrap();
        let step = rec.report.step;
        assert!(
            rec.report.volume_error < 1e-6,
            "step {step}: solve {:e}",
            rec.report.volume_error
        );
        if step.is_multiple_of(every_check as u64) || event.is_none() {
            let crossing = find_intersections(run.positions(), run.triangles());
            assert!(
                crossing.is_empty(),
                "step {step}: {} crossing pairs",
                crossing.len()
            );
        }
        let m = merges(&rec);
        if let Some(e) = m.first() {
            // The first merge joins the bubbles; later ones zip the sheets beyond
            // the wall's border together as it spreads.
            assert_eq!(m.len(), 1, "one merge per step");
            assert_eq!(e["regions"], serde_json::json!([1, 2]));
            if event.is_none() {
                event = Some(e.clone());
                assert_eq!(run.bubble_ids(), [0]);
                assert_eq!(run.bubble_ior(), [1.33]);
            }
            zips += 1;
            let foam = labelled(&run);
            foam.validate().unwrap();
            assert!(foam.soup.vertex_components().iter().all(|&c| c == 0));
            let sim = run.simulation().unwrap();
            assert_eq!(sim.region_targets(), &targets0[..], "targets changed");
            for (r, &target) in targets0.iter().enumerate().skip(1) {
                let e = (sim.region_volumes()[r] / target - 1.0).abs();
                assert!(
                    e < 1e-3,
                    "step {step}: region {r} off by {e:e} right after a merge"
                );
            }
        } else if event.is_some() {
            let e = volume_error(&rec);
            worst = worst.max(e);
            assert!(e < 1e-6, "step {step}: volume error {e:e}");
        }
        if event.is_some() {
            steps_after += 1;
            if steps_after > after {
                break;
            }
        }
    }
    eprintln!("{zips} merges in all");
    let event = event.expect("the bubbles merged");
    (run, event, worst)
}

#[test]
fn bubbles_of_radius_1_and_1_5_thrown_together_merge() {
    let (run, event, worst) = throw_and_merge(3, 1.5, 30, 1, 1.0);
    eprintln!(
        "merge event {event}; volume error after it ≤ {worst:.1e}; {} faces",
        run.triangles().len()
    );
    assert_eq!(event["regions"], serde_json::json!([1, 2]));
    assert!(event["faces_added"].as_u64().unwrap() > 0);
    // At uniform thickness the second patch outweighs the strips across the gap.
    assert!(event["liquid_removed"].as_f64().unwrap() > 0.0);
    let foam = labelled(&run);
    assert!(foam.labels.iter().any(|&l| l == [1, 2] || l == [2, 1]));
}

/// Vertices of the faces between `a` and `b`.
fn wall_vertices(foam: &LabelledSoup, a: u32, b: u32) -> Vec<DVec3> {
    let (p, _) = wall_areas(foam, a, b);
    p
}

/// Plane through `p` by least squares: (centroid, unit normal, largest distance).
fn fit_plane(p: &[DVec3]) -> (DVec3, DVec3, f64) {
    let o = centroid(p);
    let mut c = DMat3::ZERO;
    for &q in p {
        let d = q - o;
        c += DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    let m = DMat3::IDENTITY * (c.x_axis.x + c.y_axis.y + c.z_axis.z) - c;
    let mut n = DVec3::new(0.3, 0.5, 0.8).normalize();
    for _ in 0..500 {
        n = (m * n).normalize();
    }
    let dev = p.iter().map(|&q| (q - o).dot(n).abs()).fold(0.0, f64::max);
    (o, n, dev)
}

/// Relaxes the merged pair (damping 5) for `steps` steps, every 10th step (an
/// exported frame) checked for crossings, every step for the volumes.
fn relax_merged(run: &mut SimRun, steps: usize) -> StepRecord {
    run.set_params(SimParams {
        damping: 5.0,
        ..*run.simulation().unwrap().params()
    })
    .unwrap();
    let mut last = None;
    for _ in 0..steps {
        let rec = run.step().unwrap();
        let step = rec.report.step;
        assert!(
            volume_error(&rec) < 1e-6,
            "step {step}: volume error {:e}",
            volume_error(&rec)
        );
        if step.is_multiple_of(10) {
            assert!(
                find_intersections(run.positions(), run.triangles()).is_empty(),
                "step {step}: films cross"
            );
        }
        last = Some(rec);
    }
    last.unwrap()
}

#[test]
fn thrown_1_and_1_5_relax_to_the_standard_double_bubble() {
    if !slow_tests() {
        return;
    }
    let (mut run, _, _) = throw_and_merge(3, 1.5, 1, 10, 1.0);
    let rec = relax_merged(&mut run, 3000);
    let foam = labelled(&run);
    let (_, f1, _) = fit_sphere(&wall_areas(&foam, 1, 0));
    let (_, f2, _) = fit_sphere(&wall_areas(&foam, 2, 0));
    let (_, r3, rms3) = fit_sphere(&wall_areas(&foam, 1, 2));
    let m = rec.foam.clone().unwrap();
    let laplace = f1 * f2 / (f2 - f1);
    eprintln!(
        "thrown 1 + 1.5: t = {:.2}, {} faces; caps r1 = {f1:.4}, r2 = {f2:.4}; wall r3 = {r3:.4} (rms {rms3:.1e}) \
         vs 3 [{:+.2}%] and vs r1·r2/(r2−r1) of the caps {laplace:.4} [{:+.2}%]; border angles mean dev {:.3}° max {:.3}°; \
         volume error {:.1e}",
        run.time(),
        rec.faces,
        100.0 * (r3 / 3.0 - 1.0),
        100.0 * (r3 / laplace - 1.0),
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg,
        volume_error(&rec),
    );
    // The caps are not the spheres thrown (each bubble gave the wall part of its
    // surface and kept its volume: measured r1 1.11, r2 1.54), so the wall is held to
    // r1·r2/(r2 − r1) of the caps (Laplace: p1 − p2 = 2/r1 − 2/r2 = 2/r3). Measured
    // −0.77%; border angles mean 0.89°, max 2.29° (at about 2,400 faces: the
    // double:1,2 run of foam_physics has max 4.3° at 3,900).
    assert!(
        (r3 / laplace - 1.0).abs() < 0.02,
        "wall radius {r3} vs {laplace}"
    );
    assert!(
        m.border_angle_mean_dev_deg < 2.0 && m.border_angle_max_dev_deg < 3.0,
        "angles off by {}° on average, up to {}°",
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg
    );
}

#[test]
fn equal_bubbles_that_touch_relax_to_a_flat_wall() {
    if !slow_tests() {
        return;
    }
    let (mut run, _, _) = throw_and_merge(3, 1.0, 1, 10, 1.0);
    let rec = relax_merged(&mut run, 2000);
    let foam = labelled(&run);
    let (_, n, flat) = fit_plane(&wall_vertices(&foam, 1, 2));
    let m = rec.foam.clone().unwrap();
    eprintln!(
        "thrown 1 + 1: t = {:.2}, {} faces; wall normal {n:.4}, off its plane ≤ {flat:.2e}; border angles mean dev {:.3}° max {:.3}°",
        run.time(),
        rec.faces,
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg,
    );
    assert!(flat < 0.01, "wall off its plane by {flat}");
    assert!(n.x.abs() > 0.999, "wall normal {n}");
}

// ---------------------------------------------------------------------------
// A third bubble joining a double bubble

/// `foam` (at rest) and a bubble of radius `r` at `centre` moving at `velocity`, as
/// the foam's next region: a run's input in which the bubble can merge into it.
fn foam_and_bubble(foam: &LabelledSoup, r: f64, centre: DVec3, velocity: DVec3) -> RunInput {
    let ball = sphere(3, r, centre);
    let mut soup = foam.soup.clone();
    let n_foam = soup.positions.len();
    soup.append(&ball);
    let mut labels = foam.labels.clone();
    labels.extend(vec![[foam.regions, 0]; ball.triangles.len()]);
    let n = soup.positions.len();
    let mut velocities = vec![DVec3::ZERO; n_foam];
    velocities.extend(vec![velocity; n - n_foam]);
    RunInput {
        component: soup.vertex_components(),
        thickness_nm: vec![500.0; n],
        ior: vec![1.33, 1.40],
        labels: Some(bubble_sim::foam::FaceLabels {
            labels,
            regions: foam.regions + 1,
        }),
        soup,
        velocities,
        ..RunInput::default()
    }
}

/// Runs `input` until a merge whose regions are `want` and `after` steps more,
/// every step's volumes (after that merge) within 1e-6 of the unchanged targets and
/// every `every_check`-th step (and every merge's) free of crossings. Returns the run,
/// the event and the foam's metrics right after it.
fn run_to_merge(
    input: RunInput,
    config: RunConfig,
    want: &[u32],
    after: usize,
    every_check: u64,
) -> (
    SimRun,
    serde_json::Value,
    bubble_sim::foam::measure::FoamMetrics,
) {
    let mut run = SimRun::new(input, config).unwrap();
    let targets0 = run.simulation().unwrap().region_targets().to_vec();
    let mut found = None;
    let mut steps_after = 0;
    for _ in 0..600 {
        let rec = run.step().unwrap();
        let step = rec.report.step;
        let m = merges(&rec);
        if !m.is_empty() {
            let foam = labelled(&run);
            foam.validate().unwrap();
            assert_eq!(
                run.simulation().unwrap().region_targets(),
                &targets0[..],
                "targets changed"
            );
        }
        if let Some(e) = m.iter().find(|e| e["regions"] == serde_json::json!(want)) {
            if found.is_none() {
                eprintln!("step {step}: merge {e}");
                found = Some((e.clone(), rec.foam.clone().unwrap()));
            }
        } else if found.is_some() {
            let e = volume_error(&rec);
            assert!(e < 1e-6, "step {step}: volume error {e:e}");
        }
        if !m.is_empty() || step.is_multiple_of(every_check) {
            let crossing = find_intersections(run.positions(), run.triangles());
            assert!(
                crossing.is_empty(),
                "step {step}: {} crossing pairs",
                crossing.len()
            );
        }
        if found.is_some() {
            steps_after += 1;
            if steps_after > after {
                break;
            }
        }
    }
    let (event, metrics) = found.unwrap_or_else(|| panic!("no merge of {want:?}"));
    (run, event, metrics)
}

/// The equal double bubble with a unit icosphere's edges (border circle of radius
/// √3/2 in z = 0, bubble 1's cap centred at z = −1/2 below it, bubble 2's above).
fn equal_double() -> LabelledSoup {
    let s = sphere(3, 1.0, DVec3::ZERO);
    let h = bubble_sim::geometry::quality::MeshQuality::measure(&s.positions, &s.triangles)
        .edge_length_mean;
    bubble_sim::foam::shapes::double_bubble(1.0, 1.0, h)
}

#[test]
fn a_bubble_thrown_at_one_lobe_of_a_double_bubble_merges_with_it() {
    // Bubble 1's pole is at z = −3/2; bubble 3 comes up from below.
    let input = foam_and_bubble(
        &equal_double(),
        1.0,
        DVec3::new(0.0, 0.0, -2.8),
        DVec3::Z * 0.5,
    );
    let (mut run, event, at_merge) = run_to_merge(input, config(1.0, true), &[1, 3], 20, 2);
    assert!(event["faces_added"].as_u64().unwrap() > 0);
    let rec = relax_merged(&mut run, 100);
    let m = rec.foam.clone().unwrap();
    eprintln!(
        "lobe merge: border angles off 120° mean {:.2}° max {:.2}° after the merge, \
         {:.2}° / {:.2}° after 100 relaxing steps; volume error {:.1e}",
        at_merge.border_angle_mean_dev_deg,
        at_merge.border_angle_max_dev_deg,
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg,
        volume_error(&rec)
    );
    let foam = labelled(&run);
    assert!(foam.labels.iter().any(|&l| l == [1, 3] || l == [3, 1]));
    assert!(!foam
        .labels
        .iter()
        .any(|&l| l.contains(&2) && l.contains(&3)));
    assert!(m.border_angle_mean_dev_deg < at_merge.border_angle_mean_dev_deg);
}

#[test]
fn a_bubble_thrown_at_the_border_of_a_double_bubble_joins_both_lobes() {
    // A unit sphere at (c, 0, 0) is 2 + g from both caps' centres (0, 0, ∓1/2).
    let g = 0.3f64;
    let c = ((2.0 + g) * (2.0 + g) - 0.25).sqrt();
    let input = foam_and_bubble(
        &equal_double(),
        1.0,
        DVec3::new(c, 0.0, 0.0),
        -DVec3::X * 0.5,
    );
    let (mut run, event, at_merge) = run_to_merge(input, config(1.0, true), &[1, 2, 3], 20, 2);
    assert!(event["faces_added"].as_u64().unwrap() > 0);
    assert_eq!(at_merge.border_vertices_4, 2, "{at_merge:?}");
    let rec = relax_merged(&mut run, 100);
    let m = rec.foam.clone().unwrap();
    eprintln!(
        "border merge: corners {} ; border angles off 120° mean {:.2}° max {:.2}° after the merge, \
         {:.2}° / {:.2}° after 100 relaxing steps; corners off 109.47° mean {:.2}° → {:.2}°; volume error {:.1e}",
        m.border_vertices_4,
        at_merge.border_angle_mean_dev_deg,
        at_merge.border_angle_max_dev_deg,
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg,
        at_merge.corner_angle_mean_dev_deg,
        m.corner_angle_mean_dev_deg,
        volume_error(&rec)
    );
    let foam = labelled(&run);
    for (a, b) in [(1, 2), (1, 3), (2, 3)] {
        assert!(
            foam.labels.iter().any(|&l| l == [a, b] || l == [b, a]),
            "no wall {a}-{b}"
        );
    }
    assert!(m.border_angle_mean_dev_deg < at_merge.border_angle_mean_dev_deg);
}

/// The border of a double bubble's wall `[1, 2]`: its centre, the unit normal of its
/// plane and its mean radius.
fn border_circle(foam: &LabelledSoup) -> (DVec3, DVec3, f64) {
    let mut count: std::collections::BTreeMap<(u32, u32), usize> = Default::default();
    for t in &foam.soup.triangles {
        for i in 0..3 {
            let (u, v) = (t[i], t[(i + 1) % 3]);
            *count.entry((u.min(v), u.max(v))).or_default() += 1;
        }
    }
    let mut vs: Vec<u32> = count
        .iter()
        .filter(|(_, &n)| n > 2)
        .flat_map(|(&(u, v), _)| [u, v])
        .collect();
    vs.sort_unstable();
    vs.dedup();
    let p: Vec<DVec3> = vs
        .iter()
        .map(|&v| foam.soup.positions[v as usize])
        .collect();
    let (o, n, _) = fit_plane(&p);
    let r = p.iter().map(|&q| (q - o).length()).sum::<f64>() / p.len() as f64;
    (o, n, r)
}

#[test]
fn a_third_bubble_joins_a_thrown_double_bubble_to_make_the_triple_bubble() {
    if !slow_tests() {
        return;
    }
    // Two equal bubbles thrown together relax to a double bubble with a flat wall.
    let (mut run, _, _) = throw_and_merge(3, 1.0, 1, 10, 1.0);
    relax_merged(&mut run, 600);
    let double = labelled(&run);
    let (o, n, rho) = border_circle(&double);
    let (c1, r1, _) = fit_sphere(&wall_areas(&double, 1, 0));
    let (c2, r2, _) = fit_sphere(&wall_areas(&double, 2, 0));
    // A third, equal, on the wall's plane, 0.3 from both caps, thrown at the border.
    let u = n.cross(DVec3::Z).normalize();
    let s = ((c1 - o).length() + (c2 - o).length()) / 2.0;
    let reach = (r1 + r2) / 2.0 + 1.0 + 0.3;
    let centre = o + u * (reach * reach - s * s).sqrt();
    eprintln!(
        "double bubble: border radius {rho:.4} round {o:.4} (normal {n:.4}), caps r {r1:.4}, {r2:.4}; third at {centre:.4}"
    );
    let input = foam_and_bubble(&double, 1.0, centre, -u * 0.5);
    let (mut run, _, at_merge) = run_to_merge(input, config(1.0, true), &[1, 2, 3], 1, 10);
    assert_eq!(at_merge.border_vertices_4, 2);
    let rec = relax_merged(&mut run, 1500);
    let foam = labelled(&run);
    let walls: Vec<(DVec3, DVec3, f64)> = [(1, 2), (2, 3), (1, 3)]
        .iter()
        .map(|&(a, b)| fit_plane(&wall_vertices(&foam, a, b)))
        .collect();
    let flat = walls.iter().map(|w| w.2).fold(0.0, f64::max);
    // Three half-planes round one line at 120°: normals 60° apart as lines.
    let mut wall_dev = 0.0f64;
    for i in 0..3 {
        for j in i + 1..3 {
            let a = walls[i].1.dot(walls[j].1).abs().acos().to_degrees();
            wall_dev = wall_dev.max((a - 60.0).abs());
        }
    }
    let m = rec.foam.clone().unwrap();
    eprintln!(
        "triple from throws: t = {:.2}, {} faces; walls off their planes ≤ {flat:.2e}, \
         their angles off 120° ≤ {wall_dev:.2}°; border angles off 120° mean {:.2}° max {:.2}°; \
         {} four-border vertices, their angles off 109.47° mean {:.2}° max {:.2}° (chords); volume error {:.1e}",
        run.time(),
        rec.faces,
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg,
        m.border_vertices_4,
        m.corner_angle_mean_dev_deg,
        m.corner_angle_max_dev_deg,
        volume_error(&rec),
    );
    // Measured (3,420 faces, t = 38.8): walls off their planes ≤ 2.2e-3, their angles
    // off 120° ≤ 0.02°; border angles off 120° mean 2.24°, max 6.33°; the corners'
    // angles off 109.47° mean 3.47°, max 5.44° by chords (the built-in triple:1 of
    // foam_physics, relaxed from the exact shape with border refinement 0.7, is
    // within 1° by second-order tangents; here the borders are remeshed uniformly).
    assert_eq!(m.border_vertices_4, 2);
    assert!(flat < 0.01, "walls off their planes by {flat}");
    assert!(wall_dev < 1.0, "walls {wall_dev}° off 120°");
    assert!(
        m.border_angle_mean_dev_deg < 3.0 && m.border_angle_max_dev_deg < 8.0,
        "border angles off by {}° on average, up to {}°",
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg
    );
    assert!(
        m.corner_angle_mean_dev_deg < 5.0 && m.corner_angle_max_dev_deg < 7.0,
        "corners off by {}° on average, up to {}°",
        m.corner_angle_mean_dev_deg,
        m.corner_angle_max_dev_deg
    );
    assert!(volume_error(&rec) < 1e-6);
}
