//! The parallel passes a step is made of. Each is one sweep over vertices (a gather
//! over their incident corners) or over faces, writing only its own chunk's outputs
//! and accumulators, so nothing needs atomics or locks.

use super::chunks::{ChunkFlags, Chunking};
use crate::geometry::{corner_terms, Topology, VertexGeometry, NEXT};
use glam::DVec3;
use rayon::prelude::*;

/// The mesh as the passes see it.
pub(crate) struct MeshView<'a> {
    pub triangles: &'a [[u32; 3]],
    pub topology: &'a Topology,
    pub component_of_vertex: &'a [u32],
    /// One vertex per component used as the origin of its volume sum, so round-off
    /// scales with the bubble's size rather than its distance from the origin.
    pub anchors: &'a [u32],
    pub num_components: usize,
    /// Per vertex: held in place (an open film's wire). Empty when nothing is
    /// pinned, which selects pass variants without the per-vertex test, so closed
    /// bubbles run exactly the code they ran before pins existed.
    pub pinned: &'a [bool],
}

impl MeshView<'_> {
    #[inline(always)]
    fn is_pinned<const PINS: bool>(&self, i: usize) -> bool {
        PINS && self.pinned[i]
    }
}

/// Constants of one step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepCoeffs {
    pub dt: f64,
    pub sigma: f64,
    /// `e^{−γ dt}` for the semi-implicit integrator.
    pub decay: f64,
    /// `1 + γ dt` for the implicit integrator.
    pub implicit_damping: f64,
    pub gravity: DVec3,
}

#[inline(always)]
fn gershgorin(g: &VertexGeometry) -> f64 {
    if g.mass > 0.0 {
        (g.diagonal.abs() + g.abs_weight_sum) / g.mass
    } else {
        0.0
    }
}

/// Direction of the normal volume correction at a vertex: `M⁻¹ ∇ᵢV`, i.e. the unit
/// area-weighted normal times `|Σ N_f| / Σ |N_f| ≤ 1` (≈ 1 where the surface is
/// smooth). Displacing by `δ M⁻¹∇V` is the mass-weighted projection onto the volume
/// constraint, so a damped run comes to rest exactly where `σ L x ∥ ∇V`, the discrete
/// area minimiser at fixed volume; plain unit normals leave a residual tangential
/// force that keeps the mesh creeping.
#[inline(always)]
fn correction_direction(g: &VertexGeometry) -> DVec3 {
    if g.mass > 0.0 {
        g.area_vector / (6.0 * g.mass)
    } else {
        DVec3::ZERO
    }
}

/// Displacement in units of the local edge length `√mᵢ` (≈ 0.93 h on an
/// equilateral mesh of edge `h`); 0 for a vertex without area (an isolated vertex
/// has no triangle to fold).
#[inline(always)]
fn move_ratio(dx: DVec3, g: &VertexGeometry) -> f64 {
    if g.mass > 0.0 {
        (dx.length_squared() / g.mass).sqrt()
    } else {
        0.0
    }
}

#[inline(always)]
fn flag_bad(fl: &mut ChunkFlags, i: usize) {
    fl.first_bad = fl.first_bad.min(i);
}

/// Largest Gershgorin bound of `M⁻¹ L` over the free vertices (pinned rows are
/// not integrated, so they do not limit the step; their columns still count in
/// the free rows, which keeps the bound conservative).
pub(crate) fn lambda_max(positions: &[DVec3], mesh: &MeshView) -> f64 {
    (0..positions.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            if !mesh.pinned.is_empty() && mesh.pinned[i] {
                return 0.0;
            }
            gershgorin(&VertexGeometry::gather(
                i,
                positions,
                mesh.triangles,
                mesh.topology,
            ))
        })
        .reduce(|| 0.0, f64::max)
}

