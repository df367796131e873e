//! The new films of a merge: the common border loop between the two contact
//! loops, the strips that join each bubble's sheet to it, and the wall disc inside
//! it.
//!
//! LosTopos merges by "zippering" two nearby edge loops after deleting the faces
//! between them (Brochu & Bridson 2009, §4.2; `MeshMerger::zipper`); HGF labels the
//! zippered faces with the regions on their outer sides (Ishida et al. 2017, §4.3).
//! Here each loop is kept and joined to a new loop midway between them, and the
//! disc inside that loop becomes the wall, so both bubbles keep their sheets up to
//! the new Plateau border and the wall is one film, as the foam expects.

use glam::DVec3;

/// A vertex to append: `position = p[a]·wa + p[b]·wb` of earlier vertices (existing
/// or appended), and the same blend for every attribute channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Blend {
    pub(super) a: u32,
    pub(super) b: u32,
    pub(super) wa: f64,
    pub(super) wb: f64,
}

/// Appended vertices and the faces they make.
#[derive(Debug, Default)]
pub(super) struct Stitch {
    /// In order; vertex `n + k` is `blends[k]` (`n` the vertex count before).
    pub(super) blends: Vec<Blend>,
    /// Which appended vertices survive (the helpers of the blends go).
    pub(super) keep: Vec<bool>,
    pub(super) faces: Vec<[u32; 3]>,
    pub(super) labels: Vec<[u32; 2]>,
}

/// Points at `m` equal steps of arclength round the closed polyline `loop_`, from its
/// first vertex on: each as a blend of the two ends of its edge.
fn resample(positions: &[DVec3], loop_: &[u32], m: usize) -> Vec<Blend> {
    // The loop as the open path that comes back to its first vertex.
    let mut path = loop_.to_vec();
    path.extend(loop_.first());
    resample_open(positions, &path, m)
}

fn at(positions: &[DVec3], extra: &[DVec3], v: u32) -> DVec3 {
    let n = positions.len();
    if (v as usize) < n {
        positions[v as usize]
    } else {
        extra[v as usize - n]
    }
}

/// The rotation `s` of `b` that brings `b[j + s]` nearest `a[j]` (least squares).
fn best_shift(a: &[DVec3], b: &[DVec3]) -> usize {
    let m = a.len();
    (0..m)
        .min_by(|&s, &t| {
            let cost = |s: usize| -> f64 {
                (0..m)
                    .map(|j| (a[j] - b[(j + s) % m]).length_squared())
                    .sum()
            };
            cost(s).total_cmp(&cost(t))
        })
        .unwrap_or(0)
}

/// Triangulates the annulus between `outer` and `inner`, both running the same way
/// round (counter-clockwise seen from the side the faces are to face), by advancing
/// along whichever loop gives the shorter new edge (Fuchs, Kedem & Uselton 1977, the
/// greedy form). Starts at the inner vertex nearest the outer loop's first.
fn zipper(p: &dyn Fn(u32) -> DVec3, outer: &[u32], inner: &[u32]) -> Vec<[u32; 3]> {
    let (n, m) = (outer.len(), inner.len());
    let start = (0..m)
        .min_by(|&x, &y| {
            let d = |k: usize| (p(inner[k]) - p(outer[0])).length_squared();
            d(x).total_cmp(&d(y))
        })
        .unwrap_or(0);
    let l = |i: usize| outer[i % n];
    let c = |j: usize| inner[(start + j) % m];
    let mut faces = Vec::with_capacity(n + m);
    let (mut i, mut j) = (0, 0);
    while i < n || j < m {
        let advance_outer = if i == n {
            false
        } else if j == m {
            true
        } else {
            (p(l(i + 1)) - p(c(j))).length_squared() <= (p(l(i)) - p(c(j + 1))).length_squared()
        };
        if advance_outer {
            faces.push([l(i), l(i + 1), c(j)]);
            i += 1;
        } else {
            faces.push([c(j), l(i), c(j + 1)]);
            j += 1;
        }
    }
    faces
}

