//! The run driver built from typed inputs, as a Python binding would build it: the
//! geometry is laid out as `bubble`'s scene loader lays it out (crates/app/src/world.rs:
//! each closed surface its own component, then the wire films).

use super::*;
use crate::dynamics::Dt;
use crate::mesh::{BuildOptions, HalfedgeMesh};
use crate::thickness::ThicknessParams;

/// A `[[bubble]]` entry: a built-in shape, scaled and moved, constant film.
struct Bubble {
    mesh: &'static str,
    scale: f64,
    translate: [f64; 3],
    thickness_nm: f64,
    ior: f64,
}

fn placed(mesh: &str, scale: f64, translate: [f64; 3]) -> TriangleSoup {
    let mut soup = crate::shapes::parse_builtin(mesh).unwrap().unwrap();
    let (s, t) = (DVec3::splat(scale), DVec3::from(translate));
    for p in &mut soup.positions {
        *p = *p * s + t;
    }
    soup
}

fn append(out: &mut RunInput, soup: TriangleSoup, comp: Vec<u32>, h: f64, ior: f64) {
    let base = out.ior.len() as u32;
    let n_comp = comp.iter().copied().max().map_or(0, |m| m + 1);
    out.thickness_nm.extend(vec![h; soup.positions.len()]);
    out.component.extend(comp.iter().map(|c| c + base));
    out.ior.extend(std::iter::repeat_n(ior, n_comp as usize));
    out.soup.append(&soup);
}

/// Closed bubbles, then wire films on built-in wires (500 nm, IOR 1.33).
fn input(bubbles: &[Bubble], films: &[&str]) -> RunInput {
    let mut out = RunInput::default();
    for b in bubbles {
        let soup = placed(b.mesh, b.scale, b.translate);
        let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed()).unwrap();
        let (soup, comp) = built.mesh.to_compact();
        append(&mut out, soup, comp, b.thickness_nm, b.ior);
    }
    for (i, f) in films.iter().enumerate() {
        let soup = placed(f, 1.0, [0.0; 3]);
        let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::default()).unwrap();
        let (soup, comp) = built.mesh.to_compact();
        let wires = crate::shapes::builtin_wires(f);
        append(&mut out, soup, comp, 500.0, 1.33);
        out.wire_film.extend(std::iter::repeat_n(i, wires.len()));
        out.wires.extend(wires);
    }
    out
}

/// The scene file's defaults (damping 1/s) with a given step.
fn config(dt: f64, remesh_every: usize) -> RunConfig {
    RunConfig {
        params: SimParams {
            dt: Dt::Fixed(dt),
            damping: 1.0,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: remesh_every,
            ..RemeshConfig::default()
        },
        ..RunConfig::default()
    }
}

const B0: Bubble = Bubble {
    mesh: "icosphere:2",
    scale: 1.0,
    translate: [-1.5, 0.0, 0.0],
    thickness_nm: 400.0,
    ior: 1.30,
};
const B1: Bubble = Bubble {
    mesh: "icosphere:3",
    scale: 0.8,
    translate: [1.5, 0.0, 0.0],
    thickness_nm: 600.0,
    ior: 1.40,
};
const B2: Bubble = Bubble {
    mesh: "icosphere:1",
    scale: 0.5,
    translate: [0.0, 2.0, 0.0],
    thickness_nm: 700.0,
    ior: 1.50,
};

/// Three bubbles of different films, dt 0.002, no remeshing.
fn three(config_of: impl FnOnce(RunConfig) -> RunConfig) -> SimRun {
    SimRun::new(input(&[B0, B1, B2], &[]), config_of(config(0.002, 0))).unwrap()
}

/// Vertex range of component `c` (vertices are ordered by component).
fn range(run: &SimRun, c: u32) -> std::ops::Range<usize> {
    let comp = run.component_of_vertex();
    let a = comp.iter().position(|&x| x == c).unwrap();
    let b = comp.iter().rposition(|&x| x == c).unwrap() + 1;
    a..b
}

