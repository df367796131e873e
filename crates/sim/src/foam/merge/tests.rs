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
