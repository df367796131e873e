//! The volume constraint of a foam: every closed region (a bubble, id ≥ 1) keeps its
//! target volume; region 0, the outside air, is open.
//!
//! The correction is HGF's (`HGF::computeDelta_d_n` in `HGF/HGF_Evolve.cpp`, Ishida et
//! al. 2017, itself Müller 2009's per-bubble correction extended to shared walls): one
//! unknown `d_r` per bubble (`d = 0` for the outside), and
//! - every sheet vertex on an `(a, b)` sheet moves by `(d_a − d_b) n`, `n` its normal
//!   oriented out of `a`, so to first order region `a` gains and `b` loses
//!   `(d_a − d_b)·area`;
//! - (HGF) every border vertex moves by the mean move of its sheet neighbours, and
//!   every corner (four borders) by the mean of its border neighbours' moves;
//! - `d` solves `A d = V_target − V`, `A_ii` the boundary area of region `i`,
//!   `A_ij = −(area shared by i and j)`.
//!
//! Differences from HGF, all deliberate:
//! - HGF makes that one linear solve per step. Here the same system is solved by
//!   Newton's method to `SimParams::volume_tolerance` (the issue asks 1e-9), with
//!   the areas replaced by the exact derivatives `∂V/∂d` of the moves (which is what
//!   they approximate: `A` is their leading term), so it converges in 2–3
//!   iterations, as the manifold path's normal correction does. Without re-measuring
//!   the mesh: along the moves, each sheet's volume over the faces whose vertices all
//!   lie on it is an exact cubic in `t = d_a − d_b`, whose coefficients come out of
//!   the one face pass that also does the blow-up checks (as `passes::measure_faces`
//!   for one bubble); only the few faces at borders, whose vertices follow several
//!   sheets, are evaluated afresh per iteration.
//! - The sheet direction is `M⁻¹∇ᵢV_a` (the unit area-weighted normal times
//!   `|Σ N_f| / Σ |N_f| ≤ 1`), the direction of the manifold path's normal
//!   correction, rather than igl's angle-weighted unit normal: on a sheet
//!   `∇ᵢV_a = −∇ᵢV_b`, so the move there is the mass-weighted projection
//!   `M⁻¹ Σ_r d_r ∇V_r`, and a single labelled bubble moves like the unlabelled one.
//! - Border vertices (and corners) move by the same mass-weighted gradient
//!   `M⁻¹ Σ_r d_r ∇ᵢV_r` as sheet vertices, not by HGF's mean of their neighbours'
//!   moves. HGF's rule is not a gradient in the mass metric, so with this
//!   integrator, which keeps the correction as velocity, the borders drift: on
//!   `double:1,2` without remeshing the smallest angle fell from 41° to 0.02° in 200
//!   steps; with the gradient it stays above 31° (300 steps), and the borders come
//!   to rest where `σ∇A = Σ p_r ∇V_r`, Plateau's 120° emerging from the discrete
//!   area gradient alone. On sheets both rules are the same move.
//! - HGF divides a border vertex's sum of sheet moves by its number of *all*
//!   neighbours (a damped mean) and, at quad junctions, indexes the incident edge by
//!   the loop counter instead of the edge id; we take true means over the intended
//!   neighbours.

use super::chunks::{sum_blocks, ChunkFlags, Chunking};
use super::dense::{cholesky_solve, lu_solve};
use super::error::SimError;
use super::passes::MeshView;
use super::regions::{vertex_kind, RegionTopology, VertexKind, OPEN};
use crate::foam::FaceLabels;
use crate::geometry::{Topology, NEXT};
use glam::DVec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// A foam's labels, the structure derived from them, and its region volumes.
#[derive(Clone, Debug)]
pub(crate) struct Foam {
    pub labels: FaceLabels,
    pub topo: RegionTopology,
    /// Per region id; 0 (ignored) for the outside and unused ids.
    pub targets: Vec<f64>,
    /// Per region id at the committed state; entry 0 is the outside's, minus the sum.
    pub volumes: Vec<f64>,
    /// Per sheet (`topo.pairs`): `[volume oriented out of lo, area]` at the committed
    /// state.
    pub sheets: Vec<[f64; 2]>,
    layout: TermLayout,
    scratch: FoamScratch,
}

#[derive(Clone, Debug, Default)]
struct FoamScratch {
    acc: Vec<f64>,
    flags: Vec<ChunkFlags>,
    /// Per sheet, [`SHEET_STRIDE`] sums of the face pass.
    sums: Vec<f64>,
    /// Per region id, the last evaluation.
    volumes: Vec<f64>,
    /// Per sheet: volume (oriented out of `lo`) at the last evaluation.
    sheet_volumes: Vec<f64>,
    /// Per closed region (by slot): the Newton iterate `d`.
    d: Vec<f64>,
    /// Per sheet: `t = d_lo − d_hi`.
    t: Vec<f64>,
    matrix: Vec<f64>,
    /// `∂V/∂d` at the iterate it was evaluated at, kept because the solve destroys
    /// `matrix`, and reused by later steps (see [`Foam::correct`]).
    jacobian: Vec<f64>,
    /// Corrections since `jacobian` was evaluated; `None` before the first.
    jacobian_age: Option<u32>,
    /// The last step's solution `d` and its time step, the next step's first
    /// iterate (see [`Foam::correct`]); empty before the first step.
    last_d: Vec<f64>,
    last_dt: f64,
    rhs: Vec<f64>,
    /// Per term of [`TermLayout`]: `β_q`, a border vertex's move being `Σ t_q β_q`.
    beta: Vec<DVec3>,
    /// Per vertex of `topo.mixed`: its oriented direction, before the scatter.
    mixed_dirs: Vec<DVec3>,
    /// Per vertex of `topo.border_face_vertices`: its position at the current `t`.
    moved: Vec<DVec3>,
    /// Per chunk of the border faces: sheet volumes, then (with the Jacobian) `∂V/∂d`.
    face_acc: Vec<f64>,
}

