//! Blowing a bubble from a wand (issue 15): a `wand:` film blown into with a volume
//! inflow and the jet's push grows, necks, pinches off into one closed bubble that
//! keeps the volume it had at the pinch and drifts away, and leaves a disc on the
//! wand that relaxes flat. Figures are printed for the README
//! (`cargo test -p bubble-sim --test blow -- --nocapture`).

use bubble_sim::dynamics::{Dt, SimParams};
use bubble_sim::run::{
    BlowConfig, RemeshConfig, RunConfig, RunInput, SimRun, StepRecord, TopologyKind,
};
use bubble_sim::shapes::{wand, wand_wires};
use bubble_sim::thickness::ThicknessParams;
use glam::DVec3;

fn wand_run(n: u32, blow: BlowConfig) -> SimRun {
    wand_run_with(n, 500.0, blow, None)
}

/// A `wand:1,n` film at `start_nm`, blown by `blow`, with the film flow `film`.
fn wand_run_with(n: u32, start_nm: f64, blow: BlowConfig, film: Option<ThicknessParams>) -> SimRun {
    let soup = wand(1.0, n);
    let nv = soup.positions.len();
    let input = RunInput {
        component: vec![0; nv],
        thickness_nm: vec![start_nm; nv],
        ior: vec![1.33],
        wires: wand_wires(1.0),
        wire_film: vec![0],
        soup,
        ..RunInput::default()
    };
    let config = RunConfig {
        params: SimParams {
            dt: Dt::Auto,
            damping: 1.0,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: 10,
            ..RemeshConfig::default()
        },
        film,
        blow: vec![Some(blow)],
        ..RunConfig::default()
    };
    SimRun::new(input, config).unwrap()
}

fn centroid(run: &SimRun, c: u32) -> DVec3 {
    let (mut s, mut k) = (DVec3::ZERO, 0.0);
    for (p, &cv) in run.positions().iter().zip(run.component_of_vertex()) {
        if cv == c {
            s += *p;
            k += 1.0;
        }
    }
    s / k
}

#[test]
fn a_blown_wand_film_pinches_off_a_bubble_and_leaves_a_flat_disc() {
    let blow = BlowConfig::default();
    let mut run = wand_run(32, blow);
    let mut pinch = None;
    for _ in 0..3000 {
        let rec = run.step().unwrap_or_else(|e| panic!("step failed: {e}"));
        if let Some(e) = rec
            .topology_events
            .iter()
            .find(|e| e.kind == TopologyKind::Pinch)
        {
            pinch = Some((e.clone(), rec.report.dt));
            break;
        }
    }
    let (event, dt) = pinch.expect("the blown film never pinched off");
    let sim = run.simulation().unwrap();
    assert_eq!(sim.num_components(), 2);
    let (disc, bubble) = (event.regions[0], event.regions[1]);
    assert!(sim.is_open(disc as usize) && !sim.is_open(bubble as usize));
    let v0 = sim.target_volumes()[bubble as usize];
    let d0 = centroid(&run, bubble).z;
    eprintln!(
        "pinch at step {} t {:.3} (dt {dt:.3e}): bubble volume {v0:.4} (radius {:.3}), {} faces removed, {} added, centre at z {d0:.3}",
        event.step,
        event.time,
        (v0 * 3.0 / (4.0 * std::f64::consts::PI)).cbrt(),
        event.faces_removed,
        event.faces_added
    );
    assert!(v0 > 0.5, "a bubble of volume {v0} is a droplet");
    let mut worst: f64 = 0.0;
    for _ in 0..600 {
        run.step().unwrap();
        let sim = run.simulation().unwrap();
        worst = worst.max((sim.volumes()[bubble as usize] - v0).abs() / v0);
    }
    let sim = run.simulation().unwrap();
    let d1 = centroid(&run, bubble).z;
    let pts: Vec<DVec3> = sim
        .positions()
        .iter()
        .zip(sim.component_of_vertex())
        .filter(|(_, &c)| c == disc)
        .map(|(p, _)| *p)
        .collect();
    let flat = pts.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
    eprintln!(
        "600 steps later (t {:.3}): bubble volume off by {worst:.2e} at most, centre at z {d1:.3}; disc {} vertices, off its ring's plane by {flat:.2e} R, area {:.4} = πR² × {:.4}",
        run.time(),
        pts.len(),
        sim.areas()[disc as usize],
        sim.areas()[disc as usize] / std::f64::consts::PI
    );
    assert!(worst < 1e-3, "bubble volume drifted by {worst}");
    assert!(
        d1.abs() > d0.abs() + 0.1,
        "the bubble stayed at the wand: {d0} → {d1}"
    );
    assert!(flat < 0.01, "disc {flat} off flat");
}

