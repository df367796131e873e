//! Foams in the dynamics: HGF's region volume solve on the six-bubble sample, a
//! labelled single bubble against the manifold path and against Young–Laplace, and a
//! box split by a wall.

use std::collections::HashMap;
use std::path::Path;

use bubble_sim::dynamics::{Dt, Integrator, SimError, SimParams, Simulation};
use bubble_sim::foam::{FaceLabels, FoamError, LabelledSoup};
use bubble_sim::geometry::{apply_laplacian, lumped_mass, Topology};
use bubble_sim::io::load_labelled_obj;
use bubble_sim::shapes::icosphere;
use bubble_sim::TriangleSoup;
use glam::DVec3;

fn hgf_foam() -> LabelledSoup {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/foams/hgf/6bubbles.obj");
    load_labelled_obj(&path).unwrap()
}

fn foam_sim(foam: LabelledSoup, params: SimParams) -> Simulation {
    let (soup, labels) = foam.split();
    let comp = soup.vertex_components();
    Simulation::with_labels(soup, comp, labels, params).unwrap()
}

/// Largest relative error of the closed regions' volumes, measured independently
/// of the simulation's own sums ([`LabelledSoup::region_volumes`], about the origin).
fn independent_error(sim: &Simulation) -> f64 {
    let volumes = sim.to_labelled_soup().unwrap().region_volumes();
    let targets = sim.region_targets();
    (1..volumes.len() as u32)
        .filter(|&r| sim.is_closed_region(r))
        .map(|r| ((volumes[r as usize] - targets[r as usize]) / targets[r as usize]).abs())
        .fold(0.0, f64::max)
}

fn diameter(p: &[DVec3]) -> f64 {
    let (lo, hi) = p
        .iter()
        .fold((p[0], p[0]), |(lo, hi), &q| (lo.min(q), hi.max(q)));
    (hi - lo).length()
}

#[test]
fn hgf_sample_holds_every_bubble_for_200_steps() {
    let mut sim = foam_sim(hgf_foam(), SimParams::default());
    // Plateau borders (3 and 4 faces per edge) are interior: nothing is pinned.
    assert!(sim.pinned().is_empty());
    assert_eq!(sim.num_components(), 1);
    let closed: Vec<u32> = (0..11).filter(|&r| sim.is_closed_region(r)).collect();
    assert_eq!(closed, vec![1, 3, 4, 5, 6, 7]);
    let start = sim.positions().to_vec();
    let size = diameter(&start);
    let border = sim.border_vertices().to_vec();
    assert!(!border.is_empty() && sim.corner_count() > 0);
    let area0 = sim.areas()[0];
    let (mut worst, mut iterations, mut max_iterations) = (0.0f64, 0, 0);
    let (mut solve_ms, mut step_ms) = (Vec::new(), Vec::new());
    for _ in 0..200 {
        let r = sim.step().unwrap();
        assert!(
            r.volume_error < 1e-9,
            "step {}: {:e}",
            r.step,
            r.volume_error
        );
        let e = independent_error(&sim);
        assert!(e < 1e-9, "step {}: independent error {e:e}", r.step);
        assert_eq!(r.region_volumes, sim.region_volumes());
        worst = worst.max(e);
        iterations += r.volume_iterations;
        max_iterations = max_iterations.max(r.volume_iterations);
        solve_ms.push(r.volume_ms);
        step_ms.push(r.step_ms);
    }
    let moved = |vs: &mut dyn Iterator<Item = usize>| {
        vs.map(|v| (sim.positions()[v] - start[v]).length())
            .fold(0.0, f64::max)
    };
    let border_move = moved(&mut border.iter().map(|&v| v as usize));
    let any_move = moved(&mut (0..start.len()));
    solve_ms.sort_by(f64::total_cmp);
    step_ms.sort_by(f64::total_cmp);
    println!(
        "6bubbles, 200 steps: worst volume error {worst:.2e}, {:.2} solves per step (max {max_iterations}), area {area0:.6} -> {:.6}, border vertices moved ≤ {:.2e} (all ≤ {:.2e}) of size {size:.3}; median step {:.3} ms, of it the volume correction {:.3} ms",
        iterations as f64 / 200.0,
        sim.areas()[0],
        border_move,
        any_move,
        step_ms[100],
        solve_ms[100],
    );
    assert!(sim.areas()[0] < area0);
    assert!(border_move < 0.02 * size, "border moved {border_move}");
    let p = sim.region_pressures();
    for &r in &closed {
        assert!(p[r as usize] > 0.0, "region {r} pressure {}", p[r as usize]);
    }
    assert_eq!(p[0], 0.0);
}