/// Which sheets a border vertex's move has terms for, and which term each of its
/// corners adds to: fixed by the labels and the pins, so derived once per mesh
/// rather than searched for every step. Terms are in first-seen corner order, the
/// order the per-step sums were always made in.
#[derive(Clone, Debug, Default)]
struct TermLayout {
    /// Per term: its sheet `q`; border vertex `k` owns `offsets[k]..offsets[k + 1]`
    /// (none when pinned).
    sheet: Vec<u32>,
    offsets: Vec<u32>,
    /// Per corner of each border vertex (in `Topology::corners` order, `k`'s from
    /// `corner_offsets[k]`): the index of the term it adds to.
    corner_term: Vec<u32>,
    corner_offsets: Vec<u32>,
    /// Border vertex indices cutting the parallel blocks of [`border_terms`]:
    /// block `b` is `blocks[b]..blocks[b + 1]`.
    blocks: Vec<usize>,
    /// The sheet pairs `(p, q)` with `∂V_p/∂t_q ≠ 0` through a border face: `p` the
    /// face's sheet, `q` one of its vertices' terms.
    jacobian_pairs: Vec<[u32; 2]>,
    /// Per border face (CSR by `face_offsets`), per corner and term in
    /// [`for_each_term`] order: its entry in `jacobian_pairs`. The Jacobian's inner
    /// loop then adds each term once instead of into up to four matrix entries.
    face_entries: Vec<u32>,
    face_offsets: Vec<u32>,
    /// Per face, for [`measure_sheets`]: [`BORDER_FACE`], or bit `k` the `reversed`
    /// bit of corner `k`'s sheet code. The pass then reads one byte per face in
    /// order instead of `vertex_pair` at three vertices scattered over the mesh,
    /// reads that stalled it (HGF's sample numbers its vertices in no spatial
    /// order).
    face_bits: Vec<u8>,
}

/// [`TermLayout::face_bits`] of a face with a border vertex.
const BORDER_FACE: u8 = 1 << 3;

/// Border vertices per parallel block of [`border_terms`].
const TERM_BLOCK: usize = 512;

impl TermLayout {
    fn new(mesh: &MeshView, topo: &RegionTopology) -> Self {
        let mut l = Self {
            offsets: vec![0],
            corner_offsets: vec![0],
            ..Self::default()
        };
        for &v in &topo.border {
            let start = l.sheet.len();
            let pinned = !mesh.pinned.is_empty() && mesh.pinned[v as usize];
            if !pinned {
                for &c in mesh.topology.corners(v as usize) {
                    let q = topo.face_pair[Topology::unpack(c).0] >> 1;
                    let term = match l.sheet[start..].iter().position(|&e| e == q) {
                        Some(i) => start + i,
                        None => {
                            l.sheet.push(q);
                            l.sheet.len() - 1
                        }
                    };
                    l.corner_term.push(term as u32);
                }
            }
            l.offsets.push(l.sheet.len() as u32);
            l.corner_offsets.push(l.corner_term.len() as u32);
        }
        l.blocks = (0..topo.border.len())
            .step_by(TERM_BLOCK)
            .chain([topo.border.len()])
            .collect();
        let mut index: HashMap<[u32; 2], u32> = HashMap::new();
        l.face_offsets.push(0);
        for &f in &topo.border_faces {
            let p = topo.face_pair[f as usize] >> 1;
            for v in mesh.triangles[f as usize] {
                let sheets: &[u32] = match vertex_kind(topo.vertex_pair[v as usize]) {
                    VertexKind::Sheet(code) => &[code >> 1],
                    VertexKind::Border(b) => {
                        &l.sheet[l.offsets[b] as usize..l.offsets[b + 1] as usize]
                    }
                    VertexKind::NoFace => &[],
                };
                for &q in sheets {
                    let next = l.jacobian_pairs.len() as u32;
                    let e = *index.entry([p, q]).or_insert_with(|| {
                        l.jacobian_pairs.push([p, q]);
                        next
                    });
                    l.face_entries.push(e);
                }
            }
            l.face_offsets.push(l.face_entries.len() as u32);
        }
        l.face_bits = mesh
            .triangles
            .iter()
            .zip(&topo.is_border_face)
            .map(|(t, &border)| {
                if border {
                    return BORDER_FACE;
                }
                (0..3).fold(0, |bits, k| {
                    bits | ((topo.vertex_pair[t[k] as usize] & 1) as u8) << k
                })
            })
            .collect();
        l
    }

    fn heap_bytes(&self) -> usize {
        (self.sheet.capacity()
            + self.offsets.capacity()
            + self.corner_term.capacity()
            + self.corner_offsets.capacity()
            + self.jacobian_pairs.capacity() * 2
            + self.face_entries.capacity()
            + self.face_offsets.capacity())
            * 4
            + self.blocks.capacity() * 8
            + self.face_bits.capacity()
    }
}

/// Steps a Jacobian of [`Foam::correct`] serves before it is evaluated afresh.
const JACOBIAN_REUSE: u32 = 8;

/// Per sheet in the face pass: `[V₀, V₁, V₂, V₃, area]`, the cubic `V(t)` of its
/// faces away from borders and the area of all its faces.
const SHEET_STRIDE: usize = 5;

/// What one correction did.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FoamCorrection {
    /// Solves made (0 when the first iterate already met the tolerance).
    pub iterations: u32,
    /// Largest `|V − V_target| / V_target` over the closed regions, at the corrected
    /// positions.
    pub error: f64,
}

