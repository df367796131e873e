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
    #[error("simulation: foam labels: {0}")]
    Foam(#[from] crate::foam::FoamError),
    #[error("simulation: region {region} spans components {a} and {b} (at face {face}); each bubble must lie in one connected piece")]
    RegionSpansComponents {
        region: u32,
        face: usize,
        a: u32,
        b: u32,
    },
    #[error("simulation: region {region} encloses volume {volume} (needs a closed region, faces labelled with their normal pointing out of it)")]
    NonPositiveRegionVolume { region: u32, volume: f64 },
    #[error("simulation: {expected} region targets needed (one per region id, the outside's ignored), got {got}")]
    RegionTargetCount { expected: usize, got: usize },
    #[error("simulation: bubble {region} never reaches the outside through its neighbours, so its volume cannot be corrected")]
    DetachedRegion { region: u32 },
    #[error("simulation: the mesh is a foam; {0} needs face labels (use the labelled variant)")]
    LabelsRequired(&'static str),
    #[error("simulation: {0} needs face labels, and this simulation has none")]
    NotAFoam(&'static str),
    #[error("simulation: blew up at step {step}: {reason}")]
    BlowUp { step: u64, reason: String },
}
