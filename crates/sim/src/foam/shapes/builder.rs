//! Shared pieces of the foam mesh builders: a growing labelled soup, the zipper
//! triangulation between two rows of vertices, and tangential smoothing that keeps
//! each vertex on its analytic surface.

use glam::DVec3;

use crate::foam::LabelledSoup;
use crate::TriangleSoup;

/// The analytic surface a vertex lives on, for re-projection after smoothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Surface {
    Sphere {
        centre: DVec3,
        radius: f64,
    },
    /// `{x : normal·x = offset}`, `normal` of unit length.
    Plane {
        normal: DVec3,
        offset: f64,
    },
}

impl Surface {
    pub(super) fn project(self, p: DVec3) -> DVec3 {
        match self {
            Surface::Sphere { centre, radius } => {
                let d = p - centre;
                let l = d.length();
                if l > 0.0 {
                    centre + d * (radius / l)
                } else {
                    p
                }
            }
            Surface::Plane { normal, offset } => p - normal * (normal.dot(p) - offset),
        }
    }
}

/// A labelled soup under construction.
#[derive(Default)]
pub(super) struct Builder {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub labels: Vec<[u32; 2]>,
}

impl Builder {
    pub fn vertex(&mut self, p: DVec3) -> u32 {
        self.positions.push(p);
        (self.positions.len() - 1) as u32
    }

    fn p(&self, v: u32) -> DVec3 {
        self.positions[v as usize]
    }

    /// Adds triangle `t` labelled `label`, turned so that its right-hand normal has a
    /// positive component along `normal(centroid)`: the direction from `label[0]`
    /// into `label[1]`.
    pub fn triangle(&mut self, t: [u32; 3], label: [u32; 2], normal: &impl Fn(DVec3) -> DVec3) {
        let [a, b, c] = t.map(|v| self.p(v));
        let n = (b - a).cross(c - a);
        let t = if n.dot(normal((a + b + c) / 3.0)) >= 0.0 {
            t
        } else {
            [t[0], t[2], t[1]]
        };
        self.triangles.push(t);
        self.labels.push(label);
    }

    /// Triangulates the strip between rows `a` and `b` (vertex indices; both run the
    /// same way, their first vertices facing each other and likewise their last), by
    /// the usual zipper: advance on whichever row closes the shorter diagonal, which
    /// keeps triangles near-equilateral when the rows are about one edge apart. A row
    /// of one vertex gives a fan; a closed ring is passed with its first vertex
    /// repeated at the end.
    pub fn zip(&mut self, a: &[u32], b: &[u32], label: [u32; 2], normal: &impl Fn(DVec3) -> DVec3) {
        let (na, nb) = (a.len() - 1, b.len() - 1);
        let (mut i, mut j) = (0, 0);
        while i < na || j < nb {
            let via_a = if i < na {
                self.p(a[i + 1]).distance_squared(self.p(b[j]))
            } else {
                f64::INFINITY
            };
            let via_b = if j < nb {
                self.p(a[i]).distance_squared(self.p(b[j + 1]))
            } else {
                f64::INFINITY
            };
            if via_a < via_b {
                self.triangle([a[i], a[i + 1], b[j]], label, normal);
                i += 1;
            } else {
                self.triangle([a[i], b[j + 1], b[j]], label, normal);
                j += 1;
            }
        }
    }

    /// Jacobi umbrella smoothing of the vertices that have a surface (the others stay
    /// put: borders and corners), each pass moving a vertex halfway to the mean of
    /// its edge neighbours and back onto its surface. Tangential to first order, so
    /// it evens out the triangles without changing the shape.
    pub fn smooth(&mut self, surface: &[Option<Surface>], passes: usize) {
        let n = self.positions.len();
        let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
        for t in &self.triangles {
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                for (x, y) in [(u, v), (v, u)] {
                    if !neighbours[x as usize].contains(&y) {
                        neighbours[x as usize].push(y);
                    }
                }
            }
        }
        for _ in 0..passes {
            let next: Vec<DVec3> = (0..n)
                .map(|v| {
                    let p = self.positions[v];
                    match surface.get(v).copied().flatten() {
                        Some(s) if !neighbours[v].is_empty() => {
                            let mean = neighbours[v]
                                .iter()
                                .map(|&u| self.positions[u as usize])
                                .sum::<DVec3>()
                                / neighbours[v].len() as f64;
                            s.project(0.5 * (p + mean))
                        }
                        _ => p,
                    }
                })
                .collect();
            self.positions = next;
        }
    }

    pub fn finish(self, regions: u32) -> LabelledSoup {
        LabelledSoup {
            soup: TriangleSoup::new(self.positions, self.triangles),
            labels: self.labels,
            regions,
        }
    }
}

