//! Matrix-free operators: cotangent Laplacian, lumped mass, normals, area, volume,
//! mean curvature. Each is a parallel gather over [`Topology`] corners.

use super::corner::{corner_terms, CornerTerms};
use super::topology::{Topology, NEXT};
use glam::DVec3;
use rayon::prelude::*;

/// Calls `f(j, l, terms)` for every triangle `(i, j, l)` incident to vertex `i`.
#[inline(always)]
pub fn for_each_corner(
    i: usize,
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    topo: &Topology,
    mut f: impl FnMut(usize, usize, CornerTerms),
) {
    let xi = positions[i];
    for &c in topo.corners(i) {
        let (face, k) = Topology::unpack(c);
        let t = triangles[face];
        let (j, l) = (t[NEXT[k]] as usize, t[NEXT[NEXT[k]]] as usize);
        f(j, l, corner_terms(positions[j] - xi, positions[l] - xi));
    }
}

/// Everything one pass over the incident triangles of a vertex yields.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VertexGeometry {
    /// Barycentric lumped mass: ⅓ of each incident triangle's area.
    pub mass: f64,
    /// `(L x)_i = Σ_j L_ij (x_j − x_i)`.
    pub laplacian: DVec3,
    /// Sum of incident area vectors (twice the area-weighted normal).
    pub area_vector: DVec3,
    /// `L_ii = −Σ_j L_ij`.
    pub diagonal: f64,
    /// `Σ |½ cot|` over the incident half-weights: with `|L_ii|` this bounds the
    /// row's Gershgorin disc (used for the stable time step).
    pub abs_weight_sum: f64,
}

impl VertexGeometry {
    #[inline(always)]
    pub fn gather(i: usize, positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) -> Self {
        let xi = positions[i];
        let mut g = VertexGeometry::default();
        for_each_corner(i, positions, triangles, topo, |j, l, c| {
            g.mass += c.double_area;
            g.area_vector += c.cross;
            g.laplacian += (positions[j] - xi) * c.w_ij + (positions[l] - xi) * c.w_il;
            g.diagonal -= c.w_ij + c.w_il;
            g.abs_weight_sum += c.w_ij.abs() + c.w_il.abs();
        });
        g.mass /= 6.0;
        g
    }

    /// Unit area-weighted normal (zero for an isolated vertex).
    #[inline]
    pub fn normal(&self) -> DVec3 {
        self.area_vector.normalize_or_zero()
    }
}

fn gather_all<T: Send>(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    topo: &Topology,
    f: impl Fn(VertexGeometry) -> T + Sync,
) -> Vec<T> {
    (0..positions.len())
        .into_par_iter()
        .with_min_len(512)
        .map(|i| f(VertexGeometry::gather(i, positions, triangles, topo)))
        .collect()
}

/// `L x` with the cotangent Laplacian (Pinkall & Polthier 1993),
/// `L_ij = ½(cot α + cot β)`, `L_ii = −Σ L_ij`.
pub fn cotan_laplacian(positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) -> Vec<DVec3> {
    gather_all(positions, triangles, topo, |g| g.laplacian)
}

/// `out = L values`, with the weights taken from `positions` (matrix-free).
pub fn apply_laplacian(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    topo: &Topology,
    values: &[DVec3],
    out: &mut [DVec3],
) {
    out.par_iter_mut()
        .with_min_len(512)
        .enumerate()
        .for_each(|(i, o)| {
            let vi = values[i];
            let mut acc = DVec3::ZERO;
            for_each_corner(i, positions, triangles, topo, |j, l, c| {
                acc += (values[j] - vi) * c.w_ij + (values[l] - vi) * c.w_il;
            });
            *o = acc;
        });
}

/// Barycentric lumped mass per vertex.
pub fn lumped_mass(positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) -> Vec<f64> {
    gather_all(positions, triangles, topo, |g| g.mass)
}

/// Unit area-weighted vertex normals.
pub fn vertex_normals(positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) -> Vec<DVec3> {
    gather_all(positions, triangles, topo, |g| g.normal())
}

