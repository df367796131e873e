use super::*;
use crate::foam::intersect::find_intersections;
use crate::geometry::quality::MeshQuality;
use crate::mesh::{Channel, TransferRule};

/// Two unit icospheres (`sub` subdivisions) along `axis`, `gap` apart at their poles,
/// as bubbles 1 and 2 of a labelled foam, with the merge distance `0.3·h`.
pub(crate) fn two_spheres(sub: u32, r2: f64, gap: f64, axis: DVec3) -> (LabelledSoup, f64) {
    let a = crate::shapes::icosphere(sub);
    let h = MeshQuality::measure(&a.positions, &a.triangles).edge_length_mean;
    let mut b = a.clone();
    let axis = axis.normalize();
    for p in &mut b.positions {
        *p = *p * r2 + axis * (1.0 + r2 + gap);
    }
    let mut soup = a.clone();
    soup.append(&b);
    let na = a.triangles.len();
    let mut labels = vec![[1, 0]; na];
    labels.extend(vec![[2, 0]; b.triangles.len()]);
    (
        LabelledSoup {
            soup,
            labels,
            regions: 3,
        },
        0.3 * h,
    )
}

fn merged(
    sub: u32,
    r2: f64,
    gap_of_d: f64,
    axis: DVec3,
) -> (LabelledSoup, LabelledSoup, MergeReport, Vec<f64>) {
    let (probe, d) = two_spheres(sub, r2, 0.0, axis);
    drop(probe);
    let (before, _) = two_spheres(sub, r2, gap_of_d * d, axis);
    let mut foam = before.clone();
    let comp = foam.soup.vertex_components();
    let mut h: Vec<f64> = (0..foam.soup.positions.len())
        .map(|i| 400.0 + i as f64)
        .collect();
    let mut attrs =
        VertexAttributes::new().with(Channel::new("h", &mut h, TransferRule::Conserved));
    let report = merge_films(
        &mut foam.soup.positions,
        &mut foam.soup.triangles,
        &mut foam.labels,
        foam.regions,
        &comp,
        &mut attrs,
        d,
        &[],
    )
    .expect("the spheres merge");
    drop(attrs);
    (before, foam, report, h)
}

#[test]
fn two_spheres_half_the_distance_apart_merge_into_a_double_bubble() {
    for axis in [DVec3::X, DVec3::new(0.3, 1.0, -0.2)] {
        let (before, foam, report, h) = merged(3, 1.0, 0.5, axis);
        foam.validate().unwrap();
        assert!(find_intersections(&foam.soup.positions, &foam.soup.triangles).is_empty());
        assert_eq!(report.regions, [1, 2]);
        assert!(foam.labels.contains(&[1, 2]), "no wall");
        let comp = foam.soup.vertex_components();
        assert!(comp.iter().all(|&c| c == 0), "still two pieces");
        // Every vertex is used, the channel followed the renumbering.
        assert_eq!(h.len(), foam.soup.positions.len());
        let used: BTreeSet<u32> = foam.soup.triangles.iter().flatten().copied().collect();
        assert_eq!(used.len(), foam.soup.positions.len());
        for (new, &old) in report.vertices.new_to_old().iter().enumerate() {
            if (old as usize) < before.soup.positions.len() {
                assert_eq!(h[new], 400.0 + old as f64);
                assert_eq!(
                    foam.soup.positions[new],
                    before.soup.positions[old as usize]
                );
            } else {
                assert!(h[new] > 400.0 && h[new] < 400.0 + before.soup.positions.len() as f64);
            }
        }
        let (v0, v1) = (before.region_volumes(), foam.region_volumes());
        for r in 1..3 {
            assert!(
                (v1[r] - v0[r]).abs() < 1e-3 * v0[r],
                "region {r}: {} → {}",
                v0[r],
                v1[r]
            );
        }
        assert_eq!(
            report.faces_added as i64 - report.faces_removed as i64,
            foam.soup.triangles.len() as i64 - before.soup.triangles.len() as i64
        );
    }
}