/// Why a correction failed (the step is then rejected).
#[derive(Clone, Copy, Debug)]
pub(crate) enum FoamFailure {
    /// A face is non-finite, degenerate or turned against its previous normal.
    BadFace(usize),
    Collapsed {
        region: u32,
        volume: f64,
    },
    /// The area matrix is not positive definite at the row of `region`.
    Singular {
        region: u32,
    },
}

impl Foam {
    /// Derives the region structure and measures the volumes at `x`, which become
    /// the targets when `targets` is `None`. Every closed region must enclose a
    /// positive volume and reach the outside through a chain of walls.
    pub(crate) fn new(
        mesh: &MeshView,
        x: &[DVec3],
        labels: FaceLabels,
        targets: Option<Vec<f64>>,
    ) -> Result<Self, SimError> {
        let topo = RegionTopology::new(
            mesh.triangles,
            mesh.topology,
            mesh.component_of_vertex,
            &labels,
        )?;
        let layout = TermLayout::new(mesh, &topo);
        let mut foam = Self {
            labels,
            topo,
            targets: Vec::new(),
            volumes: Vec::new(),
            sheets: Vec::new(),
            layout,
            scratch: FoamScratch::default(),
        };
        foam.size_scratch(mesh.triangles.len());
        // The exact volumes at x: the face pass with no moves, then the border faces
        // (all terms zero, so they do not move either).
        let zero = vec![DVec3::ZERO; x.len()];
        measure_sheets(
            mesh,
            &foam.topo,
            &foam.layout,
            None,
            x,
            &zero,
            &mut foam.scratch,
        );
        foam.scratch.t.fill(0.0);
        foam.evaluate(mesh, x, &zero, false);
        for &r in &foam.topo.closed {
            let volume = foam.scratch.volumes[r as usize];
            if !(volume > 0.0 && volume.is_finite()) {
                return Err(SimError::NonPositiveRegionVolume { region: r, volume });
            }
        }
        // A bubble that reaches the outside through no chain of walls makes the
        // system singular at every step: say so now.
        let s = &mut foam.scratch;
        area_matrix(&foam.topo, &s.sums, &mut s.matrix);
        s.rhs.fill(0.0);
        cholesky_solve(&mut s.matrix, &mut s.rhs).map_err(|k| SimError::DetachedRegion {
            region: foam.topo.closed[k],
        })?;
        foam.swap_measured();
        let targets = match targets {
            Some(t) => t,
            None => foam
                .volumes
                .iter()
                .enumerate()
                .map(|(r, &v)| if foam.is_closed(r) { v } else { 0.0 })
                .collect(),
        };
        foam.set_targets(targets)?;
        Ok(foam)
    }

    fn size_scratch(&mut self, faces: usize) {
        let np = self.topo.pairs.len();
        let nr = self.topo.regions as usize;
        let nc = self.topo.closed.len();
        let ch = sheet_chunking(faces, np);
        let stride = np + self.layout.jacobian_pairs.len();
        let bc = border_chunking(self.topo.border_faces.len(), stride);
        let s = &mut self.scratch;
        s.face_acc.resize(bc.count * stride, 0.0);
        s.beta.resize(self.layout.sheet.len(), DVec3::ZERO);
        s.acc.resize(ch.count * SHEET_STRIDE * np, 0.0);
        s.flags.resize(ch.count, ChunkFlags::default());
        s.sums.resize(SHEET_STRIDE * np, 0.0);
        s.volumes.resize(nr, 0.0);
        s.sheet_volumes.resize(np, 0.0);
        s.d.resize(nc, 0.0);
        s.t.resize(np, 0.0);
        s.matrix.resize(nc * nc, 0.0);
        s.rhs.resize(nc, 0.0);
    }

    pub(crate) fn is_closed(&self, region: usize) -> bool {
        self.topo.slot.get(region).is_some_and(|&s| s != OPEN)
    }

    /// Checks and sets the per-region targets (one per region id; entries of the
    /// outside and of unused ids are ignored).
    pub(crate) fn set_targets(&mut self, targets: Vec<f64>) -> Result<(), SimError> {
        let expected = self.topo.regions as usize;
        if targets.len() != expected {
            return Err(SimError::RegionTargetCount {
                expected,
                got: targets.len(),
            });
        }
        for &r in &self.topo.closed {
            let volume = targets[r as usize];
            if !(volume > 0.0 && volume.is_finite()) {
                return Err(SimError::NonPositiveRegionVolume { region: r, volume });
            }
        }
        self.targets = targets;
        Ok(())
    }

