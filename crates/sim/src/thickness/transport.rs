//! The conservative edge-flux update of the liquid amount `q = h·A`.

use super::edges::EdgeGraph;
use super::noise::gradient_noise;
use super::stats::{thickness_stats, ThicknessStats};
use super::{validate_thickness, ThicknessError, ThicknessParams, DRAINAGE_REFERENCE_NM};
use crate::geometry::{lumped_mass, Topology};
use glam::DVec3;
use rayon::prelude::*;

const MIN_LEN: usize = 2048;
/// Target explicit CFL number (outflow per substep as a fraction of a vertex's liquid).
const CFL: f64 = 0.5;
/// The limiter lets a vertex give away at most this fraction of its liquid so the
/// rounding in the sum of its outflows can never take it below zero.
const LIMIT: f64 = 1.0 - 1e-12;

/// What one [`ThicknessSolver::step`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    pub substeps: u32,
    /// Liquid removed by evaporation (nm × scene units²).
    pub evaporated_volume: f64,
}

/// Edge lists and scratch for the thickness update; the thickness itself stays
/// with the caller (beside the simulation state, so the remesher can carry it).
#[derive(Clone, Debug, Default)]
pub struct ThicknessSolver {
    graph: EdgeGraph,
    /// Areas at which the caller's `h` was last consistent: `q = h·areas`.
    areas: Vec<f64>,
    psi: Vec<f64>,
    /// Per face: centroid and stream-function value, shared by its three edges.
    face_centroid: Vec<DVec3>,
    face_psi: Vec<f64>,
    face_area: Vec<f64>,
    /// Per edge: drainage coefficient, swirl flux, diffusion conductance.
    coef: Vec<[f64; 3]>,
    flux: Vec<f64>,
    out: Vec<f64>,
    q: Vec<f64>,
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
        // Validates indices so the edge builder can trust them.
        Topology::new(positions.len(), triangles)?;
        self.graph = EdgeGraph::new(positions.len(), triangles);
        self.areas = lumped_mass(positions, triangles, topo);
        Ok(())
    }

    /// Lumped vertex areas at the last step (or topology change).
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }

    pub fn num_edges(&self) -> usize {
        self.graph.edges.len()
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
        let n = positions.len();
        self.face_terms(positions, triangles, time, params);
        let new_areas = self.vertex_areas(topo);
        self.q.clear();
        self.q
            .extend(thickness.iter().zip(&self.areas).map(|(h, a)| h * a));
        let mut info = StepInfo {
            substeps: 0,
            evaporated_volume: 0.0,
        };
        if dt > 0.0 {
            self.edge_coefficients(positions, gravity, params);
            let mut dt_sub = dt;
            let mut remaining = 1u32;
            while remaining > 0 {
                self.fluxes(&new_areas);
                if info.substeps == 0 {
                    let cfl = self.max_cfl(dt);
                    let want = (cfl / CFL)
                        .ceil()
                        .clamp(1.0, params.max_substeps.max(1) as f64);
                    remaining = want as u32;
                    dt_sub = dt / remaining as f64;
                }
                self.apply(dt_sub);
                info.substeps += 1;
                remaining -= 1;
            }
        }
        for i in 0..n {
            let a = new_areas[i];
            let mut h = if a > 0.0 { self.q[i] / a } else { thickness[i] };
            if params.evaporation_rate > 0.0 && dt > 0.0 {
                let thinned = (h - params.evaporation_rate * dt).max(0.0);
                info.evaporated_volume += (h - thinned) * a;
                h = thinned;
            }
            thickness[i] = h.max(0.0);
        }
        self.areas = new_areas;
        Ok(info)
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

    /// Per-face centroid, area and stream function ψ_f (mean of the vertex values).
    fn face_terms(
        &mut self,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        time: f64,
        p: &ThicknessParams,
    ) {
        let swirl = p.swirl_strength != 0.0;
        self.psi.resize(positions.len(), 0.0);
        if swirl {
            let (c, s) = ((p.swirl_speed * time).cos(), (p.swirl_speed * time).sin());
            // ψ in area/time: speed × length scale; gradient noise has unit slope.
            let amp = p.swirl_strength * p.swirl_scale;
            let inv = 1.0 / p.swirl_scale;
            let seed = p.seed;
            self.psi
                .par_iter_mut()
                .with_min_len(MIN_LEN)
                .zip(positions.par_iter())
                .for_each(|(psi, &x)| {
                    let y = x * inv;
                    *psi = amp
                        * (c * gradient_noise(seed, y)
                            + s * gradient_noise(seed.wrapping_add(0x5EED), y));
                });
        } else {
            self.psi.fill(0.0);
        }
        let psi = &self.psi;
        let nf = triangles.len();
        self.face_centroid.resize(nf, DVec3::ZERO);
        self.face_psi.resize(nf, 0.0);
        self.face_area.resize(nf, 0.0);
        self.face_centroid
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .zip(self.face_psi.par_iter_mut())
            .zip(self.face_area.par_iter_mut())
            .zip(triangles.par_iter())
            .for_each(|(((cen, fpsi), area), t)| {
                let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
                let (xa, xb, xc) = (positions[a], positions[b], positions[c]);
                *cen = (xa + xb + xc) / 3.0;
                *fpsi = (psi[a] + psi[b] + psi[c]) / 3.0;
                *area = 0.5 * (xb - xa).cross(xc - xa).length();
            });
    }

    /// Barycentric lumped areas (⅓ of each incident face), as `lumped_mass` gives
    /// and the remesher's `Conserved` transfer uses, from the cached face areas.
    fn vertex_areas(&self, topo: &Topology) -> Vec<f64> {
        let fa = &self.face_area;
        (0..topo.num_vertices())
            .into_par_iter()
            .with_min_len(MIN_LEN)
            .map(|v| {
                topo.corners(v)
                    .iter()
                    .map(|&c| fa[Topology::unpack(c).0])
                    .sum::<f64>()
                    / 3.0
            })
            .collect()
    }

    /// Geometry-only per-edge coefficients, fixed for the whole step.
    ///
    /// The swirl flux through edge i→j's dual is `Σ ±ψ_f` over its faces: each
    /// face circulates `ψ_f` around its boundary, so the net outflow of every vertex
    /// is exactly zero (two of its edges see each face, with opposite signs). That
    /// is the discrete `∇×(ψ n)`, divergence-free on any mesh, even non-manifold.
    fn edge_coefficients(&mut self, positions: &[DVec3], gravity: DVec3, p: &ThicknessParams) {
        let drain = p.drainage / (DRAINAGE_REFERENCE_NM * DRAINAGE_REFERENCE_NM);
        let diff = p.diffusion;
        let graph = &self.graph;
        let (centroid, fpsi) = (&self.face_centroid, &self.face_psi);
        self.coef.resize(graph.edges.len(), [0.0; 3]);
        self.coef
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .enumerate()
            .for_each(|(e, coef)| {
                let [i, j] = graph.edges[e];
                let (xi, xj) = (positions[i as usize], positions[j as usize]);
                let d = xj - xi;
                let len = d.length();
                let mid = 0.5 * (xi + xj);
                let mut width = 0.0;
                let mut f_swirl = 0.0;
                for (f, reversed) in graph.faces(e) {
                    width += (centroid[f] - mid).length();
                    f_swirl += if reversed { -fpsi[f] } else { fpsi[f] };
                }
                *coef = if len > 0.0 {
                    // Barycentric dual width: always ≥ 0, so diffusion stays monotone.
                    [
                        drain * gravity.dot(d) / len * width,
                        f_swirl,
                        diff * width / len,
                    ]
                } else {
                    [0.0, f_swirl, 0.0]
                };
            });
    }

    /// Upwinded flux rates (liquid per time, positive i→j) and vertex outflows.
    fn fluxes(&mut self, areas: &[f64]) {
        let graph = &self.graph;
        let q = &self.q;
        let h = |v: usize| {
            let a = areas[v];
            if a > 0.0 {
                q[v] / a
            } else {
                0.0
            }
        };
        self.flux.resize(graph.edges.len(), 0.0);
        self.flux
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .zip(self.coef.par_iter())
            .zip(graph.edges.par_iter())
            .for_each(|((flux, &[drain, swirl, diff]), &[i, j])| {
                let (hi, hj) = (h(i as usize), h(j as usize));
                let hd = if drain > 0.0 { hi } else { hj };
                let hs = if swirl > 0.0 { hi } else { hj };
                *flux = drain * hd * hd * hd + swirl * hs + diff * (hi - hj);
            });
        let flux = &self.flux;
        self.out.resize(graph.num_vertices, 0.0);
        self.out
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .enumerate()
            .for_each(|(v, out)| {
                *out = graph
                    .vertex_edges(v)
                    .map(|(e, second)| {
                        let f = if second { -flux[e] } else { flux[e] };
                        f.max(0.0)
                    })
                    .sum();
            });
    }

    fn max_cfl(&self, dt: f64) -> f64 {
        self.out
            .par_iter()
            .with_min_len(MIN_LEN)
            .zip(self.q.par_iter())
            .map(|(&o, &q)| if q > 0.0 { o * dt / q } else { 0.0 })
            .reduce(|| 0.0, f64::max)
    }

    /// Moves liquid along edges; a vertex whose outflows would exceed its liquid
    /// has all of them scaled down (the flux-limiter that keeps `h ≥ 0`). Each
    /// transfer is one f64 subtracted from one end and added to the other.
    fn apply(&mut self, dt: f64) {
        let graph = &self.graph;
        let (q, out) = (&self.q, &self.out);
        let scale = |v: usize| {
            let o = out[v] * dt;
            if o > LIMIT * q[v] {
                if o > 0.0 {
                    LIMIT * q[v] / o
                } else {
                    0.0
                }
            } else {
                1.0
            }
        };
        self.flux
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .zip(graph.edges.par_iter())
            .for_each(|(f, &[i, j])| {
                let src = if *f > 0.0 { i } else { j };
                *f *= scale(src as usize) * dt;
            });
        let flux = &self.flux;
        self.q
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .enumerate()
            .for_each(|(v, qv)| {
                let mut net = 0.0;
                for (e, second) in graph.vertex_edges(v) {
                    if second {
                        net += flux[e];
                    } else {
                        net -= flux[e];
                    }
                }
                *qv += net;
            });
    }
}