#[test]
fn unequal_spheres_merge_with_the_wall_from_the_small_one_into_the_large() {
    let (_, foam, report, _) = merged(3, 1.5, 0.5, DVec3::Y);
    foam.validate().unwrap();
    assert!(find_intersections(&foam.soup.positions, &foam.soup.triangles).is_empty());
    assert_eq!(report.regions, [1, 2]);
    // The wall's normals point from 1 into 2: towards +y.
    let mut n = DVec3::ZERO;
    for (t, &l) in foam.soup.triangles.iter().zip(&foam.labels) {
        if l == [1, 2] {
            let [p, q, r] = t.map(|v| foam.soup.positions[v as usize]);
            n += (q - p).cross(r - p);
        }
    }
    assert!(n.normalize().y > 0.99, "{n}");
}

#[test]
fn spheres_beyond_the_distance_do_not_merge() {
    let (probe, d) = two_spheres(3, 1.0, 0.0, DVec3::X);
    drop(probe);
    let (mut foam, _) = two_spheres(3, 1.0, 2.0 * d, DVec3::X);
    let before = foam.clone();
    let comp = foam.soup.vertex_components();
    let mut attrs = VertexAttributes::new();
    let report = merge_films(
        &mut foam.soup.positions,
        &mut foam.soup.triangles,
        &mut foam.labels,
        foam.regions,
        &comp,
        &mut attrs,
        d,
        &[],
    );
    assert!(report.is_none());
    assert_eq!(foam, before);
    // Boxes far apart: nothing near at all.
    let (far, _) = two_spheres(3, 1.0, 1.0, DVec3::X);
    assert!(components_near(&far.soup.positions, &far.soup.vertex_components(), d).is_empty());
}

#[test]
fn merge_distance_is_checked() {
    assert!(MergeParams::default().validate().is_ok());
    for bad in [0.0, -0.1, 1.5, f64::NAN] {
        let e = MergeParams { distance: bad }.validate().unwrap_err();
        assert!(e.contains("merge distance"), "{e}");
    }
}

/// The equal double bubble `double:1,1` (border circle of radius √3/2 in z = 0, caps
/// centred at z = ∓1/2) with edges of a unit icosphere's (`sub`), and a unit sphere
/// as bubble 3 at `centre`; the merge distance `0.3·h`.
fn double_and_one(sub: u32, centre: DVec3) -> (LabelledSoup, f64) {
    let s = crate::shapes::icosphere(sub);
    let h = MeshQuality::measure(&s.positions, &s.triangles).edge_length_mean;
    let mut foam = crate::foam::shapes::double_bubble(1.0, 1.0, h);
    let mut c = s.clone();
    for p in &mut c.positions {
        *p += centre;
    }
    foam.soup.append(&c);
    foam.labels.extend(vec![[3, 0]; c.triangles.len()]);
    foam.regions = 4;
    foam.validate().unwrap();
    (foam, 0.3 * h)
}

fn merge_all(foam: &mut LabelledSoup, d: f64) -> Option<MergeReport> {
    let comp = foam.soup.vertex_components();
    let mut attrs = VertexAttributes::new();
    merge_films(
        &mut foam.soup.positions,
        &mut foam.soup.triangles,
        &mut foam.labels,
        foam.regions,
        &comp,
        &mut attrs,
        d,
        &[],
    )
}

/// Edges of three or more faces, by the sorted labels of their faces.
fn border_kinds(foam: &LabelledSoup) -> BTreeMap<(u32, u32), Vec<[u32; 2]>> {
    let mut faces: BTreeMap<(u32, u32), Vec<[u32; 2]>> = BTreeMap::new();
    for (t, &[a, b]) in foam.soup.triangles.iter().zip(&foam.labels) {
        for i in 0..3 {
            let (u, v) = (t[i], t[(i + 1) % 3]);
            faces
                .entry((u.min(v), u.max(v)))
                .or_default()
                .push([a.min(b), a.max(b)]);
        }
    }
    faces
        .into_iter()
        .filter(|(_, l)| l.len() > 2)
        .map(|(e, mut l)| {
            l.sort_unstable();
            (e, l)
        })
        .collect()
}