/// The window's `i` key: a wand without a scene `blow` is blown while the key is
/// held (its volume grows at the ring-scaled default rate) and let go when it is
/// released (no longer held: it flattens again). A film between two rings is no
/// wand.
#[test]
fn the_key_blows_while_held() {
    let soup = wand(1.0, 24);
    let nv = soup.positions.len();
    let input = RunInput {
        component: vec![0; nv],
        thickness_nm: vec![500.0; nv],
        ior: vec![1.33],
        wires: wand_wires(1.0),
        wire_film: vec![0],
        soup,
        ..RunInput::default()
    };
    let mut run = SimRun::new(input, RunConfig::default()).unwrap();
    assert!(!run.is_blowing());
    assert!(run.set_blowing(true));
    assert!(run.is_blowing());
    for _ in 0..20 {
        run.step().unwrap();
    }
    let sim = run.simulation().unwrap();
    let blown = sim.open_volume(0);
    let want = BlowConfig::default().volume_rate * run.time();
    eprintln!(
        "held 20 steps (t {:.3}): volume {blown:.4}, inflow {want:.4}",
        run.time()
    );
    assert!(sim.held_open_volume(0).is_some());
    assert!(
        (blown - want).abs() < 0.1 * want,
        "volume {blown} vs inflow {want}"
    );
    run.set_blowing(false);
    assert!(!run.is_blowing());
    for _ in 0..400 {
        run.step().unwrap();
    }
    let sim = run.simulation().unwrap();
    assert_eq!(sim.held_open_volume(0), None);
    let left = sim.open_volume(0);
    assert!(
        left.abs() < 0.05 * blown,
        "released film kept volume {left} of {blown}"
    );
    // Rings have two wires: nothing to blow.
    let soup = bubble_sim::shapes::rings(1.0, 1.0, 24);
    let nv = soup.positions.len();
    let input = RunInput {
        component: vec![0; nv],
        thickness_nm: vec![500.0; nv],
        ior: vec![1.33],
        wires: bubble_sim::shapes::rings_wires(1.0, 1.0),
        wire_film: vec![0, 0],
        soup,
        ..RunInput::default()
    };
    let mut rings = SimRun::new(input, RunConfig::default()).unwrap();
    assert!(!rings.set_blowing(true));
    let bad = RunConfig {
        blow: vec![Some(BlowConfig::default())],
        ..RunConfig::default()
    };
    let soup = bubble_sim::shapes::rings(1.0, 1.0, 24);
    let nv = soup.positions.len();
    let input = RunInput {
        component: vec![0; nv],
        thickness_nm: vec![500.0; nv],
        ior: vec![1.33],
        wires: bubble_sim::shapes::rings_wires(1.0, 1.0),
        wire_film: vec![0, 0],
        soup,
        ..RunInput::default()
    };
    let msg = SimRun::new(input, bad).err().unwrap().to_string();
    assert_eq!(
        msg,
        "wire film 0: blow needs a film on one ring (a wand), this one spans 2 wires"
    );
}

/// `Σ h·A` over the faces of component `c` (all with `None`), `A` a third of each
/// face's area per corner: the stats' measure, computed here from the mesh.
fn liquid(run: &SimRun, c: Option<u32>) -> f64 {
    let (x, h, comp) = (
        run.positions(),
        &run.thickness_nm,
        run.component_of_vertex(),
    );
    run.triangles()
        .iter()
        .filter(|t| c.is_none_or(|c| comp[t[0] as usize] == c))
        .map(|t| {
            let [a, b, d] = t.map(|v| x[v as usize]);
            (b - a).cross(d - a).length() / 6.0 * t.iter().map(|&v| h[v as usize]).sum::<f64>()
        })
        .sum()
}

fn area_of(run: &SimRun, c: u32) -> f64 {
    let (x, comp) = (run.positions(), run.component_of_vertex());
    run.triangles()
        .iter()
        .filter(|t| comp[t[0] as usize] == c)
        .map(|t| {
            let [a, b, d] = t.map(|v| x[v as usize]);
            0.5 * (b - a).cross(d - a).length()
        })
        .sum()
}

/// A wand film with blow.toml's film flow (drainage under gravity, swirl), blown
/// with the meniscus drawing film at `film_nm` (`None`: Frankel's law).
fn fed_wand_run(n: u32, start_nm: f64, film_nm: Option<f64>) -> SimRun {
    let film = ThicknessParams {
        gravity: Some([0.0, -9.81, 0.0]),
        drainage: 2e-4,
        swirl_strength: 0.08,
        swirl_scale: 0.3,
        ..ThicknessParams::default()
    };
    let blow = BlowConfig {
        film_nm,
        ..BlowConfig::default()
    };
    wand_run_with(n, start_nm, blow, Some(film))
}

/// The liquid accounting of a run: what the film holds now against what it started
/// with, plus what the menisci gave, less what left (removed films, the wires'
/// menisci, evaporation).
fn balance(run: &SimRun, initial: f64, rec: &StepRecord) -> f64 {
    let now = liquid(run, None);
    let expected = initial + rec.liquid_supplied
        - rec.liquid_removed
        - rec.wire_absorbed_volume
        - rec.evaporated_volume;
    (now - expected).abs() / initial
}