/// Number of segments of length about `h` on a curve of length `length`, at least
/// `min`.
pub(super) fn segments(length: f64, h: f64, min: usize) -> usize {
    ((length / h).round() as usize).max(min)
}

#[cfg(test)]
pub(super) mod checks {
    //! Measurements the shape tests share, computed from the soup alone.
    use std::collections::BTreeMap;

    use glam::DVec3;

    use crate::foam::LabelledSoup;

    /// Faces of every undirected edge.
    pub fn edge_faces(foam: &LabelledSoup) -> BTreeMap<[u32; 2], Vec<usize>> {
        let mut map: BTreeMap<[u32; 2], Vec<usize>> = BTreeMap::new();
        for (f, t) in foam.soup.triangles.iter().enumerate() {
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                map.entry([u.min(v), u.max(v)]).or_default().push(f);
            }
        }
        map
    }

    /// Unit conormal of face `f` at edge `e`: in the face's plane, perpendicular to
    /// the edge, pointing into the face.
    pub fn conormal(foam: &LabelledSoup, f: usize, e: [u32; 2]) -> DVec3 {
        let p = |v: u32| foam.soup.positions[v as usize];
        let t = foam.soup.triangles[f];
        let o = *t.iter().find(|&&v| v != e[0] && v != e[1]).unwrap();
        let axis = (p(e[1]) - p(e[0])).normalize();
        let w = p(o) - p(e[0]);
        (w - axis * axis.dot(w)).normalize()
    }

    /// |angle − 120°| in degrees for every pair of conormals at every 3-face edge:
    /// (mean, max).
    pub fn border_angle_deviation(foam: &LabelledSoup) -> (f64, f64, usize) {
        let (mut sum, mut max, mut count) = (0.0, 0.0f64, 0);
        for (&e, faces) in &edge_faces(foam) {
            if faces.len() != 3 {
                continue;
            }
            let c: Vec<DVec3> = faces.iter().map(|&f| conormal(foam, f, e)).collect();
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let dev = (c[i].dot(c[j]).clamp(-1.0, 1.0).acos().to_degrees() - 120.0).abs();
                sum += dev;
                max = max.max(dev);
                count += 1;
            }
        }
        (sum / count.max(1) as f64, max, count / 3)
    }

    /// Smallest interior angle of any face, in degrees.
    pub fn min_angle(foam: &LabelledSoup) -> f64 {
        let mut lo = 180.0f64;
        for t in &foam.soup.triangles {
            let p = t.map(|v| foam.soup.positions[v as usize]);
            for k in 0..3 {
                let a = p[(k + 1) % 3] - p[k];
                let b = p[(k + 2) % 3] - p[k];
                lo = lo.min(a.angle_between(b).to_degrees());
            }
        }
        lo
    }

    /// Longest over shortest edge.
    pub fn edge_ratio(foam: &LabelledSoup) -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for e in edge_faces(foam).keys() {
            let l = foam.soup.positions[e[0] as usize].distance(foam.soup.positions[e[1] as usize]);
            lo = lo.min(l);
            hi = hi.max(l);
        }
        hi / lo
    }

    /// No two vertices within `1e-9` of each other (the soup is welded), and every
    /// vertex used.
    pub fn assert_welded(foam: &LabelledSoup) {
        let mut order: Vec<DVec3> = foam.soup.positions.clone();
        order.sort_by(|a, b| a.x.total_cmp(&b.x));
        for (i, p) in order.iter().enumerate() {
            for q in order[i + 1..].iter().take_while(|q| q.x - p.x < 1e-9) {
                assert!(p.distance(*q) >= 1e-9, "duplicate vertex at {p}");
            }
        }
        let mut used = vec![false; foam.soup.positions.len()];
        for t in &foam.soup.triangles {
            for &v in t {
                used[v as usize] = true;
            }
        }
        assert!(used.iter().all(|&u| u), "unused vertices");
    }
}