    /// Volume, area and target totals per mesh component (`nc` of them), from the
    /// committed state: a component's volume is the sum of its bubbles'.
    pub(crate) fn component_totals(&self, nc: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut volumes, mut areas, mut targets) = (vec![0.0; nc], vec![0.0; nc], vec![0.0; nc]);
        for &r in &self.topo.closed {
            let c = self.topo.region_component[r as usize] as usize;
            volumes[c] += self.volumes[r as usize];
            targets[c] += self.targets[r as usize];
        }
        for (p, s) in self.sheets.iter().enumerate() {
            areas[self.topo.pair_component[p] as usize] += s[1];
        }
        (volumes, areas, targets)
    }

    /// Makes the last evaluation the committed state. The areas are those measured
    /// before the final moves, as on the manifold path (they change by about
    /// `|move| · 2H · A`, tiny once relaxed).
    pub(crate) fn swap_measured(&mut self) {
        std::mem::swap(&mut self.volumes, &mut self.scratch.volumes);
        let s = &self.scratch;
        self.sheets.clear();
        self.sheets.extend(
            s.sheet_volumes
                .iter()
                .zip(s.sums.chunks_exact(SHEET_STRIDE))
                .map(|(&v, c)| [v, c[4]]),
        );
    }

    /// Corrects the integrated positions `xn` in place (see the module docs). `dirs`
    /// holds the integrator's unoriented `M⁻¹∇V` per vertex at `x`; the directions of
    /// sheet vertices with mixed winding are recomputed there. On success the
    /// volumes of the corrected `xn` wait in the scratch for [`Self::swap_measured`].
    ///
    /// `dt`: the step's time step, for a step (`None`: a projection, which starts
    /// from `d = 0` and leaves the next step's start alone). A step starts from the
    /// last step's `d` scaled by `(dt / dt_last)²`: the pull the correction answers
    /// is the surface tension's `σ M⁻¹L x dt²`, which changes little from step to
    /// step (on HGF's sample the first error falls from ~4e-4 to ~3e-7). The
    /// Jacobian is a chord method's: evaluated at the first iterate of a step and
    /// reused for up to [`JACOBIAN_REUSE`] steps (the moves change it by their
    /// relative size: a stale one still gains about three digits per solve, a fresh
    /// one six, and differentiating the border faces costs about two evaluations),
    /// and evaluated afresh at the next iterate whenever a solve gained less than
    /// two.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn correct(
        &mut self,
        mesh: &MeshView,
        x: &[DVec3],
        xn: &mut [DVec3],
        dirs: &mut [DVec3],
        tolerance: f64,
        max_iterations: u32,
        dt: Option<f64>,
    ) -> Result<FoamCorrection, FoamFailure> {
        let nc = self.topo.closed.len();
        self.prepare(mesh, x, xn, dirs)?;
        let s = &mut self.scratch;
        match dt {
            Some(dt) if s.last_d.len() == nc && s.last_dt > 0.0 => {
                let scale = (dt / s.last_dt).powi(2);
                for (d, &last) in s.d.iter_mut().zip(&s.last_d) {
                    *d = last * scale;
                }
            }
            _ => s.d.fill(0.0),
        }
        let mut fresh = match s.jacobian_age {
            Some(age) if age < JACOBIAN_REUSE && s.jacobian.len() == nc * nc => {
                s.jacobian_age = Some(age + 1);
                false
            }
            _ => true,
        };
        let mut iterations = 0;
        let mut previous = f64::INFINITY;
        let error = loop {
            self.set_moves();
            self.evaluate(mesh, xn, dirs, fresh);
            let s = &mut self.scratch;
            if fresh {
                s.jacobian.clone_from(&s.matrix);
                s.jacobian_age = Some(0);
            } else {
                s.matrix.clone_from(&s.jacobian);
            }
            for &r in &self.topo.closed {
                let volume = s.volumes[r as usize];
                if !(volume > 0.0 && volume.is_finite()) {
                    return Err(FoamFailure::Collapsed { region: r, volume });
                }
            }
            let error = relative_error(&self.topo, &s.volumes, &self.targets);
            if error < tolerance || iterations >= max_iterations {
                break error;
            }
            // A stale Jacobian that gains less than two digits is evaluated afresh
            // at the next iterate.
            let refresh = !fresh && error > 1e-2 * previous;
            previous = error;
            for (k, &r) in self.topo.closed.iter().enumerate() {
                s.rhs[k] = self.targets[r as usize] - s.volumes[r as usize];
            }
            lu_solve(&mut s.matrix, &mut s.rhs).map_err(|k| FoamFailure::Singular {
                region: self.topo.closed[k],
            })?;
            for k in 0..nc {
                s.d[k] += s.rhs[k];
            }
            iterations += 1;
            fresh = refresh;
        };
        let s = &mut self.scratch;
        if let Some(dt) = dt {
            s.last_d.clone_from(&s.d);
            s.last_dt = dt;
        }
        if s.d.iter().any(|&d| d != 0.0) {
            apply_moves(&self.topo, &self.layout, dirs, xn, &self.scratch);
        }
        Ok(FoamCorrection { iterations, error })
    }

    /// What the iterations need at `x`: the mixed vertices' oriented directions
    /// (into `dirs`), the border vertices' terms, and the face pass at `xn`.
    fn prepare(
        &mut self,
        mesh: &MeshView,
        x: &[DVec3],
        xn: &[DVec3],
        dirs: &mut [DVec3],
    ) -> Result<(), FoamFailure> {
        let (topo, layout) = (&self.topo, &self.layout);
        let FoamScratch {
            beta, mixed_dirs, ..
        } = &mut self.scratch;
        // The two per-vertex gathers at x (mixed sheet vertices, border vertices)
        // side by side; most foams have no mixed vertices, and then no fork.
        if topo.mixed.is_empty() {
            border_terms(mesh, topo, layout, x, beta);
        } else {
            rayon::join(
                || orient_mixed(mesh, topo, x, dirs, mixed_dirs),
                || border_terms(mesh, topo, layout, x, beta),
            );
        }
        for (&v, &d) in self.topo.mixed.iter().zip(&self.scratch.mixed_dirs) {
            dirs[v as usize] = d;
        }
        match measure_sheets(
            mesh,
            &self.topo,
            &self.layout,
            Some(x),
            xn,
            dirs,
            &mut self.scratch,
        ) {
            usize::MAX => Ok(()),
            bad => Err(FoamFailure::BadFace(bad)),
        }
    }

    /// The sheets' moves `t_p = d_lo − d_hi` from the iterate `d` (scratch).
    fn set_moves(&mut self) {
        let s = &mut self.scratch;
        for (p, &[lo, hi]) in self.topo.pairs.iter().enumerate() {
            let d = |r: u32| match self.topo.slot[r as usize] {
                OPEN => 0.0,
                k => s.d[k as usize],
            };
            s.t[p] = d(lo) - d(hi);
        }
    }

    /// Region volumes at the moves `t` (scratch) of the face pass's sheets, into
    /// `scratch.volumes` and `scratch.sheet_volumes`; with `jacobian`, also
    /// `∂V/∂d` over the closed regions into `scratch.matrix`. `xn` is unmoved.
    fn evaluate(&mut self, mesh: &MeshView, xn: &[DVec3], dirs: &[DVec3], jacobian: bool) {
        let topo = &self.topo;
        let FoamScratch {
            sums,
            volumes,
            sheet_volumes,
            t,
            matrix,
            beta,
            moved,
            face_acc,
            ..
        } = &mut self.scratch;
        let terms = Terms {
            sheet: &self.layout.sheet,
            beta,
            offsets: &self.layout.offsets,
        };
        let np = topo.pairs.len();
        let nc = topo.closed.len();
        if jacobian {
            matrix.fill(0.0);
        }
        // ∂V_r/∂t_q → ∂V_r/∂d_s for r, s the two sides of sheets p and q.
        let add = |matrix: &mut [f64], p: usize, q: usize, value: f64| {
            let [plo, phi] = topo.pairs[p];
            let [qlo, qhi] = topo.pairs[q];
            for (r, sr) in [(plo, 1.0), (phi, -1.0)] {
                let a = topo.slot[r as usize];
                if a == OPEN {
                    continue;
                }
                for (c, sc) in [(qlo, 1.0), (qhi, -1.0)] {
                    let b = topo.slot[c as usize];
                    if b != OPEN {
                        matrix[a as usize * nc + b as usize] += sr * sc * value;
                    }
                }
            }
        };
        for (p, q) in sums.chunks_exact(SHEET_STRIDE).enumerate() {
            let tp = t[p];
            sheet_volumes[p] = q[0] + tp * (q[1] + tp * (q[2] + tp * q[3]));
            if jacobian {
                add(matrix, p, p, q[1] + tp * (2.0 * q[2] + 3.0 * tp * q[3]));
            }
        }
        // Faces at borders: positions at the moves, volume and gradient directly,
        // in fixed chunks of faces (sums bit-identical run to run).
        let t: &[f64] = t;
        topo.border_face_vertices
            .par_iter()
            .with_min_len(1024)
            .map(|&v| xn[v as usize] + vertex_move(topo, dirs, terms, t, v as usize))
            .collect_into_vec(moved);
        let moved: &[DVec3] = moved;
        let nb = topo.border_faces.len();
        let layout = &self.layout;
        let npq = layout.jacobian_pairs.len();
        let ch = border_chunking(nb, np + npq);
        let stride = np + if jacobian { npq } else { 0 };
        face_acc[..ch.count * stride]
            .par_chunks_mut(stride)
            .enumerate()
            .for_each(|(c, acc)| {
                acc.fill(0.0);
                let (vols, entries) = acc.split_at_mut(np);
                let range = c * ch.len..((c + 1) * ch.len).min(nb);
                for i in range {
                    let f = topo.border_faces[i] as usize;
                    let tri = mesh.triangles[f];
                    let comp = mesh.component_of_vertex[tri[0] as usize] as usize;
                    let o = xn[mesh.anchors[comp] as usize];
                    let p = topo.face_pair[f];
                    let sign = if p & 1 == 0 { 1.0 } else { -1.0 };
                    let p = (p >> 1) as usize;
                    let pos = topo.border_face_corners[i].map(|k| moved[k as usize] - o);
                    vols[p] += sign * pos[0].dot(pos[1].cross(pos[2])) / 6.0;
                    if !jacobian {
                        continue;
                    }
                    let mut e = layout.face_offsets[i] as usize;
                    for k in 0..3 {
                        let g = pos[NEXT[k]].cross(pos[NEXT[NEXT[k]]]) * (sign / 6.0);
                        for_each_term(topo, dirs, terms, tri[k] as usize, |_, beta| {
                            entries[layout.face_entries[e] as usize] += g.dot(beta);
                            e += 1;
                        });
                    }
                }
            });
        for acc in face_acc[..ch.count * stride].chunks_exact(stride) {
            sheet_volumes
                .iter_mut()
                .zip(&acc[..np])
                .for_each(|(s, v)| *s += v);
        }
        if jacobian {
            for (e, &[p, q]) in layout.jacobian_pairs.iter().enumerate() {
                let value: f64 = face_acc[np + e..ch.count * stride]
                    .iter()
                    .step_by(stride)
                    .sum();
                add(matrix, p as usize, q as usize, value);
            }
        }
        // `clear` first: after a swap this may be the committed vector of a mesh
        // with another region count (or the initial empty one).
        volumes.clear();
        volumes.resize(topo.regions as usize, 0.0);
        for (p, &[lo, hi]) in topo.pairs.iter().enumerate() {
            let v = sheet_volumes[p];
            volumes[lo as usize] += v;
            volumes[hi as usize] -= v;
        }
    }

    pub(crate) fn heap_bytes(&self) -> usize {
        let s = &self.scratch;
        self.labels.labels.capacity() * 8
            + self.topo.heap_bytes()
            + (self.targets.capacity() + self.volumes.capacity() + self.sheets.capacity() * 2) * 8
            + (s.acc.capacity()
                + s.sums.capacity()
                + s.volumes.capacity()
                + s.sheet_volumes.capacity()
                + s.d.capacity()
                + s.t.capacity()
                + s.matrix.capacity()
                + s.jacobian.capacity()
                + s.last_d.capacity()
                + s.rhs.capacity()
                + s.face_acc.capacity())
                * 8
            + (s.beta.capacity() + s.mixed_dirs.capacity() + s.moved.capacity()) * 24
            + self.layout.heap_bytes()
            + s.flags.capacity() * std::mem::size_of::<ChunkFlags>()
    }
}