#[test]
fn a_bubble_at_one_lobe_of_a_double_bubble_merges_with_that_lobe() {
    // Bubble 1's outer pole is at z = −3/2; bubble 3 just below it.
    let (mut foam, d) = double_and_one(3, DVec3::new(0.0, 0.0, -2.5 - 0.5 * d_of(3)));
    let before = foam.region_volumes();
    let report = merge_all(&mut foam, d).expect("merged");
    assert_eq!(report.walls, [[1, 3]]);
    foam.validate().unwrap();
    assert!(find_intersections(&foam.soup.positions, &foam.soup.triangles).is_empty());
    let kinds = border_kinds(&foam);
    let new_border = kinds
        .values()
        .filter(|l| **l == [[0, 1], [0, 3], [1, 3]])
        .count();
    let old_border = kinds
        .values()
        .filter(|l| **l == [[0, 1], [0, 2], [1, 2]])
        .count();
    assert!(new_border >= 3, "{new_border} edges of the new border");
    assert!(old_border >= 6, "{old_border} edges of the old border");
    assert_eq!(kinds.len(), new_border + old_border, "other junctions");
    let after = foam.region_volumes();
    for r in 1..4 {
        assert!((after[r] / before[r] - 1.0).abs() < 1e-3, "region {r}");
    }
}

fn d_of(sub: u32) -> f64 {
    let s = crate::shapes::icosphere(sub);
    0.3 * MeshQuality::measure(&s.positions, &s.triangles).edge_length_mean
}

#[test]
fn a_bubble_at_the_border_of_a_double_bubble_joins_both_lobes() {
    // A unit sphere at (c, 0, 0) is 2 + g from both caps' centres (0, 0, ∓1/2).
    let g = 0.5 * d_of(3);
    let c = ((2.0 + g) * (2.0 + g) - 0.25f64).sqrt();
    let (mut foam, d) = double_and_one(3, DVec3::new(c, 0.0, 0.0));
    let before = foam.region_volumes();
    let report = merge_all(&mut foam, d).expect("merged");
    eprintln!(
        "walls {:?}: {} faces off, {} on",
        report.walls, report.faces_removed, report.faces_added
    );
    assert_eq!(report.walls, [[1, 3], [2, 3]]);
    foam.validate().unwrap();
    assert!(find_intersections(&foam.soup.positions, &foam.soup.triangles).is_empty());
    let kinds = border_kinds(&foam);
    let count = |want: [[u32; 2]; 3]| kinds.values().filter(|l| **l == want).count();
    let air_1_2 = count([[0, 1], [0, 2], [1, 2]]);
    let air_1_3 = count([[0, 1], [0, 3], [1, 3]]);
    let air_2_3 = count([[0, 2], [0, 3], [2, 3]]);
    let inner = count([[1, 2], [1, 3], [2, 3]]);
    eprintln!("border edges: 1-2 {air_1_2}, 1-3 {air_1_3}, 2-3 {air_2_3}, 1-2-3 {inner}");
    assert!(air_1_2 >= 6 && air_1_3 >= 2 && air_2_3 >= 2 && inner >= 1);
    assert_eq!(
        kinds.len(),
        air_1_2 + air_1_3 + air_2_3 + inner,
        "other junctions"
    );
    // Two vertices where the four borders meet.
    let mut kinds_at: BTreeMap<u32, BTreeSet<Vec<[u32; 2]>>> = BTreeMap::new();
    for (&(u, v), l) in &kinds {
        kinds_at.entry(u).or_default().insert(l.clone());
        kinds_at.entry(v).or_default().insert(l.clone());
    }
    let corners = kinds_at.values().filter(|k| k.len() == 4).count();
    assert_eq!(corners, 2);
    assert!(kinds_at.values().all(|k| k.len() == 1 || k.len() == 4));
    // The patches reach across the valley (a few merge distances wide), so the
    // bubbles gain a little of its air (measured +0.22% for bubbles 1 and 2); the
    // volume solve of the next step takes it back.
    let after = foam.region_volumes();
    for r in 1..4 {
        let e = after[r] / before[r] - 1.0;
        assert!(e.abs() < 5e-3, "region {r}: {e:+.2e}");
    }
}
