//! The volume constraint of a foam: every closed region (a bubble, id ≥ 1) keeps its
//! target volume; region 0, the outside air, is open.
//!
//! This is HGF's correction (`HGF::computeDelta_d_n` in `HGF/HGF_Evolve.cpp`, Ishida et
//! al. 2017, itself Müller 2009's per-bubble correction extended to shared walls):
//! 1. measure the region volumes `V` and the sheet areas (one face pass);
//! 2. solve `A d = V_target − V` over the closed regions, `A_ii` the boundary area of
//!    region `i`, `A_ij = −(area shared by i and j)` (SPD once every bubble reaches
//!    the outside through its neighbours: a grounded graph Laplacian);
//! 3. move every sheet vertex on an `(a, b)` sheet by `(d_a − d_b) n`, `n` its normal
//!    oriented out of `a` (with `d = 0` for the outside), so region `a` gains and
//!    `b` loses `(d_a − d_b)·area` to first order, which is row `a` of `A d`;
//! 4. move every border vertex by the mean move of its sheet neighbours, and every
//!    corner (four borders) by the mean of its border neighbours' moves.
//!
//! Differences from HGF, all deliberate:
//! - HGF corrects once per step; we re-measure and repeat until the largest relative
//!   region error is below `SimParams::volume_tolerance`, as the manifold path does.
//! - The sheet direction is `M⁻¹∇ᵢV_a` (the unit area-weighted normal times
//!   `|Σ N_f| / Σ |N_f| ≤ 1`), the direction the manifold path's normal correction
//!   uses, rather than igl's angle-weighted unit normal: on a sheet `∇ᵢV_a = −∇ᵢV_b`,
//!   so the move is the mass-weighted projection `M⁻¹ Σ_r d_r ∇V_r` there, and a
//!   single labelled bubble moves exactly like the unlabelled one.
//! - HGF divides a border vertex's sum of sheet moves by its number of *all*
//!   neighbours (a damped mean) and, at quad junctions, indexes the incident edge by
//!   the loop counter instead of the edge id; we take true means over the intended
//!   neighbours (the iteration converges either way; the damping only slowed it).

use super::chunks::{sum_blocks, ChunkFlags, Chunking};
use super::dense::cholesky_solve;
use super::error::SimError;
use super::passes::MeshView;
use super::regions::{RegionTopology, BORDER, NO_FACE, OPEN};
use crate::foam::FaceLabels;
use crate::geometry::{Topology, NEXT};
use glam::DVec3;
use rayon::prelude::*;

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
    scratch: FoamScratch,
}

#[derive(Clone, Debug, Default)]
struct FoamScratch {
    acc: Vec<f64>,
    flags: Vec<ChunkFlags>,
    sums: Vec<f64>,
    volumes: Vec<f64>,
    /// Per region id: this iteration's `d` (0 for open regions).
    step: Vec<f64>,
    matrix: Vec<f64>,
    rhs: Vec<f64>,
    border_moves: Vec<DVec3>,
}

