//! Experiments behind issue 14's border-angle checks (`#[ignore]`, run by hand; the
//! settings come from the environment), whose findings the notes in
//! `foam_physics.rs` quote:
//!
//! - `double_bubble_wall_on_refined_meshes`: `double:1,2` at `EXP_REFINE` (border
//!   refinement), `EXP_H` (× the default edge) for `EXP_STEPS` steps, then
//!   `EXP_FROZEN` steps without remeshing; prints the caps' and wall's fitted radii
//!   (the wall's inner parts too), the border angles, and per film the discrete mean
//!   curvature `(L x)·n / 2M` against the fitted `1/r`.
//! - `hgf_sample_angles`: HGF's six-bubble sample at `EXP_REFINE`, `EXP_DAMP`,
//!   `EXP_EVERY` (remesh cadence) for `EXP_STEPS`; `EXP_T1` (T1 threshold, 0 off),
//!   `EXP_IMPLICIT=1` (the implicit integrator), `EXP_TRACE_FROM` (report every step
//!   from there), `EXP_THEN_STEPS` more at damping `EXP_THEN_DAMP`, then
//!   `EXP_FROZEN` without remeshing. Prints the angles every 100 steps with what held
//!   the step back in that window (mean and least step, the automatic limit against
//!   the median vertex's, contact retries and clamps), where the remaining deviation
//!   sits (next to the four-film edges or not), and the vertices whose Gershgorin
//!   rows set the automatic step, with their worst faces; every 100 steps also the
//!   four-film edges' lengths and the four largest rows. `EXP_SAVE=PATH` writes the
//!   end state (OBJ and labels).
//!
//! `EXP_REFINE=0.4 EXP_STEPS=3001 EXP_FROZEN=10000 cargo test -p bubble-sim --test
//! foam_angles_experiment double -- --ignored --nocapture`

mod common;

use std::time::Instant;

