//! Finding a film's neck: the shortest level curve of the distance from a rim that
//! has longer level curves on both sides.
//!
//! The distance is Dijkstra's along mesh edges (an upper bound of the geodesic
//! distance, as good as needed here: its level sets only have to be near-perpendicular
//! to a neck). The level curves are cut from each triangle by linear interpolation of
//! the distance (marching triangles), sampled at [`LEVELS`] levels, so one probe costs
//! a Dijkstra and a few visits per face.

use crate::geometry::{Topology, NEXT};
use glam::DVec3;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Levels the contour length is sampled at between the rim and the far end.
pub const LEVELS: usize = 256;

/// A neck: the level of the rim distance where the film is narrowest, and the length
/// of the contour there (its circumference).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neck {
    pub level: f64,
    pub length: f64,
}

#[derive(PartialEq)]
struct Item(f64, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Item {
    fn cmp(&self, other: &Self) -> Ordering {
        // A min-heap on the distance.
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Dijkstra distance along edges from `sources` (distance 0); `∞` for vertices not
/// connected to them (other components).
pub fn rim_distances(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    topology: &Topology,
    sources: &[u32],
) -> Vec<f64> {
    let mut dist = vec![f64::INFINITY; positions.len()];
    let mut heap = BinaryHeap::new();
    for &s in sources {
        dist[s as usize] = 0.0;
        heap.push(Item(0.0, s));
    }
    while let Some(Item(d, v)) = heap.pop() {
        let v = v as usize;
        if d > dist[v] {
            continue;
        }
        for &c in topology.corners(v) {
            let (f, k) = Topology::unpack(c);
            let t = triangles[f];
            for w in [t[NEXT[k]], t[NEXT[NEXT[k]]]] {
                let nd = d + positions[v].distance(positions[w as usize]);
                if nd < dist[w as usize] {
                    dist[w as usize] = nd;
                    heap.push(Item(nd, w));
                }
            }
        }
    }
    dist
}

/// Length of the level curve `dist = level` at each of `LEVELS` levels
/// `(k + ½)·far/LEVELS`, summed over `faces`.
fn contour_lengths(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    faces: &[usize],
    dist: &[f64],
    far: f64,
) -> Vec<f64> {
    let step = far / LEVELS as f64;
    let mut len = vec![0.0; LEVELS];
    for &f in faces {
        let mut c: [(f64, DVec3); 3] =
            triangles[f].map(|v| (dist[v as usize], positions[v as usize]));
        c.sort_by(|a, b| a.0.total_cmp(&b.0));
        let [(d0, p0), (d1, p1), (d2, p2)] = c;
        // Sorted, so d2 ≥ d0: a flat face (or one off the film, ∞) has no contour.
        if d2 <= d0 || !d2.is_finite() {
            continue;
        }
        let first = ((d0 / step - 0.5).ceil().max(0.0)) as usize;
        for (k, slot) in len.iter_mut().enumerate().skip(first) {
            let level = (k as f64 + 0.5) * step;
            if level >= d2 {
                break;
            }
            if level < d0 {
                continue;
            }
            let on = |da: f64, pa: DVec3, db: f64, pb: DVec3| {
                pa + (pb - pa) * ((level - da) / (db - da))
            };
            let a = on(d0, p0, d2, p2);
            let b = if level < d1 {
                on(d0, p0, d1, p1)
            } else {
                on(d1, p1, d2, p2)
            };
            *slot += a.distance(b);
        }
    }
    len
}

/// The neck of the film made of `faces`, given the distance `dist` from its rim, or
/// `None` when it has none shorter than `max_length`. Levels run up to `far`: the
/// smallest distance of the other rim's vertices for a film between two rims (so
/// every level curve separates them), or the largest distance of any vertex for a
/// film on one rim (a blown bubble). A level counts as a neck when its curve is
/// shorter than `max_length` and curves at least twice `max_length` long lie on both
/// sides of it (so the tip of a blown film, where the curves shrink to a point, is
/// no neck); of those, the shortest.
pub fn find_neck(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    faces: &[usize],
    dist: &[f64],
    far: f64,
    max_length: f64,
) -> Option<Neck> {
    if !(far > 0.0 && far.is_finite() && max_length > 0.0) {
        return None;
    }
    let len = contour_lengths(positions, triangles, faces, dist, far);
    let wide = 2.0 * max_length;
    let mut before = vec![0.0f64; LEVELS];
    let mut m = 0.0f64;
    for k in 0..LEVELS {
        before[k] = m;
        m = m.max(len[k]);
    }
    let mut after = 0.0f64;
    let mut best: Option<(usize, f64)> = None;
    for k in (0..LEVELS).rev() {
        let l = len[k];
        let neck = l > 0.0 && l < max_length && before[k] >= wide && after >= wide;
        if neck && best.is_none_or(|(_, b)| l < b) {
            best = Some((k, l));
        }
        after = after.max(l);
    }
    best.map(|(k, length)| Neck {
        level: (k as f64 + 0.5) * far / LEVELS as f64,
        length,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::rings;

    /// An hourglass: the rings cylinder with its radius pinched to `r(y)`; the neck
    /// is found at the waist with the waist's circumference (within the polygon's
    /// and the sampling's error).
    #[test]
    fn finds_the_waist_of_an_hourglass() {
        let mut soup = rings(1.0, 2.0, 64);
        let waist = 0.05;
        for p in &mut soup.positions {
            let r = waist + (1.0 - waist) * (p.y * p.y);
            let s = r / (p.x * p.x + p.z * p.z).sqrt();
            p.x *= s;
            p.z *= s;
        }
        let topo = Topology::new(soup.positions.len(), &soup.triangles).unwrap();
        let bottom: Vec<u32> = (0..soup.positions.len() as u32)
            .filter(|&v| soup.positions[v as usize].y < -0.999)
            .collect();
        let top: Vec<u32> = (0..soup.positions.len() as u32)
            .filter(|&v| soup.positions[v as usize].y > 0.999)
            .collect();
        let dist = rim_distances(&soup.positions, &soup.triangles, &topo, &bottom);
        let far = top
            .iter()
            .map(|&v| dist[v as usize])
            .fold(f64::INFINITY, f64::min);
        let faces: Vec<usize> = (0..soup.triangles.len()).collect();
        let circ = std::f64::consts::TAU * waist;
        let neck = find_neck(
            &soup.positions,
            &soup.triangles,
            &faces,
            &dist,
            far,
            2.0 * circ,
        )
        .expect("a neck");
        assert!(
            (neck.length - circ).abs() < 0.15 * circ,
            "neck {} vs waist circumference {circ}",
            neck.length
        );
        // At the waist: half way up (the profile is symmetric).
        assert!(
            (neck.level - 0.5 * far).abs() < 0.1 * far,
            "{neck:?} far {far}"
        );
        // Nothing that short on the plain cylinder.
        let cyl = rings(1.0, 2.0, 64);
        let dist = rim_distances(&cyl.positions, &cyl.triangles, &topo, &bottom);
        let far = top
            .iter()
            .map(|&v| dist[v as usize])
            .fold(f64::INFINITY, f64::min);
        assert_eq!(
            find_neck(&cyl.positions, &cyl.triangles, &faces, &dist, far, 3.0),
            None
        );
    }
}