/// What one correction did.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FoamCorrection {
    /// Solves made (0 when the integrated state already met the tolerance).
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
    /// positive volume.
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
        let mut foam = Self {
            labels,
            topo,
            targets: Vec::new(),
            volumes: Vec::new(),
            sheets: Vec::new(),
            scratch: FoamScratch::default(),
        };
        foam.size_scratch(mesh.triangles.len());
        foam.measure(mesh, None, x);
        for &r in &foam.topo.closed {
            let volume = foam.scratch.volumes[r as usize];
            if !(volume > 0.0 && volume.is_finite()) {
                return Err(SimError::NonPositiveRegionVolume { region: r, volume });
            }
        }
        // A bubble that reaches the outside through no chain of walls makes the
        // solve singular at every step: say so now.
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
        let ch = Chunking::new(faces, np);
        let s = &mut self.scratch;
        s.acc.resize(ch.count * 2 * np, 0.0);
        s.flags.resize(ch.count, ChunkFlags::default());
        s.sums.resize(2 * np, 0.0);
        s.volumes.resize(nr, 0.0);
        s.step.resize(nr, 0.0);
        s.matrix.resize(nc * nc, 0.0);
        s.rhs.resize(nc, 0.0);
        s.border_moves.resize(self.topo.border.len(), DVec3::ZERO);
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

    /// The volume and area totals per mesh component (`nc` of them), from the
    /// committed sheets: a component's volume is the sum of its bubbles'.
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

    /// One face pass at `xn` into the scratch sums and volumes; with `x`, returns the
    /// first face that is non-finite, degenerate or whose normal turned against its
    /// normal at `x` (`usize::MAX`: none), as the manifold path's blow-up check.
    fn measure(&mut self, mesh: &MeshView, x: Option<&[DVec3]>, xn: &[DVec3]) -> usize {
        let s = &mut self.scratch;
        let np = self.topo.pairs.len();
        let ch = measure_sheets(mesh, &self.topo, x, xn, &mut s.acc, &mut s.flags);
        let bad = ChunkFlags::merge(&s.flags[..ch.count]).first_bad;
        sum_blocks(&s.acc[..ch.count * 2 * np], 2 * np, &mut s.sums);
        // `clear` first: after a swap this may be the committed vector of a mesh
        // with another region count (or the initial empty one).
        s.volumes.clear();
        s.volumes.resize(self.topo.regions as usize, 0.0);
        for (p, &[lo, hi]) in self.topo.pairs.iter().enumerate() {
            let v = s.sums[2 * p];
            s.volumes[lo as usize] += v;
            s.volumes[hi as usize] -= v;
        }
        bad
    }

    /// Makes the last measurement the committed one.
    pub(crate) fn swap_measured(&mut self) {
        std::mem::swap(&mut self.volumes, &mut self.scratch.volumes);
        self.sheets.clear();
        self.sheets
            .extend(self.scratch.sums.chunks_exact(2).map(|c| [c[0], c[1]]));
    }

    /// Corrects the integrated positions `xn` in place (see the module docs). `dirs`
    /// holds the integrator's unoriented `M⁻¹∇V` per vertex at `x`; the directions of
    /// sheet vertices with mixed winding are recomputed there. On success the
    /// measurement of the corrected `xn` waits in the scratch for
    /// [`Self::swap_measured`].
    pub(crate) fn correct(
        &mut self,
        mesh: &MeshView,
        x: &[DVec3],
        xn: &mut [DVec3],
        dirs: &mut [DVec3],
        tolerance: f64,
        max_iterations: u32,
    ) -> Result<FoamCorrection, FoamFailure> {
        orient_mixed(mesh, &self.topo, x, dirs);
        let mut iterations = 0;
        loop {
            let bad = self.measure(mesh, Some(x), xn);
            if bad != usize::MAX {
                return Err(FoamFailure::BadFace(bad));
            }
            let s = &mut self.scratch;
            for &r in &self.topo.closed {
                let volume = s.volumes[r as usize];
                if !(volume > 0.0 && volume.is_finite()) {
                    return Err(FoamFailure::Collapsed { region: r, volume });
                }
            }
            let error = relative_error(&self.topo, &s.volumes, &self.targets);
            if error < tolerance || iterations >= max_iterations {
                return Ok(FoamCorrection { iterations, error });
            }
            area_matrix(&self.topo, &s.sums, &mut s.matrix);
            for (k, &r) in self.topo.closed.iter().enumerate() {
                s.rhs[k] = self.targets[r as usize] - s.volumes[r as usize];
            }
            cholesky_solve(&mut s.matrix, &mut s.rhs).map_err(|k| FoamFailure::Singular {
                region: self.topo.closed[k],
            })?;
            s.step.fill(0.0);
            for (k, &r) in self.topo.closed.iter().enumerate() {
                s.step[r as usize] = s.rhs[k];
            }
            apply_moves(mesh, &self.topo, &s.step, dirs, xn, &mut s.border_moves);
            iterations += 1;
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
                + s.step.capacity()
                + s.matrix.capacity()
                + s.rhs.capacity())
                * 8
            + s.border_moves.capacity() * 24
            + s.flags.capacity() * std::mem::size_of::<ChunkFlags>()
    }
}