/// Semi-implicit Euler, fused: one gather per vertex yields mass, `L x` and the
/// normal, then `v' = (v + dt (σ M⁻¹ L x + g)) e^{−γ dt}` and `x' = x + dt v'` are
/// written to `xn` (the committed velocity is recomputed from `x'` after the
/// volume correction) and the correction direction `d` to `normals`. Accumulates
/// per-component position sums (for the centroid) in blocks of 4. Pinned vertices
/// keep `xn = x` exactly with `d = 0`, and count in neither the stability bound
/// nor the displacement limit.
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate_semi_implicit(
    mesh: &MeshView,
    k: StepCoeffs,
    x: &[DVec3],
    v: &[DVec3],
    xn: &mut [DVec3],
    normals: &mut [DVec3],
    acc: &mut [f64],
    flags: &mut [ChunkFlags],
) -> Chunking {
    if mesh.pinned.is_empty() {
        integrate_semi_implicit_impl::<false>(mesh, k, x, v, xn, normals, acc, flags)
    } else {
        integrate_semi_implicit_impl::<true>(mesh, k, x, v, xn, normals, acc, flags)
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn integrate_semi_implicit_impl<const PINS: bool>(
    mesh: &MeshView,
    k: StepCoeffs,
    x: &[DVec3],
    v: &[DVec3],
    xn: &mut [DVec3],
    normals: &mut [DVec3],
    acc: &mut [f64],
    flags: &mut [ChunkFlags],
) -> Chunking {
    let ch = Chunking::new(x.len(), mesh.num_components);
    let stride = mesh.num_components * 4;
    (
        xn.par_chunks_mut(ch.len),
        normals.par_chunks_mut(ch.len),
        acc[..ch.count * stride].par_chunks_mut(stride),
        flags[..ch.count].par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (xn, normals, acc, fl))| {
            acc.fill(0.0);
            *fl = ChunkFlags::default();
            let base = c * ch.len;
            for (o, (xo, no)) in xn.iter_mut().zip(normals.iter_mut()).enumerate() {
                let i = base + o;
                if mesh.is_pinned::<PINS>(i) {
                    let s = mesh.component_of_vertex[i] as usize * 4;
                    let p = x[i];
                    if !p.is_finite() {
                        flag_bad(fl, i);
                    }
                    *xo = p;
                    *no = DVec3::ZERO;
                    acc[s] += p.x;
                    acc[s + 1] += p.y;
                    acc[s + 2] += p.z;
                    continue;
                }
                let g = VertexGeometry::gather(i, x, mesh.triangles, mesh.topology);
                let mut a = k.gravity;
                if g.mass > 0.0 {
                    a += g.laplacian * (k.sigma / g.mass);
                }
                fl.lambda_max = fl.lambda_max.max(gershgorin(&g));
                let p = x[i] + (v[i] + a * k.dt) * (k.decay * k.dt);
                if !p.is_finite() {
                    flag_bad(fl, i);
                }
                fl.max_move = fl.max_move.max(move_ratio(p - x[i], &g));
                *xo = p;
                let d = correction_direction(&g);
                *no = d;
                let s = mesh.component_of_vertex[i] as usize * 4;
                acc[s] += p.x;
                acc[s + 1] += p.y;
                acc[s + 2] += p.z;
            }
        });
    ch
}

/// Values accumulated per component by [`measure_faces`].
pub(crate) const FACE_STRIDE: usize = 6;

/// One pass over the faces at `xn`: per component (blocks of [`FACE_STRIDE`]) the
/// area and the coefficients `V₀..V₃` of the enclosed volume `V(s)` of `xn + s d`,
/// which is a cubic in `s` because each face contributes a triple product of
/// three affine functions of `s`. The normal volume correction then solves
/// `V(s) = V_target` exactly instead of re-measuring after every displacement.
/// Also flags the first face that is non-finite, degenerate or whose normal
/// turned against its normal at `x` (an inverted triangle).
pub(crate) fn measure_faces(
    mesh: &MeshView,
    x: &[DVec3],
    xn: &[DVec3],
    directions: Option<&[DVec3]>,
    acc: &mut [f64],
    flags: &mut [ChunkFlags],
) -> Chunking {
    let nf = mesh.triangles.len();
    let ch = Chunking::new(nf, mesh.num_components);
    let stride = mesh.num_components * FACE_STRIDE;
    (
        acc[..ch.count * stride].par_chunks_mut(stride),
        flags[..ch.count].par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (acc, fl))| {
            acc.fill(0.0);
            *fl = ChunkFlags::default();
            let start = c * ch.len;
            let end = (start + ch.len).min(nf);
            for f in start..end {
                let t = mesh.triangles[f];
                let comp = mesh.component_of_vertex[t[0] as usize] as usize;
                let o = xn[mesh.anchors[comp] as usize];
                let [a, b, d] = t.map(|v| xn[v as usize] - o);
                let n_new = (b - a).cross(d - a);
                let [ao, bo, d_o] = t.map(|v| x[v as usize]);
                let n_old = (bo - ao).cross(d_o - ao);
                let turn = n_new.dot(n_old);
                if turn.is_nan() || turn <= 0.0 {
                    flag_bad(fl, f);
                }
                let k = comp * FACE_STRIDE;
                let bc = b.cross(d);
                acc[k] += a.dot(bc) / 6.0;
                acc[k + 4] += 0.5 * n_new.length();
                if let Some(dir) = directions {
                    let [da, db, dd] = t.map(|v| dir[v as usize]);
                    let dbc = db.cross(d) + b.cross(dd);
                    let dbdc = db.cross(dd);
                    acc[k + 1] += (da.dot(bc) + a.dot(dbc)) / 6.0;
                    acc[k + 2] += (da.dot(dbc) + a.dot(dbdc)) / 6.0;
                    acc[k + 3] += da.dot(dbdc) / 6.0;
                }
            }
        });
    ch
}