/// HGF's matrix from the measured sheet areas: `A_ii` the boundary area of bubble
/// `i`, `A_ij = −(area of the i–j sheet)`. Only used to check at the start that the
/// system is regular (every bubble grounded to the outside).
fn area_matrix(topo: &RegionTopology, sums: &[f64], matrix: &mut [f64]) {
    let nc = topo.closed.len();
    matrix.fill(0.0);
    for (p, &[lo, hi]) in topo.pairs.iter().enumerate() {
        let area = sums[SHEET_STRIDE * p + 4];
        let (a, b) = (topo.slot[lo as usize], topo.slot[hi as usize]);
        for r in [a, b] {
            if r != OPEN {
                matrix[r as usize * (nc + 1)] += area;
            }
        }
        if a != OPEN && b != OPEN {
            matrix[a as usize * nc + b as usize] -= area;
            matrix[b as usize * nc + a as usize] -= area;
        }
    }
}

fn relative_error(topo: &RegionTopology, volumes: &[f64], targets: &[f64]) -> f64 {
    topo.closed
        .iter()
        .map(|&r| ((volumes[r as usize] - targets[r as usize]) / targets[r as usize]).abs())
        .fold(0.0, f64::max)
}

/// A sheet vertex's direction oriented out of its sheet's `lo` region.
#[inline(always)]
fn sheet_dir(dirs: &[DVec3], code: u32, v: usize) -> DVec3 {
    if code & 1 == 0 {
        dirs[v]
    } else {
        -dirs[v]
    }
}

