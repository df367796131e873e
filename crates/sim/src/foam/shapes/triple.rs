//! The symmetric standard triple bubble of three equal bubbles (Wichiramala 2004
//! proved the standard triple bubble minimal in the plane; in space it is the
//! conjectured minimiser, and it satisfies Plateau's laws, which is what matters
//! here).
//!
//! Geometry: three flat walls in the half-planes at azimuths 60°, 180° and 300°
//! around the Z axis meet along the axis; bubble `i` (region `i + 1`, azimuth
//! `120°·i`) is the part of the ball of radius `r` centred at distance `c` from the
//! axis on its wedge's bisector that lies inside the wedge. By symmetry the wall
//! between two bubbles bisects the angle of their spheres, so each sphere meets the
//! wall plane at 120° inside its bubble, as in the equal double bubble: the plane is
//! `r/2` from the centre. The centre is `c·sin 60° = c·√3/2` from the wall plane,
//! hence `c = r/√3`. Each sphere passes through the axis at `z = ±√(r² − c²) =
//! ±r·√(2/3)`, the two points where four borders meet (three wall arcs and the
//! axis).
//!
//! In its half-plane (coordinates `s` from the axis, `z`) a wall is the disc of
//! radius `ρ = r·√3/2` centred at `(c/2, 0)` cut by `s ≥ 0`; its arc runs between
//! the corners through angle `±ψ0` about the disc centre with `cos ψ0 = −1/3`.
//!
//! Meshing, conforming by construction: every piece is star-shaped about the origin,
//! so it is meshed in rows that are radial images of each other. A wall's rows are
//! copies of its arc scaled about the origin (ending on the axis at equally spaced
//! points shared by the three walls); a sphere piece's rows are curves of constant
//! polar angle (seen from the origin) through the arc vertices of its two walls.
//! Neighbouring rows are zipped, then interior vertices are smoothed tangentially.

use std::f64::consts::TAU;

use glam::DVec3;

use super::builder::{segments, Builder, Surface};
use crate::foam::LabelledSoup;

/// Smoothing passes after zipping: enough to even out the rows' spacing, which
/// differs by up to √2 between the axis and the arcs' far side.
const SMOOTHING_PASSES: usize = 20;

/// The default edge length of [`triple_bubble`], a fraction of the radius: about
/// 6100 faces.
pub fn triple_edge(r: f64) -> f64 {
    0.09 * r
}

/// The analytic triple bubble of sphere radius `r`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Triple {
    pub r: f64,
    /// Distance of the sphere centres from the axis, `r/√3`.
    pub c: f64,
    /// Height of the upper corner, `r·√(2/3)`.
    pub corner: f64,
}

impl Triple {
    pub fn new(r: f64) -> Self {
        Triple {
            r,
            c: r / 3f64.sqrt(),
            corner: r * (2.0f64 / 3.0).sqrt(),
        }
    }

    /// Azimuth of wall `w`: it separates bubbles `w` and `w + 1` (mod 3).
    fn wall_azimuth(w: usize) -> f64 {
        TAU / 6.0 + TAU / 3.0 * w as f64
    }

    /// Unit normal of wall `w`, pointing from bubble `w` towards bubble `w + 1`.
    pub fn wall_normal(w: usize) -> DVec3 {
        let t = Self::wall_azimuth(w);
        DVec3::new(-t.sin(), t.cos(), 0.0)
    }

    pub fn centre(&self, i: usize) -> DVec3 {
        let t = TAU / 3.0 * i as f64;
        DVec3::new(self.c * t.cos(), self.c * t.sin(), 0.0)
    }

    /// Where the ray from the origin along unit `dir` leaves sphere `i` (the origin
    /// is inside every ball).
    pub fn radial_hit(&self, i: usize, dir: DVec3) -> DVec3 {
        let b = dir.dot(self.centre(i));
        dir * (b + (b * b - self.c * self.c + self.r * self.r).sqrt())
    }

    /// The point of wall `w`'s half-plane at distance `s` from the axis and height `z`.
    fn on_wall(w: usize, s: f64, z: f64) -> DVec3 {
        let t = Self::wall_azimuth(w);
        DVec3::new(s * t.cos(), s * t.sin(), z)
    }

    /// Arc of a wall at angle `psi` about its disc centre, in (s, z).
    fn arc(&self, psi: f64) -> (f64, f64) {
        let rho = 0.75f64.sqrt() * self.r;
        (0.5 * self.c + rho * psi.cos(), rho * psi.sin())
    }

    /// Half the arc's angle: `cos ψ0 = −1/3`.
    fn psi0() -> f64 {
        (-1.0f64 / 3.0).acos()
    }
}