/// Scripted wires: the rings of a catenoid pulled apart at ±v carry their rim
/// vertices exactly (and stay circles), and a nudge lands in full over a few
/// steps, never more than a small part of an edge per step.
#[test]
fn scripted_and_nudged_wires_carry_the_film_rim() {
    let mut cfg = config(0.001, 5);
    cfg.wire_velocity = vec![vec![DVec3::new(0.0, -0.1, 0.0), DVec3::new(0.0, 0.1, 0.0)]];
    let mut run = SimRun::new(input(&[], &["rings:1,0.6,24"]), cfg).unwrap();
    let y = |run: &SimRun| -> Vec<f64> {
        run.wires()
            .iter()
            .map(|w| match w {
                Wire::Circle { center, .. } => center.y,
                other => panic!("a translated ring stays a circle: {other:?}"),
            })
            .collect()
    };
    let y0 = y(&run);
    let steps = 20;
    for _ in 0..steps {
        run.step().unwrap();
    }
    let t = run.time();
    let y1 = y(&run);
    // Which ring is lower is the shape's business; each moved by its velocity.
    let lower = if y0[0] < y0[1] { 0 } else { 1 };
    assert!(
        (y1[lower] - (y0[lower] - 0.1 * t)).abs() < 1e-12,
        "{y0:?} → {y1:?}"
    );
    assert!((y1[1 - lower] - (y0[1 - lower] + 0.1 * t)).abs() < 1e-12);
    assert!(run.wires_version >= steps);
    let sim = run.sim.as_ref().unwrap();
    for &v in sim.pinned() {
        let p = sim.positions()[v as usize];
        let d = run
            .wires()
            .iter()
            .map(|w| w.distance(p))
            .fold(f64::MAX, f64::min);
        assert!(d < 1e-9, "rim vertex {v} is {d} off its wire");
    }

    // A nudge of a tenth of a unit: applied in parts of at most 5% of an edge.
    let mut still = SimRun::new(input(&[], &["wand:1,24"]), config(0.001, 0)).unwrap();
    assert!(!still.nudge_wire(1, DVec3::X));
    assert!(still.nudge_wire(0, DVec3::new(0.0, 0.0, 0.1)));
    let edge = still.remesh.params.target_edge.unwrap();
    let z = |run: &SimRun| match &run.wires()[0] {
        Wire::Circle { center, .. } => center.z,
        _ => unreachable!(),
    };
    let mut last = z(&still);
    let mut n = 0;
    while (z(&still) - 0.1).abs() > 1e-12 {
        still.step().unwrap();
        let now = z(&still);
        assert!(
            now - last <= NUDGE_PER_STEP * edge * (1.0 + 1e-9),
            "{}",
            now - last
        );
        last = now;
        n += 1;
        assert!(n < 10_000, "the nudge never completed");
    }
    assert!(
        n > 1,
        "a nudge of 0.1 should take several steps at edge {edge}"
    );
}

