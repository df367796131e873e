//! Contact without interpenetration (issue 15): bubbles thrown at each other never
//! pass through each other with `collision_safe` on (and do with it off), a lone
//! bubble steps bit for bit as without it, and foams run and remesh with no two
//! faces meeting, by the exact test of `foam::intersect`.

mod common;

use std::path::Path;

use bubble_sim::contact::close_pairs;
use bubble_sim::dynamics::{SimParams, Simulation};
use bubble_sim::foam::intersect::find_intersections;
use bubble_sim::foam::shapes::parse_foam_builtin;
use bubble_sim::foam::LabelledSoup;
use bubble_sim::io::load_labelled_obj;
use bubble_sim::shapes::icosphere;
use bubble_sim::TriangleSoup;
use glam::DVec3;

/// Two unit icosphere:3 bubbles 2.2 apart (a gap of 0.2), flying at each other at
/// `speed` each.
fn thrown_pair(speed: f64, collision_safe: bool) -> Simulation {
    thrown_pair_at(0.2, speed, collision_safe)
}

/// [`thrown_pair`] with a gap of `gap`.
fn thrown_pair_at(gap: f64, speed: f64, collision_safe: bool) -> Simulation {
    let s = icosphere(3);
    let n = s.positions.len() as u32;
    let mut pos = s.positions.clone();
    pos.extend(s.positions.iter().map(|p| *p + DVec3::X * (2.0 + gap)));
    let mut tris = s.triangles.clone();
    tris.extend(s.triangles.iter().map(|t| t.map(|i| i + n)));
    let comp = (0..2 * n).map(|i| (i >= n) as u32).collect();
    let params = SimParams {
        collision_safe,
        ..SimParams::default()
    };
    let mut sim = Simulation::with_params(TriangleSoup::new(pos, tris), comp, params).unwrap();
    for (i, v) in sim.velocities_mut().iter_mut().enumerate() {
        *v = if i < n as usize { DVec3::X } else { -DVec3::X } * speed;
    }
    sim
}

/// Steps `steps` times; the first step whose state has intersecting faces, if any.
fn first_intersection(sim: &mut Simulation, steps: usize) -> Option<(usize, usize)> {
    for k in 1..=steps {
        sim.step().unwrap_or_else(|e| panic!("step {k}: {e}"));
        let hits = find_intersections(sim.positions(), sim.triangles());
        if !hits.is_empty() {
            return Some((k, hits.len()));
        }
    }
    None
}

#[test]
fn thrown_bubbles_never_interpenetrate() {
    let steps = 150;
    let mut off = thrown_pair(3.0, false);
    let hit = first_intersection(&mut off, steps);
    assert!(
        hit.is_some(),
        "without collision_safe they must pass into each other"
    );
    let mut on = thrown_pair(3.0, true);
    let (mut clamped, mut retries, mut refreshes) = (0, 0, 0);
    for k in 1..=steps {
        let r = on.step().unwrap_or_else(|e| panic!("step {k}: {e}"));
        clamped += r.contact_clamped;
        retries += r.contact_retries;
        refreshes += r.contact_refreshes;
        let hits = find_intersections(on.positions(), on.triangles());
        assert!(hits.is_empty(), "step {k}: {} faces meet", hits.len());
    }
    // They did come into contact (not kept apart by some other means) and are
    // closer than a tenth of an edge somewhere.
    assert!(clamped + retries > 0, "no step was ever held back");
    // Pressed together, they do not stall the clock (dt stays near its free value).
    assert!(on.time() > 0.3, "time {} after {steps} steps", on.time());
    let close = close_pairs(on.positions(), on.triangles(), 0.01);
    assert!(!close.is_empty(), "the films never came close");
    let v = on.volumes();
    let t = on.target_volumes();
    eprintln!(
        "off: first intersection at step {:?}; on: {refreshes} refreshes, {retries} retries, \
         {clamped} clamps, \
         {} pairs within 0.01, volumes {:?} of {:?}, t = {}",
        hit,
        close.len(),
        v,
        t,
        on.time()
    );
}