/// Mixed Voronoi area of vertex `i` (Meyer et al. 2003): the Voronoi cell inside
/// non-obtuse triangles, half or a quarter of an obtuse triangle's area otherwise.
///
/// The curvature estimate divides by this rather than the barycentric mass because
/// barycentric areas are not pointwise consistent: on icosphere:5 they put the mean
/// curvature off by up to 14.6 % at individual vertices, the Voronoi areas by far
/// less (the integrated quantity `L x` is the same either way).
#[inline(always)]
fn mixed_area(i: usize, positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) -> f64 {
    let xi = positions[i];
    let mut area = 0.0;
    for_each_corner(i, positions, triangles, topo, |j, l, c| {
        let (u, w) = (positions[j] - xi, positions[l] - xi);
        let v = positions[l] - positions[j];
        let tri = 0.5 * c.double_area;
        if u.dot(w) < 0.0 {
            area += 0.5 * tri;
        } else if u.dot(v) > 0.0 || w.dot(v) < 0.0 {
            // Obtuse at j (u·(x_l − x_j) > 0 means the angle at j exceeds 90°) or at l.
            area += 0.25 * tri;
        } else {
            // ⅛ Σ cot(opposite) |edge|², with w_ij = ½ cot(l), w_il = ½ cot(j).
            area += 0.25 * (c.w_ij * u.length_squared() + c.w_il * w.length_squared());
        }
    });
    area
}

/// `A⁻¹ L x` with the mixed Voronoi area `A`: the discrete Laplace–Beltrami of the
/// embedding, `−2 H n` for outward `n` (it points into a sphere). Zero at isolated
/// vertices.
pub fn mean_curvature_normal(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    topo: &Topology,
) -> Vec<DVec3> {
    (0..positions.len())
        .into_par_iter()
        .with_min_len(512)
        .map(|i| {
            let g = VertexGeometry::gather(i, positions, triangles, topo);
            let a = mixed_area(i, positions, triangles, topo);
            if a > 0.0 {
                g.laplacian / a
            } else {
                DVec3::ZERO
            }
        })
        .collect()
}

/// Signed mean curvature `H = |A⁻¹ L x| / 2`, positive where the surface bends away
/// from its outward normal (a sphere of radius r has H = 1/r).
pub fn mean_curvature(positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) -> Vec<f64> {
    let hn = mean_curvature_normal(positions, triangles, topo);
    (0..positions.len())
        .into_par_iter()
        .with_min_len(512)
        .map(|i| {
            let n = VertexGeometry::gather(i, positions, triangles, topo).area_vector;
            let sign = if hn[i].dot(n) <= 0.0 { 1.0 } else { -1.0 };
            0.5 * hn[i].length() * sign
        })
        .collect()
}

