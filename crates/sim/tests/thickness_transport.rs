//! Film-thickness transport: conservation, positivity, drainage direction,
//! divergence-free swirl, evaporation.

use bubble_sim::geometry::{lumped_mass, Topology};
use bubble_sim::shapes::icosphere;
use bubble_sim::thickness::{
    ThicknessError, ThicknessInit, ThicknessParams, ThicknessSolver, BLACK_FILM_NM,
};
use glam::DVec3;

fn quiet() -> ThicknessParams {
    ThicknessParams {
        drainage: 0.0,
        swirl_strength: 0.0,
        diffusion: 0.0,
        evaporation_rate: 0.0,
        ..Default::default()
    }
}

fn volume(h: &[f64], p: &[DVec3], t: &[[u32; 3]], topo: &Topology) -> f64 {
    h.iter()
        .zip(lumped_mass(p, t, topo))
        .map(|(h, a)| h * a)
        .sum()
}

/// Deterministic per-vertex jitter (tangential and normal) that changes every step.
fn jitter(base: &[DVec3], step: usize, amp: f64) -> Vec<DVec3> {
    base.iter()
        .enumerate()
        .map(|(i, &x)| {
            let s = (i * 7919 + step * 104_729) as f64;
            x + amp * DVec3::new((s * 0.37).sin(), (s * 0.53).cos(), (s * 0.71).sin())
        })
        .collect()
}

#[test]
fn liquid_volume_conserved_over_1000_steps_with_moving_positions() {
    let s = icosphere(3);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut h = ThicknessInit::Noise {
        mean: 600.0,
        amplitude: 300.0,
        scale: 0.4,
        seed: 3,
    }
    .build(&s.positions)
    .unwrap();
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let v0 = volume(&h, &s.positions, &s.triangles, &topo);
    let params = ThicknessParams {
        drainage: 0.05,
        swirl_strength: 0.3,
        swirl_scale: 0.3,
        swirl_speed: 2.0,
        diffusion: 1e-3,
        evaporation_rate: 0.0,
        ..Default::default()
    };
    let mut substeps = 0;
    for step in 0..1000 {
        // Breathing + jitter: areas change every step.
        let breathe = 1.0 + 0.1 * (step as f64 * 0.05).sin();
        let p: Vec<DVec3> = jitter(&s.positions, step, 0.01)
            .into_iter()
            .map(|x| x * breathe)
            .collect();
        let info = solver
            .step(
                &mut h,
                &p,
                &s.triangles,
                &topo,
                DVec3::new(0.0, -9.81, 0.0),
                0.01,
                step as f64 * 0.01,
                &params,
            )
            .unwrap();
        substeps += info.substeps;
        assert!(h.iter().all(|&v| v >= 0.0 && v.is_finite()));
    }
    let last = jitter(&s.positions, 999, 0.01);
    let breathe = 1.0 + 0.1 * (999.0f64 * 0.05).sin();
    let last: Vec<DVec3> = last.into_iter().map(|x| x * breathe).collect();
    let v1 = volume(&h, &last, &s.triangles, &topo);
    let rel = ((v1 - v0) / v0).abs();
    assert!(rel < 1e-9, "relative volume drift {rel:e}");
    // The field did evolve (otherwise conservation is vacuous).
    let init = ThicknessInit::Noise {
        mean: 600.0,
        amplitude: 300.0,
        scale: 0.4,
        seed: 3,
    }
    .build(&s.positions)
    .unwrap();
    let moved: f64 = h.iter().zip(&init).map(|(a, b)| (a - b).abs()).sum::<f64>() / h.len() as f64;
    assert!(moved > 10.0, "mean |Δh| only {moved} nm");
    assert!(substeps >= 1000);
}

