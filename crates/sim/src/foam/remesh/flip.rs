//! Edge flips (LosTopos `EdgeFlipper`): only inside one sheet — an edge with exactly
//! two faces carrying the same labels — so no flip ever crosses or moves a border.
//! A flip is done when it brings the four vertices' valences closer to their ideal:
//! 6 inside a sheet, 4 on a rim and, on a border with `k` sheets, 2 + 2k (two border
//! neighbours plus two per half-disc of equilateral triangles); corners have none.
//! Slivers are also flipped for their smallest angle alone (see [`SLIVER_ANGLE`]).

use glam::DVec3;

use super::work::tet_volume;
use super::Remesher;
use crate::foam::mesh::VertexKind;

/// Pairs whose smallest angle is below this (radians, 10°) may be flipped for
/// quality alone.
const SLIVER_ANGLE: f64 = 0.1745;

/// The smallest angle of a triangle (radians).
fn min_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let p = [a, b, c];
    (0..3)
        .map(|k| (p[(k + 1) % 3] - p[k]).angle_between(p[(k + 2) % 3] - p[k]))
        .fold(f64::INFINITY, f64::min)
}

impl Remesher<'_, '_> {
    pub(super) fn flip_to_valence(&mut self) -> usize {
        // Sheet flips change no border or rim edge, so kinds and ideal valences stay
        // as computed here; valences are updated per flip.
        let topo = self.smooth_topology();
        let target: Vec<Option<i64>> = topo
            .kind
            .iter()
            .zip(&topo.border_degree)
            .map(|(k, &d)| match k {
                VertexKind::Sheet => Some(6),
                VertexKind::Rim => Some(4),
                VertexKind::Border => Some(2 + 2 * d as i64),
                VertexKind::Corner => None,
            })
            .collect();
        let mut valence: Vec<i64> = topo
            .start
            .windows(2)
            .map(|w| (w[1] - w[0]) as i64)
            .collect();
        let candidates: Vec<(u32, u32)> = self
            .w
            .edges()
            .into_iter()
            .filter(|e| e.degree == 2)
            .map(|e| (e.a, e.b))
            .collect();
        let mut n = 0;
        for (a, b) in candidates {
            if let Some([a, b, c, d]) = self.try_flip(a, b, &target, &valence) {
                valence[a as usize] -= 1;
                valence[b as usize] -= 1;
                valence[c as usize] += 1;
                valence[d as usize] += 1;
                n += 1;
            }
        }
        n
    }

    /// Flips `a–b` if that pays; returns the quad (a, b, c, d) flipped.
    fn try_flip(
        &mut self,
        a: u32,
        b: u32,
        target: &[Option<i64>],
        valence: &[i64],
    ) -> Option<[u32; 4]> {
        let faces = self.w.edge_faces(a, b);
        let [f1, f2] = faces[..] else {
            return None;
        };
        if self.w.labels[f1 as usize] != self.w.labels[f2 as usize] {
            return None;
        }
        // Orient: f1 holds a→b with apex c, f2 holds b→a with apex d.
        let rotate = |f: u32, u: u32, x: u32| -> Option<u32> {
            let t = self.w.tris[f as usize];
            (0..3)
                .find(|&k| t[k] == u && t[(k + 1) % 3] == x)
                .map(|k| t[(k + 2) % 3])
        };
        let (f1, f2, a, b) = if rotate(f1, a, b).is_some() {
            (f1, f2, a, b)
        } else {
            (f1, f2, b, a)
        };
        let (Some(c), Some(d)) = (rotate(f1, a, b), rotate(f2, b, a)) else {
            return None; // same winding on both faces: not a consistent sheet
        };
        if c == d
            || self.w.vfaces[c as usize]
                .iter()
                .any(|&f| self.w.tris[f as usize].contains(&d))
        {
            return None;
        }
        let dev = |(t, v): (Option<i64>, i64), delta: i64| t.map_or(0, |t| (v + delta - t).abs());
        let [ta, tb, tc, td] = [a, b, c, d].map(|v| (target[v as usize], valence[v as usize]));
        let before = dev(ta, 0) + dev(tb, 0) + dev(tc, 0) + dev(td, 0);
        let after = dev(ta, -1) + dev(tb, -1) + dev(tc, 1) + dev(td, 1);
        let [pa, pb, pc, pd] = [a, b, c, d].map(|v| self.w.pos[v as usize]);
        let old0 = (pb - pa).cross(pc - pa); // (a, b, c)
        let old1 = (pa - pb).cross(pd - pb); // (b, a, d)
        let new0 = (pa - pc).cross(pd - pc); // (c, a, d)
        let new1 = (pb - pd).cross(pc - pd); // (d, b, c)
        let ok = if after < before {
            self.normal_ok(old0, old1)
                && self.normal_ok(new0, new1)
                && self.normal_ok(old0, new0)
                && self.normal_ok(old0, new1)
                && self.normal_ok(old1, new0)
                && self.normal_ok(old1, new1)
                && super::not_needle(pc, pa, pd)
                && super::not_needle(pd, pb, pc)
        } else {
            // A sliver the valence rule leaves alone (typically a cap filling the
            // angle between two border edges, which no collapse may touch): flip
            // when that multiplies the pair's smallest angle, at most slightly
            // worsening the valences. The sliver's own normal is unreliable, so the
            // new faces are compared with the pair's summed normal.
            let old_min = min_angle(pa, pb, pc).min(min_angle(pb, pa, pd));
            let new_min = min_angle(pc, pa, pd).min(min_angle(pd, pb, pc));
            let sum = old0 + old1;
            after <= before + 2
                && old_min < SLIVER_ANGLE
                && new_min > 2.0 * old_min
                && self.normal_ok(new0, new1)
                && self.normal_ok(sum, new0)
                && self.normal_ok(sum, new1)
        };
        if !ok {
            return None;
        }
        if self.collides(&[[c, a, d], [d, b, c]], &[f1, f2]) {
            return None;
        }
        let label = self.w.labels[f1 as usize];
        self.budget.clear();
        let dv = tet_volume([pc, pa, pd]) + tet_volume([pd, pb, pc])
            - tet_volume([pa, pb, pc])
            - tet_volume([pb, pa, pd]);
        self.budget.add(label, dv);
        if !self.budget.accept() {
            self.volume_refused += 1;
            return None;
        }
        self.w.tris[f1 as usize] = [c, a, d];
        self.w.tris[f2 as usize] = [d, b, c];
        super::work::remove(&mut self.w.vfaces[a as usize], f2);
        super::work::remove(&mut self.w.vfaces[b as usize], f1);
        self.w.vfaces[c as usize].push(f2);
        self.w.vfaces[d as usize].push(f1);
        self.reinsert(&[f1, f2]);
        Some([a, b, c, d])
    }
}
