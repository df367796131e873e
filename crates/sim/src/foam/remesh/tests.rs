use glam::DVec3;

use super::work::{VolumeBudget, Work};
use super::*;
use crate::foam::mesh::{FoamMesh, VertexKind};
use crate::geometry::quality::MeshQuality;
use crate::io::load_labelled_obj;
use crate::mesh::Channel;

fn hgf_sample() -> LabelledSoup {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/foams/hgf/6bubbles.obj");
    load_labelled_obj(&path).unwrap()
}

/// Number of border curves (corner to corner, or closed loops).
fn border_curves(foam: &LabelledSoup) -> usize {
    crate::foam::borders::border_curves(&FoamMesh::new(foam).unwrap()).len()
}

/// Figures the remeshing must keep: corners, 4-face edges, border length.
struct Features {
    corners: usize,
    four_face: usize,
    border_length: f64,
    mean_edge: f64,
}

/// The kinds of the vertices of the face with the smallest angle (where quality is
/// limited, for the printed figures).
fn worst_face_kinds(foam: &LabelledSoup) -> Vec<VertexKind> {
    let m = FoamMesh::new(foam).unwrap();
    let kinds = m.vertex_kinds();
    let angle = |t: &[u32; 3]| {
        let p = t.map(|i| foam.soup.positions[i as usize]);
        (0..3)
            .map(|k| (p[(k + 1) % 3] - p[k]).angle_between(p[(k + 2) % 3] - p[k]))
            .fold(f64::INFINITY, f64::min)
    };
    let worst = foam
        .soup
        .triangles
        .iter()
        .min_by(|a, b| angle(a).total_cmp(&angle(b)))
        .unwrap();
    worst.iter().map(|&v| kinds[v as usize]).collect()
}

/// Per-face smallest angles (degrees), sorted: the 1 % quantile and the share under
/// 10° say how many slivers are left, which the global minimum (set by a few faces
/// between nearly touching borders, which only a T1 may change) does not.
fn face_min_angles(foam: &LabelledSoup) -> Vec<f64> {
    let mut out: Vec<f64> = foam
        .soup
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| foam.soup.positions[i as usize]);
            (0..3)
                .map(|k| (p[(k + 1) % 3] - p[k]).angle_between(p[(k + 2) % 3] - p[k]))
                .fold(f64::INFINITY, f64::min)
                .to_degrees()
        })
        .collect();
    out.sort_unstable_by(f64::total_cmp);
    out
}

/// (1 % quantile of the face minimum angles, number of faces with an angle under 10°).
fn sliver_figures(foam: &LabelledSoup) -> (f64, usize) {
    let a = face_min_angles(foam);
    (a[a.len() / 100], a.iter().filter(|&&x| x < 10.0).count())
}

fn features(foam: &LabelledSoup) -> Features {
    let m = FoamMesh::new(foam).unwrap();
    Features {
        corners: m
            .vertex_kinds()
            .iter()
            .filter(|&&k| k == VertexKind::Corner)
            .count(),
        four_face: m.edge_degree_histogram().get(4).copied().unwrap_or(0),
        border_length: m.border_length(),
        mean_edge: m.mean_edge_length(),
    }
}

/// `Σ h·A` with barycentric vertex areas.
fn integral(foam: &LabelledSoup, h: &[f64]) -> f64 {
    let area = soup_vertex_areas(&foam.soup.positions, foam.soup.triangles.iter());
    area.iter().zip(h).map(|(a, h)| a * h).sum()
}

struct Outcome {
    foam: LabelledSoup,
    report: FoamRemeshReport,
    thickness: Vec<f64>,
    velocity: Vec<DVec3>,
}