#[test]
fn a_popped_bubble_leaves_the_others_untouched() {
    let mut run = three(|c| c);
    for _ in 0..5 {
        run.step().unwrap();
    }
    let sim = run.sim.as_ref().unwrap();
    let keep = [range(&run, 0), range(&run, 2)];
    let gone = range(&run, 1);
    let snapshot = |run: &SimRun, r: &std::ops::Range<usize>| {
        let s = run.sim.as_ref().unwrap();
        (
            s.positions()[r.clone()].to_vec(),
            s.velocities()[r.clone()].to_vec(),
            run.thickness_nm[r.clone()].to_vec(),
        )
    };
    let before: Vec<_> = keep.iter().map(|r| snapshot(&run, r)).collect();
    let targets = sim.target_volumes().to_vec();
    let old_tris = sim.triangles().to_vec();
    let faces_gone = sim
        .triangles()
        .iter()
        .filter(|t| sim.component_of_vertex()[t[0] as usize] == 1)
        .count();
    let (n, f, version) = (
        run.positions().len(),
        run.triangles().len(),
        run.topology_version,
    );

    let e = run
        .pop(1, BurstReason::User)
        .unwrap()
        .expect("bubble 1 is there");
    assert_eq!((e.bubble, e.reason, e.step), (1, BurstReason::User, 5));
    assert_eq!(e.vertices, gone.len());
    assert_eq!(e.faces, faces_gone);
    assert_eq!(run.positions().len(), n - gone.len());
    assert_eq!(run.triangles().len(), f - faces_gone);
    assert!(run.topology_version > version);
    assert_eq!(run.bubble_ids(), &[0, 2]);
    assert_eq!(run.bubble_ior(), &[1.30, 1.50]);
    let sim = run.sim.as_ref().unwrap();
    assert_eq!(sim.num_components(), 2);
    assert_eq!(sim.target_volumes(), &[targets[0], targets[2]]);
    // The survivors, renumbered 0 and 1, are bit-for-bit what they were.
    for (c, b) in before.iter().enumerate() {
        let r = range(&run, c as u32);
        assert_eq!(&snapshot(&run, &r), b, "bubble {}", run.bubble_ids()[c]);
    }
    // Their faces are the old ones, the third bubble's shifted by the removed block.
    let shift = gone.len() as u32;
    let expect: Vec<[u32; 3]> = old_tris
        .iter()
        .filter(|t| !gone.contains(&(t[0] as usize)))
        .map(|t| t.map(|v| if v as usize >= gone.end { v - shift } else { v }))
        .collect();
    assert_eq!(run.triangles(), &expect[..]);
    // Popping it again does nothing; an unknown bubble neither.
    assert!(run.pop(1, BurstReason::User).unwrap().is_none());
    assert!(run.pop(9, BurstReason::User).unwrap().is_none());
    // The next line reports the pop once, and the survivors keep their volumes.
    let rec = run.step().unwrap();
    assert_eq!(rec.events, vec![e]);
    assert!(
        rec.report.volume_error < 1e-9,
        "{}",
        rec.report.volume_error
    );
    assert_eq!(
        rec.bubbles.iter().map(|b| b.bubble).collect::<Vec<_>>(),
        [0, 2]
    );
    assert!(run.step().unwrap().events.is_empty());
}

#[test]
fn the_survivors_move_as_if_the_popped_bubble_never_was() {
    // Fixed dt, no gravity, per-component volume correction: the bubbles do not
    // interact, so after a pop the others evolve as in a scene without that bubble
    // (up to the summation order of the parallel reductions).
    let mut a = three(|c| c);
    let mut b = SimRun::new(input(&[B0, B2], &[]), config(0.002, 0)).unwrap();
    for k in 0..13 {
        if k == 3 {
            a.pop(1, BurstReason::User).unwrap().unwrap();
        }
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.positions().len(), b.positions().len());
    let worst = a
        .positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "survivors differ by {worst}");
    assert_eq!(
        a.sim.as_ref().unwrap().target_volumes(),
        b.sim.as_ref().unwrap().target_volumes()
    );
}

#[test]
fn popping_every_bubble_leaves_an_empty_scene_that_keeps_time() {
    let mut run = three(|c| c);
    run.step().unwrap();
    let dt = run.time();
    for id in [2, 0, 1] {
        run.pop(id, BurstReason::User).unwrap().unwrap();
    }
    assert!(run.sim.as_ref().is_none());
    assert!(run.positions().is_empty() && run.thickness_nm.is_empty());
    let rec = run.step().unwrap();
    assert_eq!(rec.events.len(), 3);
    assert_eq!((rec.report.step, rec.vertices, rec.faces), (2, 0, 0));
    assert!((run.time() - 2.0 * dt).abs() < 1e-15);
    assert!(rec.to_json()["bubbles"].as_array().unwrap().is_empty());
    let dir = tempfile::tempdir().unwrap();
    assert!(!run.export(dir.path(), "obj").unwrap());
}

