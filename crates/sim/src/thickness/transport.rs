//! The conservative edge-flux update of the liquid amount `q = h·A`.
//!
//! Cost is the point of this layout (issue 7: the update must add at most 30 % to a
//! simulation step on icosphere:7). After a check of the input, a step is three
//! flat parallel passes, each a map over faces or edges or a gather over a
//! vertex's edges, so there are no atomics and, once the buffers have grown, no
//! allocation:
//!
//! 1. faces: area and stream function ψ_f;
//! 2. edges: flux rate, and the sum of the incident face areas;
//! 3. vertices: new lumped area, explicit update, evaporation, CFL check.
//!
//! When pass 3 finds the CFL number above [`CFL`] somewhere (rare at simulation
//! time steps) the step is redone from the liquid it kept, in substeps with the
//! flux limiter, which needs a fourth pass per substep. The expensive part of the
//! swirl, two 3D gradient noises per vertex, is cached (see [`SwirlCache`]); the
//! dual-edge width comes from the face areas already needed for the lumped areas,
//! so an edge costs no square root.

use super::edges::EdgeGraph;
use super::noise::NoisePair;
use super::stats::{thickness_stats, ThicknessStats};
use super::{validate_thickness, ThicknessError, ThicknessParams, DRAINAGE_REFERENCE_NM};
use crate::geometry::Topology;
use glam::DVec3;
use rayon::prelude::*;

/// Parallel chunk size: large enough that rayon's per-task cost vanishes next to the
/// work, small enough that two cores still split every pass evenly.
const MIN_LEN: usize = 4096;
/// The hot passes hand rayon chunks of this many items and loop inside: a closure
/// per item was not inlined into rayon's loop and its call cost a third of a pass.
const CHUNK: usize = 2048;
/// Target explicit CFL number (outflow per substep as a fraction of a vertex's liquid).
const CFL: f64 = 0.5;
/// The limiter lets a vertex give away at most this fraction of its liquid so the
/// rounding in the sum of its outflows can never take it below zero.
const LIMIT: f64 = 1.0 - 1e-12;
/// Seed offset of the second swirl noise field (the pattern morphs between the two).
const SECOND_FIELD: u64 = 0x5EED;
/// The swirl noise is resampled at every vertex once any vertex has moved this
/// fraction of `swirl_scale` from where it was last sampled (see [`SwirlCache`]).
const RESAMPLE_FRACTION: f64 = 0.02;
/// ...which is checked for one of this many contiguous parts of the vertices per
/// step, in turn (and for all after a topology change): checking all positions
/// every step cost a twentieth of the update, and vertices move far less than the
/// threshold per step. Parts, not every n-th step, so that no periodic motion can
/// hide by always being back in place when it is looked at.
const CHECK_PARTS: usize = 4;

/// `-x` if `c`, else `x`, by flipping the sign bit: the signs this is used for
/// (edge orientation against a face, which end of an edge a vertex is) follow no
/// pattern, and as branches they were mispredicted often enough to dominate.
#[inline(always)]
fn neg_if(x: f64, c: bool) -> f64 {
    f64::from_bits(x.to_bits() ^ (c as u64) << 63)
}

/// `a` if `c`, else `b`, without a branch (upwinding picks by the sign of a flux).
#[inline(always)]
fn pick(c: bool, a: f64, b: f64) -> f64 {
    let m = (c as u64).wrapping_neg();
    f64::from_bits(a.to_bits() & m | b.to_bits() & !m)
}

/// Upwinded flux rate (positive i → j) of edge `(i, j)` from its incident face
/// area and swirl coefficient, and that area (see [`ThicknessSolver::edge_fluxes`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn edge_flux(
    positions: &[DVec3],
    h: &[f64],
    drain_g: DVec3,
    diff: f64,
    i: usize,
    j: usize,
    area: f64,
    swirl: f64,
) -> [f64; 2] {
    let d = positions[j] - positions[i];
    let len2 = d.length_squared();
    // Dual width over edge length.
    let w = if len2 > 0.0 {
        area * (2.0 / 3.0) / len2
    } else {
        0.0
    };
    let drain = drain_g.dot(d) * w;
    let (hi, hj) = (h[i], h[j]);
    let hd = pick(drain > 0.0, hi, hj);
    let hs = pick(swirl > 0.0, hi, hj);
    [
        drain * hd * hd * hd + swirl * hs + diff * w * (hi - hj),
        area,
    ]
}