use bubble_sim::foam::measure::FoamMetrics;
use bubble_sim::foam::shapes::{double_bubble, double_edge};
use bubble_sim::foam::LabelledSoup;
use bubble_sim::run::SimRun;
use common::{fit_sphere, gershgorin_rows, run_of, stretched, wall_areas};
use glam::DVec3;

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Per interface (a, b): the mean over its interior vertices (all faces on the
/// interface) of the discrete mean curvature the dynamics sees, `(L x)·n / (2 M)` with
/// barycentric `M` (what `passes.rs` divides by), and the same with the Voronoi
/// (mixed) area, against the fitted sphere's `1/r`.
fn curvature_report(foam: &LabelledSoup, name: &str) {
    let n = foam.soup.positions.len();
    let x = &foam.soup.positions;
    for (a, b) in [(1u32, 0u32), (2, 0), (1, 2)] {
        let on = |l: &[u32; 2]| *l == [a, b] || *l == [b, a];
        let mut lap = vec![DVec3::ZERO; n];
        let mut mass = vec![0.0; n];
        let mut vor = vec![0.0; n];
        let mut nrm = vec![DVec3::ZERO; n];
        let mut other = vec![false; n];
        for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
            if !on(l) {
                for &v in t {
                    other[v as usize] = true;
                }
                continue;
            }
            let mut t = *t;
            if *l != [a, b] {
                t.swap(1, 2);
            }
            let p = t.map(|v| x[v as usize]);
            let nn = (p[1] - p[0]).cross(p[2] - p[0]);
            let area = 0.5 * nn.length();
            for k in 0..3 {
                let (i, j, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let (pi, pj, po) = (x[i as usize], x[j as usize], x[o as usize]);
                let (u, w) = (pi - po, pj - po);
                let cot = u.dot(w) / u.cross(w).length();
                // area gradient: 0.5 * cot * (xi - xj)
                lap[i as usize] += 0.5 * cot * (pi - pj);
                lap[j as usize] += 0.5 * cot * (pj - pi);
                vor[i as usize] += cot * (pi - pj).length_squared() / 8.0;
                vor[j as usize] += cot * (pi - pj).length_squared() / 8.0;
            }
            for &v in &t {
                mass[v as usize] += area / 3.0;
                nrm[v as usize] += nn;
            }
        }
        let (c, r, _) = fit_sphere(&wall_areas(foam, a, b));
        let (mut hb, mut hv, mut cnt, mut tang) = (0.0, 0.0, 0.0, 0.0);
        let (mut hb_in, mut cnt_in) = (0.0, 0.0);
        for v in 0..n {
            if mass[v] == 0.0 || other[v] {
                continue;
            }
            let nv = nrm[v].normalize();
            let g = lap[v];
            let h = g.dot(nv);
            hb += h.abs() / (2.0 * mass[v]);
            hv += h.abs() / (2.0 * vor[v]);
            tang += g.reject_from(nv).length() / g.length();
            cnt += 1.0;
            // the inner half by distance from the sphere's axis... use distance to c
            let _ = c;
            if h.abs() > 0.0 {
                hb_in += (h.abs() / (2.0 * mass[v])) * mass[v];
                cnt_in += mass[v];
            }
        }
        eprintln!(
            "{name} ({a},{b}): fitted 1/r = {:.5}; discrete H (bary) mean {:.5} [{:+.3}%], area-weighted {:.5} [{:+.3}%], (voronoi) {:.5} [{:+.3}%]; |tangential|/|grad| mean {:.3}; {cnt} vertices",
            1.0 / r,
            hb / cnt,
            100.0 * (hb / cnt * r - 1.0),
            hb_in / cnt_in,
            100.0 * (hb_in / cnt_in * r - 1.0),
            hv / cnt,
            100.0 * (hv / cnt * r - 1.0),
            tang / cnt
        );
    }
}

fn report(run: &SimRun, name: &str, t0: Instant) {
    let foam = run.simulation().unwrap().to_labelled_soup().unwrap();
    let (c1, f1, _) = fit_sphere(&wall_areas(&foam, 1, 0));
    let (c2, f2, _) = fit_sphere(&wall_areas(&foam, 2, 0));
    let (c3, r3, _) = fit_sphere(&wall_areas(&foam, 1, 2));
    // The inner part of the wall: within `k` of the border circle's radius of the axis.
    let axis = (c2 - c1).normalize();
    let (wp, ww) = wall_areas(&foam, 1, 2);
    let rmax = wp
        .iter()
        .map(|&q| (q - c1).reject_from(axis).length())
        .fold(0.0, f64::max);
    let mut inner = String::new();
    for k in [0.9, 0.7, 0.5] {
        let sel: (Vec<DVec3>, Vec<f64>) = wp
            .iter()
            .zip(&ww)
            .filter(|(&q, _)| (q - c1).reject_from(axis).length() < k * rmax)
            .map(|(&q, &w)| (q, w))
            .unzip();
        let (_, ri, _) = fit_sphere(&sel);
        inner += &format!(" inner {k}: {ri:.5} [{:+.3}%]", 100.0 * (ri / 2.0 - 1.0));
    }
    eprintln!("{name}: wall fits{inner}; c3 {c3:.4}");
    let m = FoamMetrics::measure(&foam.soup.positions, &foam.soup.triangles);
    eprintln!(
        "{name}: step {} t = {:.2} faces {}: r1 {f1:.5} r2 {f2:.5} r3 {r3:.5} [{:+.3}%] (caps give {:.5}); d {:.5}; angles mean {:.3}° max {:.3}°; {:.1} s",
        run.steps_done(),
        run.time(),
        foam.soup.triangles.len(),
        100.0 * (r3 / 2.0 - 1.0),
        f1 * f2 / (f2 - f1),
        c1.distance(c2),
        m.border_angle_mean_dev_deg,
        m.border_angle_max_dev_deg,
        t0.elapsed().as_secs_f64()
    );
    curvature_report(&foam, name);
}

#[test]
#[ignore]
fn double_bubble_wall_on_refined_meshes() {
    let (r1, r2) = (1.0, 2.0);
    let refine = env("EXP_REFINE", 0.4);
    let steps = env("EXP_STEPS", 3001.0) as usize;
    let frozen = env("EXP_FROZEN", 0.0) as usize;
    let h = double_edge(r1, r2) * env("EXP_H", 1.0);
    let mut foam = double_bubble(r1, r2, h);
    foam = stretched(foam);
    let mut run = run_of(foam, 5.0, 10, refine);
    let t0 = Instant::now();
    let name = format!("refine {refine}");
    for i in 0..steps {
        run.step().unwrap();
        if (i + 1) % 500 == 0 {
            report(&run, &name, t0);
        }
    }
    report(&run, &name, t0);
    if frozen > 0 {
        let te = run.target_edge();
        run.set_remesh(0, 1, Some(te));
        for i in 0..frozen {
            run.step().unwrap();
            if (i + 1) % 2000 == 0 {
                report(&run, &format!("{name} then {} steps unremeshed", i + 1), t0);
            }
        }
        report(&run, &format!("{name} then {frozen} steps unremeshed"), t0);
    }
}

#[test]
#[ignore]
fn hgf_sample_angles() {
    use bubble_sim::foam::intersect::find_intersections;
    let refine = env("EXP_REFINE", 0.7);
    let steps = env("EXP_STEPS", 1000.0) as usize;
    let frozen = env("EXP_FROZEN", 0.0) as usize;
    let damping = env("EXP_DAMP", 5.0);
    let every = env("EXP_EVERY", 10.0) as usize;
    // Every step from this one on is reported (how the angles go between remeshes).
    let trace_from = env("EXP_TRACE_FROM", f64::INFINITY) as usize;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/foams/hgf/6bubbles.obj");
    let foam = bubble_sim::io::load_labelled_obj(&path).unwrap();
    // T1 transitions after each remeshing at this threshold (target edges; 0: off).
    let t1 = env("EXP_T1", 0.0);
    let implicit = env("EXP_IMPLICIT", 0.0) != 0.0;
    let config = bubble_sim::run::RunConfig {
        params: bubble_sim::dynamics::SimParams {
            damping,
            integrator: if implicit {
                bubble_sim::dynamics::Integrator::Implicit
            } else {
                bubble_sim::dynamics::Integrator::SemiImplicit
            },
            ..Default::default()
        },
        remesh: bubble_sim::run::RemeshConfig {
            every,
            border_refinement: refine,
            t1_threshold: (t1 > 0.0).then_some(t1),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut run = SimRun::new(common::foam_input(foam, 500.0), config).unwrap();
    let t0 = Instant::now();
    let name =
        format!("hgf refine {refine} damping {damping} every {every} implicit {implicit} t1 {t1}");
    let rep = |run: &SimRun, rec: &bubble_sim::run::StepRecord, label: &str| {
        let m = rec.foam.clone().unwrap();
        let ve = rec
            .regions
            .iter()
            .map(|g| (g.volume / g.target - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{label}: step {} t = {:.3} dt {:.2e} faces {} angles mean {:.3}° max {:.2}° vol err {ve:.1e}; {:.1} s",
            run.steps_done(),
            run.time(),
            rec.report.dt,
            rec.faces,
            m.border_angle_mean_dev_deg,
            m.border_angle_max_dev_deg,
            t0.elapsed().as_secs_f64()
        );
    };
    // Per window of 100 steps: the steps taken against the automatic limit at the
    // window's end (half the Gershgorin bound's, as `Dt::Auto`), and the contact
    // retries and clamps, to tell what holds the step back.
    let (mut dt_sum, mut dt_min, mut retries, mut clamped) = (0.0, f64::INFINITY, 0, 0);
    for i in 0..steps {
        let rec = run.step().unwrap();
        dt_sum += rec.report.dt;
        dt_min = dt_min.min(rec.report.dt);
        retries += rec.report.contact_retries;
        clamped += rec.report.contact_clamped;
        if i + 1 >= trace_from && (i + 1) % 100 != 0 {
            rep(&run, &rec, &format!("{name} trace"));
        }
        if (i + 1) % 100 == 0 || i + 1 == steps {
            rep(&run, &rec, &name);
            let lam = gershgorin_rows(run.positions(), run.triangles());
            eprintln!(
                "  window: dt mean {:.2e} min {dt_min:.2e}; auto limit now {:.2e} (median row's {:.2e}); contact retries {retries}, clamped {clamped}",
                dt_sum / 100.0,
                1.0 / lam[0].0.sqrt(),
                1.0 / lam[lam.len() / 2].0.sqrt()
            );
            (dt_sum, dt_min, retries, clamped) = (0.0, f64::INFINITY, 0, 0);
            eprintln!("  4-face edges: {}", four_face_edges(&run));
            eprintln!("  top rows: {}", top_rows(&run, &lam, 4));
        }
    }
    // Then `EXP_THEN_STEPS` more steps at damping `EXP_THEN_DAMP`, remeshing as before:
    // whether what remains is ringing (which strong damping stills) or the rest state.
    let then_steps = env("EXP_THEN_STEPS", 0.0) as usize;
    if then_steps > 0 {
        let then_damp = env("EXP_THEN_DAMP", damping);
        let params = bubble_sim::dynamics::SimParams {
            damping: then_damp,
            ..*run.simulation().unwrap().params()
        };
        run.set_params(params).unwrap();
        for i in 0..then_steps {
            let rec = run.step().unwrap();
            if (i + 1) % 50 == 0 || i + 1 == then_steps {
                rep(&run, &rec, &format!("{name} then damping {then_damp}"));
            }
        }
    }
    if frozen > 0 {
        let te = run.target_edge();
        run.set_remesh(0, 1, Some(te));
        for i in 0..frozen {
            let rec = run.step().unwrap();
            if (i + 1) % 200 == 0 || i + 1 == frozen {
                rep(&run, &rec, &format!("{name} frozen"));
            }
        }
    }
    let crossings = find_intersections(run.positions(), run.triangles());
    eprintln!("{name}: {} crossings", crossings.len());
    // `EXP_SAVE=PATH`: the end state as an OBJ with its labels, for looking into
    // the remesher's choices without rerunning the dynamics.
    if let Ok(path) = std::env::var("EXP_SAVE") {
        let foam = run.simulation().unwrap().to_labelled_soup().unwrap();
        bubble_sim::io::save_labelled_obj(std::path::Path::new(&path), &foam).unwrap();
    }
    // Where the deviation is: the 3-face edges with an end on a 4+-face edge (next to
    // HGF's irregular junctions) against the rest.
    let (pos, tris) = (run.positions(), run.triangles());
    let mut m: std::collections::BTreeMap<(u32, u32), Vec<u32>> = Default::default();
    for t in tris {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            m.entry((a.min(b), a.max(b))).or_default().push(c);
        }
    }
    let mut near4 = vec![false; pos.len()];
    for (&(a, b), o) in &m {
        if o.len() >= 4 {
            near4[a as usize] = true;
            near4[b as usize] = true;
        }
    }
    let mut devs: Vec<(bool, f64)> = Vec::new();
    for (&(a, b), o) in &m {
        if o.len() != 3 {
            continue;
        }
        let sub = [[a, b, o[0]], [a, b, o[1]], [a, b, o[2]]];
        let mm = FoamMetrics::measure(pos, &sub);
        let n = near4[a as usize] || near4[b as usize];
        devs.push((n, mm.border_angle_mean_dev_deg));
    }
    let (mut s_near, mut c_near, mut s_far, mut c_far) = (0.0, 0, 0.0, 0);
    for &(n, d) in &devs {
        if n {
            s_near += d;
            c_near += 1;
        } else {
            s_far += d;
            c_far += 1;
        }
    }
    // What limits the automatic step: Gershgorin's row bound of M⁻¹L per vertex,
    // beside each vertex's shortest edge and smallest corner angle.
    let nv = pos.len();
    let mut min_edge = vec![f64::INFINITY; nv];
    let mut min_angle = vec![180.0f64; nv];
    for t in tris {
        for k in 0..3 {
            let (i, j, l) = (
                t[k] as usize,
                t[(k + 1) % 3] as usize,
                t[(k + 2) % 3] as usize,
            );
            let e = pos[i].distance(pos[j]);
            min_edge[i] = min_edge[i].min(e);
            min_edge[j] = min_edge[j].min(e);
            let ang = (pos[i] - pos[l])
                .angle_between(pos[j] - pos[l])
                .to_degrees();
            for v in t {
                min_angle[*v as usize] = min_angle[*v as usize].min(ang);
            }
        }
    }
    let lam = gershgorin_rows(pos, tris);
    let border_count = |v: usize| {
        m.iter()
            .filter(|(&(a, b), o)| o.len() >= 3 && (a as usize == v || b as usize == v))
            .count()
    };
    let te = run.target_edge();
    eprintln!(
        "{name}: target edge {te:.4}; λ max {:.3e}, 10th {:.3e}, 1% {:.3e}, median {:.3e}",
        lam[0].0,
        lam[9].0,
        lam[lam.len() / 100].0,
        lam[lam.len() / 2].0
    );
    for &(l, v) in lam.iter().take(8) {
        eprintln!(
            "  v{v}: λ {l:.3e}, min edge {:.4} ({:.2} L), min angle {:.2}°, border edges {}, near a 4-face edge {}",
            min_edge[v],
            min_edge[v] / te,
            min_angle[v],
            border_count(v),
            near4[v]
        );
        // Its worst face: edge lengths (in L), the edges' face counts, angles, and the
        // number of border edges at each corner.
        for t in tris.iter().filter(|t| t.contains(&(v as u32))) {
            let p3 = t.map(|u| pos[u as usize]);
            let ang: Vec<f64> = (0..3)
                .map(|k| {
                    (p3[(k + 1) % 3] - p3[k])
                        .angle_between(p3[(k + 2) % 3] - p3[k])
                        .to_degrees()
                })
                .collect();
            if ang.iter().cloned().fold(180.0, f64::min) > 3.0 {
                continue;
            }
            let edges: Vec<String> = (0..3)
                .map(|k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    format!(
                        "{}-{}: {:.3}L x{}",
                        a,
                        b,
                        pos[a as usize].distance(pos[b as usize]) / te,
                        m[&(a.min(b), a.max(b))].len()
                    )
                })
                .collect();
            let kinds: Vec<usize> = t.iter().map(|&u| border_count(u as usize)).collect();
            eprintln!("    face {t:?}: angles {ang:.1?}, edges {edges:?}, border edges at corners {kinds:?}");
        }
    }
    let mut sorted: Vec<f64> = devs.iter().map(|d| d.1).collect();
    sorted.sort_by(f64::total_cmp);
    let top: f64 = sorted.iter().rev().take(20).sum();
    eprintln!(
        "{name}: edges next to 4-face junctions: {c_near}, mean {:.3}°; others {c_far}, mean {:.3}°; all {:.3}°; the worst 20 edges carry {:.3}° of the mean",
        s_near / c_near.max(1) as f64,
        s_far / c_far.max(1) as f64,
        (s_near + s_far) / (c_near + c_far) as f64,
        top / sorted.len() as f64
    );
}

/// The edges of four or more faces (HGF's four-film edges) with their lengths in
/// target edges and their ends' counts of border (3+ face) edges.
fn four_face_edges(run: &SimRun) -> String {
    let (pos, tris) = (run.positions(), run.triangles());
    let mut m: std::collections::BTreeMap<(u32, u32), usize> = Default::default();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *m.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let borders = |v: u32| {
        m.iter()
            .filter(|(&(a, b), &n)| n >= 3 && (a == v || b == v))
            .count()
    };
    let te = run.target_edge();
    m.iter()
        .filter(|(_, &n)| n >= 4)
        .map(|(&(a, b), &n)| {
            format!(
                "{a}-{b} x{n} {:.4} L [{} {}]",
                pos[a as usize].distance(pos[b as usize]) / te,
                borders(a),
                borders(b)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The `k` largest Gershgorin rows: vertex, row, its count of border (3+ face) edges
/// and its faces' largest and smallest angles (degrees).
fn top_rows(run: &SimRun, lam: &[(f64, usize)], k: usize) -> String {
    let (pos, tris) = (run.positions(), run.triangles());
    let mut m: std::collections::HashMap<(u32, u32), usize> = Default::default();
    for t in tris {
        for j in 0..3 {
            let (a, b) = (t[j], t[(j + 1) % 3]);
            *m.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    lam.iter()
        .take(k)
        .map(|&(l, v)| {
            let vu = v as u32;
            let borders = m
                .iter()
                .filter(|(&(a, b), &n)| n >= 3 && (a == vu || b == vu))
                .map(|(_, &n)| n)
                .collect::<Vec<_>>();
            let (mut hi, mut lo) = (0.0f64, 180.0f64);
            for t in tris.iter().filter(|t| t.contains(&vu)) {
                let p3 = t.map(|u| pos[u as usize]);
                for j in 0..3 {
                    let a = (p3[(j + 1) % 3] - p3[j])
                        .angle_between(p3[(j + 2) % 3] - p3[j])
                        .to_degrees();
                    hi = hi.max(a);
                    lo = lo.min(a);
                }
            }
            format!("v{v} {l:.2e} borders {borders:?} angles {lo:.2}..{hi:.1}")
        })
        .collect::<Vec<_>>()
        .join("; ")
}