/// Applies the volume correction and commits: `x' = c + k (xn − c) + s d` with
/// `correction[comp] = [cx, cy, cz, k, s]`, then `v = (x' − x)/dt`, `x = x'`.
pub(crate) fn commit(
    comp: &[u32],
    correction: &[[f64; 5]],
    directions: &[DVec3],
    dt: f64,
    x: &mut [DVec3],
    v: &mut [DVec3],
    xn: &[DVec3],
) {
    let inv_dt = 1.0 / dt;
    (
        x.par_iter_mut(),
        v.par_iter_mut(),
        xn.par_iter(),
        directions.par_iter(),
        comp.par_iter(),
    )
        .into_par_iter()
        .with_min_len(2048)
        .for_each(|(x, v, xn, d, &c)| {
            let [cx, cy, cz, k, s] = correction[c as usize];
            let centre = DVec3::new(cx, cy, cz);
            let p = centre + (*xn - centre) * k + *d * s;
            *v = (p - *x) * inv_dt;
            *x = p;
        });
}

/// The positions [`commit`] would commit, written into `xn` in place (the same
/// arithmetic, so the same bits): for a check of the end state before committing.
pub(crate) fn correct_in_place(
    comp: &[u32],
    correction: &[[f64; 5]],
    directions: &[DVec3],
    xn: &mut [DVec3],
) {
    (xn.par_iter_mut(), directions.par_iter(), comp.par_iter())
        .into_par_iter()
        .with_min_len(2048)
        .for_each(|(xn, d, &c)| {
            let [cx, cy, cz, k, s] = correction[c as usize];
            let centre = DVec3::new(cx, cy, cz);
            *xn = centre + (*xn - centre) * k + *d * s;
        });
}

/// Commits corrected positions as they are: `v = (xn − x)/dt`, `x = xn` (the foam
/// path, whose correction already moved `xn`).
pub(crate) fn commit_positions(dt: f64, x: &mut [DVec3], v: &mut [DVec3], xn: &[DVec3]) {
    let inv_dt = 1.0 / dt;
    (x.par_iter_mut(), v.par_iter_mut(), xn.par_iter())
        .into_par_iter()
        .with_min_len(2048)
        .for_each(|(x, v, xn)| {
            *v = (*xn - *x) * inv_dt;
            *x = *xn;
        });
}

/// Shared-weight gather of `L` applied to two fields at once.
#[inline(always)]
fn gather_two(i: usize, x: &[DVec3], f: &[DVec3], mesh: &MeshView) -> (VertexGeometry, DVec3) {
    let xi = x[i];
    let fi = f[i];
    let mut g = VertexGeometry::default();
    let mut lf = DVec3::ZERO;
    for &c in mesh.topology.corners(i) {
        let (face, k) = Topology::unpack(c);
        let t = mesh.triangles[face];
        let (j, l) = (t[NEXT[k]] as usize, t[NEXT[NEXT[k]]] as usize);
        let ct = corner_terms(x[j] - xi, x[l] - xi);
        g.mass += ct.double_area;
        g.area_vector += ct.cross;
        g.laplacian += (x[j] - xi) * ct.w_ij + (x[l] - xi) * ct.w_il;
        g.diagonal -= ct.w_ij + ct.w_il;
        g.abs_weight_sum += ct.w_ij.abs() + ct.w_il.abs();
        lf += (f[j] - fi) * ct.w_ij + (f[l] - fi) * ct.w_il;
    }
    g.mass /= 6.0;
    (g, lf)
}