fn remesh_with_channels(foam: &LabelledSoup, params: &FoamRemeshParams) -> Outcome {
    let mut foam = foam.clone();
    let mut thickness: Vec<f64> = foam
        .soup
        .positions
        .iter()
        .map(|p| 1.0 + 0.3 * (3.0 * p.x).sin() * p.y.cos())
        .collect();
    let mut velocity: Vec<DVec3> = foam
        .soup
        .positions
        .iter()
        .map(|p| DVec3::new(1.0, -2.0, 0.5) + 0.1 * *p)
        .collect();
    let report = {
        let mut attrs = VertexAttributes::new()
            .with(Channel::new(
                "thickness",
                &mut thickness,
                TransferRule::Conserved,
            ))
            .with(Channel::new(
                "velocity",
                &mut velocity,
                TransferRule::MassWeighted,
            ));
        remesh_foam(&mut foam, &mut attrs, params).unwrap()
    };
    Outcome {
        foam,
        report,
        thickness,
        velocity,
    }
}

#[test]
fn hgf_sample_remeshes_keeping_borders_corners_and_volumes() {
    let input = hgf_sample();
    let before = features(&input);
    let q0 = MeshQuality::measure(&input.soup.positions, &input.soup.triangles);
    let v0 = input.region_volumes();
    let h0: Vec<f64> = input
        .soup
        .positions
        .iter()
        .map(|p| 1.0 + 0.3 * (3.0 * p.x).sin() * p.y.cos())
        .collect();
    let integral0 = integral(&input, &h0);
    println!(
        "hgf input: {} faces, mean edge {:.5}, min angle {:.2}°, cv {:.3}, {} corners, {} four-face edges, border length {:.5}",
        input.soup.triangles.len(),
        before.mean_edge,
        q0.min_angle_deg,
        q0.edge_length_cv,
        before.corners,
        before.four_face,
        before.border_length
    );
    let (p1_0, under0) = sliver_figures(&input);
    println!(
        "hgf input worst face {:?}; 1% min-angle quantile {p1_0:.2}°, {under0} faces under 10°",
        worst_face_kinds(&input),
    );
    assert_eq!(before.four_face, 5);
    let curves0 = border_curves(&input);
    println!("hgf input: {curves0} border curves between corners");
    for factor in [0.7, 1.0, 1.5] {
        let params = FoamRemeshParams {
            target_edge: Some(factor * before.mean_edge),
            ..Default::default()
        };
        let out = remesh_with_channels(&input, &params);
        let r = &out.report;
        out.foam.validate().unwrap();
        let after = features(&out.foam);
        let q = MeshQuality::measure(&out.foam.soup.positions, &out.foam.soup.triangles);
        let v = out.foam.region_volumes();
        let max_dv = v0
            .iter()
            .zip(&v)
            .skip(1)
            .filter(|(&b, _)| b > 0.0)
            .map(|(&b, &a)| ((a - b) / b).abs())
            .fold(0.0, f64::max);
        let border_change = (after.border_length - before.border_length) / before.border_length;
        let cons = (integral(&out.foam, &out.thickness) - integral0) / integral0;
        println!(
            "hgf ×{factor}: {} faces, {} splits, {} collapses, {} flips, {} smoothing refused, {} volume refused, \
             {:.1} ms; mean edge {:.5} (target {:.5}), cv {:.3}, min angle {:.2}°, max |ΔV|/V {:.2e}, \
             border length {:+.3e}, corners {}, four-face edges {}, ∫h dA {:+.1e}; worst face {:?}",
            out.foam.soup.triangles.len(),
            r.splits,
            r.collapses,
            r.flips,
            r.smoothing_refused,
            r.volume_refused,
            r.ms,
            after.mean_edge,
            r.target_edge,
            q.edge_length_cv,
            q.min_angle_deg,
            max_dv,
            border_change,
            after.corners,
            after.four_face,
            cons,
            worst_face_kinds(&out.foam)
        );
        assert!(r.topology_changed);
        assert!((max_dv - r.max_region_volume_change).abs() < 1e-12);
        assert!(max_dv < 1e-2, "×{factor}: {max_dv:e}");
        assert!(max_dv <= params.iterations as f64 * params.max_volume_change * (1.0 + 1e-6));
        assert_eq!(after.corners, before.corners, "×{factor}");
        assert_eq!(after.four_face, 5, "×{factor}");
        assert_eq!(border_curves(&out.foam), curves0, "×{factor}");
        assert!(border_change.abs() < 0.01, "×{factor}: {border_change:e}");
        let (p1, under) = sliver_figures(&out.foam);
        println!(
            "    1% min-angle quantile {p1:.2}° (input {p1_0:.2}°), {under} faces under 10° (input {under0})"
        );
        assert!(p1 > p1_0 && under <= under0, "×{factor}");
        assert!(q.min_angle_deg > 0.5 * q0.min_angle_deg, "×{factor}");
        assert!(cons.abs() < 1e-9, "×{factor}: {cons:e}");
        assert_eq!(out.thickness.len(), out.foam.soup.positions.len());
        assert_eq!(out.velocity.len(), out.foam.soup.positions.len());
        // Mass-weighted blends of an affine field stay in its range.
        for u in &out.velocity {
            assert!(u.x > 0.5 && u.x < 1.5, "{u}");
        }
        // The mesh follows the target.
        assert!(
            (after.mean_edge / r.target_edge - 1.0).abs() < 0.25,
            "×{factor}"
        );
    }
}