/// Bubbles starting a sliver apart (a tenth of an edge: their facing faces are
/// close pairs, tested on every step by themselves) and pressed together never
/// cross, by the exact test after every step; without the check they do. About a
/// minute in a debug build: with `BUBBLE_SLOW_TESTS=1`.
#[test]
fn bubbles_a_sliver_apart_pressed_together_never_cross() {
    if !std::env::var("BUBBLE_SLOW_TESTS").is_ok_and(|v| v == "1") {
        eprintln!("skipped: set BUBBLE_SLOW_TESTS=1 to run it");
        return;
    }
    let steps = 60;
    let hit = first_intersection(&mut thrown_pair_at(0.008, 1.0, false), steps);
    assert!(hit.is_some(), "without collision_safe they must meet");
    let mut on = thrown_pair_at(0.008, 1.0, true);
    let mut clamped = 0;
    for k in 1..=steps {
        let r = on.step().unwrap_or_else(|e| panic!("step {k}: {e}"));
        clamped += r.contact_clamped;
        let hits = find_intersections(on.positions(), on.triangles());
        assert!(hits.is_empty(), "step {k}: {} faces meet", hits.len());
    }
    assert!(clamped > 0, "no step was ever held back");
}

/// A lone bubble relaxing from a stretch: nothing comes near, so the contact check
/// never shortens anything and the steps are the same bits as without it (which
/// keeps `tests/cli_golden.rs` as it is).
#[test]
fn a_lone_bubble_steps_bit_identically_with_contact_on_and_off() {
    let run = |collision_safe: bool| {
        let s = icosphere(3);
        let n = s.positions.len();
        let params = SimParams {
            collision_safe,
            ..SimParams::default()
        };
        let mut sim = Simulation::with_params(s, vec![0; n], params).unwrap();
        for p in sim.positions_mut() {
            *p *= DVec3::new(1.3, 1.0 / 1.3, 1.0);
        }
        let mut refreshes = 0;
        let mut dts = Vec::new();
        for _ in 0..80 {
            let r = sim.step().unwrap();
            refreshes += r.contact_refreshes;
            assert_eq!(r.contact_clamped + r.contact_retries, 0);
            dts.push(r.dt);
        }
        (
            sim.positions().to_vec(),
            sim.velocities().to_vec(),
            dts,
            refreshes,
        )
    };
    let (x_on, v_on, dt_on, refreshes) = run(true);
    let (x_off, v_off, dt_off, none) = run(false);
    assert_eq!(none, 0);
    assert!(refreshes >= 1, "the first step measures the clearances");
    let bits = |v: &[DVec3]| {
        v.iter()
            .flat_map(|p| p.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&x_on), bits(&x_off));
    assert_eq!(bits(&v_on), bits(&v_off));
    assert_eq!(dt_on, dt_off);
    eprintln!("{refreshes} clearance measurements in 80 steps");
}

fn hgf_foam() -> LabelledSoup {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj");
    load_labelled_obj(&path).unwrap()
}

/// Foams stepped by the run (no remeshing): no two faces meet after any step.
#[test]
fn foams_step_without_intersections() {
    let cluster = parse_foam_builtin("cluster:8").unwrap().unwrap();
    for (name, foam, steps) in [("hgf", hgf_foam(), 100), ("cluster:8", cluster, 100)] {
        assert!(find_intersections(&foam.soup.positions, &foam.soup.triangles).is_empty());
        let mut run = common::run_of(foam, 1.0, 0, 1.0);
        for k in 1..=steps {
            run.step()
                .unwrap_or_else(|e| panic!("{name} step {k}: {e}"));
            let hits = find_intersections(run.positions(), run.triangles());
            assert!(
                hits.is_empty(),
                "{name} step {k}: {} pairs meet",
                hits.len()
            );
        }
    }
}

/// The same foams with the run's remesher every 10 steps: a remesh pass whose
/// result would have faces meeting is refused (`run::remesh_foam_simulation`), so
/// no state of the run has any. HGF's sample, stepped and remeshed like this, did
/// get faces crossing from the foam remesher alone before (a collapse or smoothing
/// move near a border at step 60, nine pairs).
#[test]
fn foams_run_and_remesh_without_intersections() {
    let cluster = parse_foam_builtin("cluster:8").unwrap().unwrap();
    for (name, foam, steps) in [("hgf", hgf_foam(), 100), ("cluster:8", cluster, 100)] {
        let mut run = common::run_of(foam, 1.0, 10, 1.0);
        for k in 1..=steps {
            run.step()
                .unwrap_or_else(|e| panic!("{name} step {k}: {e}"));
            if k % 10 == 0 {
                let hits = find_intersections(run.positions(), run.triangles());
                assert!(
                    hits.is_empty(),
                    "{name} step {k}: {} pairs meet",
                    hits.len()
                );
            }
        }
    }
}

