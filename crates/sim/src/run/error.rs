//! Why a run could not be built or stepped. The texts are what `bubble` prints after
//! the scene's name (tests/cli_burst.rs and the run tests compare some verbatim).

use crate::dynamics::SimError;
use crate::io::MeshIoError;
use crate::mesh::MeshError;
use crate::thickness::ThicknessError;
use thiserror::Error;

/// The context strings say where in the run the inner error arose; none of them is a
/// `source`, so `{:#}` prints each message once.
#[derive(Debug, Error)]
pub enum RunError {
    #[error("[[burst]] {entry}: bubble {bubble} does not exist (the scene has {count} bubble{}, numbered from 0)", plural(.count))]
    NoSuchBubble {
        entry: usize,
        bubble: usize,
        count: usize,
    },
    #[error("target_edge must be positive, got {0}")]
    TargetEdge(f64),
    #[error("border_radius must be finite and >= 0, got {0}")]
    BorderRadius(f64),
    #[error("t1_threshold must be finite and >= 0, got {0}")]
    T1Threshold(f64),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Thickness(#[from] ThicknessError),
    #[error("{what}: {err}")]
    SimAt { what: String, err: SimError },
    #[error("{what}: {err}")]
    ThicknessAt { what: String, err: ThicknessError },
    #[error("remeshing failed: {0}")]
    Remesh(MeshError),
    #[error("{0}")]
    Params(String),
    #[error(transparent)]
    Io(#[from] MeshIoError),
    /// A foam's wall could not burst ([`crate::foam::burst`]).
    #[error("{what}: {err}")]
    FoamBurst {
        what: String,
        err: crate::foam::burst::BurstError,
    },
    /// A `[[burst]]` entry names a wall or bubble the foam does not have.
    #[error("[[burst]] {what}: {why}")]
    NoSuchWall { what: String, why: String },
    /// [`super::remesh_simulation`] was given a foam, or
    /// [`super::remesh_foam_simulation`] a plain mesh.
    #[error("remesh_simulation is for plain meshes and remesh_foam_simulation for foams")]
    FoamRemesh,
    #[error("remeshing the foam failed: {0}")]
    FoamRemesher(crate::foam::remesh::FoamRemeshError),
}

fn plural(n: &usize) -> &'static str {
    if *n == 1 {
        ""
    } else {
        "s"
    }
}

/// Puts a context in front of a simulation or film error.
pub(crate) trait Context<T> {
    fn at(self, what: impl FnOnce() -> String) -> Result<T, RunError>;
}

impl<T> Context<T> for Result<T, SimError> {
    fn at(self, what: impl FnOnce() -> String) -> Result<T, RunError> {
        self.map_err(|err| RunError::SimAt { what: what(), err })
    }
}

impl<T> Context<T> for Result<T, ThicknessError> {
    fn at(self, what: impl FnOnce() -> String) -> Result<T, RunError> {
        self.map_err(|err| RunError::ThicknessAt { what: what(), err })
    }
}