#[test]
fn single_bubble_edge_lengths_even_out_like_the_manifold_remesher() {
    // The icosphere as it is, and stretched into an ellipsoid so that there is
    // something to even out.
    for stretch in [1.0, 1.6] {
        single_bubble_against_manifold(stretch);
    }
}

fn single_bubble_against_manifold(stretch: f64) {
    let mut soup = crate::shapes::icosphere(3);
    for p in &mut soup.positions {
        p.x *= stretch;
    }
    let input = LabelledSoup::single_bubble(soup.clone());
    let q0 = MeshQuality::measure(&input.soup.positions, &input.soup.triangles);
    let out = remesh_with_channels(&input, &FoamRemeshParams::default());
    out.foam.validate().unwrap();
    let q = MeshQuality::measure(&out.foam.soup.positions, &out.foam.soup.triangles);
    // The manifold remesher on the same input and target.
    let (mut pos, mut tris) = (soup.positions.clone(), soup.triangles.clone());
    let mut comp = vec![0; pos.len()];
    let manifold = crate::remesh::remesh_compact(
        &mut pos,
        &mut tris,
        &mut comp,
        &mut VertexAttributes::new(),
        &crate::remesh::RemeshParams {
            target_edge: Some(out.report.target_edge),
            ..Default::default()
        },
    )
    .unwrap();
    let qm = MeshQuality::measure(&pos, &tris);
    let m = FoamMesh::new(&out.foam).unwrap();
    println!(
        "icosphere(3) ×{stretch} in x: input cv {:.3}; foam remesh cv {:.3}, min angle {:.1}°, valence-6 {:.2}, {} splits {} collapses {} flips, {:.1} ms, |ΔV|/V {:.1e}; \
         manifold remesh cv {:.3}, min angle {:.1}°, valence-6 {:.2}, {:.1} ms",
        q0.edge_length_cv,
        q.edge_length_cv,
        q.min_angle_deg,
        q.valence6_fraction,
        out.report.splits,
        out.report.collapses,
        out.report.flips,
        out.report.ms,
        out.report.max_region_volume_change,
        qm.edge_length_cv,
        qm.min_angle_deg,
        qm.valence6_fraction,
        manifold.ms
    );
    assert!(m.edges().all(|e| m.edge_degree(e) == 2));
    if stretch > 1.0 {
        assert!(q.edge_length_cv < q0.edge_length_cv);
    }
    assert!(
        q.edge_length_cv < 1.25 * qm.edge_length_cv + 0.02,
        "{q:?} vs {qm:?}"
    );
    assert!(out.report.max_region_volume_change <= 5e-3 * (1.0 + 1e-6));
}

