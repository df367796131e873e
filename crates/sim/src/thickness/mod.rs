//! Per-vertex soap-film thickness `h` (nanometres) on the simulated surface.
//!
//! The field is stored as the liquid amount per vertex, `q_i = h_i·A_i` (A_i the
//! barycentric lumped area, the same area the remesher's `Conserved` transfer
//! uses), and evolved by a finite-volume scheme on mesh edges: every flux is taken
//! from one vertex and given to the other, so `Σ q = ∫h dA` is conserved to
//! round-off by transport, and `h = q/A` with the *current* areas keeps it
//! conserved while the surface stretches. The stretch is shared evenly over each
//! connected piece of film (each vertex's liquid is not carried with it: the mesh's
//! vertices slide along the surface, see `transport`). Terms: lubrication drainage (tangential
//! gravity, flow ∝ h³), swirl advection by a curl-noise stream function (exactly
//! discretely divergence-free), Marangoni-like smoothing (diffusion) and uniform
//! evaporation (the one term that removes liquid). A per-vertex limiter keeps
//! `h ≥ 0`. Where `h` drops below [`BLACK_FILM_NM`] the film renders black.
//!
//! Open films (meshes with boundary edges, e.g. on a wire frame) need little
//! special: every flux runs between two vertices of the film, so none crosses the
//! rim, and a boundary edge simply has one face where an interior edge has two.
//! What the rim cannot hold (beyond `wire_thickness_nm`) the wire's meniscus takes.
//!
//! Foams add a reservoir: each Plateau border holds liquid of its own
//! ([`BorderLiquid`], `border`), fed by the films beyond
//! [`ThicknessParams::border_thickness_nm`] and drained along the border network;
//! films plus borders are conserved.
//!
//! The update has to stay a small fraction of a simulation step (issue 7), so it
//! is three flat parallel passes (see `transport`), the swirl's noise is resampled
//! only when the surface has moved by a fraction of its feature size, and the film
//! is advanced only every few steps while that still resolves it (`cadence`).

mod border;
mod cadence;
mod edges;
mod noise;
mod stats;
mod transfer;
mod transport;

pub use border::{
    border_cross_section, border_radius, BorderLiquid, BorderSnapshot, PLATEAU_AREA_FACTOR,
};
pub use cadence::{FilmCadence, CADENCE_CFL, CADENCE_EVAPORATION, CADENCE_PHASE};
pub use noise::gradient_noise;
pub use stats::{thickness_stats, ThicknessStats};
pub use transfer::nearest_values;
pub use transport::{StepInfo, ThicknessSolver};

use glam::DVec3;
use thiserror::Error;

/// Below this the film reflects almost nothing (destructive interference of the
/// two faces): "black film".
pub const BLACK_FILM_NM: f64 = 30.0;

/// Thickness scale at which [`ThicknessParams::drainage`] is quoted (1 µm).
pub const DRAINAGE_REFERENCE_NM: f64 = 1000.0;

/// Problems with thickness input; nothing here panics on bad data.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ThicknessError {
    #[error("film thickness: {what} has {got} entries but the mesh has {expected} vertices")]
    LengthMismatch {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("film thickness: mesh has {vertices} vertices / {faces} triangles but the edge lists were built for {built_vertices} / {built_faces}; call on_topology_change after remeshing")]
    StaleTopology {
        vertices: usize,
        faces: usize,
        built_vertices: usize,
        built_faces: usize,
    },
    #[error("film thickness: vertex {vertex} has thickness {value} nm (must be finite and ≥ 0)")]
    InvalidThickness { vertex: usize, value: f64 },
    #[error("film thickness: parameter {name} = {value} is invalid ({why})")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("film thickness: mesh topology: {0}")]
    Topology(#[from] crate::geometry::TopologyError),
}

