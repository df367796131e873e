//! Open films on wires: pinned boundaries under both integrators and both volume
//! corrections, next to a closed bubble in the same simulation; the pin API.
//! (Moving wires are tested with the catenoid, whose shape is known.)

use bubble_sim::dynamics::{Dt, Integrator, SimError, SimParams, Simulation, VolumeCorrection};
use bubble_sim::remesh::{remesh_compact, RemeshParams, VertexAttributes};
use bubble_sim::shapes::{icosphere, parse_builtin, wand};
use bubble_sim::TriangleSoup;
use glam::DVec3;

mod common;
use common::remesh_sim;

/// A wand (open, component 0) and a bubble beside it (closed, component 1).
fn wand_and_bubble() -> (TriangleSoup, Vec<u32>) {
    let mut soup = wand(1.0, 48);
    let mut comp = vec![0; soup.positions.len()];
    let mut ball = icosphere(2);
    ball.transform(0.5, DVec3::new(3.0, 0.0, 0.0));
    soup.append(&ball);
    comp.resize(soup.positions.len(), 1);
    (soup, comp)
}

/// An off-plane bump on the wand's disc, `0.1 (1 − r²)(1 + x + y²/2)`: zero on the
/// rim, no symmetry.
fn bump(soup: &mut TriangleSoup, n_wand: usize) {
    for p in &mut soup.positions[..n_wand] {
        let r2 = p.x * p.x + p.y * p.y;
        p.z += 0.1 * (1.0 - r2) * (1.0 + p.x + 0.5 * p.y * p.y);
    }
}

/// Any off-plane bump of a disc spanning a flat ring relaxes back to the plane
/// (the flat disc is the least area), with the rim held bit for bit and the
/// bubble beside it keeping its volume.
#[test]
fn wand_film_flattens_with_either_integrator() {
    for integrator in [Integrator::SemiImplicit, Integrator::Implicit] {
        let (mut soup, comp) = wand_and_bubble();
        let n_wand = comp.iter().filter(|&&c| c == 0).count();
        bump(&mut soup, n_wand);
        let start = soup.positions.clone();
        let mut sim = Simulation::with_params(
            soup,
            comp,
            SimParams {
                dt: Dt::Auto,
                damping: 4.0,
                gravity: DVec3::ZERO,
                integrator,
                ..SimParams::default()
            },
        )
        .unwrap();
        assert_eq!(sim.open_components(), [true, false]);
        assert_eq!(sim.pinned().len(), 48);
        assert!(sim.pinned().iter().all(|&v| (v as usize) < n_wand));
        assert_eq!(sim.target_volumes()[0], 0.0);
        let v_ball = sim.target_volumes()[1];
        let what = format!("{integrator:?}");
        let mut steps = 0;
        let mut zmax = f64::INFINITY;
        while zmax > 1e-8 && steps < 1000 {
            let r = sim
                .step()
                .unwrap_or_else(|e| panic!("{what}: step {steps}: {e}"));
            assert!(
                r.volume_error < 1e-8,
                "{what}: bubble volume off by {}",
                r.volume_error
            );
            steps += 1;
            zmax = sim.positions()[..n_wand]
                .iter()
                .map(|p| p.z.abs())
                .fold(0.0, f64::max);
        }
        eprintln!(
            "{what}: flat to {zmax:e} after {steps} steps, t = {:.3}",
            sim.time()
        );
        assert!(zmax <= 1e-8, "{what}: still {zmax} off the plane");
        for &v in sim.pinned() {
            let v = v as usize;
            assert_eq!(sim.positions()[v], start[v], "{what}: rim vertex {v} moved");
            assert_eq!(sim.velocities()[v], DVec3::ZERO);
        }
        // The film lies flat on the disc it started over: the inscribed polygon.
        let polygon = 0.5 * 48.0 * (std::f64::consts::TAU / 48.0).sin();
        assert!(
            (sim.areas()[0] - polygon).abs() < 1e-6,
            "{what}: area {}",
            sim.areas()[0]
        );
        assert!((sim.volumes()[1] - v_ball).abs() < 1e-8 * v_ball);
    }
}