/// Connected pieces of the vertices joined by `edges` (union-find), numbered from 0
/// in order of their lowest vertex.
fn pieces(n: usize, edges: &[[u32; 2]]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            let up = parent[parent[v as usize] as usize];
            parent[v as usize] = up;
            v = up;
        }
        v
    }
    for &[a, b] in edges {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }
    let mut id = vec![u32::MAX; n];
    let mut next = 0;
    (0..n as u32)
        .map(|v| {
            let r = root(&mut parent, v) as usize;
            if id[r] == u32::MAX {
                id[r] = next;
                next += 1;
            }
            id[r]
        })
        .collect()
}

/// What the vertex pass of a step found.
#[derive(Clone, Copy, Debug, Default)]
struct VertexPass {
    /// Largest `outflow·dt / liquid` over the vertices.
    cfl: f64,
    liquid: f64,
    evaporated: f64,
}

/// What one [`ThicknessSolver::step`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    pub substeps: u32,
    /// CFL number of the step: the largest fraction of its liquid that any vertex
    /// would give away over the whole `dt` (before limiting; ∞ where a vertex
    /// without liquid has outflow). [`super::FilmCadence`] sizes the film's
    /// interval from it.
    pub cfl: f64,
    /// Liquid held before the step (nm × scene units²).
    pub liquid_volume: f64,
    /// Liquid removed by evaporation (nm × scene units²).
    pub evaporated_volume: f64,
    /// Liquid an open film's rim gave to its wire (see
    /// [`ThicknessParams::wire_thickness_nm`]), same units.
    pub absorbed_volume: f64,
}

/// The two noise fields of the swirl, sampled at the vertices.
///
/// Evaluating them costs half as much as the whole rest of the update (it was
/// most of the update before this cache), yet they only depend on position (time enters through two scalar weights), and vertices move
/// a small fraction of the swirl's feature size per step. So they are resampled
/// all at once, only when some vertex has moved more than [`RESAMPLE_FRACTION`] of
/// `swirl_scale` (or the seed, scale or vertex count changed); a quarter of the
/// vertices is compared each step, in turn (see [`CHECK_PARTS`]). Between resamples the
/// pattern rides with the surface; because every vertex is resampled together (not
/// one by one), the stale field is the true field shifted by a smooth displacement,
/// so the velocity error stays a smooth few per cent instead of vertex-to-vertex
/// noise. Divergence-freedom and conservation do not depend on ψ's values at all.
#[derive(Clone, Debug, Default)]
struct SwirlCache {
    seed: u64,
    scale: f64,
    /// Where each vertex was sampled (f32 is ample for a 2 % of feature size test).
    at: Vec<[f32; 3]>,
    /// The two fields there.
    noise: Vec<[f32; 2]>,
    /// Set when some vertex was seen too far from where it was sampled, or when
    /// a step ran without swirl (and so without looking): resample before use.
    stale: bool,
    /// The part of the vertices (of [`CHECK_PARTS`]) to check next.
    next_part: usize,
    /// Number of resamples (for tests of the cache policy).
    resamples: u64,
}

impl SwirlCache {
    /// Squared distance from its sample point at which a vertex makes the cache stale.
    fn tolerance2(&self) -> f64 {
        (RESAMPLE_FRACTION * self.scale).powi(2)
    }