#[test]
fn drainage_thins_top_and_thickens_bottom_without_going_negative() {
    let s = icosphere(3);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut h = vec![800.0; s.positions.len()];
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let params = ThicknessParams {
        drainage: 2.0,
        ..quiet()
    };
    let v0 = volume(&h, &s.positions, &s.triangles, &topo);
    for step in 0..300 {
        solver
            .step(
                &mut h,
                &s.positions,
                &s.triangles,
                &topo,
                DVec3::new(0.0, -9.81, 0.0),
                0.02,
                step as f64,
                &params,
            )
            .unwrap();
        assert!(h.iter().all(|&v| v >= 0.0));
    }
    let mean_where = |pred: &dyn Fn(f64) -> bool| {
        let v: Vec<f64> = s
            .positions
            .iter()
            .zip(&h)
            .filter(|(x, _)| pred(x.y))
            .map(|(_, &h)| h)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let top = mean_where(&|y| y > 0.8);
    let bottom = mean_where(&|y| y < -0.8);
    let equator = mean_where(&|y| y.abs() < 0.1);
    assert!(top < 0.5 * 800.0, "top {top}");
    assert!(bottom > 1.5 * 800.0, "bottom {bottom}");
    assert!(
        top < equator && equator < bottom,
        "{top} {equator} {bottom}"
    );
    let stats = solver.stats(&h, &[]).unwrap();
    assert!(stats.black_area_fraction > 0.0 || stats.min_nm < BLACK_FILM_NM * 10.0);
    assert!(((volume(&h, &s.positions, &s.triangles, &topo) - v0) / v0).abs() < 1e-12);
}

#[test]
fn strong_drainage_stays_non_negative() {
    let s = icosphere(2);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut h = vec![2000.0; s.positions.len()];
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    // Huge coefficient, one substep allowed: only the limiter stands between the
    // top vertices and negative thickness.
    let params = ThicknessParams {
        drainage: 1e4,
        max_substeps: 1,
        ..quiet()
    };
    for step in 0..50 {
        solver
            .step(
                &mut h,
                &s.positions,
                &s.triangles,
                &topo,
                DVec3::new(0.0, -9.81, 0.0),
                0.1,
                step as f64,
                &params,
            )
            .unwrap();
        assert!(
            h.iter().all(|&v| v >= 0.0),
            "negative thickness at step {step}"
        );
    }
    let top = s
        .positions
        .iter()
        .zip(&h)
        .filter(|(x, _)| x.y > 0.9)
        .map(|(_, &h)| h)
        .fold(0.0, f64::max);
    assert!(top < 1.0, "top should be drained to black, got {top}");
}

#[test]
fn uniform_film_stays_uniform_under_pure_swirl() {
    let s = icosphere(3);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut h = vec![500.0; s.positions.len()];
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let params = ThicknessParams {
        swirl_strength: 1.0,
        swirl_scale: 0.25,
        swirl_speed: 3.0,
        ..quiet()
    };
    for step in 0..200 {
        solver
            .step(
                &mut h,
                &s.positions,
                &s.triangles,
                &topo,
                DVec3::ZERO,
                0.01,
                step as f64 * 0.01,
                &params,
            )
            .unwrap();
    }
    let dev = h.iter().map(|v| (v - 500.0).abs()).fold(0.0, f64::max);
    assert!(dev < 1e-9, "max deviation {dev} nm");

    // ...while a non-uniform field is genuinely stirred.
    let mut g: Vec<f64> = s.positions.iter().map(|x| 500.0 + 400.0 * x.x).collect();
    let g0 = g.clone();
    for step in 0..200 {
        solver
            .step(
                &mut g,
                &s.positions,
                &s.triangles,
                &topo,
                DVec3::ZERO,
                0.01,
                step as f64 * 0.01,
                &params,
            )
            .unwrap();
    }
    let moved = g
        .iter()
        .zip(&g0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 50.0, "swirl moved the field by only {moved} nm");
}

/// On a curved, non-spherical surface the swirl still has zero discrete divergence:
/// each face circulates its stream-function value around its own boundary, so no
/// vertex gains or loses net liquid from a uniform film.
#[test]
fn uniform_film_stays_uniform_under_swirl_on_an_ellipsoid() {
    let s = icosphere(3);
    let p: Vec<DVec3> = s
        .positions
        .iter()
        .map(|x| *x * DVec3::new(1.5, 0.7, 1.0))
        .collect();
    let topo = Topology::new(p.len(), &s.triangles).unwrap();
    let mut h = vec![300.0; p.len()];
    let mut solver = ThicknessSolver::new(&p, &s.triangles, &topo).unwrap();
    let params = ThicknessParams {
        swirl_strength: 2.0,
        swirl_scale: 0.2,
        ..quiet()
    };
    for step in 0..100 {
        solver
            .step(
                &mut h,
                &p,
                &s.triangles,
                &topo,
                DVec3::ZERO,
                0.01,
                step as f64,
                &params,
            )
            .unwrap();
    }
    assert!(h.iter().all(|v| (v - 300.0).abs() < 1e-9));
}

#[test]
fn evaporation_removes_rate_dt_area() {
    let s = icosphere(2);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut h = vec![100.0; s.positions.len()];
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let area: f64 = lumped_mass(&s.positions, &s.triangles, &topo).iter().sum();
    let params = ThicknessParams {
        evaporation_rate: 5.0,
        diffusion: 1e-3,
        ..quiet()
    };
    let v0 = volume(&h, &s.positions, &s.triangles, &topo);
    let info = solver
        .step(
            &mut h,
            &s.positions,
            &s.triangles,
            &topo,
            DVec3::ZERO,
            0.5,
            0.0,
            &params,
        )
        .unwrap();
    let v1 = volume(&h, &s.positions, &s.triangles, &topo);
    let expected = 5.0 * 0.5 * area;
    assert!(
        ((v0 - v1) - expected).abs() < 1e-9 * v0,
        "{} vs {expected}",
        v0 - v1
    );
    assert!((info.evaporated_volume - expected).abs() < 1e-9 * v0);
    // Evaporation stops at zero.
    for step in 0..100 {
        solver
            .step(
                &mut h,
                &s.positions,
                &s.triangles,
                &topo,
                DVec3::ZERO,
                0.5,
                step as f64,
                &params,
            )
            .unwrap();
    }
    assert!(h.iter().all(|&v| v == 0.0));
    let st = solver.stats(&h, &[]).unwrap();
    assert_eq!(st.liquid_volume, 0.0);
    assert_eq!(st.black_area_fraction, 1.0);
}

#[test]
fn stats_report_volume_extremes_and_components() {
    let a = icosphere(1);
    let mut both = a.clone();
    let mut b = a.clone();
    b.transform(2.0, DVec3::new(5.0, 0.0, 0.0));
    both.append(&b);
    let topo = Topology::new(both.positions.len(), &both.triangles).unwrap();
    let solver = ThicknessSolver::new(&both.positions, &both.triangles, &topo).unwrap();
    let n = a.positions.len();
    let h: Vec<f64> = (0..both.positions.len())
        .map(|i| if i < n { 100.0 } else { 400.0 })
        .collect();
    let comp: Vec<u32> = (0..both.positions.len()).map(|i| (i >= n) as u32).collect();
    let st = solver.stats(&h, &comp).unwrap();
    let area_a: f64 = solver.areas()[..n].iter().sum();
    let area_b: f64 = solver.areas()[n..].iter().sum();
    assert!((area_b / area_a - 4.0).abs() < 1e-12);
    assert!((st.component_liquid_volumes[0] - 100.0 * area_a).abs() < 1e-9);
    assert!((st.component_liquid_volumes[1] - 400.0 * area_b).abs() < 1e-9);
    assert_eq!((st.min_nm, st.max_nm), (100.0, 400.0));
    // Area-weighted mean: (100·1 + 400·4)/5.
    assert!((st.mean_nm - 340.0).abs() < 1e-9, "{}", st.mean_nm);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let s = icosphere(1);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let mut short = vec![1.0; 3];
    let p = ThicknessParams::default();
    assert!(matches!(
        solver.step(
            &mut short,
            &s.positions,
            &s.triangles,
            &topo,
            DVec3::ZERO,
            0.1,
            0.0,
            &p
        ),
        Err(ThicknessError::LengthMismatch { .. })
    ));
    let mut h = vec![1.0; s.positions.len()];
    h[4] = f64::NAN;
    let e = solver
        .step(
            &mut h,
            &s.positions,
            &s.triangles,
            &topo,
            DVec3::ZERO,
            0.1,
            0.0,
            &p,
        )
        .unwrap_err();
    assert!(matches!(
        e,
        ThicknessError::InvalidThickness { vertex: 4, .. }
    ));
    // Nothing was written: the input comes back as it went in.
    assert!(h[4].is_nan());
    assert!(h.iter().enumerate().all(|(i, &v)| i == 4 || v == 1.0));
    assert!(!e.to_string().contains('\n'));
    let mut h = vec![1.0; s.positions.len()];
    let bad = ThicknessParams {
        diffusion: -1.0,
        ..Default::default()
    };
    assert!(solver
        .step(
            &mut h,
            &s.positions,
            &s.triangles,
            &topo,
            DVec3::ZERO,
            0.1,
            0.0,
            &bad
        )
        .is_err());
    assert!(solver
        .step(
            &mut h,
            &s.positions,
            &s.triangles,
            &topo,
            DVec3::ZERO,
            f64::INFINITY,
            0.0,
            &p
        )
        .is_err());
    let fewer = &s.triangles[..10];
    assert!(matches!(
        solver.step(
            &mut h,
            &s.positions,
            fewer,
            &topo,
            DVec3::ZERO,
            0.1,
            0.0,
            &p
        ),
        Err(ThicknessError::StaleTopology { .. })
    ));
    // A vertex in no triangle is never on an edge, and still checked (and kept).
    let mut loose = s.positions.clone();
    loose.push(DVec3::new(3.0, 0.0, 0.0));
    let topo_loose = Topology::new(loose.len(), &s.triangles).unwrap();
    let mut solver_loose = ThicknessSolver::new(&loose, &s.triangles, &topo_loose).unwrap();
    let mut h = vec![1.0; loose.len()];
    let last = loose.len() - 1;
    h[last] = -2.0;
    let e = solver_loose
        .step(
            &mut h,
            &loose,
            &s.triangles,
            &topo_loose,
            DVec3::ZERO,
            0.1,
            0.0,
            &p,
        )
        .unwrap_err();
    assert!(matches!(e, ThicknessError::InvalidThickness { vertex, .. } if vertex == last));
    assert!(h[..last].iter().all(|&v| v == 1.0));
    h[last] = 7.0;
    solver_loose
        .step(
            &mut h,
            &loose,
            &s.triangles,
            &topo_loose,
            DVec3::ZERO,
            0.1,
            0.0,
            &p,
        )
        .unwrap();
    assert_eq!(h[last], 7.0);
    // Bad indices behind a topology of the right size: an error, not a panic.
    let mut wild = s.triangles.clone();
    wild[7][1] = s.positions.len() as u32;
    assert!(matches!(
        ThicknessSolver::new(&s.positions, &wild, &topo),
        Err(ThicknessError::Topology(_))
    ));
    wild[7][1] = wild[7][2];
    assert!(matches!(
        solver.on_topology_change(&s.positions, &wild, &topo),
        Err(ThicknessError::Topology(_))
    ));
    assert!(ThicknessInit::PerVertex(vec![1.0])
        .build(&s.positions)
        .is_err());
    assert!(ThicknessInit::PerVertex(vec![-1.0; s.positions.len()])
        .build(&s.positions)
        .is_err());
    assert!(ThicknessInit::Noise {
        mean: 1.0,
        amplitude: 1.0,
        scale: 0.0,
        seed: 0
    }
    .build(&s.positions)
    .is_err());
}

/// An open disc (a film on a circular wire) of `rings` rings of 6r vertices around a
/// centre, standing upright in the x-y plane and bulging a little in z; each ring is
/// zipped to the next by angle, counter-clockwise seen from +z.
fn disc(rings: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    use std::f64::consts::TAU;
    let mut positions = vec![DVec3::new(0.0, 0.0, 0.2)];
    let mut start = vec![0usize];
    for r in 1..=rings {
        start.push(positions.len());
        let rho = r as f64 / rings as f64;
        for k in 0..6 * r {
            let a = TAU * k as f64 / (6 * r) as f64;
            positions.push(DVec3::new(
                rho * a.cos(),
                rho * a.sin(),
                0.2 * (1.0 - rho * rho),
            ));
        }
    }
    let mut triangles = vec![];
    for r in 1..=rings {
        let (n_in, n_out) = (if r == 1 { 1 } else { 6 * (r - 1) }, 6 * r);
        let (s_in, s_out) = (start[r - 1], start[r]);
        let (mut i, mut j) = (0, 0);
        // Walk both rings by angle, always advancing the one whose next vertex
        // comes first, until both have gone once around.
        // The centre (ring 0) is a single vertex: only the outer ring advances.
        while j < n_out || (r > 1 && i < n_in) {
            let next_in = (i + 1) as f64 / n_in as f64;
            let next_out = (j + 1) as f64 / n_out as f64;
            let (a, b) = (s_in + i % n_in, s_out + j % n_out);
            if j < n_out && (r == 1 || i == n_in || next_out <= next_in) {
                triangles.push([a as u32, b as u32, (s_out + (j + 1) % n_out) as u32]);
                j += 1;
            } else {
                triangles.push([a as u32, b as u32, (s_in + (i + 1) % n_in) as u32]);
                i += 1;
            }
        }
    }
    (positions, triangles)
}

/// Edges of `triangles` with the number of triangles on each.
fn edge_counts(triangles: &[[u32; 3]]) -> std::collections::HashMap<(u32, u32), usize> {
    let mut m = std::collections::HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *m.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    m
}

#[test]
fn disc_builder_makes_an_oriented_open_disc() {
    let rings = 8;
    let (p, t) = disc(rings);
    let e = edge_counts(&t);
    // A disc has Euler characteristic 1, its rim 6R edges with one triangle each.
    assert_eq!(p.len() as i64 - e.len() as i64 + t.len() as i64, 1);
    assert_eq!(e.values().filter(|&&c| c == 1).count(), 6 * rings);
    assert!(e.values().all(|&c| c == 1 || c == 2));
    // Counter-clockwise from +z, no slivers.
    for tri in &t {
        let [a, b, c] = tri.map(|i| p[i as usize]);
        let n = (b - a).cross(c - a);
        assert!(n.z > 0.0);
        assert!(n.length() > 1e-3 / (rings * rings) as f64);
    }
}

/// Open films: every flux runs between two vertices of the film, so with the wire
/// taking nothing (`wire_thickness_nm = None`) liquid that drains to the rim stays
/// on the film; the volume is conserved to round-off with
/// drainage (strong enough to need substeps and the limiter), swirl and smoothing
/// while the wire-framed film breathes and jitters.
#[test]
fn open_disc_conserves_liquid_and_stays_non_negative() {
    let (base, t) = disc(12);
    let topo = Topology::new(base.len(), &t).unwrap();
    let mut h: Vec<f64> = base
        .iter()
        .map(|x| 700.0 + 250.0 * (5.0 * x.x).sin())
        .collect();
    let mut solver = ThicknessSolver::new(&base, &t, &topo).unwrap();
    let v0 = volume(&h, &base, &t, &topo);
    let params = ThicknessParams {
        drainage: 0.5,
        swirl_strength: 0.3,
        swirl_scale: 0.3,
        swirl_speed: 2.0,
        diffusion: 1e-4,
        wire_thickness_nm: None,
        ..quiet()
    };
    let moved = |step: usize| -> Vec<DVec3> {
        let breathe = 1.0 + 0.05 * (step as f64 * 0.07).sin();
        jitter(&base, step, 0.002)
            .into_iter()
            .map(|x| DVec3::new(x.x, x.y, x.z * breathe))
            .collect()
    };
    let (mut single, mut multi) = (0, 0);
    for step in 0..1000 {
        let p = moved(step);
        let info = solver
            .step(
                &mut h,
                &p,
                &t,
                &topo,
                DVec3::new(0.0, -9.81, 0.0),
                0.01,
                step as f64 * 0.01,
                &params,
            )
            .unwrap();
        if info.substeps == 1 {
            single += 1;
        } else {
            multi += 1;
        }
        assert!(h.iter().all(|&v| v >= 0.0 && v.is_finite()), "step {step}");
    }
    let v1 = volume(&h, &moved(999), &t, &topo);
    let rel = ((v1 - v0) / v0).abs();
    assert!(rel < 1e-9, "relative volume drift {rel:e}");
    // Both the plain explicit step and the substepped, limited one were exercised.
    assert!(
        single > 0 && multi > 0,
        "{single} single, {multi} substepped"
    );
    // Liquid drained down and piled up on the lower rim instead of leaving.
    let mean_where = |pred: &dyn Fn(DVec3) -> bool| {
        let v: Vec<f64> = base
            .iter()
            .zip(&h)
            .filter(|(x, _)| pred(**x))
            .map(|(_, &h)| h)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let top = mean_where(&|x| x.y > 0.7);
    let bottom_rim = mean_where(&|x| x.y < -0.7 && x.length_squared() > 0.95);
    assert!(top < 300.0, "top {top}");
    assert!(bottom_rim > 1500.0, "bottom rim {bottom_rim}");
}

/// The face-circulation swirl is divergence-free on an open mesh too: the rim's
/// edges have one face each, and still no vertex gains or loses net liquid from a
/// uniform film.
#[test]
fn uniform_film_stays_uniform_under_swirl_on_an_open_disc() {
    let (p, t) = disc(10);
    let topo = Topology::new(p.len(), &t).unwrap();
    let mut h = vec![400.0; p.len()];
    let mut solver = ThicknessSolver::new(&p, &t, &topo).unwrap();
    let params = ThicknessParams {
        swirl_strength: 2.0,
        swirl_scale: 0.2,
        swirl_speed: 3.0,
        ..quiet()
    };
    let step = |solver: &mut ThicknessSolver, h: &mut Vec<f64>, k: usize| {
        solver
            .step(
                h,
                &p,
                &t,
                &topo,
                DVec3::ZERO,
                0.01,
                k as f64 * 0.01,
                &params,
            )
            .unwrap();
    };
    for k in 0..200 {
        step(&mut solver, &mut h, k);
    }
    let dev = h.iter().map(|v| (v - 400.0).abs()).fold(0.0, f64::max);
    assert!(dev < 1e-9, "max deviation {dev} nm");
    // ...while a gradient is stirred, including along the rim.
    let mut g: Vec<f64> = p.iter().map(|x| 400.0 + 300.0 * x.y).collect();
    let g0 = g.clone();
    for k in 0..200 {
        step(&mut solver, &mut g, k);
    }
    let rim_moved = p
        .iter()
        .zip(g.iter().zip(&g0))
        .filter(|(x, _)| x.length_squared() > 0.99)
        .map(|(_, (a, b))| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(rim_moved > 20.0, "rim stirred by only {rim_moved} nm");
}

/// The swirl's noise is cached between steps and resampled only once the surface
/// has moved by 2 % of the swirl scale (a quarter of the vertices checked per step): a film carried along by a slow translation
/// (0.005, under the 0.006 threshold) ends up where one with the noise sampled
/// afresh at every step does, and larger moves, parameter changes and renumbered
/// vertices do bring a resample.
#[test]
fn swirl_noise_cache_follows_the_surface() {
    let s = icosphere(3);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let params = ThicknessParams {
        swirl_strength: 1.0,
        swirl_scale: 0.3,
        swirl_speed: 1.0,
        ..quiet()
    };
    let h0: Vec<f64> = s.positions.iter().map(|x| 500.0 + 300.0 * x.x).collect();
    let at = |k: usize| -> Vec<DVec3> {
        let shift = DVec3::new(5e-5 * k as f64, 0.0, 0.0);
        s.positions.iter().map(|&x| x + shift).collect()
    };
    let mut cached = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
    let (mut h_cached, mut h_fresh) = (h0.clone(), h0.clone());
    for k in 0..100 {
        let p = at(k);
        let (t, dt, g) = (k as f64 * 0.01, 0.01, DVec3::ZERO);
        cached
            .step(&mut h_cached, &p, &s.triangles, &topo, g, dt, t, &params)
            .unwrap();
        // A new solver samples the noise where the vertices are now; translation
        // leaves the areas alone, so only the noise differs.
        let mut fresh = ThicknessSolver::new(&p, &s.triangles, &topo).unwrap();
        fresh
            .step(&mut h_fresh, &p, &s.triangles, &topo, g, dt, t, &params)
            .unwrap();
    }
    assert_eq!(cached.swirl_resamples(), 1);
    let change: f64 = h_fresh.iter().zip(&h0).map(|(a, b)| (a - b).abs()).sum();
    let error: f64 = h_fresh
        .iter()
        .zip(&h_cached)
        .map(|(a, b)| (a - b).abs())
        .sum();
    assert!(change > 1000.0, "the swirl barely acted: {change}");
    assert!(
        error < 0.05 * change,
        "cache error {error} vs change {change}"
    );

    let step = |solver: &mut ThicknessSolver, p: &[DVec3], params: &ThicknessParams| {
        let mut h = h0.clone();
        solver
            .step(
                &mut h,
                p,
                &s.triangles,
                &topo,
                DVec3::ZERO,
                0.01,
                0.0,
                params,
            )
            .unwrap();
    };
    // A jump past the threshold: a quarter of the vertices is compared each step,
    // so it is resampled within four, and then left alone.
    let far = at(200);
    for _ in 0..4 {
        step(&mut cached, &far, &params);
    }
    assert_eq!(cached.swirl_resamples(), 2);
    for _ in 0..8 {
        step(&mut cached, &far, &params);
    }
    assert_eq!(cached.swirl_resamples(), 2);
    // Shaking back and forth every step cannot hide from the rotating check.
    let near = at(0);
    let before = cached.swirl_resamples();
    for k in 0..8 {
        step(&mut cached, if k % 2 == 0 { &near } else { &far }, &params);
    }
    assert!(cached.swirl_resamples() >= before + 4);
    // A new seed or scale is a new field.
    let reseeded = ThicknessParams {
        seed: 9,
        ..params.clone()
    };
    let before = cached.swirl_resamples();
    step(&mut cached, &far, &reseeded);
    assert_eq!(cached.swirl_resamples(), before + 1);
    // Renumbered vertices (same count, same surface): stale after the rebuild.
    let n = s.positions.len();
    let perm = |i: usize| (i * 7 + 3) % n;
    let mut inv = vec![0u32; n];
    let mut moved = vec![DVec3::ZERO; n];
    for (i, &x) in far.iter().enumerate() {
        moved[perm(i)] = x;
        inv[i] = perm(i) as u32;
    }
    let tris: Vec<[u32; 3]> = s
        .triangles
        .iter()
        .map(|t| t.map(|v| inv[v as usize]))
        .collect();
    let topo2 = Topology::new(n, &tris).unwrap();
    cached.on_topology_change(&moved, &tris, &topo2).unwrap();
    let mut h = vec![100.0; n];
    cached
        .step(
            &mut h,
            &moved,
            &tris,
            &topo2,
            DVec3::ZERO,
            0.01,
            0.0,
            &reseeded,
        )
        .unwrap();
    assert_eq!(cached.swirl_resamples(), before + 2);
}

/// The multirate film (advanced every few steps over their summed dt, as
/// [`FilmCadence`] allows) follows the film advanced every step closely, on a
/// surface that breathes and jitters between updates, and conserves the liquid
/// just as exactly.
#[test]
fn film_advanced_every_few_steps_tracks_the_every_step_film() {
    use bubble_sim::thickness::FilmCadence;
    let s = icosphere(3);
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let init = ThicknessInit::Noise {
        mean: 600.0,
        amplitude: 300.0,
        scale: 0.4,
        seed: 3,
    }
    .build(&s.positions)
    .unwrap();
    let weak = ThicknessParams {
        drainage: 0.05,
        swirl_strength: 0.3,
        swirl_scale: 0.3,
        swirl_speed: 2.0,
        diffusion: 1e-3,
        max_steps_per_update: 8,
        ..Default::default()
    };
    // Breathing and a travelling bulge: areas change every step, smoothly, as a
    // simulated film's do.
    let surface = |step: usize| -> Vec<DVec3> {
        let t = step as f64 * 0.02;
        let breathe = 1.0 + 0.1 * t.sin();
        s.positions
            .iter()
            .map(|&x| x * (breathe + 0.05 * (3.0 * x.x + t).sin()))
            .collect()
    };
    let g = DVec3::new(0.0, -9.81, 0.0);
    let dt = 1e-3;
    let steps = 400;
    // Ten times the swirl: each step trades ~4% of a vertex's liquid, so the CFL
    // bound, not the step cap, sets the interval (about 6 steps).
    let strong = ThicknessParams {
        swirl_strength: 3.0,
        ..weak.clone()
    };
    let run = |multirate: bool, params: &ThicknessParams| {
        let mut h = init.clone();
        let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
        let mut cadence = FilmCadence::default();
        let mut updates = 0;
        for step in 1..=steps {
            let p = surface(step);
            let interval = if multirate {
                cadence.tick(dt, step == steps)
            } else {
                Some(dt)
            };
            if let Some(interval) = interval {
                let t = step as f64 * dt;
                let info = solver
                    .step(&mut h, &p, &s.triangles, &topo, g, interval, t, params)
                    .unwrap();
                cadence.advanced(&info, interval, dt, params);
                updates += 1;
            }
        }
        (h, updates)
    };
    for (params, fewest, most) in [(&weak, 50, 60), (&strong, 55, 150)] {
        let (every, n_every) = run(false, params);
        let (multi, n_multi) = run(true, params);
        assert_eq!(n_every, steps);
        assert!(
            (fewest..=most).contains(&n_multi),
            "{n_multi} updates in {steps} steps"
        );
        let last = surface(steps);
        let v0 = volume(&init, &s.positions, &s.triangles, &topo);
        for h in [&every, &multi] {
            let rel = ((volume(h, &last, &s.triangles, &topo) - v0) / v0).abs();
            assert!(rel < 1e-12, "relative volume drift {rel:e}");
        }
        // Against how far the field moved, the multirate film is off by under 1%
        // (0.5% measured).
        let l1 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>();
        let (moved, off) = (l1(&every, &init), l1(&every, &multi));
        assert!(
            moved > 20.0 * init.len() as f64,
            "the field barely moved: {moved}"
        );
        eprintln!("{n_multi} updates; off {off:.1} vs motion {moved:.1}");
        assert!(
            off < 0.01 * moved,
            "multirate off by {off} vs motion {moved}"
        );
    }
}

/// A vertical wand film drains towards its lowest rim point. The wire takes what
/// the rim cannot hold, so no vertex grows past the cap, and film liquid plus what
/// the wire took is the start's liquid. Without the cap the lowest rim vertex keeps
/// swelling (the artefact this guards against).
#[test]
fn a_draining_wand_gives_its_excess_liquid_to_the_wire() {
    let s = bubble_sim::shapes::wand(1.0, 16);
    // The wand lies in the XY plane; gravity along −Y drains it top to bottom.
    let topo = Topology::new(s.positions.len(), &s.triangles).unwrap();
    let g = DVec3::new(0.0, -9.81, 0.0);
    let run = |cap: Option<f64>| {
        let params = ThicknessParams {
            drainage: 0.05,
            swirl_strength: 0.0,
            diffusion: 0.0,
            wire_thickness_nm: cap,
            ..Default::default()
        };
        let mut h = vec![1500.0; s.positions.len()];
        let mut solver = ThicknessSolver::new(&s.positions, &s.triangles, &topo).unwrap();
        let v0 = volume(&h, &s.positions, &s.triangles, &topo);
        let mut absorbed = 0.0;
        for step in 0..400 {
            let info = solver
                .step(
                    &mut h,
                    &s.positions,
                    &s.triangles,
                    &topo,
                    g,
                    0.01,
                    step as f64 * 0.01,
                    &params,
                )
                .unwrap();
            absorbed += info.absorbed_volume;
        }
        let v1 = volume(&h, &s.positions, &s.triangles, &topo);
        (h, v0, v1, absorbed)
    };
    let (h, v0, v1, absorbed) = run(Some(3000.0));
    let max = h.iter().cloned().fold(0.0, f64::max);
    assert!(max <= 3000.0, "rim thickness {max} nm over the cap");
    assert!(
        absorbed > 0.01 * v0,
        "the wire took only {absorbed} of {v0}"
    );
    let rel = ((v1 + absorbed - v0) / v0).abs();
    assert!(rel < 1e-9, "film + wire liquid drifted by {rel:e}");
    // Still drained: the top of the disc thinner than the bottom.
    let (top, bottom) = s
        .positions
        .iter()
        .zip(&h)
        .fold((0.0f64, f64::MAX), |(t, b), (p, &h)| {
            if p.y > 0.5 {
                (t.max(h), b)
            } else if p.y < -0.5 {
                (t, b.min(h))
            } else {
                (t, b)
            }
        });
    assert!(top < bottom, "top {top} nm vs bottom {bottom} nm");
    let (h_free, v0, v1, absorbed) = run(None);
    assert_eq!(absorbed, 0.0);
    assert!(((v1 - v0) / v0).abs() < 1e-9);
    let max_free = h_free.iter().cloned().fold(0.0, f64::max);
    assert!(
        max_free > 2.0 * 3000.0,
        "uncapped rim only reached {max_free} nm"
    );
}
