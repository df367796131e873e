//! A bubble's outer wall bursts: the bubble joins the air.

use super::{check_region, check_targets, cut, Burst, BurstError};
use crate::foam::LabelledSoup;

/// Bursts bubble `region`'s films against the air (every face labelled
/// `{region, 0}`), as HGF's `burstBubbles` does: the region becomes air, so its
/// walls with other bubbles `[region, b]` become outer walls `[0, b]` of those
/// (relabelled in place: the normal still points from `label[0]` into `label[1]`,
/// the geometry is untouched). Its Plateau borders with the air are left with two
/// films, a kinked sheet the dynamics smooths; its borders with two other bubbles
/// keep three. `targets` (one per region id) comes back with the region's entry
/// 0 and every other entry as given.
///
/// A bubble whose walls are all shared (an inner cell) has nothing to burst to the
/// air: [`BurstError::NoOuterWall`]. If the bubble was alone in its connected piece,
/// that piece vanishes; if it held its neighbours together, they fall apart into
/// separate pieces (callers that track connected components recompute them).
pub fn burst_outer(foam: &LabelledSoup, region: u32, targets: &[f64]) -> Result<Burst, BurstError> {
    check_region(foam, region)?;
    check_targets(foam, targets)?;
    let outer = |[a, b]: [u32; 2]| (a == region && b == 0) || (a == 0 && b == region);
    if !foam.labels.iter().any(|&l| outer(l)) {
        return Err(BurstError::NoOuterWall { region });
    }
    let mut targets = targets.to_vec();
    targets[region as usize] = 0.0;
    cut(foam, outer, |r| if r == region { 0 } else { r }, targets)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{builtin, targets};
    use super::*;
    use crate::shapes::icosphere;
    use glam::DVec3;

    #[test]
    fn triple_outer_burst_keeps_the_others_and_turns_walls_outward() {
        let foam = builtin("triple:1");
        let t0 = targets(&foam);
        let v0 = foam.region_volumes();
        let b = burst_outer(&foam, 1, &t0).unwrap();
        let after = &b.foam;
        assert!(after.labels.iter().all(|l| !l.contains(&1)));
        let outer1 = foam
            .labels
            .iter()
            .filter(|l| l.contains(&1) && l.contains(&0));
        assert_eq!(b.wall_faces, outer1.count());
        assert_eq!(b.retracted_faces, 0);
        assert_eq!(after.labels.len(), foam.labels.len() - b.wall_faces);
        // The walls [1, b] are now [0, b] with the same vertices in the same order.
        for (new, &old) in b.faces.new_to_old().iter().enumerate() {
            let (lo, ln) = (foam.labels[old as usize], after.labels[new]);
            assert_eq!(ln, lo.map(|r| if r == 1 { 0 } else { r }));
            let to = foam.soup.triangles[old as usize];
            let tn = after.soup.triangles[new].map(|v| b.vertices.new_to_old()[v as usize]);
            assert_eq!(to, tn);
        }
        for (new, &old) in b.vertices.new_to_old().iter().enumerate() {
            assert_eq!(after.soup.positions[new], foam.soup.positions[old as usize]);
        }
        // Untouched targets bit for bit, the volumes as before to round-off.
        let v1 = after.region_volumes();
        for r in [2, 3] {
            assert_eq!(b.targets[r].to_bits(), t0[r].to_bits());
            assert!((v1[r] - v0[r]).abs() < 1e-12 * v0[r], "region {r}");
        }
        assert_eq!(b.targets[1], 0.0);
        // The borders with the air and bubble 1 lost a film; the central one kept three.
        let hist = after.edge_face_histogram();
        let hist0 = foam.edge_face_histogram();
        assert!(hist[3] > 0 && hist[3] < hist0[3], "{hist:?} vs {hist0:?}");
        assert!(hist.len() <= 4 && hist[1] == 0, "{hist:?}");
    }

    #[test]
    fn the_last_bubble_leaves_nothing_and_errors_name_the_region() {
        let foam = builtin("double:1,1");
        let t0 = targets(&foam);
        let one = burst_outer(&foam, 1, &t0).unwrap();
        // Bubble 2 alone, its old wall now part of its outer surface.
        assert!(one
            .foam
            .labels
            .iter()
            .all(|l| l.contains(&0) && l.contains(&2)));
        assert_eq!(one.foam.edge_face_histogram()[3..].iter().sum::<usize>(), 0);
        let none = burst_outer(&one.foam, 2, &one.targets).unwrap();
        assert!(none.foam.soup.triangles.is_empty() && none.foam.soup.positions.is_empty());
        assert_eq!(
            burst_outer(&one.foam, 1, &one.targets).unwrap_err(),
            BurstError::EmptyRegion { region: 1 }
        );
        assert_eq!(burst_outer(&foam, 0, &t0).unwrap_err(), BurstError::Air);
        assert!(matches!(
            burst_outer(&foam, 3, &t0),
            Err(BurstError::NoSuchRegion {
                region: 3,
                regions: 3
            })
        ));
        assert!(matches!(
            burst_outer(&foam, 1, &t0[..2]),
            Err(BurstError::TargetCount { .. })
        ));
    }

    /// A bubble inside another: the inner one has no film against the air.
    #[test]
    fn an_inner_cell_has_no_outer_wall() {
        let big = icosphere(2);
        let mut small = icosphere(1);
        small.transform(0.3, DVec3::ZERO);
        let mut soup = big.clone();
        soup.append(&small);
        let labels = (0..soup.triangles.len())
            .map(|f| {
                if f < big.triangles.len() {
                    [1, 0]
                } else {
                    [2, 1]
                }
            })
            .collect();
        let foam = LabelledSoup {
            soup,
            labels,
            regions: 3,
        };
        foam.validate().unwrap();
        let t0 = targets(&foam);
        assert_eq!(
            burst_outer(&foam, 2, &t0).unwrap_err(),
            BurstError::NoOuterWall { region: 2 }
        );
        // Bursting the outer one frees the inner bubble, untouched.
        let b = burst_outer(&foam, 1, &t0).unwrap();
        assert!(b.foam.labels.iter().all(|&l| l == [2, 0]));
        assert_eq!(b.targets[2].to_bits(), t0[2].to_bits());
    }
}
