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
