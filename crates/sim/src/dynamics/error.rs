//! Simulation errors.

use crate::geometry::TopologyError;
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    #[error(transparent)]
    Topology(#[from] TopologyError),
    #[error("simulation: {what} has {got} entries but the mesh has {expected} vertices")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("simulation: triangle {face} spans components {a} and {b}")]
    FaceSpansComponents { face: usize, a: u32, b: u32 },
    #[error("simulation: component {component} encloses volume {volume} (needs a closed, outward-oriented surface)")]
    NonPositiveVolume { component: usize, volume: f64 },
    #[error("simulation: {expected} target volumes needed (one per component), got {got}")]
    TargetVolumeCount { expected: usize, got: usize },
    #[error("simulation: no component {component} (the mesh has {count})")]
    NoComponent { component: u32, count: usize },
    #[error("simulation: the mesh has no triangles")]
    EmptyMesh,
    #[error("simulation: bad parameters: {0}")]
    InvalidParams(String),
    #[error("simulation: pinned vertex {vertex} was moved to a non-finite position")]
    NonFinitePinned { vertex: u32 },
    #[error("simulation: blew up at step {step}: {reason}")]
    BlowUp { step: u64, reason: String },
}