    /// Makes `noise` valid for `positions`, comparing the next part of them with
    /// their sample points and resampling everything if stale.
    fn refresh(&mut self, positions: &[DVec3], p: &ThicknessParams) {
        let n = positions.len();
        if self.seed != p.seed || self.scale != p.swirl_scale || self.at.len() != n {
            self.stale = true;
        }
        if !self.stale {
            let part = n.div_ceil(CHECK_PARTS);
            let range = (self.next_part * part).min(n)..((self.next_part + 1) * part).min(n);
            self.next_part = (self.next_part + 1) % CHECK_PARTS;
            self.stale |= any_moved(
                &positions[range.clone()],
                &self.at[range],
                self.tolerance2(),
            );
        }
        if !self.stale {
            return;
        }
        self.seed = p.seed;
        self.scale = p.swirl_scale;
        self.stale = false;
        self.at.resize(n, [0.0; 3]);
        self.noise.resize(n, [0.0; 2]);
        let (a, b) = (p.seed, p.seed.wrapping_add(SECOND_FIELD));
        let inv = 1.0 / p.swirl_scale;
        self.at
            .par_chunks_mut(CHUNK)
            .zip(self.noise.par_chunks_mut(CHUNK))
            .zip(positions.par_chunks(CHUNK))
            .for_each(|((at, noise), x)| {
                let mut sampler = NoisePair::new(a, b);
                for ((at, noise), &x) in at.iter_mut().zip(noise).zip(x) {
                    *at = [x.x as f32, x.y as f32, x.z as f32];
                    let (na, nb) = sampler.sample(x * inv);
                    *noise = [na as f32, nb as f32];
                }
            });
        self.resamples += 1;
    }

    /// Marks the cache stale if any of `positions` is too far from its sample
    /// point.
    fn check(&mut self, positions: &[DVec3]) {
        if self.at.len() != positions.len() {
            self.stale = true;
            return;
        }
        self.stale |= any_moved(positions, &self.at, self.tolerance2());
    }
}

/// Whether any of `positions` is more than `√tol2` from its sample point in `at`.
fn any_moved(positions: &[DVec3], at: &[[f32; 3]], tol2: f64) -> bool {
    positions
        .par_iter()
        .with_min_len(MIN_LEN)
        .zip(at.par_iter())
        .any(|(x, a)| moved2(*x, a) > tol2)
}

/// Squared distance of `x` from the f32 sample point `a`.
#[inline(always)]
fn moved2(x: DVec3, a: &[f32; 3]) -> f64 {
    (x - DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64)).length_squared()
}

/// Edge lists and scratch for the thickness update; the thickness itself stays
/// with the caller (beside the simulation state, so the remesher can carry it).
#[derive(Clone, Debug, Default)]
pub struct ThicknessSolver {
    graph: EdgeGraph,
    /// Areas at which the caller's `h` was last consistent: `q = h·areas`.
    areas: Vec<f64>,
    /// Areas on the positions of the step in progress.
    new_areas: Vec<f64>,
    swirl: SwirlCache,
    /// Per face: `[area, ψ_f]`, shared by its three edges.
    face: Vec<[f64; 2]>,
    /// Per edge: `[flux rate (liquid per time, positive i → j), sum of the incident
    /// face areas]`. A vertex's area is ⅙ of the sum of the latter over its edges
    /// (each incident face is seen by two of them); together because the vertex
    /// pass reads both.
    edge: Vec<[f64; 2]>,
    /// Per vertex: liquid amount at the start of the step (or substep).
    q: Vec<f64>,
    /// Per vertex: the longest substep for which its outflows stay below
    /// [`LIMIT`] of its liquid (∞ without outflow).
    cap: Vec<f64>,
    /// Vertices on an open film's rim (empty for closed surfaces).
    rim: Vec<u32>,
    /// Per vertex: its connected piece of the mesh, within which a step's stretch
    /// is shared (see [`ThicknessSolver::share_stretch`]).
    piece: Vec<u32>,
    /// Per piece: liquid and liquid over the new areas (scratch of the share).
    piece_sums: Vec<[f64; 2]>,
}

impl ThicknessSolver {
    pub fn new(
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        topo: &Topology,
    ) -> Result<Self, ThicknessError> {
        let mut s = Self::default();
        s.on_topology_change(positions, triangles, topo)?;
        Ok(s)
    }