/// HGF's matrix from the measured sheet areas (`sums`: `[volume, area]` per sheet):
/// `A_ii` the boundary area of bubble `i`, `A_ij = −(area of the i–j sheet)`.
fn area_matrix(topo: &RegionTopology, sums: &[f64], matrix: &mut [f64]) {
    let nc = topo.closed.len();
    matrix.fill(0.0);
    for (p, &[lo, hi]) in topo.pairs.iter().enumerate() {
        let area = sums[2 * p + 1];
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

/// Per sheet, `[volume term oriented out of lo, area]` summed over its faces at
/// `xn`, in per-chunk blocks of `2 × sheets`. Each face's term `a·(b×c)/6` is taken
/// about its component's anchor vertex, so round-off scales with the foam's size, not
/// its distance from the origin (a region's terms only sum to its volume because its
/// faces close up within the component, which [`RegionTopology::new`] checks).
fn measure_sheets(
    mesh: &MeshView,
    topo: &RegionTopology,
    x: Option<&[DVec3]>,
    xn: &[DVec3],
    acc: &mut [f64],
    flags: &mut [ChunkFlags],
) -> Chunking {
    let nf = mesh.triangles.len();
    let np = topo.pairs.len();
    let ch = Chunking::new(nf, np);
    let stride = 2 * np;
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
                if let Some(x) = x {
                    let [ao, bo, d_o] = t.map(|v| x[v as usize]);
                    let turn = n_new.dot((bo - ao).cross(d_o - ao));
                    if turn.is_nan() || turn <= 0.0 {
                        fl.first_bad = fl.first_bad.min(f);
                    }
                }
                let code = topo.face_pair[f];
                let k = (code >> 1) as usize * 2;
                let v = a.dot(b.cross(d)) / 6.0;
                acc[k] += if code & 1 == 0 { v } else { -v };
                acc[k + 1] += 0.5 * n_new.length();
            }
        });
    ch
}

/// `d_lo − d_hi` along a sheet vertex's stored direction (sign from its winding).
#[inline(always)]
fn sheet_scale(topo: &RegionTopology, step: &[f64], code: u32) -> f64 {
    let [lo, hi] = topo.pairs[(code >> 1) as usize];
    let s = step[lo as usize] - step[hi as usize];
    if code & 1 == 0 {
        s
    } else {
        -s
    }
}

/// Adds the moves of one solve to `xn`: sheet vertices along their direction, border
/// vertices the mean of their sheet neighbours' moves, corners the mean of their
/// border neighbours' (border) moves. Pinned vertices stay.
fn apply_moves(
    mesh: &MeshView,
    topo: &RegionTopology,
    step: &[f64],
    dirs: &[DVec3],
    xn: &mut [DVec3],
    border_moves: &mut [DVec3],
) {
    let pinned = |i: usize| !mesh.pinned.is_empty() && mesh.pinned[i];
    border_moves
        .par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(k, m)| {
            let nb = topo.sheet_neighbours(k);
            let sum: DVec3 = nb
                .iter()
                .map(|&j| dirs[j as usize] * sheet_scale(topo, step, topo.vertex_pair[j as usize]))
                .sum();
            *m = if nb.is_empty() {
                DVec3::ZERO
            } else {
                sum / nb.len() as f64
            };
        });
    xn.par_iter_mut()
        .enumerate()
        .with_min_len(2048)
        .for_each(|(i, p)| {
            let code = topo.vertex_pair[i];
            if code != BORDER && code != NO_FACE && !pinned(i) {
                *p += dirs[i] * sheet_scale(topo, step, code);
            }
        });
    let moves: &[DVec3] = border_moves;
    for (k, &v) in topo.border.iter().enumerate() {
        if pinned(v as usize) {
            continue;
        }
        let corner = topo.corner_neighbours(k);
        xn[v as usize] += if corner.is_empty() {
            moves[k]
        } else {
            corner.iter().map(|&q| moves[q as usize]).sum::<DVec3>() / corner.len() as f64
        };
    }
}

/// Oriented `M⁻¹∇ᵢV_lo` at the sheet vertices whose faces are wound both ways: each
/// face's area vector counted as if it pointed out of the sheet's `lo` region.
fn orient_mixed(mesh: &MeshView, topo: &RegionTopology, x: &[DVec3], dirs: &mut [DVec3]) {
    for &v in &topo.mixed {
        let i = v as usize;
        if !mesh.pinned.is_empty() && mesh.pinned[i] {
            continue;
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
        dirs[i] = if double_area > 0.0 {
            area_vector / double_area
        } else {
            DVec3::ZERO
        };
    }
}