/// The border vertices' move terms: [`TermLayout`]'s sheets and the step's `β`.
#[derive(Clone, Copy)]
struct Terms<'a> {
    sheet: &'a [u32],
    beta: &'a [DVec3],
    offsets: &'a [u32],
}

/// Calls `f(q, β)` for the terms of vertex `v`'s move `Σ_q t_q β_q`.
#[inline(always)]
fn for_each_term(
    topo: &RegionTopology,
    dirs: &[DVec3],
    s: Terms,
    v: usize,
    mut f: impl FnMut(usize, DVec3),
) {
    match vertex_kind(topo.vertex_pair[v]) {
        VertexKind::Sheet(code) => f((code >> 1) as usize, sheet_dir(dirs, code, v)),
        VertexKind::Border(k) => {
            let range = s.offsets[k] as usize..s.offsets[k + 1] as usize;
            for (&q, &beta) in s.sheet[range.clone()].iter().zip(&s.beta[range]) {
                f(q as usize, beta);
            }
        }
        VertexKind::NoFace => {}
    }
}

/// The move of vertex `v` at the sheet moves `t`.
#[inline(always)]
fn vertex_move(topo: &RegionTopology, dirs: &[DVec3], s: Terms, t: &[f64], v: usize) -> DVec3 {
    let mut m = DVec3::ZERO;
    for_each_term(topo, dirs, s, v, |q, beta| m += beta * t[q]);
    m
}

/// The face pass at `xn` (the integrated positions, before any move): per sheet the
/// cubic `V(t)` of its faces away from borders along `t · dir` and the area of all
/// its faces, into `s.sums`; returns the first bad face (with `x`: non-finite,
/// degenerate or turned against its normal at `x`; `usize::MAX`: none). Each face's
/// term `a·(b×c)/6` is taken about its component's anchor vertex, so round-off scales
/// with the foam's size, not its distance from the origin (a region's terms only sum
/// to its volume because its faces close up within the component, which
/// [`RegionTopology::new`] checks).
fn measure_sheets(
    mesh: &MeshView,
    topo: &RegionTopology,
    layout: &TermLayout,
    x: Option<&[DVec3]>,
    xn: &[DVec3],
    dirs: &[DVec3],
    s: &mut FoamScratch,
) -> usize {
    let nf = mesh.triangles.len();
    let np = topo.pairs.len();
    let ch = sheet_chunking(nf, np);
    let stride = SHEET_STRIDE * np;
    (
        s.acc[..ch.count * stride].par_chunks_mut(stride),
        s.flags[..ch.count].par_iter_mut(),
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
                if let Some(x) = x {
                    let [ao, bo, d_o] = t.map(|v| x[v as usize]);
                    let turn = n_new.dot((bo - ao).cross(d_o - ao));
                    if turn.is_nan() || turn <= 0.0 {
                        fl.first_bad = fl.first_bad.min(f);
                    }
                }
                let code = topo.face_pair[f];
                let k = (code >> 1) as usize * SHEET_STRIDE;
                acc[k + 4] += 0.5 * n_new.length();
                let bits = layout.face_bits[f];
                if bits == BORDER_FACE {
                    continue;
                }
                let sign = if code & 1 == 0 { 1.0 } else { -1.0 };
                // The moves, each along its vertex's sheet direction (out of lo, the
                // code's reversed bit read from `face_bits`); the face's own winding
                // only signs its term.
                let [da, db, dd] =
                    [0, 1, 2].map(|c| sheet_dir(dirs, u32::from(bits >> c), t[c] as usize));
                let bc = b.cross(d);
                let dbc = db.cross(d) + b.cross(dd);
                let dbdc = db.cross(dd);
                acc[k] += sign * a.dot(bc) / 6.0;
                acc[k + 1] += (da.dot(bc) + a.dot(dbc)) * (sign / 6.0);
                acc[k + 2] += (da.dot(dbc) + a.dot(dbdc)) * (sign / 6.0);
                acc[k + 3] += da.dot(dbdc) * (sign / 6.0);
            }
        });
    sum_blocks(&s.acc[..ch.count * stride], stride, &mut s.sums);
    ChunkFlags::merge(&s.flags[..ch.count]).first_bad
}