    /// Rebuilds the edge lists after remeshing; `positions` must be the ones the
    /// (remeshed) thickness refers to.
    pub fn on_topology_change(
        &mut self,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        topo: &Topology,
    ) -> Result<(), ThicknessError> {
        if topo.num_vertices() != positions.len() || topo.num_faces() != triangles.len() {
            return Err(ThicknessError::StaleTopology {
                vertices: positions.len(),
                faces: triangles.len(),
                built_vertices: topo.num_vertices(),
                built_faces: topo.num_faces(),
            });
        }
        // The edge builder trusts the indices. A parallel check first: building a
        // whole `Topology` just to find the (rare) error would double the cost.
        let n = positions.len() as u32;
        let bad = |t: &[u32; 3]| {
            t.iter().any(|&v| v >= n) || t[0] == t[1] || t[1] == t[2] || t[2] == t[0]
        };
        if triangles.len() >= 1 << 30 || triangles.par_iter().with_min_len(MIN_LEN).any(bad) {
            Topology::new(positions.len(), triangles)?;
        }
        self.graph.rebuild(positions.len(), triangles);
        self.rim = self.graph.boundary_vertices();
        self.piece = pieces(positions.len(), &self.graph.edges);
        self.lumped_areas(positions, triangles, topo);
        // The swirl cache survives a remesh that only moved vertices a little;
        // renumbered or moved ones make it stale here, before the next step uses it.
        self.swirl.check(positions);
        Ok(())
    }