#[test]
fn border_split_halves_all_three_faces_and_keeps_volumes() {
    let input = hgf_sample();
    let m = FoamMesh::new(&input).unwrap();
    let target = 0.5 * m.mean_edge_length();
    // Splits alone, through the remesher's own split pass.
    let mut attrs = VertexAttributes::new();
    let mut r = Remesher {
        w: Work::new(
            input.soup.positions.clone(),
            input.soup.triangles.clone(),
            input.labels.clone(),
        ),
        attrs: &mut attrs,
        target,
        cos_max: 0.0,
        budget: VolumeBudget::new(input.region_volumes(), 1e-3),
        need_mass: false,
        volume_refused: 0,
        sizing: sizing::BorderSizing {
            refinement: 1.0,
            grading: 1.0,
        },
        size: Vec::new(),
        grid: None,
        collision_refused: 0,
    };
    r.update_sizes();
    let splits = r.split_long();
    let (foam, _, _) = compact(r.w, input.regions);
    foam.validate().unwrap();
    let after = FoamMesh::new(&foam).unwrap();
    let (h0, h1) = (m.edge_degree_histogram(), after.edge_degree_histogram());
    println!("splits at 0.5× mean edge: {splits}; histogram {h0:?} → {h1:?}");
    assert!(splits > 0);
    // No edge is left long, every split border edge became two border edges.
    assert!(after
        .edges()
        .all(|e| after.edge_length(e) <= 4.0 / 3.0 * target));
    assert!(h1[3] > 2 * h0[3], "{h0:?} → {h1:?}");
    assert_eq!(h1[4], h0[4], "4-face edges are never split");
    // Faces: each split adds one face per face on the edge.
    let added = foam.soup.triangles.len() - input.soup.triangles.len();
    assert!(added >= 2 * splits);
    // Midpoints keep every volume and the border's length.
    for (a, b) in input.region_volumes().iter().zip(foam.region_volumes()) {
        assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} vs {b}");
    }
    assert!((after.border_length() - m.border_length()).abs() < 1e-9 * m.border_length());
    // Corners stay corners, and there are no new ones.
    let count = |m: &FoamMesh| {
        m.vertex_kinds()
            .iter()
            .filter(|&&k| k == VertexKind::Corner)
            .count()
    };
    assert_eq!(count(&after), count(&m));
}