/// With strong damping and a step well inside the stability limit the flow is a
/// gradient flow of the area at fixed volumes: every step lowers it. (With
/// `Dt::Auto` the step sits at half the limit, where the stiffest modes ring and
/// single steps may raise the area a little.)
#[test]
fn hgf_sample_area_decreases_monotonically_when_damped() {
    let params = SimParams {
        damping: 50.0,
        dt: Dt::Fixed(5e-4),
        ..SimParams::default()
    };
    let mut sim = foam_sim(hgf_foam(), params);
    let mut area = sim.areas()[0];
    for _ in 0..100 {
        let r = sim.step().unwrap();
        assert!(
            r.area < area,
            "step {}: area {} after {area}",
            r.step,
            r.area
        );
        assert!(r.volume_error < 1e-9);
        area = r.area;
    }
}

#[test]
fn hgf_sample_implicit_integrator_holds_the_volumes() {
    let params = SimParams {
        integrator: Integrator::Implicit,
        ..SimParams::default()
    };
    let mut sim = foam_sim(hgf_foam(), params);
    for _ in 0..20 {
        let r = sim.step().unwrap();
        assert!(r.volume_error < 1e-9 && r.cg_iterations > 0);
        assert!(independent_error(&sim) < 1e-9);
    }
}

/// The semi-implicit step bound is Gershgorin's on `M⁻¹L`, summed over every face
/// at a vertex; at borders (3–4 faces per edge) it must still bound the true largest
/// eigenvalue, found here by power iteration.
#[test]
fn stability_bound_holds_at_plateau_borders() {
    let foam = hgf_foam();
    let mut sim = foam_sim(foam.clone(), SimParams::default());
    let bound = 4.0 / sim.stable_dt().powi(2); // σ = 1: dt = 2/√λ
    let (x, t) = (&foam.soup.positions, &foam.soup.triangles);
    let topo = Topology::new(x.len(), t).unwrap();
    let mass = lumped_mass(x, t, &topo);
    let mut v: Vec<DVec3> = (0..x.len())
        .map(|i| {
            DVec3::new(
                (i % 7) as f64 - 3.0,
                (i % 5) as f64 - 2.0,
                (i % 3) as f64 - 1.0,
            )
        })
        .collect();
    let mut lv = vec![DVec3::ZERO; x.len()];
    let mut lambda = 0.0;
    for _ in 0..300 {
        apply_laplacian(x, t, &topo, &v, &mut lv);
        // u = −M⁻¹ L v; Rayleigh quotient in the M inner product.
        let u: Vec<DVec3> = lv.iter().zip(&mass).map(|(l, m)| -*l / *m).collect();
        let num: f64 = u
            .iter()
            .zip(&v)
            .zip(&mass)
            .map(|((u, v), m)| u.dot(*v) * m)
            .sum();
        let den: f64 = v.iter().zip(&mass).map(|(v, m)| v.dot(*v) * m).sum();
        lambda = num / den;
        let norm = u.iter().map(|u| u.length_squared()).sum::<f64>().sqrt();
        v = u.iter().map(|u| *u / norm).collect();
    }
    println!("6bubbles: λ_max ≈ {lambda:.1}, Gershgorin bound {bound:.1}");
    assert!(lambda <= bound * (1.0 + 1e-9), "{lambda} > {bound}");
    assert!(
        lambda > 0.2 * bound,
        "bound {bound} far too loose for {lambda}"
    );
}