#[test]
fn threshold_and_schedule_pop_at_the_right_step() {
    let mut run = three(|c| RunConfig {
        film: Some(ThicknessParams {
            drainage: 0.0,
            swirl_strength: 0.0,
            diffusion: 0.0,
            evaporation_rate: 20000.0,
            ..ThicknessParams::default()
        }),
        bursting: BurstingConfig {
            threshold_nm: Some(450.0),
            hole_duration: 0.0,
        },
        bursts: vec![ScheduledBurst {
            bubble: 2,
            at: BurstTrigger::Step(3),
        }],
        ..c
    });
    // Uniform evaporation of 20000 nm/s × 0.002 s = 40 nm a step: bubble 0 (400 nm)
    // drops below 450 nm after the first step; bubble 1 (600 nm) after the fourth (440 nm);
    // bubble 2 is scheduled after step 3.
    let mut seen = Vec::new();
    for _ in 0..6 {
        let rec = run.step().unwrap();
        for e in &rec.events {
            seen.push((rec.report.step, e.bubble, e.reason));
            assert!(e.reason != BurstReason::Threshold || e.min_thickness_nm < 450.0);
        }
    }
    assert_eq!(
        seen,
        [
            (1, 0, BurstReason::Threshold),
            (3, 2, BurstReason::Scheduled),
            (4, 1, BurstReason::Threshold)
        ]
    );
    assert!(run.sim.as_ref().is_none());
}

#[test]
fn scheduled_bubble_must_exist() {
    let mut cfg = config(0.002, 0);
    cfg.bursts = vec![ScheduledBurst {
        bubble: 3,
        at: BurstTrigger::Time(0.1),
    }];
    let msg = SimRun::new(input(&[B0, B1, B2], &[]), cfg.clone())
        .err()
        .unwrap()
        .to_string();
    assert_eq!(
        msg,
        "[[burst]] 0: bubble 3 does not exist (the scene has 3 bubbles, numbered from 0)"
    );
    let msg = SimRun::new(input(&[B0], &[]), cfg)
        .err()
        .unwrap()
        .to_string();
    assert!(
        msg.ends_with("(the scene has 1 bubble, numbered from 0)"),
        "{msg}"
    );
}

#[test]
fn the_hole_opens_from_the_thinnest_point_and_closes_after_its_duration() {
    let mut run = three(|c| RunConfig {
        bursting: BurstingConfig {
            threshold_nm: None,
            hole_duration: 0.01,
        },
        ..c
    });
    run.step().unwrap();
    let e = run.pop(1, BurstReason::User).unwrap().unwrap();
    let holes = run.hole_meshes();
    assert_eq!(holes.len(), 1);
    // Right at the pop only the faces around the rupture point are gone.
    assert!(holes[0].triangles.len() < e.faces && holes[0].triangles.len() > e.faces * 9 / 10);
    let mut last = holes[0].triangles.len();
    let v = run.topology_version;
    run.step().unwrap();
    assert!(
        run.topology_version > v,
        "an opening hole is a topology change"
    );
    while let Some(h) = run.hole_meshes().first().map(|h| h.triangles.len()) {
        assert!(h < last, "the hole grows");
        last = h;
        run.step().unwrap();
    }
    assert!(run.time() >= e.time + 0.01 - 1e-12);
    assert!(run.time() < e.time + 0.01 + 0.0021);
}

#[test]
fn a_bad_target_edge_is_refused() {
    let mut cfg = config(0.002, 0);
    cfg.remesh.target_edge = Some(-1.0);
    let msg = SimRun::new(input(&[B2], &[]), cfg)
        .err()
        .unwrap()
        .to_string();
    assert_eq!(msg, "target_edge must be positive, got -1");
}