/// Where intersections come from on HGF's sample: the step, the foam remesher or
/// the volume projection after it (diagnostic; prints).
#[test]
#[ignore]
fn diagnose_hgf_sources() {
    let foam = match std::env::var("BUBBLE_DIAG_FOAM") {
        Ok(name) => parse_foam_builtin(&name).unwrap().unwrap(),
        Err(_) => hgf_foam(),
    };
    diagnose_sources(foam);
}

fn diagnose_sources(foam: LabelledSoup) {
    use bubble_sim::foam::remesh::{remesh_foam, FoamRemeshParams};
    use bubble_sim::mesh::VertexAttributes;
    use bubble_sim::run::remesh_foam_simulation;
    let target = bubble_sim::geometry::quality::MeshQuality::measure(
        &foam.soup.positions,
        &foam.soup.triangles,
    )
    .edge_length_mean;
    let (soup, labels) = foam.split();
    let comp = soup.vertex_components();
    let mut sim = Simulation::with_labels(
        soup,
        comp,
        labels,
        SimParams {
            damping: 1.0,
            ..SimParams::default()
        },
    )
    .unwrap();
    let params = FoamRemeshParams {
        target_edge: Some(target),
        collision_safe: true,
        ..FoamRemeshParams::default()
    };
    let mut step_ms = 0.0;
    let mut refreshes = 0;
    for k in 1..=100 {
        let r = sim.step().unwrap();
        step_ms += r.step_ms;
        refreshes += r.contact_refreshes;
        if k % 10 == 0 {
            eprintln!("steps to {k}: {step_ms:.1} ms, {refreshes} refreshes");
        }
        let n = find_intersections(sim.positions(), sim.triangles()).len();
        if n > 0 {
            eprintln!("step {k}: the step made {n}");
        }
        if k % 10 == 0 {
            let mut f = sim.to_labelled_soup().unwrap();
            let plain = FoamRemeshParams {
                collision_safe: false,
                ..params.clone()
            };
            let r0 = remesh_foam(&mut f, &mut VertexAttributes::new(), &plain).unwrap();
            eprintln!("step {k}: remesh without collision checks {:.1} ms", r0.ms);
            let n = find_intersections(&f.soup.positions, &f.soup.triangles).len();
            eprintln!("step {k}: remesh_foam alone makes {n}");
            let r = remesh_foam_simulation(&mut sim, &params, None).unwrap();
            let n = find_intersections(sim.positions(), sim.triangles()).len();
            eprintln!(
                "step {k}: remesh + projection: {n} (ops refused {}, pass refused {}, {:.1} ms)",
                r.collision_refused, r.pass_refused, r.ms
            );
        }
    }
}