/// The symmetric standard triple bubble of sphere radius `r` (regions 1..=3, each of
/// the same volume), edges about `h` long (clamped to at least `r/1000`). Wall `w`'s
/// faces are labelled `[w + 1, (w + 1) % 3 + 1]`, the outer pieces `[i, 0]`.
pub fn triple_bubble(r: f64, h: f64) -> LabelledSoup {
    let h = h.max(1e-3 * r);
    let g = Triple::new(r);
    let psi0 = Triple::psi0();
    let rho = 0.75f64.sqrt() * r;
    let arc_length = 2.0 * psi0 * rho;
    let mut b = Builder::default();

    // Axis vertices z = corner·j/m, j = −m..=m; the ends are the corners. The rows
    // of a wall are spaced by the axis step near the axis and √2 times that on the
    // arc's far side, so aim for the mean at the equilateral row spacing.
    let mean_extent = 0.5 * (g.corner + 0.5 * g.c + rho);
    let m = segments(mean_extent, 0.75f64.sqrt() * h, 1);
    let axis: Vec<u32> = (0..=2 * m)
        .map(|k| {
            let j = k as f64 - m as f64;
            let z = if k == 0 {
                -g.corner
            } else if k == 2 * m {
                g.corner
            } else {
                g.corner * j / m as f64
            };
            b.vertex(DVec3::new(0.0, 0.0, z))
        })
        .collect();
    let axis_at = |j: isize| axis[(j + m as isize) as usize];

    // Arc vertices, top corner to bottom corner, and their polar angles from +z.
    let arcs = segments(arc_length, h, 4);
    let psi = |k: usize, n: usize| psi0 - 2.0 * psi0 * k as f64 / n as f64;
    let polar: Vec<f64> = (0..=arcs)
        .map(|k| {
            let (s, z) = g.arc(psi(k, arcs));
            s.atan2(z)
        })
        .collect();
    // Only sector 0 is zipped (wall 0, sphere piece 0, which also uses wall 2's arc);
    // the other two are its rotations with the same connectivity, so the three
    // volumes agree to rounding (zipping each separately breaks the rows' mirror
    // ties differently).
    let arc_row = |b: &mut Builder, w: usize| -> Vec<u32> {
        (0..=arcs)
            .map(|k| match k {
                0 => axis_at(m as isize),
                k if k == arcs => axis_at(-(m as isize)),
                _ => {
                    let (s, z) = g.arc(psi(k, arcs));
                    b.vertex(Triple::on_wall(w, s, z))
                }
            })
            .collect()
    };
    let arc0_start = b.positions.len() as u32;
    let arc0 = arc_row(&mut b, 0);
    let arc2_start = b.positions.len() as u32;
    let arc2 = arc_row(&mut b, 2);
    let rest_start = b.positions.len() as u32;

    {
        let w = 0;
        let normal = Triple::wall_normal(w);
        let label = [1, 2];
        let mut previous = vec![axis_at(0)];
        for j in 1..=m {
            let row: Vec<u32> = if j == m {
                arc0.clone()
            } else {
                let t = j as f64 / m as f64;
                let n = segments(t * arc_length, h, 1);
                let mut row = vec![axis_at(j as isize)];
                for k in 1..n {
                    let (s, z) = g.arc(psi(k, n));
                    row.push(b.vertex(Triple::on_wall(w, t * s, t * z)));
                }
                row.push(axis_at(-(j as isize)));
                row
            };
            b.zip(&previous, &row, label, &|_| normal);
            previous = row;
        }
    }
    let outer_start = b.positions.len() as u32;
    {
        let i = 0;
        let centre = g.centre(i);
        let (left, right) = (&arc2, &arc0);
        let azimuth = 0.0;
        let label = [1, 0];
        let normal = move |p: DVec3| p - centre;
        let mut previous = vec![left[0]];
        for k in 1..=arcs {
            let row: Vec<u32> = if k == arcs {
                vec![left[k]]
            } else {
                let (sin, cos) = polar[k].sin_cos();
                let at = |phi: f64| {
                    let dir = DVec3::new(sin * phi.cos(), sin * phi.sin(), cos);
                    g.radial_hit(i, dir)
                };
                // Tabulate the row's length against its azimuth, then place the
                // vertices at equal lengths.
                const SAMPLES: usize = 64;
                let phis: Vec<f64> = (0..=SAMPLES)
                    .map(|q| azimuth - TAU / 6.0 + TAU / 3.0 * q as f64 / SAMPLES as f64)
                    .collect();
                let mut lengths = vec![0.0];
                for q in 1..=SAMPLES {
                    let l = lengths[q - 1] + at(phis[q]).distance(at(phis[q - 1]));
                    lengths.push(l);
                }
                let total = lengths[SAMPLES];
                let n = segments(total, h, 1);
                let mut row = vec![left[k]];
                let mut q = 0;
                for v in 1..n {
                    let target = total * v as f64 / n as f64;
                    while lengths[q + 1] < target {
                        q += 1;
                    }
                    let f = (target - lengths[q]) / (lengths[q + 1] - lengths[q]);
                    row.push(b.vertex(at(phis[q] + f * (phis[q + 1] - phis[q]))));
                }
                row.push(right[k]);
                row
            };
            b.zip(&previous, &row, label, &normal);
            previous = row;
        }
    }

    // Sectors 1 and 2: rotations of sector 0 by 120° and 240°. Arc 0 turns into
    // arc 1 (new) and arc 2 (built); arc 2 into arc 0 and arc 1; the axis stays.
    let base = b.positions.len() as u32;
    let arcs_len = arc2_start - arc0_start;
    let rest_len = base - rest_start;
    let arc1 = |v: u32| base + (v - arc0_start);
    let rest_image = |k: u32, v: u32| base + arcs_len + (k - 1) * rest_len + (v - rest_start);
    let image = |k: u32, v: u32| -> u32 {
        if v < arc0_start || k == 0 {
            v
        } else if v < arc2_start {
            if k == 1 {
                arc1(v)
            } else {
                v - arc0_start + arc2_start
            }
        } else if v < rest_start {
            let arc0_vertex = v - arc2_start + arc0_start;
            if k == 1 {
                arc0_vertex
            } else {
                arc1(arc0_vertex)
            }
        } else {
            rest_image(k, v)
        }
    };
    let rotate = |p: DVec3, k: u32| {
        let (sin, cos) = (TAU / 3.0 * k as f64).sin_cos();
        DVec3::new(cos * p.x - sin * p.y, sin * p.x + cos * p.y, p.z)
    };
    for v in arc0_start..arc2_start {
        let p = rotate(b.positions[v as usize], 1);
        b.positions.push(p);
    }
    for k in 1..3u32 {
        for v in rest_start..base {
            let p = rotate(b.positions[v as usize], k);
            b.positions.push(p);
        }
    }
    let faces = b.triangles.len();
    for k in 1..3u32 {
        for f in 0..faces {
            let t = b.triangles[f].map(|v| image(k, v));
            let l = b.labels[f].map(|r| if r == 0 { 0 } else { (r - 1 + k) % 3 + 1 });
            b.triangles.push(t);
            b.labels.push(l);
        }
    }
    // Interior vertices of walls lie on their planes, of sphere pieces on their
    // spheres; axis and arc vertices stay.
    let mut surface: Vec<Option<Surface>> = vec![None; b.positions.len()];
    for k in 0..3u32 {
        let of = |v: u32| if k == 0 { v } else { rest_image(k, v) };
        let plane = Surface::Plane {
            normal: Triple::wall_normal(k as usize),
            offset: 0.0,
        };
        let sphere = Surface::Sphere {
            centre: g.centre(k as usize),
            radius: r,
        };
        for v in rest_start..outer_start {
            surface[of(v) as usize] = Some(plane);
        }
        for v in outer_start..base {
            surface[of(v) as usize] = Some(sphere);
        }
    }
    b.smooth(&surface, SMOOTHING_PASSES);
    b.finish(4)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::super::builder::checks;
    use super::*;

    /// The volume of one bubble, ∫ R(dir)³/3 dΩ over its wedge of directions with
    /// R the distance from the origin to its sphere, by the midpoint rule in
    /// (cos θ, φ).
    fn bubble_volume(r: f64) -> f64 {
        let g = Triple::new(r);
        let n = 600;
        let mut sum = 0.0;
        for a in 0..n {
            let cos = -1.0 + 2.0 * (a as f64 + 0.5) / n as f64;
            let sin = (1.0 - cos * cos).sqrt();
            for q in 0..n {
                let phi = -TAU / 6.0 + TAU / 3.0 * (q as f64 + 0.5) / n as f64;
                let dir = DVec3::new(sin * phi.cos(), sin * phi.sin(), cos);
                sum += g.radial_hit(0, dir).length().powi(3) / 3.0;
            }
        }
        sum * (2.0 / n as f64) * (TAU / 3.0 / n as f64)
    }

    #[test]
    fn triple_bubble_validates_with_three_equal_volumes() {
        let r = 1.0;
        let h = triple_edge(r);
        let foam = triple_bubble(r, h);
        foam.validate().unwrap();
        checks::assert_welded(&foam);
        let v = foam.region_volumes();
        for k in 2..=3 {
            assert!((v[k] - v[1]).abs() < 1e-9 * v[1], "{v:?}");
        }
        let exact = bubble_volume(r);
        let err = (v[1] - exact).abs() / exact;
        // Inscribed, like the double bubble: measured 0.38% = 0.47·(h/r)².
        assert!(
            err < 0.6 * (h / r).powi(2),
            "volume {} vs {exact}: {err}",
            v[1]
        );
        let faces = foam.soup.triangles.len();
        assert!((4000..=8000).contains(&faces), "{faces} faces");
        assert_eq!(foam, triple_bubble(r, h));
    }

    #[test]
    fn two_corners_with_tetrahedral_borders() {
        let r = 1.5;
        let g = Triple::new(r);
        let foam = triple_bubble(r, triple_edge(r));
        let edges = checks::edge_faces(&foam);
        let mut border_of: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (e, faces) in &edges {
            assert!(faces.len() <= 3);
            if faces.len() == 3 {
                border_of.entry(e[0]).or_default().push(e[1]);
                border_of.entry(e[1]).or_default().push(e[0]);
            }
        }
        let corners: Vec<u32> = border_of
            .iter()
            .filter(|(_, n)| n.len() >= 3)
            .map(|(&v, _)| v)
            .collect();
        assert_eq!(corners.len(), 2);
        assert!(border_of.values().all(|n| n.len() == 2 || n.len() == 4));
        let p = |v: u32| foam.soup.positions[v as usize];
        let ideal = (-1.0f64 / 3.0).acos().to_degrees();
        let mut worst = 0.0f64;
        let mut worst_chord = 0.0f64;
        for &corner in &corners {
            assert!((p(corner).abs() - DVec3::new(0.0, 0.0, g.corner)).length() < 1e-12);
            // Each border curve's tangent at the corner from its first two edges, by
            // the one-sided second-order difference 4(p1 − p0) − (p2 − p0), and from
            // the first chord alone.
            let mut tangents = Vec::new();
            let mut chords = Vec::new();
            for &first in &border_of[&corner] {
                let second = *border_of[&first].iter().find(|&&v| v != corner).unwrap();
                let (p0, p1, p2) = (p(corner), p(first), p(second));
                tangents.push((4.0 * (p1 - p0) - (p2 - p0)).normalize());
                chords.push((p1 - p0).normalize());
            }
            for i in 0..4 {
                for j in i + 1..4 {
                    let angle = |t: &[DVec3]| t[i].angle_between(t[j]).to_degrees();
                    worst = worst.max((angle(&tangents) - ideal).abs());
                    worst_chord = worst_chord.max((angle(&chords) - ideal).abs());
                }
            }
        }
        // Measured at the default h: tangents 0.02°, first chords 3.0° (half a
        // segment's arc).
        assert!(worst < 2.0, "{worst}° off 109.47° (chords {worst_chord}°)");
    }

    #[test]
    fn walls_are_flat_outer_pieces_spherical_and_borders_at_120() {
        let r = 1.0;
        let g = Triple::new(r);
        let foam = triple_bubble(r, triple_edge(r));
        for (t, &[a, b]) in foam.soup.triangles.iter().zip(&foam.labels) {
            let [p0, p1, p2] = t.map(|v| foam.soup.positions[v as usize]);
            let n = (p1 - p0).cross(p2 - p0);
            if b == 0 {
                let c = g.centre(a as usize - 1);
                for q in [p0, p1, p2] {
                    assert!((q.distance(c) - r).abs() < 1e-12);
                }
                assert!(n.dot((p0 + p1 + p2) / 3.0 - c) > 0.0);
            } else {
                let w = a as usize - 1;
                assert_eq!(b as usize, (w + 1) % 3 + 1);
                let wn = Triple::wall_normal(w);
                for q in [p0, p1, p2] {
                    assert!(q.dot(wn).abs() < 1e-12);
                }
                assert!(n.normalize().dot(wn) > 1.0 - 1e-12);
            }
        }
        let (mean, max, borders) = checks::border_angle_deviation(&foam);
        assert!(borders > 0);
        // Discretisation only (chords off the spheres' tangent planes); measured at
        // h = 0.09 r: mean 1.8°, max 5.8° (next to the corners).
        assert!(mean < 2.5 && max < 7.0, "{mean}° mean, {max}° max");
        // Measured 24.5° (rows squeezed next to the corners).
        let min = checks::min_angle(&foam);
        assert!(min > 20.0, "min angle {min}°");
    }
}