fn sphere_labels(soup: &TriangleSoup) -> FaceLabels {
    FaceLabels::single_bubble(soup.triangles.len())
}

#[test]
fn single_bubble_pressure_is_two_sigma_over_r() {
    for (sigma, radius) in [(1.0, 1.0), (0.5, 2.0)] {
        let mut soup = icosphere(5);
        soup.transform(radius, DVec3::new(0.3, -0.2, 0.1));
        let n = soup.positions.len();
        let labels = sphere_labels(&soup);
        let params = SimParams {
            surface_tension: sigma,
            ..SimParams::default()
        };
        let sim = Simulation::with_labels(soup, vec![0; n], labels, params).unwrap();
        let p = sim.region_pressures();
        let expected = 2.0 * sigma / radius;
        println!(
            "icosphere(5), σ {sigma}, R {radius}: Δp {:.6} (2σ/R = {expected})",
            p[1]
        );
        assert!(
            (p[1] / expected - 1.0).abs() < 0.01,
            "{} vs {expected}",
            p[1]
        );
        assert_eq!(p[0], 0.0);
    }
}

/// One bubble labelled [1, 0] runs the foam path; it must follow the manifold path
/// (same directions, same tolerance), from a stretched start so that it moves.
#[test]
fn labelled_single_bubble_follows_the_manifold_path() {
    let mut soup = icosphere(3);
    for p in &mut soup.positions {
        p.x *= 1.3;
    }
    let n = soup.positions.len();
    let labels = sphere_labels(&soup);
    let mut plain = Simulation::new(soup.clone(), vec![0; n]).unwrap();
    let mut foam = Simulation::with_labels(soup, vec![0; n], labels, SimParams::default()).unwrap();
    assert!((foam.region_targets()[1] / plain.target_volumes()[0] - 1.0).abs() < 1e-12);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        let (a, b) = (plain.step().unwrap(), foam.step().unwrap());
        assert!((a.dt / b.dt - 1.0).abs() < 1e-9);
        assert!(b.volume_error < 1e-9 && a.volume_error < 1e-9);
        assert!((b.volume / a.volume - 1.0).abs() < 1e-9);
        assert!((b.area / a.area - 1.0).abs() < 1e-9);
        let d = plain
            .positions()
            .iter()
            .zip(foam.positions())
            .map(|(p, q)| (*p - *q).length())
            .fold(0.0, f64::max);
        worst = worst.max(d);
    }
    println!("labelled vs plain icosphere(3), 100 steps: positions differ by ≤ {worst:.2e}");
    assert!(worst < 1e-8, "{worst}");
    assert_eq!(foam.volumes(), &foam.region_volumes()[1..2]);
}

/// Two unit cubes side by side sharing the wall x = 1 (regions 1 and 2), each face a
/// grid of `m × m` squares.
fn split_box(m: u32) -> LabelledSoup {
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut labels = Vec::new();
    let mut vertex = |p: [u32; 3], positions: &mut Vec<DVec3>| {
        *index.entry(p).or_insert_with(|| {
            positions.push(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / m as f64);
            positions.len() as u32 - 1
        })
    };
    for (region, x0) in [(1u32, 0u32), (2, m)] {
        for axis in 0..3 {
            for high in [false, true] {
                let wall = axis == 0 && x0 + if high { m } else { 0 } == m;
                if wall && region == 2 {
                    continue; // region 1's +x face is the wall
                }
                let label = if wall { [1, 2] } else { [region, 0] };
                let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
                for u in 0..m {
                    for v in 0..m {
                        let corner = |du: u32, dv: u32| {
                            let mut p = [0; 3];
                            p[axis] = if high { m } else { 0 };
                            p[b] = u + du;
                            p[c] = v + dv;
                            p[0] += x0;
                            p
                        };
                        let q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                            .map(|p| vertex(p, &mut positions));
                        // e_b × e_c = e_axis: counter-clockwise in (b, c) is outward
                        // on the high side.
                        let (t1, t2) = if high {
                            ([q[0], q[1], q[2]], [q[0], q[2], q[3]])
                        } else {
                            ([q[0], q[2], q[1]], [q[0], q[3], q[2]])
                        };
                        triangles.extend([t1, t2]);
                        labels.extend([label, label]);
                    }
                }
            }
        }
    }
    LabelledSoup {
        soup: TriangleSoup::new(positions, triangles),
        labels,
        regions: 3,
    }
}