/// Sum of triangle areas.
pub fn total_area(positions: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .par_iter()
        .with_min_len(1024)
        .map(|t| {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

/// Signed volume of the tetrahedron (origin, a, b, c): summed over a closed outward
/// surface it is the enclosed volume, independent of the origin.
#[inline(always)]
pub fn face_volume(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    a.dot(b.cross(c)) / 6.0
}

/// Enclosed signed volume per component (`component_of_vertex[t[0]]` picks a face's
/// component). The sum is translation-invariant for closed surfaces; measuring from
/// each component's first vertex keeps round-off proportional to the bubble's size
/// rather than to its distance from the origin.
pub fn component_volumes(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    component_of_vertex: &[u32],
    num_components: usize,
) -> Vec<f64> {
    let mut origin = vec![None::<DVec3>; num_components];
    for (v, &c) in component_of_vertex.iter().enumerate() {
        if let Some(o) = origin.get_mut(c as usize) {
            o.get_or_insert(positions[v]);
        }
    }
    triangles
        .par_chunks(4096)
        .fold(
            || vec![0.0; num_components],
            |mut acc, chunk| {
                for t in chunk {
                    let c = component_of_vertex[t[0] as usize] as usize;
                    if c < num_components {
                        let o = origin[c].unwrap_or_default();
                        let [a, b, d] = t.map(|v| positions[v as usize] - o);
                        acc[c] += face_volume(a, b, d);
                    }
                }
                acc
            },
        )
        .reduce(
            || vec![0.0; num_components],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                a
            },
        )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::{cube, icosphere};
    use std::f64::consts::PI;

    fn sphere(n: u32, r: f64) -> (crate::TriangleSoup, Topology) {
        let mut s = icosphere(n);
        s.transform(r, DVec3::new(0.3, -0.2, 0.1));
        let t = Topology::new(s.positions.len(), &s.triangles).unwrap();
        (s, t)
    }

    #[test]
    fn mean_curvature_of_sphere_is_one_over_r_at_every_vertex() {
        let r = 2.5;
        let (s, t) = sphere(5, r);
        let h = mean_curvature(&s.positions, &s.triangles, &t);
        let worst = h.iter().map(|h| (h * r - 1.0).abs()).fold(0.0, f64::max);
        assert!(worst < 0.01, "worst relative curvature error {worst}");
        // The barycentric mass is what the dynamics use; it is not pointwise
        // consistent, which is why the curvature does not divide by it.
        let m = lumped_mass(&s.positions, &s.triangles, &t);
        let lx = cotan_laplacian(&s.positions, &s.triangles, &t);
        let bary = (0..m.len())
            .map(|i| (0.5 * lx[i].length() / m[i] * r - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!("worst curvature error: mixed Voronoi {worst:.2e}, barycentric {bary:.2e}");
    }

    #[test]
    fn mean_curvature_normal_points_inward() {
        let (s, t) = sphere(3, 1.0);
        let hn = mean_curvature_normal(&s.positions, &s.triangles, &t);
        let c = DVec3::new(0.3, -0.2, 0.1);
        for (p, v) in s.positions.iter().zip(&hn) {
            assert!(v.dot(*p - c) < 0.0);
        }
    }

    #[test]
    fn mass_sums_to_area_and_normals_are_radial() {
        let (s, t) = sphere(4, 1.7);
        let m = lumped_mass(&s.positions, &s.triangles, &t);
        let a = total_area(&s.positions, &s.triangles);
        assert!((m.iter().sum::<f64>() / a - 1.0).abs() < 1e-12);
        assert!((a / (4.0 * PI * 1.7 * 1.7) - 1.0).abs() < 0.01);
        let n = vertex_normals(&s.positions, &s.triangles, &t);
        let c = DVec3::new(0.3, -0.2, 0.1);
        for (p, n) in s.positions.iter().zip(&n) {
            assert!(n.dot((*p - c).normalize()) > 0.999);
        }
    }

    #[test]
    fn laplacian_of_plane_is_zero_inside_and_rows_sum_to_zero() {
        // A flat cube face interior: L x = 0 for linear functions on a flat patch.
        let s = cube(4);
        let t = Topology::new(s.positions.len(), &s.triangles).unwrap();
        let lx = cotan_laplacian(&s.positions, &s.triangles, &t);
        for (p, l) in s.positions.iter().zip(&lx) {
            let on_edge = p
                .to_array()
                .iter()
                .filter(|c| (c.abs() - 1.0).abs() < 1e-12)
                .count()
                > 1;
            if !on_edge {
                assert!(l.length() < 1e-12, "{p} {l}");
            }
        }
        // Constants are in the kernel: L 1 = 0 everywhere.
        let ones = vec![DVec3::ONE; s.positions.len()];
        let mut out = vec![DVec3::ZERO; s.positions.len()];
        apply_laplacian(&s.positions, &s.triangles, &t, &ones, &mut out);
        assert!(out.iter().all(|o| o.length() < 1e-12));
    }

    #[test]
    fn laplacian_matches_area_gradient() {
        // (L x)_i = −∂A/∂x_i: compare with central finite differences of the area.
        let mut s = icosphere(1);
        s.positions
            .iter_mut()
            .enumerate()
            .for_each(|(i, p)| *p *= 1.0 + 0.05 * (i as f64).sin());
        let t = Topology::new(s.positions.len(), &s.triangles).unwrap();
        let lx = cotan_laplacian(&s.positions, &s.triangles, &t);
        let h = 1e-6;
        for i in [0usize, 5, 17, 33] {
            for axis in 0..3 {
                let mut p = s.positions.clone();
                p[i][axis] += h;
                let ap = total_area(&p, &s.triangles);
                p[i][axis] -= 2.0 * h;
                let am = total_area(&p, &s.triangles);
                let grad = (ap - am) / (2.0 * h);
                assert!(
                    (lx[i][axis] + grad).abs() < 1e-7,
                    "{} vs {}",
                    lx[i][axis],
                    -grad
                );
            }
        }
    }

    #[test]
    fn volumes_per_component() {
        let mut a = icosphere(4);
        a.transform(2.0, DVec3::new(10.0, 0.0, 0.0));
        let mut b = cube(3);
        b.transform(0.5, DVec3::new(-10.0, 5.0, 0.0));
        let na = a.positions.len();
        a.append(&b);
        let comp: Vec<u32> = (0..a.positions.len()).map(|v| (v >= na) as u32).collect();
        let v = component_volumes(&a.positions, &a.triangles, &comp, 2);
        assert!((v[0] / (4.0 / 3.0 * PI * 8.0) - 1.0).abs() < 0.01);
        assert!((v[1] - 1.0).abs() < 1e-12);
    }
}
