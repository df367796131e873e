//! Curvature-adaptive target edge lengths.
//!
//! A chord of length `l` on a circle of curvature `κ` deviates from the arc by
//! about `ε = κ l² / 8`; Botsch's rule `l = sqrt(6ε/κ − 3ε²)` (exact for the
//! inscribed equilateral triangle) turns an allowed deviation into a length.
//! The largest normal curvature at a vertex is estimated from its edges: the
//! circle through `p_v` tangent to the vertex plane and through a neighbour `p_w`
//! has curvature `2 |n·(p_w − p_v)| / |p_w − p_v|²`.

use crate::mesh::HalfedgeMesh;

/// Per-vertex target lengths (indexed by vertex id), clamped to `range · base`.
pub(super) fn vertex_sizes(
    mesh: &HalfedgeMesh,
    base: f64,
    error: f64,
    range: (f64, f64),
) -> Vec<f64> {
    let (lo, hi) = (range.0 * base, range.1 * base);
    let mut size = vec![hi; mesh.vertex_capacity()];
    for v in mesh.vertices() {
        let n = mesh.vertex_normal(v);
        let p = mesh.position(v);
        let mut kappa: f64 = 0.0;
        for w in mesh.neighbors(v) {
            let d = mesh.position(w) - p;
            let l2 = d.length_squared();
            if l2 > 0.0 {
                kappa = kappa.max(2.0 * n.dot(d).abs() / l2);
            }
        }
        let s = if kappa > 0.0 {
            (6.0 * error / kappa - 3.0 * error * error).max(0.0).sqrt()
        } else {
            hi
        };
        size[v.idx()] = s.clamp(lo, hi);
    }
    // One pass of neighbour minimum keeps sizes from jumping between adjacent vertices.
    let raw = size.clone();
    for v in mesh.vertices() {
        let m = mesh
            .neighbors(v)
            .map(|w| raw[w.idx()])
            .fold(raw[v.idx()], f64::min);
        size[v.idx()] = 0.5 * (raw[v.idx()] + m);
    }
    size
}