/// Chunks of the sheet face pass. [`Chunking::new`] keeps the per-chunk sums small
/// next to the mesh by cutting only `faces / (64 · sheets)` chunks, which leaves a
/// foam of tens of sheets with two or three (one core idle half the pass); here the
/// sums may take up to one f64 per face, and chunks stay at least 512 faces long so
/// small foams do not pay the pool's overhead per handful of faces.
fn sheet_chunking(faces: usize, sheets: usize) -> Chunking {
    chunking(faces, SHEET_STRIDE * sheets, 512)
}

/// Chunks of the border faces in [`Foam::evaluate`] (`stride` sums: the sheet
/// volumes and the Jacobian's entries).
fn border_chunking(faces: usize, stride: usize) -> Chunking {
    chunking(faces, stride, 1024)
}

/// `items` cut into at most 64 chunks of at least `min_len`, with at most one sum
/// of `stride` f64 per `stride` items; depends on the sizes only.
fn chunking(items: usize, stride: usize, min_len: usize) -> Chunking {
    let wanted = (items / min_len).min(items / stride.max(1)).clamp(1, 64);
    let len = items.div_ceil(wanted).max(1);
    Chunking {
        len,
        count: items.div_ceil(len).max(1),
    }
}

/// `β` of every border vertex's move terms ([`TermLayout`]): the mass-weighted
/// gradient `M⁻¹ Σ_r d_r ∇V_r`, each incident face adding its area vector, oriented
/// out of its sheet's `lo`, to its sheet's term. Pinned border vertices have none.
/// In parallel blocks of border vertices, each owning its terms.
fn border_terms(
    mesh: &MeshView,
    topo: &RegionTopology,
    layout: &TermLayout,
    x: &[DVec3],
    beta: &mut [DVec3],
) {
    let mut parts = Vec::with_capacity(layout.blocks.len());
    let mut rest = beta;
    for w in layout.blocks.windows(2) {
        let len = (layout.offsets[w[1]] - layout.offsets[w[0]]) as usize;
        let (head, tail) = rest.split_at_mut(len);
        parts.push((w[0]..w[1], head));
        rest = tail;
    }
    parts.into_par_iter().for_each(|(block, out)| {
        let base = layout.offsets[block.start] as usize;
        for b in block {
            let v = topo.border[b] as usize;
            let first = layout.offsets[b] as usize;
            let terms = &mut out[first - base..layout.offsets[b + 1] as usize - base];
            if terms.is_empty() {
                continue;
            }
            terms.fill(DVec3::ZERO);
            let corners = layout.corner_offsets[b] as usize..layout.corner_offsets[b + 1] as usize;
            let corner_term = &layout.corner_term[corners];
            let xi = x[v];
            let mut mass = 0.0;
            for (&c, &term) in mesh.topology.corners(v).iter().zip(corner_term) {
                let (face, k) = Topology::unpack(c);
                let t = mesh.triangles[face];
                let (j, l) = (t[NEXT[k]] as usize, t[NEXT[NEXT[k]]] as usize);
                let n = (x[j] - xi).cross(x[l] - xi);
                mass += n.length();
                terms[term as usize - first] += if topo.face_pair[face] & 1 == 0 { n } else { -n };
            }
            if mass > 0.0 {
                for e in terms {
                    *e /= mass;
                }
            }
        }
    });
}

/// Adds the final moves at `s.t` to `xn`: sheet vertices along their direction,
/// border vertices by their terms. Pinned vertices have zero directions and terms.
fn apply_moves(
    topo: &RegionTopology,
    layout: &TermLayout,
    dirs: &[DVec3],
    xn: &mut [DVec3],
    s: &FoamScratch,
) {
    xn.par_iter_mut()
        .enumerate()
        .with_min_len(2048)
        .for_each(|(i, p)| match vertex_kind(topo.vertex_pair[i]) {
            VertexKind::Sheet(code) => *p += sheet_dir(dirs, code, i) * s.t[(code >> 1) as usize],
            VertexKind::Border(k) => {
                let range = layout.offsets[k] as usize..layout.offsets[k + 1] as usize;
                *p += layout.sheet[range.clone()]
                    .iter()
                    .zip(&s.beta[range])
                    .map(|(&q, &beta)| beta * s.t[q as usize])
                    .sum::<DVec3>();
            }
            VertexKind::NoFace => {}
        });
}