/// Buffers of the conjugate-gradient solve (the solution lives in `xn`, the
/// residual in the normals buffer, which is free until the correction).
pub(crate) struct CgVectors<'a> {
    pub x: &'a mut [DVec3],
    pub r: &'a mut [DVec3],
    pub p: &'a mut [DVec3],
    pub ap: &'a mut [DVec3],
    /// Jacobi preconditioner. f32 suffices: any fixed positive diagonal is a valid
    /// preconditioner, so rounding it changes the convergence rate by nothing
    /// measurable and the answer not at all, and it saves 4 bytes per vertex.
    pub diag: &'a mut [f32],
}

/// Sets up `A V' = b` with `A = (1+γdt) M − dt² σ L`, `b = M V + dt σ L X + dt M g`:
/// `x₀ = V`, `r₀ = b − A x₀`, `p₀ = z₀ = D⁻¹ r₀`. Returns flags with
/// `sums = [r·z, b·b, 0]`.
///
/// Pinned rows become the identity with `b = 0` (`V' = 0`): `x₀ = r₀ = p₀ = 0`
/// there, and [`cg_matvec`] writes 0 to their rows, so CG never moves them and the
/// free rows see the pinned velocities as the fixed zero they are.
pub(crate) fn cg_setup(
    mesh: &MeshView,
    k: StepCoeffs,
    xs: &[DVec3],
    vs: &[DVec3],
    cg: &mut CgVectors,
    flags: &mut [ChunkFlags],
) -> ChunkFlags {
    if mesh.pinned.is_empty() {
        cg_setup_impl::<false>(mesh, k, xs, vs, cg, flags)
    } else {
        cg_setup_impl::<true>(mesh, k, xs, vs, cg, flags)
    }
}

#[inline(always)]
fn cg_setup_impl<const PINS: bool>(
    mesh: &MeshView,
    k: StepCoeffs,
    xs: &[DVec3],
    vs: &[DVec3],
    cg: &mut CgVectors,
    flags: &mut [ChunkFlags],
) -> ChunkFlags {
    let ch = Chunking::new(xs.len(), 1);
    let a_m = k.implicit_damping;
    let h2s = k.dt * k.dt * k.sigma;
    (
        cg.x.par_chunks_mut(ch.len),
        cg.r.par_chunks_mut(ch.len),
        cg.p.par_chunks_mut(ch.len),
        cg.diag.par_chunks_mut(ch.len),
        flags[..ch.count].par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (x, r, p, d, fl))| {
            *fl = ChunkFlags::default();
            let base = c * ch.len;
            for o in 0..x.len() {
                let i = base + o;
                if mesh.is_pinned::<PINS>(i) {
                    x[o] = DVec3::ZERO;
                    r[o] = DVec3::ZERO;
                    p[o] = DVec3::ZERO;
                    d[o] = 1.0;
                    continue;
                }
                let (g, lv) = gather_two(i, xs, vs, mesh);
                fl.lambda_max = fl.lambda_max.max(gershgorin(&g));
                let vi = vs[i];
                let diag = a_m * g.mass - h2s * g.diagonal;
                if !(diag > 0.0 && diag.is_finite()) {
                    // Isolated vertex: a zero row and column of A; it just falls.
                    x[o] = (vi + k.gravity * k.dt) / a_m;
                    r[o] = DVec3::ZERO;
                    p[o] = DVec3::ZERO;
                    d[o] = 1.0;
                    continue;
                }
                let b = vi * g.mass + g.laplacian * (k.dt * k.sigma) + k.gravity * (k.dt * g.mass);
                let res = vi * (g.mass * (1.0 - a_m))
                    + g.laplacian * (k.dt * k.sigma)
                    + k.gravity * (k.dt * g.mass)
                    + lv * h2s;
                let df = diag as f32;
                let z = res / df as f64;
                x[o] = vi;
                r[o] = res;
                p[o] = z;
                d[o] = df;
                fl.sums[0] += res.dot(z);
                fl.sums[1] += b.length_squared();
            }
        });
    ChunkFlags::merge(&flags[..ch.count])
}

/// `ap = A p`; returns `p · A p`. Pinned rows are zero (see [`cg_setup`]).
pub(crate) fn cg_matvec(
    mesh: &MeshView,
    k: StepCoeffs,
    xs: &[DVec3],
    p: &[DVec3],
    ap: &mut [DVec3],
    flags: &mut [ChunkFlags],
) -> f64 {
    if mesh.pinned.is_empty() {
        cg_matvec_impl::<false>(mesh, k, xs, p, ap, flags)
    } else {
        cg_matvec_impl::<true>(mesh, k, xs, p, ap, flags)
    }
}

