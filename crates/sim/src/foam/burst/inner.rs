//! An inner wall bursts: its two cells coalesce into one region.

use super::{check_region, check_targets, cut, Burst, BurstError};
use crate::foam::LabelledSoup;

/// Bursts every wall between bubbles `a` and `b` (faces labelled `{a, b}`, both ≥ 1):
/// the two cells become region `a`, whose target is the sum of the two, and `b` is
/// freed (no face, target 0; the region count stays, as in HGF's files where burst
/// ids stay declared). Every other target is kept bit for bit.
///
/// What is left of the wall retracts to the border: the Plateau borders the wall
/// met lose a film each, so the two other films there become one kinked sheet of
/// region `a` against their third region, which the dynamics straightens. Faces
/// that would be left with `a` on both sides, or sheets left hanging by an edge
/// that had other faces before, are removed too ([`super::retract`]); in a valid
/// foam that happens only where `a` and `b` met along a border with four or more
/// films, and [`Burst::retracted_faces`] counts them. When `a` and `b` share
/// several separate walls, all of them go.
pub fn burst_inner(
    foam: &LabelledSoup,
    a: u32,
    b: u32,
    targets: &[f64],
) -> Result<Burst, BurstError> {
    if a == b {
        return Err(BurstError::SameRegion { a });
    }
    check_region(foam, a)?;
    check_region(foam, b)?;
    check_targets(foam, targets)?;
    let wall = |l: [u32; 2]| l == [a, b] || l == [b, a];
    if !foam.labels.iter().any(|&l| wall(l)) {
        return Err(BurstError::NoWall { a, b });
    }
    let mut targets = targets.to_vec();
    targets[a as usize] += targets[b as usize];
    targets[b as usize] = 0.0;
    cut(foam, wall, |r| if r == b { a } else { r }, targets)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{builtin, targets};
    use super::*;

    #[test]
    fn a_double_bubble_coalesces_into_one_closed_surface() {
        let foam = builtin("double:1,1");
        let t0 = targets(&foam);
        let v0 = foam.region_volumes();
        let b = burst_inner(&foam, 1, 2, &t0).unwrap();
        assert!(b
            .foam
            .labels
            .iter()
            .all(|l| l.contains(&0) && l.contains(&1)));
        // A closed manifold: every edge has two faces.
        let hist = b.foam.edge_face_histogram();
        assert_eq!(hist.iter().sum::<usize>(), hist[2], "{hist:?}");
        assert_eq!(b.targets[1], t0[1] + t0[2]);
        assert_eq!(b.targets[2], 0.0);
        let v1 = b.foam.region_volumes();
        assert!((v1[1] - (v0[1] + v0[2])).abs() < 1e-12 * v1[1]);
        assert_eq!(b.retracted_faces, 0);
        assert_eq!(b.faces.len() + b.wall_faces, foam.labels.len());
    }

    #[test]
    fn a_cluster_wall_keeps_every_other_region_exactly() {
        let foam = builtin("cluster:8");
        let t0 = targets(&foam);
        let v0 = foam.region_volumes();
        // The first wall between two bubbles.
        let [a, b] = *foam.labels.iter().find(|l| l[0] > 0 && l[1] > 0).unwrap();
        let (a, b) = (a.min(b), a.max(b));
        let burst = burst_inner(&foam, a, b, &t0).unwrap();
        let v1 = burst.foam.region_volumes();
        for r in 1..foam.regions as usize {
            if r == a as usize || r == b as usize {
                continue;
            }
            assert_eq!(burst.targets[r].to_bits(), t0[r].to_bits(), "region {r}");
            assert!((v1[r] - v0[r]).abs() < 1e-12 * v0[r], "region {r}");
        }
        assert!((v1[a as usize] - (v0[a as usize] + v0[b as usize])).abs() < 1e-9);
        assert!(burst.foam.labels.iter().all(|l| !l.contains(&b)));
    }

    #[test]
    fn errors_name_the_wall() {
        let foam = builtin("double:1,1");
        let t0 = targets(&foam);
        assert_eq!(
            burst_inner(&foam, 1, 1, &t0).unwrap_err(),
            BurstError::SameRegion { a: 1 }
        );
        assert_eq!(burst_inner(&foam, 0, 1, &t0).unwrap_err(), BurstError::Air);
        let once = burst_inner(&foam, 2, 1, &t0).unwrap();
        assert_eq!(once.targets[2], t0[1] + t0[2]);
        assert_eq!(
            burst_inner(&once.foam, 2, 1, &once.targets).unwrap_err(),
            BurstError::EmptyRegion { region: 1 }
        );
        assert_eq!(
            BurstError::NoWall { a: 1, b: 3 }.to_string(),
            "regions 1 and 3 share no wall"
        );
    }
}