/// Allowances against step sizes on HGF's sample (diagnostic; prints).
#[test]
#[ignore]
fn diagnose_hgf_allowances() {
    use bubble_sim::contact::clearance::{face_clearances, Clearance};
    let foam = hgf_foam();
    let (soup, labels) = foam.split();
    let comp = soup.vertex_components();
    let mut sim = Simulation::with_labels(soup, comp, labels, SimParams::default()).unwrap();
    let t0 = std::time::Instant::now();
    let c = face_clearances(sim.positions(), sim.triangles());
    eprintln!(
        "face_clearances: {:.1} ms for {} faces",
        t0.elapsed().as_secs_f64() * 1e3,
        c.len()
    );
    let mut edges: Vec<f64> = sim
        .triangles()
        .iter()
        .map(|t| sim.positions()[t[0] as usize].distance(sim.positions()[t[1] as usize]))
        .collect();
    edges.sort_by(f64::total_cmp);
    let mut cs = c.clone();
    cs.sort_by(f64::total_cmp);
    let q = |v: &[f64], f: f64| v[((v.len() - 1) as f64 * f) as usize];
    eprintln!(
        "edges min {:.4} p10 {:.4} median {:.4}; clearances min {:.2e} p1 {:.2e} p10 {:.4} median {:.4}",
        q(&edges, 0.0), q(&edges, 0.1), q(&edges, 0.5), q(&cs, 0.0), q(&cs, 0.01), q(&cs, 0.1), q(&cs, 0.5)
    );
    let cl = Clearance::measure(sim.positions(), sim.triangles());
    let x0 = sim.positions().to_vec();
    for k in 1..=5 {
        let before = sim.positions().to_vec();
        let r = sim.step().unwrap();
        let step_max = sim
            .positions()
            .iter()
            .zip(&before)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max);
        let worst = cl.worst_ratio_sq(sim.positions()).sqrt();
        let (wi, _) = sim
            .positions()
            .iter()
            .zip(&x0)
            .zip(&cl.allowance_sq)
            .enumerate()
            .map(|(i, ((a, b), al))| (i, a.distance_squared(*b) / al))
            .fold((0, 0.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        eprintln!(
            "step {k}: dt {:.2e}, max move {step_max:.2e}, worst ratio vs start {worst:.2} at vertex {wi} (allowance {:.2e}), refreshes {}",
            r.dt,
            cl.allowance_sq[wi].sqrt(),
            r.contact_refreshes
        );
    }
}

/// Step cost with the contact check on against off, the two simulations stepped
/// alternately so that they share the machine's load (prints; the criterion
/// figures are `cargo bench -p bubble-sim --bench step -- contact`).
#[test]
#[ignore]
fn contact_cost_figures() {
    use bubble_sim::foam::shapes::{cluster, CLUSTER_EDGE};
    let foam_sim = |foam: LabelledSoup, on: bool| {
        let (soup, labels) = foam.split();
        let comp = soup.vertex_components();
        let params = SimParams {
            collision_safe: on,
            ..SimParams::default()
        };
        Simulation::with_labels(soup, comp, labels, params).unwrap()
    };
    let single = |on: bool| {
        let s = icosphere(4);
        let n = s.positions.len();
        let params = SimParams {
            collision_safe: on,
            ..SimParams::default()
        };
        Simulation::with_params(s, vec![0; n], params).unwrap()
    };
    let cases: Vec<(&str, Simulation, Simulation)> = vec![
        ("icosphere:4", single(true), single(false)),
        (
            "cluster:20",
            foam_sim(cluster(20, 1, CLUSTER_EDGE), true),
            foam_sim(cluster(20, 1, CLUSTER_EDGE), false),
        ),
        (
            "hgf",
            foam_sim(hgf_foam(), true),
            foam_sim(hgf_foam(), false),
        ),
    ];
    for (name, mut on, mut off) in cases {
        for _ in 0..20 {
            on.step().unwrap();
            off.step().unwrap();
        }
        let (mut t_on, mut t_off) = (0.0, 0.0);
        let (mut refreshes, mut measures, mut retries, mut clamped, mut contact_ms) =
            (0, 0, 0, 0, 0.0);
        let (time_on, time_off) = (on.time(), off.time());
        let steps = 100;
        for _ in 0..steps {
            let t = std::time::Instant::now();
            let r = on.step().unwrap();
            t_on += t.elapsed().as_secs_f64();
            refreshes += r.contact_refreshes;
            measures += r.contact_measures;
            retries += r.contact_retries;
            clamped += r.contact_clamped;
            contact_ms += r.contact_ms;
            let t = std::time::Instant::now();
            off.step().unwrap();
            t_off += t.elapsed().as_secs_f64();
        }
        let (sim_on, sim_off) = (on.time() - time_on, off.time() - time_off);
        eprintln!(
            "{name}: {} faces, on {:.3} ms, off {:.3} ms per step (+{:.1}%), \
             per simulated second on {:.1} s, off {:.1} s (+{:.1}%); contact check \
             {:.3} ms/step; {refreshes} refreshes ({measures} whole), {retries} retries, \
             {clamped} vertices clamped in {steps} steps",
            on.triangles().len(),
            1e3 * t_on / steps as f64,
            1e3 * t_off / steps as f64,
            100.0 * (t_on / t_off - 1.0),
            t_on / sim_on,
            t_off / sim_off,
            100.0 * ((t_on / sim_on) / (t_off / sim_off) - 1.0),
            contact_ms / steps as f64,
        );
    }
}

/// Which pairs set the smallest clearances on `cluster:20` after a few steps
/// (diagnostic; prints).
#[test]
#[ignore]
fn diagnose_small_clearances() {
    use bubble_sim::contact::bvh::{triangle_box, Bvh};
    use bubble_sim::contact::clearance::face_clearances;
    use bubble_sim::contact::distance::pair_clearance_sq;
    let name = std::env::var("BUBBLE_DIAG_FOAM").unwrap_or("cluster:20".into());
    let foam = if name == "hgf" {
        hgf_foam()
    } else {
        parse_foam_builtin(&name).unwrap().unwrap()
    };
    let (soup, labels) = foam.split();
    let comp = soup.vertex_components();
    let mut sim = Simulation::with_labels(soup, comp, labels, SimParams::default()).unwrap();
    for k in 0..40 {
        let r = sim.step().unwrap();
        if k >= 20 {
            eprintln!(
                "step {k}: dt {:.3e} refreshes {} retries {} clamped {} contact {:.1} ms step {:.1} ms",
                r.dt, r.contact_refreshes, r.contact_retries, r.contact_clamped, r.contact_ms, r.step_ms
            );
        }
    }
    let (x, tris) = (sim.positions(), sim.triangles());
    let c = face_clearances(x, tris);
    let mut edges: Vec<f64> = tris
        .iter()
        .flat_map(|t| [x[t[0] as usize].distance(x[t[1] as usize])])
        .collect();
    edges.sort_by(f64::total_cmp);
    let mean = edges.iter().sum::<f64>() / edges.len() as f64;
    let mut cs = c.clone();
    cs.sort_by(f64::total_cmp);
    let q = |v: &[f64], f: f64| v[((v.len() - 1) as f64 * f) as usize] / mean;
    eprintln!(
        "mean edge {mean:.4}; edges/mean min {:.3} p1 {:.3} p10 {:.3}; clearance/mean min {:.3} p1 {:.3} p5 {:.3} p10 {:.3} p50 {:.3}",
        q(&edges, 0.0), q(&edges, 0.01), q(&edges, 0.1),
        q(&cs, 0.0), q(&cs, 0.01), q(&cs, 0.05), q(&cs, 0.1), q(&cs, 0.5)
    );
    let boxes: Vec<_> = tris.iter().map(|&t| triangle_box(x, t)).collect();
    let bvh = Bvh::build(&boxes);
    let labels = &sim.face_labels().unwrap().labels;
    let mut order: Vec<usize> = (0..tris.len()).collect();
    order.sort_by(|&a, &b| c[a].total_cmp(&c[b]));
    let mut kinds = [0usize; 4];
    let mut same_label = 0;
    let limit = cs[(cs.len() - 1) / 20];
    for &f in order.iter().take_while(|&&f| c[f] <= limit) {
        let t = tris[f];
        let r = DVec3::splat(c[f] * 1.0001);
        let mut best = (f64::INFINITY, 0usize);
        bvh.query(boxes[f].0 - r, boxes[f].1 + r, |u| {
            let u = u as usize;
            if u == f {
                return;
            }
            if let Some(e) = pair_clearance_sq(x, t, tris[u]) {
                if e > 0.0 && e < best.0 {
                    best = (e, u);
                }
            }
        });
        let u = best.1;
        let shared = t.iter().filter(|i| tris[u].contains(i)).count();
        kinds[shared] += 1;
        same_label += (labels[f] == labels[u]) as usize;
        let size = |t: [u32; 3]| {
            let p = t.map(|i| x[i as usize]);
            p[0].distance(p[1])
                .min(p[1].distance(p[2]))
                .min(p[2].distance(p[0]))
                / mean
        };
        if kinds.iter().sum::<usize>() <= 12 {
            eprintln!(
                "face {f} c/mean {:.3} partner {u} shared {shared} labels {:?} {:?} min edges {:.3} {:.3}",
                c[f] / mean, labels[f], labels[u], size(t), size(tris[u])
            );
        }
    }
    eprintln!(
        "lowest 5%: partner shares 0/1/2 vertices: {:?}, same labels {same_label}",
        &kinds[..3]
    );
}

/// Step by step, the contact check's work and the time step with it on against
/// off (diagnostic; prints; `BUBBLE_DIAG_FOAM` picks the foam, `hgf` for HGF's).
#[test]
#[ignore]
fn diagnose_contact_steps() {
    let name = std::env::var("BUBBLE_DIAG_FOAM").unwrap_or("cluster:20".into());
    let foam = || {
        if name == "hgf" {
            hgf_foam()
        } else {
            parse_foam_builtin(&name).unwrap().unwrap()
        }
    };
    let sim = |on: bool| {
        let (soup, labels) = foam().split();
        let comp = soup.vertex_components();
        let params = SimParams {
            collision_safe: on,
            ..SimParams::default()
        };
        Simulation::with_labels(soup, comp, labels, params).unwrap()
    };
    let (mut on, mut off) = (sim(true), sim(false));
    for k in 0..60 {
        let r = on.step().unwrap();
        let q = off.step().unwrap();
        eprintln!(
            "step {k}: dt on {:.3e} off {:.3e}; refreshes {} ({} whole) retries {} clamped {} \
             contact {:.2} ms, step {:.2} ms (off {:.2} ms)",
            r.dt,
            q.dt,
            r.contact_refreshes,
            r.contact_measures,
            r.contact_retries,
            r.contact_clamped,
            r.contact_ms,
            r.step_ms,
            q.step_ms
        );
    }
}
