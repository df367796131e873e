//! The pressure of each bubble of a foam relative to the outside, as the Lagrange
//! multipliers of the volume constraints.
//!
//! At a constrained equilibrium the surface-tension force balances the pressures,
//! `σ ∇ᵢA = Σ_r p_r ∇ᵢV_r` at every vertex (Young–Laplace: `Δp = 2σH`, `2σ/R` for a
//! sphere). Away from equilibrium, and on a discrete mesh, no `p` makes that hold
//! exactly, so we take the least-squares multipliers in the `M⁻¹` norm,
//!
//! `p = argmin Σᵢ |σ ∇ᵢA − Σ_r p_r ∇ᵢV_r|² / mᵢ`,
//!
//! whose normal equations `G p = b` are one more small SPD system,
//! `G_rs = Σᵢ ∇ᵢV_r·∇ᵢV_s / mᵢ`, `b_r = Σᵢ σ ∇ᵢA·∇ᵢV_r / mᵢ`. Here `∇ᵢA = −(L x)ᵢ`
//! with the cotangent Laplacian summed over every face at `i` (the area gradient of
//! the non-manifold surface), and `∇ᵢV_r = Σ ±N_f/6` over the faces of region `r`'s
//! boundary at `i` (`N_f = (x_j − x_i) × (x_l − x_i)`, `+` where the face points out
//! of `r`): origin-free because those faces close up around `i`. Weighting by `1/mᵢ`
//! makes the estimate the `M`-orthogonal projection the dynamics itself performs; on a
//! sphere, where `∇ᵢA ≈ (2/R) mᵢ n` and `∇ᵢV ≈ mᵢ n`, it gives `2σ/R`.

use super::chunks::{sum_blocks, Chunking};
use super::dense::cholesky_solve;
use super::passes::MeshView;
use super::regions::{RegionTopology, OPEN};
use crate::geometry::{corner_terms, Topology, NEXT};
use glam::DVec3;
use rayon::prelude::*;

/// Regions a vertex may touch before the per-vertex list spills to the heap.
const LOCAL: usize = 8;

/// Per region id (0 for the outside and unused ids); `Err(region)` when the normal
/// equations are singular at that region's row (it bounds no movable vertex).
pub(crate) fn region_pressures(
    mesh: &MeshView,
    topo: &RegionTopology,
    x: &[DVec3],
    sigma: f64,
) -> Result<Vec<f64>, u32> {
    let nc = topo.closed.len();
    let mut out = vec![0.0; topo.regions as usize];
    if nc == 0 {
        return Ok(out);
    }
    let stride = nc * nc + nc;
    let n = x.len();
    // Few chunks when the dense blocks are large next to the mesh.
    let ch = Chunking::new(n, stride.div_ceil(16));
    let mut acc = vec![0.0; ch.count * stride];
    acc.par_chunks_mut(stride).enumerate().for_each(|(c, acc)| {
        let mut local: Vec<(u32, DVec3)> = Vec::with_capacity(LOCAL);
        for i in c * ch.len..((c + 1) * ch.len).min(n) {
            if !mesh.pinned.is_empty() && mesh.pinned[i] {
                continue;
            }
            local.clear();
            let xi = x[i];
            let (mut double_area, mut laplacian) = (0.0, DVec3::ZERO);
            for &corner in mesh.topology.corners(i) {
                let (face, k) = Topology::unpack(corner);
                let t = mesh.triangles[face];
                let (j, l) = (t[NEXT[k]] as usize, t[NEXT[NEXT[k]]] as usize);
                let ct = corner_terms(x[j] - xi, x[l] - xi);
                double_area += ct.double_area;
                laplacian += (x[j] - xi) * ct.w_ij + (x[l] - xi) * ct.w_il;
                let code = topo.face_pair[face];
                let [lo, hi] = topo.pairs[(code >> 1) as usize];
                // The face points out of lo unless reversed.
                let g = ct.cross / 6.0;
                let (out_of, into) = if code & 1 == 0 { (lo, hi) } else { (hi, lo) };
                for (r, gr) in [(out_of, g), (into, -g)] {
                    let s = topo.slot[r as usize];
                    if s == OPEN {
                        continue;
                    }
                    match local.iter_mut().find(|e| e.0 == s) {
                        Some(e) => e.1 += gr,
                        None => local.push((s, gr)),
                    }
                }
            }
            let mass = double_area / 6.0;
            if mass <= 0.0 {
                continue;
            }
            let force = -laplacian * sigma;
            for &(r, gr) in &local {
                acc[nc * nc + r as usize] += force.dot(gr) / mass;
                for &(s, gs) in &local {
                    acc[r as usize * nc + s as usize] += gr.dot(gs) / mass;
                }
            }
        }
    });
    let mut sums = vec![0.0; stride];
    sum_blocks(&acc, stride, &mut sums);
    let (g, b) = sums.split_at_mut(nc * nc);
    cholesky_solve(g, b).map_err(|k| topo.closed[k])?;
    for (k, &r) in topo.closed.iter().enumerate() {
        out[r as usize] = b[k];
    }
    Ok(out)
}