#[test]
fn split_box_keeps_both_volumes_while_one_grows() {
    let m = 6;
    let foam = split_box(m);
    foam.validate().unwrap();
    let v = foam.region_volumes();
    assert!((v[1] - 1.0).abs() < 1e-12 && (v[2] - 1.0).abs() < 1e-12);
    let centre = foam
        .soup
        .positions
        .iter()
        .position(|p| (*p - DVec3::new(1.0, 0.5, 0.5)).length() < 1e-12)
        .unwrap();
    let params = SimParams {
        damping: 5.0,
        ..SimParams::default()
    };
    let mut sim = foam_sim(foam, params);
    assert!(sim.pinned().is_empty());
    for step in 1..=300u32 {
        // Double region 2 over the first 100 steps.
        let grow = 1.0 + step.min(100) as f64 / 100.0;
        sim.set_region_targets(vec![0.0, 1.0, grow]).unwrap();
        let r = sim.step().unwrap();
        assert!(r.volume_error < 1e-9, "step {step}: {:e}", r.volume_error);
        assert!(independent_error(&sim) < 1e-9);
        assert!((sim.region_volumes()[2] / grow - 1.0).abs() < 1e-9);
    }
    let wall_x = sim.positions()[centre].x;
    let p = sim.region_pressures();
    println!(
        "split box: wall centre at x = {wall_x:.4}, pressures {:.4} {:.4}",
        p[1], p[2]
    );
    // The bigger bubble pushes the wall into the smaller one, which then has the
    // higher pressure (smaller radius of curvature).
    assert!(wall_x < 0.98, "wall centre at {wall_x}");
    assert!(p[1] > p[2] && p[2] > 0.0);
}

#[test]
fn bad_foams_are_errors() {
    let foam = split_box(2);
    let comp = foam.soup.vertex_components();
    let (soup, mut labels) = foam.clone().split();
    labels.labels.pop();
    let e = Simulation::with_labels(soup.clone(), comp.clone(), labels, SimParams::default())
        .unwrap_err();
    assert!(
        matches!(e, SimError::Foam(FoamError::LabelCount { .. })),
        "{e}"
    );
    println!("{e}");

    // Two separate spheres both called region 1.
    let mut two = icosphere(1);
    let mut other = icosphere(1);
    other.transform(1.0, DVec3::new(3.0, 0.0, 0.0));
    two.append(&other);
    let labels = sphere_labels(&two);
    let comp = two.vertex_components();
    assert_eq!(*comp.iter().max().unwrap(), 1);
    let e = Simulation::with_labels(two, comp, labels, SimParams::default()).unwrap_err();
    assert!(
        matches!(e, SimError::RegionSpansComponents { region: 1, .. }),
        "{e}"
    );
    println!("{e}");

    let mut sim = foam_sim(foam, SimParams::default());
    let e = sim.set_region_targets(vec![1.0, 1.0]).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::RegionTargetCount {
                expected: 3,
                got: 2
            }
        ),
        "{e}"
    );
    let e = sim.set_region_targets(vec![0.0, 1.0, -1.0]).unwrap_err();
    assert!(
        matches!(e, SimError::NonPositiveRegionVolume { region: 2, .. }),
        "{e}"
    );
    assert!(matches!(
        sim.set_target_volumes(vec![2.0]),
        Err(SimError::LabelsRequired(_))
    ));
    let n = sim.positions().len();
    let e = sim
        .replace_mesh(sim.to_soup(), vec![0; n], vec![DVec3::ZERO; n], None)
        .unwrap_err();
    assert!(matches!(e, SimError::LabelsRequired(_)), "{e}");
    let mut plain = Simulation::new(icosphere(1), vec![0; 42]).unwrap();
    assert!(matches!(
        plain.set_region_targets(vec![]),
        Err(SimError::NotAFoam(_))
    ));
    assert!(plain.face_labels().is_none() && plain.region_volumes().is_empty());
    assert!(plain.region_pressures().is_empty());
}