#[inline(always)]
fn cg_matvec_impl<const PINS: bool>(
    mesh: &MeshView,
    k: StepCoeffs,
    xs: &[DVec3],
    p: &[DVec3],
    ap: &mut [DVec3],
    flags: &mut [ChunkFlags],
) -> f64 {
    let ch = Chunking::new(xs.len(), 1);
    let a_m = k.implicit_damping;
    let h2s = k.dt * k.dt * k.sigma;
    (ap.par_chunks_mut(ch.len), flags[..ch.count].par_iter_mut())
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (ap, fl))| {
            let base = c * ch.len;
            let mut dot = 0.0;
            for (o, out) in ap.iter_mut().enumerate() {
                let i = base + o;
                if mesh.is_pinned::<PINS>(i) {
                    *out = DVec3::ZERO;
                    continue;
                }
                let (g, lp) = gather_two(i, xs, p, mesh);
                let v = p[i] * (a_m * g.mass) - lp * h2s;
                dot += v.dot(p[i]);
                *out = v;
            }
            fl.sums[0] = dot;
        });
    flags[..ch.count].iter().map(|f| f.sums[0]).sum()
}

/// `x += α p`, `r −= α A p`; returns `(r·D⁻¹r, r·r)`.
pub(crate) fn cg_update(alpha: f64, cg: &mut CgVectors, flags: &mut [ChunkFlags]) -> (f64, f64) {
    let ch = Chunking::new(cg.x.len(), 1);
    (
        cg.x.par_chunks_mut(ch.len),
        cg.r.par_chunks_mut(ch.len),
        cg.p.par_chunks(ch.len),
        cg.ap.par_chunks(ch.len),
        cg.diag.par_chunks(ch.len),
        flags[..ch.count].par_iter_mut(),
    )
        .into_par_iter()
        .for_each(|(x, r, p, ap, d, fl)| {
            let (mut rz, mut rr) = (0.0, 0.0);
            for o in 0..x.len() {
                x[o] += p[o] * alpha;
                r[o] -= ap[o] * alpha;
                rz += r[o].length_squared() / d[o] as f64;
                rr += r[o].length_squared();
            }
            fl.sums = [rz, rr, 0.0];
        });
    let m = ChunkFlags::merge(&flags[..ch.count]);
    (m.sums[0], m.sums[1])
}

/// `p = D⁻¹ r + β p`.
pub(crate) fn cg_direction(beta: f64, cg: &mut CgVectors) {
    (cg.p.par_iter_mut(), cg.r.par_iter(), cg.diag.par_iter())
        .into_par_iter()
        .with_min_len(2048)
        .for_each(|(p, r, &d)| *p = *r / d as f64 + *p * beta);
}

/// Turns the solved velocity in `xn` into positions `xn = x + dt v'` in place,
/// accumulating per-component position sums (blocks of 4) and flagging non-finite
/// vertices; with `want_normals` also writes the correction directions at `x`
/// like [`integrate_semi_implicit`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn implicit_positions(
    mesh: &MeshView,
    dt: f64,
    want_normals: bool,
    x: &[DVec3],
    xn: &mut [DVec3],
    normals: &mut [DVec3],
    acc: &mut [f64],
    flags: &mut [ChunkFlags],
) -> Chunking {
    let ch = Chunking::new(x.len(), mesh.num_components);
    let stride = mesh.num_components * 4;
    (
        xn.par_chunks_mut(ch.len),
        normals.par_chunks_mut(ch.len),
        acc[..ch.count * stride].par_chunks_mut(stride),
        flags[..ch.count].par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (xn, normals, acc, fl))| {
            acc.fill(0.0);
            *fl = ChunkFlags::default();
            let base = c * ch.len;
            for (o, (xo, no)) in xn.iter_mut().zip(normals.iter_mut()).enumerate() {
                let i = base + o;
                let p = x[i] + *xo * dt;
                if !p.is_finite() {
                    flag_bad(fl, i);
                }
                *xo = p;
                let s = mesh.component_of_vertex[i] as usize * 4;
                // A pinned vertex solved to V' = 0 exactly, so p == x[i] already.
                if want_normals && (mesh.pinned.is_empty() || !mesh.pinned[i]) {
                    let g = VertexGeometry::gather(i, x, mesh.triangles, mesh.topology);
                    let d = correction_direction(&g);
                    *no = d;
                    fl.max_move = fl.max_move.max(move_ratio(p - x[i], &g));
                }
                acc[s] += p.x;
                acc[s + 1] += p.y;
                acc[s + 2] += p.z;
            }
        });
    ch
}