/// Coefficients of the thickness evolution. Lengths are scene units, time seconds,
/// thickness nanometres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ThicknessParams {
    /// Mean drainage speed (scene units/s) of a [`DRAINAGE_REFERENCE_NM`] film per
    /// unit tangential gravity (scene units/s²); speed scales as h², flux as h³
    /// (lubrication: `ρ g h² / 3μ`, ≈ 3.3e-4 s for water in metres).
    pub drainage: f64,
    /// Typical swirl speed (scene units/s).
    pub swirl_strength: f64,
    /// Feature size of the swirl (scene units).
    pub swirl_scale: f64,
    /// Angular rate (rad/s) at which the swirl pattern morphs into a new one.
    pub swirl_speed: f64,
    /// Marangoni-like smoothing diffusivity (scene units²/s).
    pub diffusion: f64,
    /// Uniform thinning rate (nm/s); removes liquid.
    pub evaporation_rate: f64,
    /// Seed of the swirl noise.
    pub seed: u64,
    /// Upper bound on explicit substeps per step (chosen from a CFL estimate).
    pub max_substeps: u32,
    /// Gravity that drains the film (scene units/s²); `None`: the simulation's. Real
    /// films are far too light for gravity to bend them, yet it drains them: a film on
    /// a wire wants drainage without the mesh sagging under the dynamics' gravity.
    pub gravity: Option<[f64; 3]>,
    /// Thickest an open film gets at its wire (nm): liquid beyond it drains into
    /// the wire's meniscus (the Plateau border along the frame, a reservoir far
    /// larger than the film) and leaves the film, as evaporation does; without it
    /// drainage piles the liquid into the lowest rim vertex. `None`: the rim keeps
    /// all liquid (∫h dA then conserved on open films too).
    pub wire_thickness_nm: Option<f64>,
    /// Most dynamics steps one film update may span (see [`FilmCadence`]: it waits
    /// only while the flow stays resolved); 1 advances the film every step.
    pub max_steps_per_update: u32,
    /// Foams: thickest a film gets where it meets a Plateau border (nm). The border's
    /// liquid is at a lower pressure than the film's (`γ/r` below the gas), so film
    /// liquid beyond this is sucked into the border's reservoir (see [`BorderLiquid`]);
    /// `None`: films and borders keep their own liquid.
    pub border_thickness_nm: Option<f64>,
    /// Foams: drainage coefficient `k` of the liquid along the Plateau borders
    /// (s/units²): a border of cross-section `a` carries `k (g·t̂) a²` units³/s
    /// down its tangent `t̂` (Poiseuille flow in the channel: `ρ/(fμ)` with the
    /// geometric factor f ≈ 50, ≈ 2 s/cm² for water). The default, 200, is water's
    /// flow with 1 unit = 1 cm under the scenes' gravity of 9.81 units/s² (a hundredth
    /// of g in cm/s², hence 100 × 2). 0: the borders' liquid stays put.
    pub border_drainage: f64,
    /// Foams: capillary coefficient `c` of the border flow (units³/s²): the flux
    /// gains `−k c √a ∂a/∂s`, liquid pushed from fat border sections to thin ones, so
    /// it does not pile up in the lowest vertex (`γ√(√3 − π/2)/2ρ` ≈ 6 cm³/s² for
    /// water, divided by the 100 in `border_drainage`'s default; the foam drainage
    /// equation of Verbist, Weaire & Kraynik 1996).
    pub border_capillarity: f64,
    /// Length of one scene unit in metres (default 0.01: 1 unit = 1 cm). Only the
    /// conversion of film liquid (nm × units²) into border liquid (units³) needs it.
    pub scene_unit_m: f64,
}

impl Default for ThicknessParams {
    fn default() -> Self {
        Self {
            drainage: 3.3e-4,
            swirl_strength: 0.05,
            swirl_scale: 0.3,
            swirl_speed: 0.5,
            diffusion: 1e-4,
            evaporation_rate: 0.0,
            seed: 1,
            max_substeps: 8,
            gravity: None,
            max_steps_per_update: 4,
            wire_thickness_nm: Some(3000.0),
            border_thickness_nm: Some(1000.0),
            border_drainage: 200.0,
            border_capillarity: 0.06,
            scene_unit_m: 0.01,
        }
    }
}

impl ThicknessParams {
    /// Scene units per nanometre: film liquid `h·A` (nm × units²) times this is a
    /// volume in units³.
    pub fn nm_to_units(&self) -> f64 {
        1e-9 / self.scene_unit_m
    }

