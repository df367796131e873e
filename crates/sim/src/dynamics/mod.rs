//! Soap-film dynamics: surface tension as `σ L x` with the cotangent Laplacian,
//! integrated semi-implicitly (symplectic Euler) or implicitly (HGF-style backward Euler),
//! with per-bubble volume correction (per region for foams) and blow-up detection.

mod chunks;
mod dense;
mod error;
mod params;
mod passes;
mod pressure;
mod region_volumes;
mod regions;
mod removal;
mod report;
mod simulation;

pub use error::SimError;
pub use params::{Dt, Integrator, SimParams, VolumeCorrection};
pub use removal::RemovedComponent;
pub use report::StepReport;
pub use simulation::Simulation;