/// The merge's new films between the boundary `la` of region `a`'s patch and `lb` of
/// region `b`'s (each counter-clockwise seen from outside its own region, so they run
/// opposite ways round in space when the sheets face each other). New vertices are
/// numbered on from `positions.len()`.
pub(super) fn stitch(positions: &[DVec3], la: &[u32], lb: &[u32], a: u32, b: u32) -> Stitch {
    let m = ((la.len() + lb.len()) / 2).max(3);
    let mut s = Builder::new(positions);
    let lb_same_way: Vec<u32> = lb.iter().rev().copied().collect();
    let common = s.common_loop(
        resample(positions, la, m),
        resample(positions, &lb_same_way, m),
    );
    let centre = s.centre(&common);
    let t = zipper(&|v| s.at(v), la, &common);
    s.faces(t, [a, 0]);
    let common_b: Vec<u32> = common.iter().rev().copied().collect();
    let t = zipper(&|v| s.at(v), lb, &common_b);
    s.faces(t, [b, 0]);
    s.faces(
        (0..m).map(|j| [centre, common[j], common[(j + 1) % m]]),
        [a, b],
    );
    s.s
}

/// A stitch as it is built: the blends so far and their positions, which later
/// blends and the zippers read.
struct Builder<'a> {
    positions: &'a [DVec3],
    s: Stitch,
    extra: Vec<DVec3>,
}

impl<'a> Builder<'a> {
    fn new(positions: &'a [DVec3]) -> Self {
        Self {
            positions,
            s: Stitch::default(),
            extra: Vec::new(),
        }
    }

    fn at(&self, v: u32) -> DVec3 {
        at(self.positions, &self.extra, v)
    }

    /// Appends `bl` and returns its vertex.
    fn push(&mut self, bl: Blend, keep: bool) -> u32 {
        let q = self.at(bl.a) * bl.wa + self.at(bl.b) * bl.wb;
        self.extra.push(q);
        self.s.blends.push(bl);
        self.s.keep.push(keep);
        (self.positions.len() + self.extra.len()) as u32 - 1
    }

    /// The new Plateau border: midway between the two rims' resampled points, which
    /// are paired by the cyclic shift that matches them closest (the helpers go).
    fn common_loop(&mut self, ra: Vec<Blend>, rb: Vec<Blend>) -> Vec<u32> {
        let m = ra.len();
        let ra: Vec<u32> = ra.into_iter().map(|bl| self.push(bl, false)).collect();
        let rb: Vec<u32> = rb.into_iter().map(|bl| self.push(bl, false)).collect();
        let pa: Vec<DVec3> = ra.iter().map(|&v| self.at(v)).collect();
        let pb: Vec<DVec3> = rb.iter().map(|&v| self.at(v)).collect();
        let shift = best_shift(&pa, &pb);
        (0..m)
            .map(|j| {
                let bl = Blend {
                    a: ra[j],
                    b: rb[(j + shift) % m],
                    wa: 0.5,
                    wb: 0.5,
                };
                self.push(bl, true)
            })
            .collect()
    }

    /// A wall disc's centre, the mean of its loop `w` as a chain of running-mean
    /// blends of which only the last survives.
    fn centre(&mut self, w: &[u32]) -> u32 {
        let mut centre = w[0];
        for (k, &v) in w.iter().enumerate().skip(1) {
            let wk = 1.0 / (k + 1) as f64;
            let bl = Blend {
                a: centre,
                b: v,
                wa: 1.0 - wk,
                wb: wk,
            };
            centre = self.push(bl, k + 1 == w.len());
        }
        centre
    }

    fn faces(&mut self, faces: impl IntoIterator<Item = [u32; 3]>, label: [u32; 2]) {
        for t in faces {
            self.s.faces.push(t);
            self.s.labels.push(label);
        }
    }
}