    pub fn validate(&self) -> Result<(), ThicknessError> {
        let bad = |name, value, why| Err(ThicknessError::InvalidParameter { name, value, why });
        for (name, v) in [
            ("drainage", self.drainage),
            ("swirl_strength", self.swirl_strength),
            ("swirl_scale", self.swirl_scale),
            ("swirl_speed", self.swirl_speed),
            ("diffusion", self.diffusion),
            ("evaporation_rate", self.evaporation_rate),
        ] {
            if !v.is_finite() {
                return bad(name, v, "not finite");
            }
        }
        if self.drainage < 0.0 {
            return bad("drainage", self.drainage, "must be ≥ 0");
        }
        if let Some(g) = self.gravity {
            if let Some(&v) = g.iter().find(|v| !v.is_finite()) {
                return bad("gravity", v, "not finite");
            }
        }
        if let Some(w) = self.wire_thickness_nm {
            if !(w.is_finite() && w >= 0.0) {
                return bad("wire_thickness_nm", w, "must be finite and ≥ 0");
            }
        }
        if let Some(w) = self.border_thickness_nm {
            if !(w.is_finite() && w >= 0.0) {
                return bad("border_thickness_nm", w, "must be finite and ≥ 0");
            }
        }
        for (name, v) in [
            ("border_drainage", self.border_drainage),
            ("border_capillarity", self.border_capillarity),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "must be finite and ≥ 0");
            }
        }
        if !(self.scene_unit_m.is_finite() && self.scene_unit_m > 0.0) {
            return bad("scene_unit_m", self.scene_unit_m, "must be finite and > 0");
        }
        if self.max_steps_per_update == 0 {
            return bad("max_steps_per_update", 0.0, "must be ≥ 1");
        }
        if self.diffusion < 0.0 {
            return bad("diffusion", self.diffusion, "must be ≥ 0");
        }
        if self.evaporation_rate < 0.0 {
            return bad("evaporation_rate", self.evaporation_rate, "must be ≥ 0");
        }
        if self.swirl_strength != 0.0 && self.swirl_scale <= 0.0 {
            return bad("swirl_scale", self.swirl_scale, "must be > 0");
        }
        Ok(())
    }
}

/// How the thickness starts out.
#[derive(Clone, Debug, PartialEq)]
pub enum ThicknessInit {
    Uniform(f64),
    /// `mean + amplitude·noise(x/scale)` nm, clamped at 0.
    Noise {
        mean: f64,
        amplitude: f64,
        scale: f64,
        seed: u64,
    },
    /// From a scene file, one value per vertex.
    PerVertex(Vec<f64>),
}

impl ThicknessInit {
    /// Per-vertex thickness (nm) for `positions`.
    pub fn build(&self, positions: &[DVec3]) -> Result<Vec<f64>, ThicknessError> {
        let h = match self {
            ThicknessInit::Uniform(h) => vec![*h; positions.len()],
            ThicknessInit::Noise {
                mean,
                amplitude,
                scale,
                seed,
            } => {
                if !(*scale > 0.0 && scale.is_finite()) {
                    return Err(ThicknessError::InvalidParameter {
                        name: "noise scale",
                        value: *scale,
                        why: "must be finite and > 0",
                    });
                }
                positions
                    .iter()
                    .map(|&p| (mean + amplitude * gradient_noise(*seed, p / *scale)).max(0.0))
                    .collect()
            }
            ThicknessInit::PerVertex(v) => {
                if v.len() != positions.len() {
                    return Err(ThicknessError::LengthMismatch {
                        what: "per-vertex initial thickness",
                        got: v.len(),
                        expected: positions.len(),
                    });
                }
                v.clone()
            }
        };
        validate_thickness(&h)?;
        Ok(h)
    }
}

/// Runs every step over every vertex, so the common all-valid case is one
/// parallel `all`; only a failure pays for finding the first bad vertex.
pub(crate) fn validate_thickness(h: &[f64]) -> Result<(), ThicknessError> {
    use rayon::prelude::*;
    let valid = |v: &f64| v.is_finite() && *v >= 0.0;
    if h.par_iter().with_min_len(16384).all(valid) {
        return Ok(());
    }
    match h.iter().position(|v| !valid(v)) {
        Some(vertex) => Err(ThicknessError::InvalidThickness {
            vertex,
            value: h[vertex],
        }),
        None => Ok(()),
    }
}