#[test]
fn bad_parameters_and_attribute_lengths_are_errors() {
    let mut foam = LabelledSoup::single_bubble(crate::shapes::icosphere(1));
    let params = FoamRemeshParams {
        max_volume_change: 0.0,
        ..Default::default()
    };
    let e = remesh_foam(&mut foam, &mut VertexAttributes::new(), &params).unwrap_err();
    assert!(e.to_string().contains("max_volume_change"), "{e}");
    let mut short = vec![0.0; 3];
    let mut attrs =
        VertexAttributes::new().with(Channel::new("h", &mut short, TransferRule::Conserved));
    let e = remesh_foam(&mut foam, &mut attrs, &FoamRemeshParams::default()).unwrap_err();
    assert!(matches!(e, FoamRemeshError::Attributes(_)), "{e}");
    // The array form leaves the arrays as they were on error.
    let (mut pos, mut tris, mut labels) = (
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let e = remesh_foam_arrays(
        &mut pos,
        &mut tris,
        &mut labels,
        2,
        &mut attrs,
        &FoamRemeshParams::default(),
    );
    assert!(e.is_err());
    assert_eq!(
        (&pos, &tris, &labels),
        (&foam.soup.positions, &foam.soup.triangles, &foam.labels)
    );
    let r = remesh_foam_arrays(
        &mut pos,
        &mut tris,
        &mut labels,
        2,
        &mut VertexAttributes::new(),
        &FoamRemeshParams::default(),
    )
    .unwrap();
    // The regular icosahedron subdivision is already what the target asks for.
    assert!(!r.topology_changed);
    assert_eq!((labels.len(), tris.len()), (80, 80));
    let mut bad = foam.clone();
    bad.labels.pop();
    let e = remesh_foam(
        &mut bad,
        &mut VertexAttributes::new(),
        &FoamRemeshParams::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("label pairs"), "{e}");
}

#[test]
fn glued_tetrahedra_neither_collapse_across_the_border_nor_lose_its_kinks() {
    // Far too coarse a target: every edge is short, yet any collapse would fold a
    // tetrahedron onto the wall (duplicate faces) or merge the border with itself.
    let mut foam = crate::foam::glued_tetrahedra();
    let r = remesh_foam(
        &mut foam,
        &mut VertexAttributes::new(),
        &FoamRemeshParams {
            target_edge: Some(10.0),
            ..Default::default()
        },
    )
    .unwrap();
    println!("glued, coarse: {r:?}");
    assert_eq!(r.collapses, 0);
    foam.validate().unwrap();
    assert_eq!(foam.soup.triangles.len(), 7);
    // Refined: still valid, the border is the same triangle (its kinks stay put and
    // its new vertices lie on its sides), volumes within the budget.
    let mut foam = crate::foam::glued_tetrahedra();
    let r = remesh_foam(
        &mut foam,
        &mut VertexAttributes::new(),
        &FoamRemeshParams {
            target_edge: Some(0.25),
            ..Default::default()
        },
    )
    .unwrap();
    foam.validate().unwrap();
    let m = FoamMesh::new(&foam).unwrap();
    println!(
        "glued, refined: {} faces, {r:?}, border length {}",
        foam.soup.triangles.len(),
        m.border_length()
    );
    assert!(r.splits > 20);
    for (i, p) in [DVec3::ZERO, DVec3::X, DVec3::Y].iter().enumerate() {
        assert_eq!(m.position(crate::mesh::VertexId(i as u32)), *p);
    }
    let perimeter = 2.0 + 2f64.sqrt();
    assert!((m.border_length() - perimeter).abs() < 1e-9 * perimeter);
    for e in m.edges().filter(|&e| m.is_border(e)) {
        for v in m.edge_vertices(e) {
            let p = m.position(v);
            assert!(
                p.z.abs() < 1e-12
                    && (p.x.abs() < 1e-12 || p.y.abs() < 1e-12 || (p.x + p.y - 1.0).abs() < 1e-12),
                "{p}"
            );
        }
    }
    assert!(r.max_region_volume_change <= 5e-3 * (1.0 + 1e-6));
    assert_eq!(border_curves(&foam), 1);
}

#[test]
fn open_film_keeps_its_rims() {
    // The catenoid-like open cylinder: two rims (1-face edges), no border.
    let soup = crate::shapes::rings(1.0, 0.8, 24);
    let input = LabelledSoup::single_bubble(soup);
    let m0 = FoamMesh::new(&input).unwrap();
    let rim0: Vec<DVec3> = m0
        .vertices()
        .filter(|&v| m0.vertex_kind(v) == VertexKind::Rim)
        .map(|v| m0.position(v))
        .collect();
    let mut foam = input.clone();
    let r = remesh_foam(
        &mut foam,
        &mut VertexAttributes::new(),
        &FoamRemeshParams {
            target_edge: Some(0.6 * m0.mean_edge_length()),
            ..Default::default()
        },
    )
    .unwrap();
    let m = FoamMesh::new(&foam).unwrap();
    let hist = m.edge_degree_histogram();
    println!(
        "open film: {r:?}; histogram {:?} → {hist:?}",
        m0.edge_degree_histogram()
    );
    assert!(
        r.splits > 0 && hist.len() == 3,
        "no border appears: {hist:?}"
    );
    // Rim vertices never move and never go; new ones lie on the rim circles' chords.
    let rim: Vec<DVec3> = m
        .vertices()
        .filter(|&v| m.vertex_kind(v) == VertexKind::Rim)
        .map(|v| m.position(v))
        .collect();
    for p in &rim0 {
        assert!(rim.contains(p), "{p}");
    }
    for p in &rim {
        assert!((p.y.abs() - 0.4).abs() < 1e-12, "{p}");
    }
    assert!(hist[1] > m0.edge_degree_histogram()[1]);
}

#[test]
fn repeated_remeshing_of_a_jittered_sample_stays_valid() {
    // The dynamics remesh every few steps after moving the vertices: jitter the
    // sample (a fixed LCG, ±0.15 of the mean edge per axis), remesh, repeat.
    let mut foam = hgf_sample();
    let before = features(&foam);
    let curves0 = border_curves(&foam);
    let v0 = foam.region_volumes();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let params = FoamRemeshParams {
        target_edge: Some(before.mean_edge),
        ..Default::default()
    };
    let (mut splits, mut collapses, mut ms) = (0, 0, 0.0);
    for _round in 0..6 {
        for p in &mut foam.soup.positions {
            *p += 0.3 * before.mean_edge * DVec3::new(noise(), noise(), noise());
        }
        let r = remesh_foam(&mut foam, &mut VertexAttributes::new(), &params).unwrap();
        foam.validate().unwrap();
        (splits, collapses, ms) = (splits + r.splits, collapses + r.collapses, ms + r.ms);
    }
    let after = features(&foam);
    let q = MeshQuality::measure(&foam.soup.positions, &foam.soup.triangles);
    let dv = v0
        .iter()
        .zip(foam.region_volumes())
        .skip(1)
        .filter(|(&b, _)| b > 0.0)
        .map(|(&b, a)| ((a - b) / b).abs())
        .fold(0.0, f64::max);
    println!(
        "6 jitter+remesh rounds: {} faces, {splits} splits, {collapses} collapses, {ms:.0} ms, cv {:.3}, min angle {:.2}°, max |ΔV|/V {dv:.2e}, border length {:+.2e}",
        foam.soup.triangles.len(),
        q.edge_length_cv,
        q.min_angle_deg,
        after.border_length / before.border_length - 1.0
    );
    assert_eq!(after.corners, before.corners);
    assert_eq!(after.four_face, 5);
    assert_eq!(border_curves(&foam), curves0);
    assert!(q.edge_length_cv < 0.2, "{q:?}");
}

/// The sizing field is honoured: after remeshing with refinement `f`, the edges on
/// the Plateau border are shorter than the edges far from it (beyond the grading
/// band) by about `f`, and with `f = 1` they are not.
#[test]
fn border_refinement_shortens_the_edges_near_borders_by_its_factor() {
    let input = crate::foam::shapes::double_bubble(1.0, 2.0, 0.25);
    let target = features(&input).mean_edge;
    // (mean length of border edges, of edges whose ends are both beyond the band).
    let lengths = |f: f64| {
        let params = FoamRemeshParams {
            target_edge: Some(target),
            border_refinement: f,
            border_grading: 2.0,
            iterations: 8,
            ..Default::default()
        };
        let mut foam = input.clone();
        let r = remesh_foam(&mut foam, &mut VertexAttributes::new(), &params).unwrap();
        foam.validate().unwrap();
        let w = Work::new(
            foam.soup.positions.clone(),
            foam.soup.triangles.clone(),
            foam.labels.clone(),
        );
        let d = sizing::border_distance(&w);
        let (mut near, mut far) = ((0.0, 0usize), (0.0, 0usize));
        for e in w.edges() {
            let l = w.pos[e.a as usize].distance(w.pos[e.b as usize]);
            if e.degree >= 3 {
                near = (near.0 + l, near.1 + 1);
            } else if d[e.a as usize].min(d[e.b as usize]) > 2.0 * target {
                far = (far.0 + l, far.1 + 1);
            }
        }
        assert!(near.1 > 0 && far.1 > 0);
        let (near, far) = (near.0 / near.1 as f64, far.0 / far.1 as f64);
        let q = MeshQuality::measure(&foam.soup.positions, &foam.soup.triangles);
        println!(
            "double:1,2 h 0.25, refinement {f}: {} → {} faces, border edges {near:.4}, far {far:.4} (ratio {:.3}), min angle {:.1}°, {} splits {} collapses",
            input.soup.triangles.len(),
            foam.soup.triangles.len(),
            near / far,
            q.min_angle_deg,
            r.splits,
            r.collapses
        );
        (near, far, foam.soup.triangles.len())
    };
    let (n1, f1, faces1) = lengths(1.0);
    let (n5, f5, faces5) = lengths(0.5);
    assert!((n1 / f1 - 1.0).abs() < 0.2, "uniform: {n1} vs {f1}");
    assert!((n5 / f5 - 0.5).abs() < 0.1, "refined: {n5} vs {f5}");
    // Far from the border the size is the target either way.
    assert!((f5 / f1 - 1.0).abs() < 0.15, "{f5} vs {f1}");
    assert!(faces5 > faces1);
}

#[test]
fn bad_border_sizing_parameters_are_errors() {
    let mut foam = LabelledSoup::single_bubble(crate::shapes::icosphere(1));
    for (f, g, name) in [
        (0.0, 3.0, "border_refinement"),
        (1.5, 3.0, "border_refinement"),
        (f64::NAN, 3.0, "border_refinement"),
        (0.5, 0.0, "border_grading"),
        (0.5, f64::INFINITY, "border_grading"),
    ] {
        let params = FoamRemeshParams {
            border_refinement: f,
            border_grading: g,
            ..Default::default()
        };
        let before = foam.clone();
        let e = remesh_foam(&mut foam, &mut VertexAttributes::new(), &params).unwrap_err();
        assert!(e.to_string().contains(name), "{f} {g}: {e}");
        assert_eq!(foam, before);
    }
}

/// The edges of four or more faces with their lengths, and the junctions among their
/// ends (vertices with three or more border edges) with their positions.
fn four_film_edges(foam: &LabelledSoup) -> (Vec<f64>, Vec<DVec3>) {
    let w = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let edges = w.edges();
    let mut borders = vec![0usize; w.pos.len()];
    for e in edges.iter().filter(|e| e.degree >= 3) {
        borders[e.a as usize] += 1;
        borders[e.b as usize] += 1;
    }
    let mut lengths = Vec::new();
    let mut junctions = Vec::new();
    for e in edges.iter().filter(|e| e.degree >= 4) {
        lengths.push(w.pos[e.a as usize].distance(w.pos[e.b as usize]));
        for v in [e.a, e.b] {
            if borders[v as usize] >= 3 {
                junctions.push(w.pos[v as usize]);
            }
        }
    }
    junctions.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).unwrap());
    junctions.dedup();
    (lengths, junctions)
}