/// Points at `m` equal steps of arclength along the open polyline `path`, from its
/// first vertex on, short of its last.
fn resample_open(positions: &[DVec3], path: &[u32], m: usize) -> Vec<Blend> {
    let n = path.len() - 1;
    let lengths: Vec<f64> = (0..n)
        .map(|i| (positions[path[i + 1] as usize] - positions[path[i] as usize]).length())
        .collect();
    let total: f64 = lengths.iter().sum();
    let mut out = Vec::with_capacity(m);
    let (mut i, mut before) = (0usize, 0.0);
    for j in 0..m {
        let target = total * j as f64 / m as f64;
        while i + 1 < n && before + lengths[i] < target {
            before += lengths[i];
            i += 1;
        }
        let t = if lengths[i] > 0.0 {
            ((target - before) / lengths[i]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(Blend {
            a: path[i],
            b: path[i + 1],
            wa: 1.0 - t,
            wb: t,
        });
    }
    out
}

/// [`zipper`] for two open paths whose first vertices and last vertices face each
/// other: the strip between them.
fn zipper_open(p: &dyn Fn(u32) -> DVec3, outer: &[u32], inner: &[u32]) -> Vec<[u32; 3]> {
    let (n, m) = (outer.len() - 1, inner.len() - 1);
    let mut faces = Vec::with_capacity(n + m);
    let (mut i, mut j) = (0, 0);
    while i < n || j < m {
        let advance_outer = if i == n {
            false
        } else if j == m {
            true
        } else {
            (p(outer[i + 1]) - p(inner[j])).length_squared()
                <= (p(outer[i]) - p(inner[j + 1])).length_squared()
        };
        if advance_outer {
            faces.push([outer[i], outer[i + 1], inner[j]]);
            i += 1;
        } else {
            faces.push([inner[j], outer[i], inner[j + 1]]);
            j += 1;
        }
    }
    faces
}

/// A face of `label` on the vertices `t` turned to run the edge `(u, v)` the other
/// way from `old`, the face of the same label across that edge, so the film is
/// oriented throughout.
fn against(t: [u32; 3], old: [u32; 3], (u, v): (u32, u32)) -> [u32; 3] {
    let runs = |t: [u32; 3], u: u32, v: u32| (0..3).any(|i| t[i] == u && t[(i + 1) % 3] == v);
    let forward = runs(old, u, v);
    if runs(t, u, v) == forward {
        [t[0], t[2], t[1]]
    } else {
        t
    }
}

/// The foam side of a merge across a Plateau border: its patch's boundary split at
/// the border into `arcs[0]` (from `path[0]` to `path[k]`, round region `regions[0]`'s
/// sheet) and `arcs[1]` (back, round `regions[1]`'s), both counter-clockwise seen
/// from the air, and the border's vertices `path` inside the patch, which stay.
/// `old_ends` are the faces of the wall `label` on the border's first and last edges
/// in the patch.
pub(super) struct FoamSide<'a> {
    pub(super) arcs: [&'a [u32]; 2],
    pub(super) regions: [u32; 2],
    pub(super) path: &'a [u32],
    pub(super) label: [u32; 2],
    pub(super) old_ends: [[u32; 3]; 2],
}

/// The new films where the lone bubble `x`, whose patch is bounded by `lb`, meets a
/// foam's two sheets across the border between them: the common loop (two of whose
/// vertices, where the old border reaches it, join four borders), the strips of the
/// three sheets to it, the walls `[regions[0], x]` and `[regions[1], x]` inside it,
/// split along the old border's path, and the old wall carried up to the loop.
pub(super) fn stitch_across(positions: &[DVec3], foam: &FoamSide, lb: &[u32], x: u32) -> Stitch {
    let arc_length = |a: &[u32]| -> f64 {
        a.windows(2)
            .map(|w| (positions[w[1] as usize] - positions[w[0] as usize]).length())
            .sum()
    };
    let la_len = foam.arcs[0].len() + foam.arcs[1].len() - 2;
    let m = ((la_len + lb.len()) / 2).max(6);
    let (l0, l1) = (arc_length(foam.arcs[0]), arc_length(foam.arcs[1]));
    let m0 = ((m as f64 * l0 / (l0 + l1)).round() as usize).clamp(2, m - 2);
    let mut s = Builder::new(positions);
    let lb_same_way: Vec<u32> = lb.iter().rev().copied().collect();
    let mut ra = resample_open(positions, foam.arcs[0], m0);
    ra.extend(resample_open(positions, foam.arcs[1], m - m0));
    let common = s.common_loop(ra, resample(positions, &lb_same_way, m));
    let inner = &foam.path[1..foam.path.len() - 1];
    // The two walls' loops, each counter-clockwise seen from the lone bubble.
    let mut w0: Vec<u32> = common[..=m0].to_vec();
    w0.extend(inner.iter().rev());
    let mut w1: Vec<u32> = common[m0..].to_vec();
    w1.push(common[0]);
    w1.extend(inner);
    let centres = [s.centre(&w0), s.centre(&w1)];
    let [r0, r1] = foam.regions;
    let t = zipper_open(&|v| s.at(v), foam.arcs[0], &common[..=m0]);
    s.faces(t, [r0, 0]);
    let mut back: Vec<u32> = common[m0..].to_vec();
    back.push(common[0]);
    let t = zipper_open(&|v| s.at(v), foam.arcs[1], &back);
    s.faces(t, [r1, 0]);
    let common_b: Vec<u32> = common.iter().rev().copied().collect();
    let t = zipper(&|v| s.at(v), lb, &common_b);
    s.faces(t, [x, 0]);
    for (w, (&c, r)) in [&w0, &w1].into_iter().zip(centres.iter().zip([r0, r1])) {
        s.faces(
            (0..w.len()).map(|j| [c, w[j], w[(j + 1) % w.len()]]),
            [r, x],
        );
    }
    // The old wall reaches up to the loop: a triangle at each end of the path, or
    // (the path one edge long) a quad.
    let path = foam.path;
    let k = path.len() - 1;
    let (first, last) = (common[0], common[m0]);
    let mut wall = Vec::new();
    if k == 1 {
        let t = against(
            [path[0], path[1], last],
            foam.old_ends[0],
            (path[0], path[1]),
        );
        wall.push(t);
        wall.push(against([path[0], last, first], t, (path[0], last)));
    } else {
        wall.push(against(
            [path[0], path[1], first],
            foam.old_ends[0],
            (path[0], path[1]),
        ));
        wall.push(against(
            [path[k - 1], path[k], last],
            foam.old_ends[1],
            (path[k - 1], path[k]),
        ));
    }
    s.faces(wall, foam.label);
    s.s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_steps_evenly_round_a_square() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        let r = resample(&p, &[0, 1, 2, 3], 8);
        let q: Vec<DVec3> = r
            .iter()
            .map(|b| p[b.a as usize] * b.wa + p[b.b as usize] * b.wb)
            .collect();
        for (j, w) in q.iter().zip(q.iter().cycle().skip(1)).enumerate() {
            assert!(((*w.1 - *w.0).length() - 0.5).abs() < 1e-12, "step {j}");
        }
        assert_eq!(q[0], DVec3::ZERO);
        assert!((q[3] - DVec3::new(1.0, 0.5, 0.0)).length() < 1e-12);
    }

    #[test]
    fn zipper_fills_an_annulus_facing_up() {
        let ring = |r: f64, k: usize, n: usize| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            DVec3::new(r * a.cos(), r * a.sin(), 0.0)
        };
        let mut pts: Vec<DVec3> = (0..7).map(|k| ring(2.0, k, 7)).collect();
        pts.extend((0..4).map(|k| ring(1.0, k, 4)));
        let p = |v: u32| pts[v as usize];
        let faces = zipper(&p, &[0, 1, 2, 3, 4, 5, 6], &[7, 8, 9, 10]);
        assert_eq!(faces.len(), 11);
        let mut area = 0.0;
        for t in &faces {
            let n = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
            assert!(n.z > 0.0, "{t:?} faces down");
            area += n.z / 2.0;
        }
        // The heptagon less the square.
        let hept = 3.5 * 4.0 * (std::f64::consts::TAU / 7.0).sin();
        assert!((area - (hept - 2.0)).abs() < 1e-12);
    }
}