/// The meniscus feeds the growing film: blown from a disc of area πR² into a bubble
/// of area ~5πR², a film drawn at the thickness it started with keeps it (without
/// the feed it would thin to a fifth, as ∫h dA is conserved), so the bubble that
/// pinches off has its mean thickness within the drainage's redistribution of it.
/// Closed, without evaporation, the bubble then keeps its liquid, so its mean stays
/// while its area rounds off (and it is far from black: drainage at 800 nm moves
/// liquid at ~1e-3 units/s, too slow to empty any part of it in a second).
/// The accounting balances at every step (to 1e-9 of the liquid), and the pinch's
/// `liquid_removed` is what the film lost in that step, measured here on the mesh.
#[test]
fn a_fed_blown_bubble_keeps_its_thickness_and_the_liquid_balances() {
    let h0 = 800.0;
    let mut run = fed_wand_run(32, h0, Some(h0));
    run.flush_film().unwrap();
    let initial = liquid(&run, None);
    let mut last = (initial, 0.0, 0.0, 0.0);
    let mut pinch = None;
    for _ in 0..3000 {
        let rec = run.step().unwrap_or_else(|e| panic!("step failed: {e}"));
        run.flush_film().unwrap();
        let err = balance(&run, initial, &rec);
        assert!(
            err < 1e-9,
            "step {}: balance off by {err:.2e}",
            rec.report.step
        );
        assert!(rec.liquid_removed >= 0.0);
        let now = liquid(&run, None);
        if let Some(e) = rec
            .topology_events
            .iter()
            .find(|e| e.kind == TopologyKind::Pinch)
        {
            let lost = last.0 + (rec.liquid_supplied - last.1)
                - (rec.wire_absorbed_volume - last.2)
                - (rec.evaporated_volume - last.3)
                - now;
            eprintln!(
                "pinch at t {:.3}: band liquid {:.4e}, the film lost {lost:.4e} in the step; supplied {:.4e} of initial {initial:.4e}",
                e.time, e.liquid_removed, rec.liquid_supplied
            );
            assert!(e.liquid_removed > 0.0);
            assert!(
                (lost - e.liquid_removed).abs() < 1e-9 * initial,
                "lost {lost} vs event {}",
                e.liquid_removed
            );
            pinch = Some(e.regions[1]);
            break;
        }
        last = (
            now,
            rec.liquid_supplied,
            rec.wire_absorbed_volume,
            rec.evaporated_volume,
        );
    }
    let bubble = pinch.expect("the blown film never pinched off");
    let (l0, a0) = (liquid(&run, Some(bubble)), area_of(&run, bubble));
    let t0 = run.time();
    eprintln!(
        "bubble at pinch: area {a0:.3} (disc {:.3}), mean {:.0} nm",
        std::f64::consts::PI,
        l0 / a0
    );
    assert!(a0 > 3.0 * std::f64::consts::PI, "bubble area {a0}");
    assert!(
        (l0 / a0 - h0).abs() < 0.25 * h0,
        "mean {} nm at the pinch, fed at {h0}",
        l0 / a0
    );
    let mut black: f64 = 0.0;
    while run.time() < t0 + 1.0 {
        let rec = run.step().unwrap();
        run.flush_film().unwrap();
        assert!(balance(&run, initial, &rec) < 1e-9);
        let l = liquid(&run, Some(bubble));
        assert!(
            (l - l0).abs() < 1e-9 * l0,
            "closed bubble liquid {l0} -> {l}"
        );
        let (x, comp, h) = (
            run.positions(),
            run.component_of_vertex(),
            &run.thickness_nm,
        );
        let (mut thin, mut all) = (0.0, 0.0);
        for t in run.triangles() {
            if comp[t[0] as usize] != bubble {
                continue;
            }
            let [a, b, d] = t.map(|v| x[v as usize]);
            let third = (b - a).cross(d - a).length() / 6.0;
            for &v in t {
                all += third;
                if h[v as usize] < 100.0 {
                    thin += third;
                }
            }
        }
        black = black.max(thin / all);
    }
    let mean = liquid(&run, Some(bubble)) / area_of(&run, bubble);
    eprintln!(
        "1 s after the pinch: mean {mean:.0} nm, at most {:.2}% of the area under 100 nm",
        100.0 * black
    );
    assert!((100.0..1500.0).contains(&mean), "mean {mean} nm");
    assert!(black < 0.01, "{black} of the bubble under 100 nm");
    // Popped, it takes its liquid with it: the pop's `liquid_removed`, and the
    // run's total, grow by what the bubble held.
    let held = liquid(&run, Some(bubble));
    let removed_before = run.step().unwrap().liquid_removed;
    run.flush_film().unwrap();
    let held_now = liquid(&run, Some(bubble));
    let id = run.bubble_ids()[bubble as usize];
    let event = run
        .pop(id, bubble_sim::run::BurstReason::User)
        .unwrap()
        .expect("the bubble is there");
    assert!((held_now - held).abs() < 1e-9 * held);
    assert!(
        (event.liquid_removed - held_now).abs() < 1e-12 * held_now,
        "pop removed {} of {held_now}",
        event.liquid_removed
    );
    let rec = run.step().unwrap();
    run.flush_film().unwrap();
    assert!((rec.liquid_removed - removed_before - held_now).abs() < 1e-12 * initial);
    assert!(balance(&run, initial, &rec) < 1e-9);
}