/// HGF's sample has a chain of four four-film edges (0.11–0.45 of the mean edge)
/// whose inner vertices the dynamics drifts along it; the remesher slides them along
/// the chain like border vertices (`smooth.rs`), so its edges come out even, while
/// the junctions at its ends, and the isolated four-film edge, stay where they are.
#[test]
fn four_film_chain_evens_out_between_fixed_junctions() {
    let input = hgf_sample();
    let (l0, j0) = four_film_edges(&input);
    let params = FoamRemeshParams {
        border_refinement: 0.55,
        ..Default::default()
    };
    let mut foam = input.clone();
    let r = remesh_foam(&mut foam, &mut VertexAttributes::new(), &params).unwrap();
    foam.validate().unwrap();
    let (l1, j1) = four_film_edges(&foam);
    let mean = features(&input).mean_edge;
    let spread = |l: &[f64]| {
        // The chain is every four-film edge but the longest (the isolated one).
        let mut s = l.to_vec();
        s.sort_by(f64::total_cmp);
        s.pop();
        (s[0] / mean, s[s.len() - 1] / mean)
    };
    let ((lo0, hi0), (lo1, hi1)) = (spread(&l0), spread(&l1));
    println!(
        "four-film chain edges {lo0:.3}..{hi0:.3} → {lo1:.3}..{hi1:.3} mean edges; junctions {} → {}; max |ΔV|/V {:.1e}",
        j0.len(),
        j1.len(),
        r.max_region_volume_change
    );
    assert_eq!(l0.len(), 5);
    assert_eq!(l1.len(), 5);
    assert!(hi0 / lo0 > 3.5, "{lo0} {hi0}");
    assert!(hi1 / lo1 < 1.25, "{lo1} {hi1}");
    // Sliding keeps the chain's length (its vertices stay on the circles through
    // their neighbours) and the junctions exactly.
    let sum = |l: &[f64]| l.iter().sum::<f64>();
    assert!((sum(&l1) / sum(&l0) - 1.0).abs() < 0.05);
    assert_eq!(j0.len(), 4);
    assert_eq!(j1, j0);
    assert!(r.max_region_volume_change < 5e-3);
}
