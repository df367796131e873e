//! Blowing a bubble from a wand (issue 15): a `wand:` film blown into with a volume
//! inflow and the jet's push grows, necks, pinches off into one closed bubble that
//! keeps the volume it had at the pinch and drifts away, and leaves a disc on the
//! wand that relaxes flat. Figures are printed for the README
//! (`cargo test -p bubble-sim --test blow -- --nocapture`).

use bubble_sim::dynamics::{Dt, SimParams};
use bubble_sim::run::{BlowConfig, RemeshConfig, RunConfig, RunInput, SimRun, TopologyKind};
use bubble_sim::shapes::{wand, wand_wires};
use glam::DVec3;

fn wand_run(n: u32, blow: BlowConfig) -> SimRun {
    let soup = wand(1.0, n);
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