    /// Barycentric lumped areas (⅓ of each incident face), the ones
    /// [`lumped_mass`](crate::geometry::lumped_mass) gives and the remesher's
    /// `Conserved` transfer uses; from the face pass the step runs anyway, since
    /// `lumped_mass` also works out the whole cotangent geometry.
    fn lumped_areas(&mut self, positions: &[DVec3], triangles: &[[u32; 3]], topo: &Topology) {
        let quiet = ThicknessParams::default();
        self.face_terms(positions, triangles, 0.0, &quiet, false);
        let face = &self.face;
        self.areas.resize(positions.len(), 0.0);
        self.areas
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(chunk, areas)| {
                for (k, area) in areas.iter_mut().enumerate() {
                    let corners = topo.corners(chunk * CHUNK + k);
                    *area = corners
                        .iter()
                        .map(|&c| face[Topology::unpack(c).0][0])
                        .sum::<f64>()
                        / 3.0;
                }
            });
    }

    /// Lumped vertex areas at the last step (or topology change).
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }

    pub fn num_edges(&self) -> usize {
        self.graph.edges.len()
    }

    /// How many times the swirl noise has been sampled at the vertices.
    pub fn swirl_resamples(&self) -> u64 {
        self.swirl.resamples
    }

    /// Stats of `thickness` with the areas of the last step.
    pub fn stats(
        &self,
        thickness: &[f64],
        component_of_vertex: &[u32],
    ) -> Result<ThicknessStats, ThicknessError> {
        thickness_stats(thickness, &self.areas, component_of_vertex)
    }

    /// Advances `thickness` (nm, per vertex) by `dt` on the surface `positions`
    /// (which may have moved since the last call; liquid is conserved through the
    /// stretch), with gravity `gravity` and swirl evaluated at `time`.
    ///
    /// Every flux runs between two vertices of the mesh, so on an open film nothing
    /// crosses the boundary: liquid that drains to a rim stays there, up to
    /// [`ThicknessParams::wire_thickness_nm`], beyond which the wire takes it.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        thickness: &mut [f64],
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        topo: &Topology,
        gravity: DVec3,
        dt: f64,
        time: f64,
        params: &ThicknessParams,
    ) -> Result<StepInfo, ThicknessError> {
        self.check(thickness, positions, triangles, topo)?;
        params.validate()?;
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(ThicknessError::InvalidParameter {
                name: "dt",
                value: dt,
                why: "must be finite and ≥ 0",
            });
        }
        if !(gravity.is_finite() && time.is_finite()) {
            return Err(ThicknessError::InvalidParameter {
                name: "gravity/time",
                value: f64::NAN,
                why: "must be finite",
            });
        }
        validate_thickness(thickness)?;
        let swirl = params.swirl_strength != 0.0;
        if swirl {
            self.swirl.refresh(positions, params);
        } else {
            self.swirl.stale = true;
        }
        self.face_terms(positions, triangles, time, params, swirl);
        self.edge_fluxes(thickness, positions, gravity, params);
        self.share_stretch(thickness);
        let evaporate = params.evaporation_rate * dt;
        let pass = self.explicit_update(thickness, dt, evaporate);
        let mut info = StepInfo {
            substeps: if dt > 0.0 { 1 } else { 0 },
            cfl: pass.cfl,
            liquid_volume: pass.liquid,
            evaporated_volume: pass.evaporated,
            absorbed_volume: 0.0,
        };
        // Within the CFL bound no vertex gives away more than half its liquid, so the
        // plain explicit update already written is the limited one.
        // NaN also takes the limited path.
        if pass.cfl.is_nan() || pass.cfl > CFL {
            (info.substeps, info.evaporated_volume) =
                self.limited_substeps(thickness, positions, gravity, params, dt);
        }
        if let Some(cap) = params.wire_thickness_nm {
            for &v in &self.rim {
                let v = v as usize;
                if thickness[v] > cap {
                    info.absorbed_volume += (thickness[v] - cap) * self.new_areas[v];
                    thickness[v] = cap;
                }
            }
        }
        std::mem::swap(&mut self.areas, &mut self.new_areas);
        Ok(info)
    }

    /// Redoes the step in limited substeps, as many as the CFL number asks for (at
    /// most `max_substeps`), from the fluxes, liquid and areas that
    /// [`Self::explicit_update`] left; returns the substeps taken and the
    /// evaporated volume.
    fn limited_substeps(
        &mut self,
        thickness: &mut [f64],
        positions: &[DVec3],
        gravity: DVec3,
        params: &ThicknessParams,
        dt: f64,
    ) -> (u32, f64) {
        let (mut substeps, mut dt_sub) = (1, dt);
        let mut evaporated = 0.0;
        let mut k = 0;
        while k < substeps {
            if k > 0 {
                self.edge_fluxes(thickness, positions, gravity, params);
            }
            let rate = self.limiter_capacity();
            if k == 0 && dt > 0.0 {
                substeps = (rate * dt / CFL)
                    .ceil()
                    .clamp(1.0, params.max_substeps.max(1) as f64)
                    as u32;
                dt_sub = dt / substeps as f64;
            }
            let last = k + 1 == substeps;
            let evaporate = if last {
                params.evaporation_rate * dt
            } else {
                0.0
            };
            evaporated = self.apply(thickness, dt_sub, evaporate);
            k += 1;
        }
        (if dt > 0.0 { substeps } else { 0 }, evaporated)
    }

    fn check(
        &self,
        thickness: &[f64],
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        topo: &Topology,
    ) -> Result<(), ThicknessError> {
        let g = &self.graph;
        if positions.len() != g.num_vertices
            || triangles.len() != g.num_faces
            || topo.num_vertices() != g.num_vertices
            || topo.num_faces() != g.num_faces
        {
            return Err(ThicknessError::StaleTopology {
                vertices: positions.len(),
                faces: triangles.len(),
                built_vertices: g.num_vertices,
                built_faces: g.num_faces,
            });
        }
        if thickness.len() != positions.len() {
            return Err(ThicknessError::LengthMismatch {
                what: "thickness",
                got: thickness.len(),
                expected: positions.len(),
            });
        }
        Ok(())
    }

    /// Per-face area and stream function ψ_f, the mean of the vertex values
    /// `amp·(cos ωt·N₁ + sin ωt·N₂)`.
    ///
    /// A face of zero area carries no swirl: then a vertex whose faces are all
    /// degenerate (zero lumped area, so it cannot hold liquid) has no flux at all,
    /// and conservation stays exact even on such meshes.
    fn face_terms(
        &mut self,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        time: f64,
        p: &ThicknessParams,
        swirl: bool,
    ) {
        // ψ in area/time: speed × length scale; gradient noise has unit slope.
        let amp = if swirl {
            p.swirl_strength * p.swirl_scale / 3.0
        } else {
            0.0
        };
        let (wa, wb) = (
            amp * (p.swirl_speed * time).cos(),
            amp * (p.swirl_speed * time).sin(),
        );
        let noise: &[[f32; 2]] = if swirl { &self.swirl.noise } else { &[] };
        // One zero entry past the end: the missing face of every boundary edge.
        self.face.resize(triangles.len() + 1, [0.0; 2]);
        self.face[triangles.len()] = [0.0; 2];
        self.face[..triangles.len()]
            .par_chunks_mut(CHUNK)
            .zip(triangles.par_chunks(CHUNK))
            .for_each(|(out, tris)| {
                for (out, t) in out.iter_mut().zip(tris) {
                    let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
                    let xa = positions[a];
                    let area = 0.5 * (positions[b] - xa).cross(positions[c] - xa).length();
                    let psi = if swirl && area > 0.0 {
                        let (na, nb, nc) = (noise[a], noise[b], noise[c]);
                        wa * (na[0] as f64 + nb[0] as f64 + nc[0] as f64)
                            + wb * (na[1] as f64 + nb[1] as f64 + nc[1] as f64)
                    } else {
                        0.0
                    };
                    *out = [area, psi];
                }
            });
    }

    /// Upwinded flux rate of every edge from the thickness `h`, plus the edge's
    /// incident face area.
    ///
    /// The swirl flux through edge i→j's dual is `Σ ±ψ_f` over its faces: each
    /// face circulates `ψ_f` around its boundary, so the net outflow of every vertex
    /// is exactly zero (two of its edges see each face, with opposite signs). That
    /// is the discrete `∇×(ψ n)`, divergence-free on any mesh: closed, open (a
    /// boundary edge has one face) or non-manifold.
    ///
    /// Drainage and smoothing cross the barycentric dual edge, whose width is the
    /// distance from the edge to the face centroids, `Σ 2A_f / 3ℓ`: this needs no
    /// square root, is never negative (so smoothing stays monotone), and on
    /// equilateral triangles equals the cotangent weight `ℓ(cot α + cot β)/2`.
    fn edge_fluxes(&mut self, h: &[f64], positions: &[DVec3], gravity: DVec3, p: &ThicknessParams) {
        // Mean speed drain·g_t·h² (h in units of the reference), flux × h × width.
        let drain_g = gravity * (p.drainage / (DRAINAGE_REFERENCE_NM * DRAINAGE_REFERENCE_NM));
        let diff = p.diffusion;
        let graph = &self.graph;
        let face = &self.face;
        self.edge.resize(graph.edges.len(), [0.0; 2]);
        let flux = |i: u32, j: u32, area: f64, swirl: f64| {
            edge_flux(
                positions, h, drain_g, diff, i as usize, j as usize, area, swirl,
            )
        };
        let chunks = self.edge.par_chunks_mut(CHUNK).enumerate();
        match graph.pairs() {
            Some(pairs) => chunks.for_each(|(chunk, out)| {
                let first = chunk * CHUNK;
                for (out, &[i, j, f, g]) in out.iter_mut().zip(&pairs[first..]) {
                    let ([af, pf], [ag, pg]) = (face[(f >> 1) as usize], face[(g >> 1) as usize]);
                    let swirl = neg_if(pf, f & 1 == 1) + neg_if(pg, g & 1 == 1);
                    *out = flux(i, j, af + ag, swirl);
                }
            }),
            // Some edge has more than two faces (a non-manifold junction).
            None => chunks.for_each(|(chunk, out)| {
                let first = chunk * CHUNK;
                let n = out.len();
                for (k, (out, &[i, j])) in out
                    .iter_mut()
                    .zip(&graph.edges[first..first + n])
                    .enumerate()
                {
                    let (mut area, mut swirl) = (0.0, 0.0);
                    for &f in graph.faces_packed(first + k) {
                        let [a, psi] = face[(f >> 1) as usize];
                        area += a;
                        swirl += neg_if(psi, f & 1 == 1);
                    }
                    *out = flux(i, j, area, swirl);
                }
            }),
        }
    }

    /// Spreads the change of area since the last step evenly over each connected
    /// piece of film: the old areas the update takes its liquid `q = h·A` from
    /// become the new ones times the piece's own `Σ h A_old / Σ h A_new`, so a
    /// piece keeps its liquid (to round-off) and, fluxes aside, every vertex of it
    /// is thinned or thickened by the same factor.
    ///
    /// Why not each vertex's own `A_old/A_new`: the mesh's vertices are not material
    /// points. The dynamics and the remesher slide them along the surface, and
    /// carrying each vertex's liquid with it turned that sliding into transport:
    /// after a blown bubble pinched off, its retracting tips dragged the mesh so
    /// that within 0.2 s (30 steps) a few vertices held 7·10⁴ nm and 81% of its area
    /// was black (93% after 5 s), with drainage, swirl and smoothing all off as
    /// well. A soap film resists uneven stretching anyway: a stretched patch is
    /// poorer in surfactant, and its higher tension pulls surface (and the liquid
    /// under it) from around it (Marangoni elasticity), so sharing the stretch is
    /// the film's own tendency, not only the mesh's cure.
    fn share_stretch(&mut self, h: &[f64]) {
        let n = h.len();
        let (graph, edge) = (&self.graph, &self.edge);
        self.new_areas.resize(n, 0.0);
        self.new_areas
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(chunk, out)| {
                for (k, a) in out.iter_mut().enumerate() {
                    let mut area = 0.0;
                    for &p in graph.vertex_edges(chunk * CHUNK + k) {
                        area += edge[(p >> 1) as usize][1];
                    }
                    *a = area * (1.0 / 6.0);
                }
            });
        let pieces = self
            .piece
            .iter()
            .map(|&c| c as usize + 1)
            .max()
            .unwrap_or(0);
        self.piece_sums.clear();
        self.piece_sums.resize(pieces, [0.0; 2]);
        for (((&c, &hv), &old), &new) in self
            .piece
            .iter()
            .zip(h)
            .zip(&self.areas)
            .zip(&self.new_areas)
        {
            let sums = &mut self.piece_sums[c as usize];
            sums[0] += hv * old;
            sums[1] += hv * new;
        }
        let (sums, piece) = (&self.piece_sums, &self.piece);
        self.areas
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .zip(self.new_areas.par_iter())
            .enumerate()
            .for_each(|(v, (old, &new))| {
                let [q, q_new] = sums[piece[v] as usize];
                *old = if q_new > 0.0 { new * (q / q_new) } else { *old };
            });
    }

    /// The whole explicit update in one gather per vertex: liquid at the old areas,
    /// new area, net flux over `dt`, thickness thinned by `evaporate` nm, written
    /// over `h`. A redo in limited substeps needs only the liquid and areas kept
    /// here.
    fn explicit_update(&mut self, h: &mut [f64], dt: f64, evaporate: f64) -> VertexPass {
        let graph = &self.graph;
        let (edge, old_areas) = (&self.edge, &self.areas);
        let n = h.len();
        self.q.resize(n, 0.0);
        self.new_areas.resize(n, 0.0);
        self.q
            .par_chunks_mut(CHUNK)
            .zip(self.new_areas.par_chunks_mut(CHUNK))
            .zip(h.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(chunk, ((q, new_area), h))| {
                let first = chunk * CHUNK;
                let mut r = VertexPass::default();
                for k in 0..q.len() {
                    let v = first + k;
                    let mut out = 0.0;
                    let mut net = 0.0;
                    let mut area = 0.0;
                    for &p in graph.vertex_edges(v) {
                        let [f, a] = edge[(p >> 1) as usize];
                        // Outflow from v.
                        let f = neg_if(f, p & 1 == 1);
                        out += f.max(0.0);
                        net -= f;
                        area += a;
                    }
                    let hv = h[k];
                    let qv = hv * old_areas[v];
                    q[k] = qv;
                    r.liquid += qv;
                    let a = area * (1.0 / 6.0);
                    new_area[k] = a;
                    h[k] = if a > 0.0 {
                        let h = ((qv + net * dt) / a).max(0.0);
                        let thinned = (h - evaporate).max(0.0);
                        r.evaporated += (h - thinned) * a;
                        thinned
                    } else {
                        // No area, hence no flux (see `face_terms`): nothing moves.
                        hv
                    };
                    let moved = out * dt;
                    if moved > r.cfl * qv {
                        // Only here does it divide: ∞ for outflow without liquid.
                        r.cfl = if qv > 0.0 { moved / qv } else { f64::INFINITY };
                    } else if moved.is_nan() {
                        r.cfl = f64::NAN;
                    }
                }
                r
            })
            .reduce(VertexPass::default, |a, b| VertexPass {
                cfl: if a.cfl.is_nan() || b.cfl.is_nan() {
                    f64::NAN
                } else {
                    a.cfl.max(b.cfl)
                },
                liquid: a.liquid + b.liquid,
                evaporated: a.evaporated + b.evaporated,
            })
    }

    /// For every vertex, the longest substep over which its outflows stay within
    /// [`LIMIT`] of its liquid; returns the largest outflow rate relative to the
    /// liquid held (∞ where a vertex without liquid would give some away).
    fn limiter_capacity(&mut self) -> f64 {
        let graph = &self.graph;
        let (edge, q) = (&self.edge, &self.q);
        self.cap.resize(q.len(), 0.0);
        self.cap
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(chunk, cap)| {
                let mut max_rate = 0.0f64;
                for (k, cap) in cap.iter_mut().enumerate() {
                    let v = chunk * CHUNK + k;
                    let out: f64 = graph
                        .vertex_edges(v)
                        .iter()
                        .map(|&p| neg_if(edge[(p >> 1) as usize][0], p & 1 == 1).max(0.0))
                        .sum();
                    let qv = q[v];
                    *cap = if out > 0.0 {
                        LIMIT * qv / out
                    } else {
                        f64::INFINITY
                    };
                    let rate = match (out > 0.0, qv > 0.0) {
                        (false, _) => 0.0,
                        (true, true) => out / qv,
                        (true, false) => f64::INFINITY,
                    };
                    max_rate = max_rate.max(rate);
                }
                max_rate
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Moves liquid along edges for `dt` and writes `h = q/A`, thinned by
    /// `evaporate` nm; returns the evaporated volume.
    ///
    /// An edge moves `flux·min(dt, cap_src)`: a vertex whose outflows would exceed
    /// its liquid has all of them scaled down (the flux limiter that keeps `h ≥ 0`).
    /// Both ends compute that product from the same three numbers, so what one end
    /// loses the other gains bit for bit.
    fn apply(&mut self, h: &mut [f64], dt: f64, evaporate: f64) -> f64 {
        let graph = &self.graph;
        let (edge, cap, areas) = (&self.edge, &self.cap, &self.new_areas);
        self.q
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .zip(h.par_iter_mut())
            .enumerate()
            .map(|(v, (q, h))| {
                let mut net = 0.0;
                for (e, second, other) in graph.vertex_edges_with_others(v) {
                    let f = edge[e][0];
                    // f > 0 runs i → j, so the source is v exactly when v is the
                    // first end and f > 0, or the second end and f ≤ 0.
                    let src = if (f > 0.0) != second { v } else { other };
                    let moved = f * cap[src].min(dt);
                    if second {
                        net += moved;
                    } else {
                        net -= moved;
                    }
                }
                *q += net;
                let a = areas[v];
                if a > 0.0 {
                    let hv = (*q / a).max(0.0);
                    let thinned = (hv - evaporate).max(0.0);
                    *h = thinned;
                    (hv - thinned) * a
                } else {
                    // No area, hence no flux (see `face_terms`): nothing to move.
                    0.0
                }
            })
            .sum()
    }
}
