//! A film between two coaxial rings relaxes to the catenoid `r(y) = a cosh(y/a)`
//! with `R = a cosh(h/a)`: the analytic minimal surface, reached by the damped
//! dynamics with pinned boundaries and remeshing that keeps the boundary on the
//! rings, the way the app runs it.

use bubble_sim::dynamics::{Dt, SimParams, Simulation};
use bubble_sim::mesh::HalfedgeMesh;
use bubble_sim::remesh::RemeshParams;
use bubble_sim::shapes::{parse_builtin, rings, rings_wires};
use bubble_sim::wire::Wire;
use glam::DVec3;

mod common;
use common::remesh_sim;

/// `h/a` at the minimum of `a cosh(h/a)`: the root of `t tanh t = 1`.
const T_CRITICAL: f64 = 1.199_678_640_257_734;

/// The stable catenoid's neck radius `a` (the larger root of `a cosh(h/a) = R`),
/// by bisection between the fold `a = h/t*` (where `a cosh(h/a)` is smallest)
/// and `a = R` (where it exceeds `R`).
fn catenoid_neck(radius: f64, h: f64) -> f64 {
    let g = |a: f64| a * (h / a).cosh() - radius;
    let (mut lo, mut hi) = (h / T_CRITICAL, radius);
    assert!(
        g(lo) < 0.0,
        "h/R = {} is past the critical ratio",
        h / radius
    );
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Relaxes `sim` with remeshing every `every` steps (velocities carried
/// mass-weighted, as bubble_sim::run's remesher does) until `probe` (a shape
/// figure such as the neck radius) changes by less than `tol` over 50 steps, or
/// `max_steps` ran out; returns the steps taken.
///
/// Rest is judged on the shape, not on the speed: remeshing's tangential smoothing
/// and the cotangent Laplacian's tangential part trade vertices back and forth
/// along the surface forever (a cycle of ~1e-3 with the surface itself still), so
/// the fastest vertex never comes to zero.
fn relax(
    sim: &mut Simulation,
    remesh: &RemeshParams,
    every: u64,
    probe: impl Fn(&Simulation) -> f64,
    tol: f64,
    max_steps: u64,
) -> u64 {
    let mut last = probe(sim);
    for step in 1..=max_steps {
        sim.step()
            .unwrap_or_else(|e| panic!("step {step} failed: {e}"));
        if every > 0 && step % every == 0 {
            remesh_sim(sim, remesh);
        }
        if step % 50 == 0 {
            let now = probe(sim);
            if (now - last).abs() < tol {
                return step;
            }
            last = now;
        }
    }
    max_steps
}

/// Largest distance of a pinned vertex from its nearest wire.
fn off_wire(sim: &Simulation, wires: &[Wire]) -> f64 {
    sim.pinned()
        .iter()
        .map(|&v| {
            let p = sim.positions()[v as usize];
            wires
                .iter()
                .map(|w| w.distance(p))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Neck radius from a least-squares fit `r = c₀ + c₂ y²` to the vertices with
/// `|y| < band` (the catenoid's Taylor series, even in `y`).
fn fitted_neck(positions: &[DVec3], band: f64) -> f64 {
    let (mut s0, mut s2, mut s4, mut r0, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in positions.iter().filter(|p| p.y.abs() < band) {
        let (r, y2) = ((p.x * p.x + p.z * p.z).sqrt(), p.y * p.y);
        s0 += 1.0;
        s2 += y2;
        s4 += y2 * y2;
        r0 += r;
        r2 += r * y2;
    }
    assert!(s0 >= 3.0, "no vertices near the neck");
    (r0 * s4 - r2 * s2) / (s0 * s4 - s2 * s2)
}

/// Largest `|r/(a cosh(y/a)) − 1|` over the vertices with `|y| ≤ y_max`.
fn profile_error(positions: &[DVec3], a: f64, y_max: f64) -> f64 {
    positions
        .iter()
        .filter(|p| p.y.abs() <= y_max)
        .map(|p| ((p.x * p.x + p.z * p.z).sqrt() / (a * (p.y / a).cosh()) - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn rings_relax_to_the_catenoid() {
    let (radius, h) = (1.0, 0.5);
    let a = catenoid_neck(radius, h);
    // The analytic side of the test: the root really solves R = a cosh(h/a) and is
    // the larger one (left of it lies the fold at h/t*).
    assert!((a * (h / a).cosh() - radius).abs() < 1e-12);
    assert!(
        a > h / T_CRITICAL && (a - 0.848_338).abs() < 1e-5,
        "a = {a}"
    );

    // Start coarser than the target so the first remeshing splits every boundary
    // edge: without the wires those vertices would land on the chords, 0.5% inside.
    let name = format!("rings:{radius},{},32", 2.0 * h);
    let soup = parse_builtin(&name).unwrap().unwrap();
    let wires = bubble_sim::shapes::builtin_wires(&name);
    assert_eq!(wires, rings_wires(radius, 2.0 * h));
    let n = soup.positions.len();
    let target_edge = 2.0 * std::f64::consts::PI * radius / 64.0;
    let mut sim = Simulation::with_params(
        soup,
        vec![0; n],
        SimParams {
            dt: Dt::Auto,
            damping: 4.0,
            ..SimParams::default()
        },
    )
    .unwrap();
    assert!(sim.is_open(0) && sim.open_components() == [true]);
    assert_eq!(sim.pinned().len(), 64);
    let remesh = RemeshParams {
        target_edge: Some(target_edge),
        wires: wires.clone(),
        ..RemeshParams::default()
    };
    remesh_sim(&mut sim, &remesh);
    let steps = relax(
        &mut sim,
        &remesh,
        10,
        |s| fitted_neck(s.positions(), 0.2),
        1e-6,
        2000,
    );
    assert!(steps < 2000, "not at rest after {steps} steps");

    let x = sim.positions();
    let neck = fitted_neck(x, 0.2);
    let neck_err = (neck - a).abs() / a;
    let profile = profile_error(x, a, h);
    let off = off_wire(&sim, &wires);
    eprintln!(
        "catenoid h/R {h}: {steps} steps, {} vertices, neck {neck:.6} vs a {a:.6} \
         ({:.3}%), profile error {:.3}%, boundary off the rings {off:e}",
        x.len(),
        neck_err * 100.0,
        profile * 100.0
    );
    // Far from the cylinder it started as (the neck shrank by 15%)...
    assert!(neck_err < 0.01, "neck {neck} vs a {a}");
    // ... and the catenoid all the way to the rings.
    assert!(profile < 0.015, "profile off by {profile}");
    // The rim ends exactly on the wires, with the two boundary loops intact.
    assert!(off < 1e-9 * radius, "boundary {off} off the rings");
    let mesh =
        HalfedgeMesh::from_compact(sim.positions(), sim.triangles(), sim.component_of_vertex())
            .unwrap();
    mesh.validate().unwrap();
    assert_eq!(mesh.boundary_loops().len(), 2);
    assert_eq!(mesh.euler_characteristic(), 0);
    let on_ring = |s: f64| {
        sim.pinned()
            .iter()
            .filter(|&&v| (sim.positions()[v as usize].y - s * h).abs() < 1e-12)
            .count()
    };
    assert_eq!(on_ring(-1.0) + on_ring(1.0), sim.pinned().len());
    assert!(on_ring(-1.0) >= 60 && on_ring(1.0) >= 60);
}

/// The HGF-style scripted wire: rings pulled apart from h = 0.4 to 0.5 while the
/// film is stepping, the remesher's wires carried along with the same map; the
/// film follows without blowing up and settles on the catenoid of the new gap.
#[test]
fn moving_rings_carry_the_film() {
    let (radius, h0, h1) = (1.0, 0.4, 0.5);
    let soup = rings(radius, 2.0 * h0, 48);
    let n = soup.positions.len();
    let mut sim = Simulation::with_params(
        soup,
        vec![0; n],
        SimParams {
            damping: 4.0,
            ..SimParams::default()
        },
    )
    .unwrap();
    let mut remesh = RemeshParams {
        target_edge: Some(std::f64::consts::TAU * radius / 48.0),
        wires: rings_wires(radius, 2.0 * h0),
        ..RemeshParams::default()
    };
    let moves = 50;
    let dy = (h1 - h0) / moves as f64;
    for step in 1..=moves {
        let away = |p: DVec3| p + DVec3::Y * (dy * p.y.signum());
        sim.move_pinned(|_, p| away(p)).unwrap();
        remesh.wires = remesh.wires.iter().map(|w| w.transformed(away)).collect();
        sim.step()
            .unwrap_or_else(|e| panic!("step {step} with the wire moving: {e}"));
        if step % 10 == 0 {
            remesh_sim(&mut sim, &remesh);
        }
    }
    // The wires moved as analytic circles, to the new gap.
    assert_eq!(remesh.wires.len(), 2);
    for (w, want) in remesh.wires.iter().zip(rings_wires(radius, 2.0 * h1)) {
        let (
            Wire::Circle {
                center, radius: r, ..
            },
            Wire::Circle { center: c1, .. },
        ) = (w, &want)
        else {
            panic!("a translated circle stays a circle")
        };
        assert!((*center - *c1).length() < 1e-12 && (r - radius).abs() < 1e-12);
    }
    let steps = relax(
        &mut sim,
        &remesh,
        10,
        |s| fitted_neck(s.positions(), 0.2),
        1e-6,
        2000,
    );
    let a = catenoid_neck(radius, h1);
    let neck = fitted_neck(sim.positions(), 0.2);
    let off = off_wire(&sim, &remesh.wires);
    eprintln!("moved rings: settled after {steps} steps, neck {neck:.6} vs a {a:.6}, off {off:e}");
    assert!(steps < 2000);
    assert!((neck - a).abs() < 0.01 * a, "neck {neck} vs a {a}");
    assert!(off < 1e-9 * radius, "boundary {off} off the moved rings");
}