/// Neither volume correction touches an open film: at a fixed step the wand
/// moves exactly as it does alone, whichever correction holds the bubble beside
/// it (bit for bit with the per-vertex semi-implicit pass; to the solver
/// tolerance with the implicit one, whose CG sums run over both).
#[test]
fn volume_corrections_leave_open_films_alone() {
    for integrator in [Integrator::SemiImplicit, Integrator::Implicit] {
        let params = SimParams {
            dt: Dt::Fixed(0.02),
            damping: 2.0,
            integrator,
            ..SimParams::default()
        };
        let run = |soup: TriangleSoup, comp: Vec<u32>, correction| {
            let mut sim = Simulation::with_params(
                soup,
                comp,
                SimParams {
                    volume_correction: correction,
                    ..params
                },
            )
            .unwrap();
            for _ in 0..100 {
                sim.step().unwrap();
            }
            sim.positions().to_vec()
        };
        let (mut soup, comp) = wand_and_bubble();
        let n_wand = comp.iter().filter(|&&c| c == 0).count();
        bump(&mut soup, n_wand);
        let alone = TriangleSoup::new(
            soup.positions[..n_wand].to_vec(),
            soup.triangles
                .iter()
                .filter(|t| (t[0] as usize) < n_wand)
                .copied()
                .collect(),
        );
        let reference = run(alone, vec![0; n_wand], VolumeCorrection::Normal);
        // It did move: the bump is relaxing.
        assert!(reference.iter().map(|p| p.z).fold(0.0, f64::max) < 0.05);
        for correction in [VolumeCorrection::Normal, VolumeCorrection::Scale] {
            let x = run(soup.clone(), comp.clone(), correction);
            let diff = reference
                .iter()
                .zip(&x[..n_wand])
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f64::max);
            let tol = match integrator {
                Integrator::SemiImplicit => 0.0,
                Integrator::Implicit => 1e-8,
            };
            assert!(
                diff <= tol,
                "{integrator:?}/{correction:?}: wand differs by {diff}"
            );
        }
    }
}

#[test]
fn pins_api() {
    let (soup, comp) = wand_and_bubble();
    let mut sim = Simulation::new(soup.clone(), comp.clone()).unwrap();
    assert!(sim.is_open(0) && !sim.is_open(1) && !sim.is_open(7));
    let rim = sim.pinned()[3];
    assert!(sim.is_pinned(rim as usize) && !sim.is_pinned(0));
    // A non-finite wire position is refused and changes nothing.
    let before = sim.positions().to_vec();
    let err = sim
        .move_pinned(|v, p| if v == rim { DVec3::NAN } else { p + DVec3::Z })
        .unwrap_err();
    assert_eq!(err, SimError::NonFinitePinned { vertex: rim });
    assert_eq!(sim.positions(), &before[..]);
    // Only the pinned vertices move.
    sim.move_pinned(|_, p| p + DVec3::Z).unwrap();
    for (v, (p, q)) in sim.positions().iter().zip(&before).enumerate() {
        let want = if sim.is_pinned(v) { *q + DVec3::Z } else { *q };
        assert_eq!(*p, want);
    }
    // An open film's target volume is ignored; a closed one's must be positive.
    sim.set_target_volumes(vec![-1.0, 0.5]).unwrap();
    assert!(sim.set_target_volumes(vec![0.0, 0.0]).is_err());
    // Remeshing finds the rim afresh: a finer rim pins more vertices.
    let mut sim = Simulation::new(soup, comp).unwrap();
    remesh_sim(
        &mut sim,
        &RemeshParams {
            target_edge: Some(0.05),
            wires: bubble_sim::shapes::builtin_wires("wand:1"),
            ..RemeshParams::default()
        },
    );
    // 48 rim edges of 0.13 split once into 96 (under 4/3 of the target), each new
    // vertex on the ring rather than its chord.
    assert_eq!(sim.pinned().len(), 96);
    for &v in sim.pinned() {
        let p = sim.positions()[v as usize];
        assert!((p.length() - 1.0).abs() < 1e-12 && p.z == 0.0);
    }
    assert_eq!(sim.open_components(), [true, false]);
    // The closed bubble is unchanged in kind: a closed mesh alone pins nothing.
    let ball = parse_builtin("icosphere:2").unwrap().unwrap();
    let n = ball.positions.len();
    let sim = Simulation::new(ball, vec![0; n]).unwrap();
    assert!(sim.pinned().is_empty() && sim.open_components() == [false]);
}

/// With `pin_boundary` off the remesher slides rim vertices along the boundary;
/// given the wire it puts them back on the ring, where sliding along the chords
/// alone would cut inside it.
#[test]
fn sliding_rim_vertices_stay_on_the_wire() {
    let off_circle = |wires| {
        let soup = wand(1.0, 24);
        let (mut positions, mut triangles) = (soup.positions, soup.triangles);
        let mut component = vec![0; positions.len()];
        remesh_compact(
            &mut positions,
            &mut triangles,
            &mut component,
            &mut VertexAttributes::new(),
            &RemeshParams {
                target_edge: Some(0.1),
                pin_boundary: false,
                wires,
                ..RemeshParams::default()
            },
        )
        .unwrap();
        let mesh = bubble_sim::mesh::HalfedgeMesh::from_compact(&positions, &triangles, &component)
            .unwrap();
        mesh.validate().unwrap();
        let rim: Vec<_> = mesh.boundary_loops().concat();
        assert!(rim.len() > 24, "the rim was refined");
        rim.iter()
            .map(|&h| {
                let p = mesh.position(mesh.tail(h));
                (p.length() - 1.0).abs() + p.z.abs()
            })
            .fold(0.0, f64::max)
    };
    let with = off_circle(bubble_sim::shapes::builtin_wires("wand:1"));
    let without = off_circle(Vec::new());
    assert!(with < 1e-12, "{with} off the ring with the wire");
    assert!(without > 1e-4, "only {without} off the ring without it");
}