/// Oriented `M⁻¹∇ᵢV_lo` at the sheet vertices whose faces are wound both ways (into
/// `out`, per entry of `topo.mixed`; pinned ones keep their direction): each face's
/// area vector counted as if it pointed out of the sheet's `lo` region.
fn orient_mixed(
    mesh: &MeshView,
    topo: &RegionTopology,
    x: &[DVec3],
    dirs: &[DVec3],
    out: &mut Vec<DVec3>,
) {
    topo.mixed
        .par_iter()
        .with_min_len(256)
        .map(|&v| {
            let i = v as usize;
            if !mesh.pinned.is_empty() && mesh.pinned[i] {
                return dirs[i];
            }
            let xi = x[i];
            let (mut area_vector, mut double_area) = (DVec3::ZERO, 0.0);
            for &c in mesh.topology.corners(i) {
                let (face, k) = Topology::unpack(c);
                let t = mesh.triangles[face];
                let n = (x[t[NEXT[k]] as usize] - xi).cross(x[t[NEXT[NEXT[k]]] as usize] - xi);
                double_area += n.length();
                area_vector += if topo.face_pair[face] & 1 == 0 { n } else { -n };
            }
            // area_vector / (6 m) with m = Σ|N|/6, as `correction_direction`.
            if double_area > 0.0 {
                area_vector / double_area
            } else {
                DVec3::ZERO
            }
        })
        .collect_into_vec(out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foam::shapes::triple_bubble;
    use crate::geometry::VertexGeometry;

    /// The first evaluation's Jacobian `∂V/∂d` against central differences of the
    /// evaluated volumes on the triple bubble (sheets, borders and corners between
    /// three bubbles), away from `d = 0`: checks the precomputed term layout, the
    /// chunked border-face sums and the sheet-pair-to-region mapping together. The
    /// volumes are cubic in `d`, so the differences are exact up to `h²` terms.
    #[test]
    fn jacobian_matches_central_differences() {
        let (soup, labels) = triple_bubble(1.0, 0.03).split();
        let (x, triangles) = (soup.positions, soup.triangles);
        let n = x.len();
        let topology = Topology::new(n, &triangles).unwrap();
        let comp = vec![0u32; n];
        let mesh = MeshView {
            triangles: &triangles,
            topology: &topology,
            component_of_vertex: &comp,
            anchors: &[0],
            num_components: 1,
            pinned: &[],
        };
        let mut foam = Foam::new(&mesh, &x, labels, None).unwrap();
        assert!(foam.topo.num_corners() > 0 && foam.topo.closed.len() == 3);
        // Several chunks of border faces, so their sums are checked too.
        let np = foam.topo.pairs.len();
        let stride = np + foam.layout.jacobian_pairs.len();
        assert!(border_chunking(foam.topo.border_faces.len(), stride).count > 1);
        let mut dirs: Vec<DVec3> = (0..n)
            .map(|i| {
                let g = VertexGeometry::gather(i, &x, &triangles, &topology);
                g.area_vector / (6.0 * g.mass)
            })
            .collect();
        foam.prepare(&mesh, &x, &x, &mut dirs).unwrap();
        let volumes = |foam: &mut Foam, d: &[f64], jacobian: bool| -> Vec<f64> {
            foam.scratch.d.copy_from_slice(d);
            foam.set_moves();
            foam.evaluate(&mesh, &x, &dirs, jacobian);
            let v = &foam.scratch.volumes;
            foam.topo.closed.iter().map(|&r| v[r as usize]).collect()
        };
        let d0 = [0.02, -0.03, 0.01];
        volumes(&mut foam, &d0, true);
        let jacobian = foam.scratch.matrix.clone();
        let scale = jacobian.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let h = 1e-4;
        for j in 0..3 {
            let mut dp = d0;
            dp[j] += h;
            let mut dm = d0;
            dm[j] -= h;
            let (vp, vm) = (
                volumes(&mut foam, &dp, false),
                volumes(&mut foam, &dm, false),
            );
            for i in 0..3 {
                let fd = (vp[i] - vm[i]) / (2.0 * h);
                let exact = jacobian[i * 3 + j];
                assert!(
                    (fd - exact).abs() < 1e-6 * scale,
                    "∂V{i}/∂d{j}: {exact} against {fd}"
                );
            }
        }
    }

    /// Volumes, Jacobian and mixed-vertex count of the first evaluation at `d`, on
    /// a fresh foam at `x` with directions as the integrator leaves them.
    fn first_evaluation(
        triangles: &[[u32; 3]],
        labels: FaceLabels,
        x: &[DVec3],
        d: &[f64],
    ) -> (Vec<f64>, Vec<f64>, usize) {
        let n = x.len();
        let topology = Topology::new(n, triangles).unwrap();
        let comp = vec![0u32; n];
        let mesh = MeshView {
            triangles,
            topology: &topology,
            component_of_vertex: &comp,
            anchors: &[0],
            num_components: 1,
            pinned: &[],
        };
        let mut foam = Foam::new(&mesh, x, labels, None).unwrap();
        let mut dirs: Vec<DVec3> = (0..n)
            .map(|i| {
                let g = VertexGeometry::gather(i, x, triangles, &topology);
                g.area_vector / (6.0 * g.mass)
            })
            .collect();
        foam.prepare(&mesh, x, x, &mut dirs).unwrap();
        foam.scratch.d.copy_from_slice(d);
        foam.set_moves();
        foam.evaluate(&mesh, x, &dirs, true);
        let v = &foam.scratch.volumes;
        let volumes = foam.topo.closed.iter().map(|&r| v[r as usize]).collect();
        (volumes, foam.scratch.matrix.clone(), foam.topo.mixed.len())
    }

    /// Rewinding a face and swapping its labels describes the same foam, so the
    /// solve must see the same volumes and Jacobian when every third face is
    /// flipped; the sheets are then wound both ways, which sends their vertices
    /// through the re-oriented directions (`orient_mixed`) instead of the
    /// integrator's.
    #[test]
    fn sheets_wound_both_ways_evaluate_as_wound_one_way() {
        let (soup, labels) = triple_bubble(1.0, 0.3).split();
        let (x, triangles) = (soup.positions, soup.triangles);
        let mut flipped_triangles = triangles.clone();
        let mut flipped = labels.clone();
        for (f, (t, l)) in flipped_triangles
            .iter_mut()
            .zip(&mut flipped.labels)
            .enumerate()
        {
            if f % 3 == 0 {
                t.swap(1, 2);
                l.swap(0, 1);
            }
        }
        let d = [0.02, -0.03, 0.01];
        let (v, j, mixed) = first_evaluation(&triangles, labels, &x, &d);
        let (vf, jf, mixed_f) = first_evaluation(&flipped_triangles, flipped, &x, &d);
        assert_eq!(mixed, 0);
        assert!(mixed_f > 100, "{mixed_f} mixed vertices");
        for (a, b) in v.iter().zip(&vf).chain(j.iter().zip(&jf)) {
            assert!((a - b).abs() < 1e-12 * a.abs().max(1.0), "{a} against {b}");
        }
    }
}