#[test]
fn replacing_and_removing_foam_meshes() {
    // Two labelled spheres, regions 1 and 2, in two components.
    let mut soup = icosphere(2);
    let n0 = soup.positions.len();
    let f0 = soup.triangles.len();
    let mut other = icosphere(2);
    other.transform(0.5, DVec3::new(3.0, 0.0, 0.0));
    soup.append(&other);
    let mut labels = sphere_labels(&soup);
    for l in &mut labels.labels[f0..] {
        *l = [2, 0];
    }
    labels.regions = 3;
    let comp = soup.vertex_components();
    let mut sim = Simulation::with_labels(soup, comp, labels, SimParams::default()).unwrap();
    let targets = sim.region_targets().to_vec();
    assert_eq!(sim.target_volumes().len(), 2);
    assert!((sim.target_volumes()[1] - targets[2]).abs() < 1e-15);
    for _ in 0..5 {
        sim.step().unwrap();
    }
    // The same mesh with the labels again: targets kept.
    let (s, l) = sim.to_labelled_soup().unwrap().split();
    let comp = sim.component_of_vertex().to_vec();
    let v = sim.velocities().to_vec();
    sim.replace_foam_mesh(s, comp, l, v, None).unwrap();
    assert_eq!(sim.region_targets(), &targets[..]);
    let removed = sim.remove_component(0).unwrap();
    assert_eq!(removed.positions.len(), n0);
    assert!(!sim.is_closed_region(1) && sim.is_closed_region(2));
    assert_eq!(sim.face_labels().unwrap().regions, 3);
    for _ in 0..5 {
        let r = sim.step().unwrap();
        assert!(r.volume_error < 1e-9);
    }
    assert!((sim.region_volumes()[2] / targets[2] - 1.0).abs() < 1e-9);
    assert_eq!(sim.region_volumes()[1], 0.0);
}

/// Not a test: per-step figures for the closing note (run with `--ignored
/// --nocapture`, best with `RAYON_NUM_THREADS=1` on a busy machine). Medians over
/// the steps, so that other processes' bursts do not count.
#[test]
#[ignore]
fn step_cost_figures() {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut sim = foam_sim(hgf_foam(), SimParams::default());
    let (mut step, mut volume) = (Vec::new(), Vec::new());
    for _ in 0..300 {
        let r = sim.step().unwrap();
        step.push(r.step_ms);
        volume.push(r.volume_ms);
    }
    let faces = sim.triangles().len() as f64;
    let (s, v) = (median(step), median(volume));
    println!(
        "6bubbles: {s:.3} ms/step ({:.3} µs/face), volume correction {v:.3} ms ({:.1}%)",
        s * 1e3 / faces,
        100.0 * v / s
    );
    for level in [4, 5] {
        let soup = icosphere(level);
        let n = soup.positions.len();
        let mut plain = Simulation::new(soup, vec![0; n]).unwrap();
        let steps: Vec<f64> = (0..100).map(|_| plain.step().unwrap().step_ms).collect();
        let faces = plain.triangles().len() as f64;
        let s = median(steps);
        println!(
            "icosphere:{level}: {s:.3} ms/step ({:.3} µs/face)",
            s * 1e3 / faces
        );
    }
}
