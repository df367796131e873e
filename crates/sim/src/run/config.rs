//! What a run is configured with, as plain values: a scene file, a Python binding or a
//! Blender add-on fills these in; [`super::SimRun::new`] checks what depends on the
//! loaded meshes (a scheduled bubble exists, the remeshing target).

use crate::dynamics::SimParams;
use crate::foam::FaceLabels;
use crate::thickness::ThicknessParams;
use crate::wire::Wire;
use crate::TriangleSoup;
use glam::DVec3;

/// Remeshing inside the run: every `every` steps (0: never, and no initial remesh),
/// `iterations` outer passes towards `target_edge` (`None`: the loaded mesh's mean
/// edge length, fixed at the start). Foams only: `border_refinement` is the target at
/// the Plateau borders as a fraction of `target_edge`
/// ([`crate::foam::remesh::FoamRemeshParams::border_refinement`]; 1 uniform).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemeshConfig {
    pub every: usize,
    pub iterations: usize,
    pub target_edge: Option<f64>,
    pub border_refinement: f64,
    /// Foams: T1 transitions after each remeshing, `None` (the default): none. With
    /// `Some(t)` a Plateau border shorter than `t` target edges swaps
    /// ([`crate::foam::remesh::T1Params::threshold`]; 0: no swaps) and every invalid
    /// junction is split. Off by default for now: on HGF's six-bubble sample the
    /// films the pops create let the dynamics cross films later (21 crossing pairs
    /// after 1,000 steps, `tests/foam_physics.rs`), until the contact-safe step lands.
    pub t1_threshold: Option<f64>,
}

impl Default for RemeshConfig {
    /// The scene file's defaults (README, `[simulation]`).
    fn default() -> Self {
        Self {
            every: 10,
            iterations: 5,
            target_edge: None,
            border_refinement: crate::foam::remesh::DEFAULT_BORDER_REFINEMENT,
            t1_threshold: None,
        }
    }
}

/// How bubbles pop by themselves and how a pop is shown.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BurstingConfig {
    /// Pop a bubble once its thinnest point is below this (only with a film flow:
    /// without it the thickness never changes); `None`: only scheduled and user pops.
    pub threshold_nm: Option<f64>,
    /// Simulated seconds over which the rupture hole opens in renders; 0: the bubble
    /// vanishes at once.
    pub hole_duration: f64,
}

/// When a scheduled pop fires: after the step that reaches it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BurstTrigger {
    Step(u64),
    Time(f64),
}

/// A scheduled pop of bubble `bubble` (its index in [`RunInput::ior`]'s order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduledBurst {
    pub bubble: usize,
    pub at: BurstTrigger,
}

/// A scheduled burst of a foam's wall between regions `wall[0]` and `wall[1]`
/// (`[[burst]] wall = [a, b]`): with 0 on either side the other region's outer wall
/// bursts (that bubble joins the air), otherwise the inner wall bursts and the two
/// cells coalesce into `wall[0]` ([`super::SimRun::pop_wall`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduledWallBurst {
    pub wall: [u32; 2],
    pub at: BurstTrigger,
}

/// Everything that tunes a run besides its initial geometry.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RunConfig {
    pub params: SimParams,
    pub remesh: RemeshConfig,
    /// The film thickness flow; `None`: the thickness stays as initialised.
    pub film: Option<ThicknessParams>,
    pub bursting: BurstingConfig,
    /// Pops at given steps or times, in the scene's order (its errors name the entry
    /// by this index).
    pub bursts: Vec<ScheduledBurst>,
    /// Foams: walls that burst at given steps or times, in the scene's order.
    pub wall_bursts: Vec<ScheduledWallBurst>,
    /// Scripted velocity (units/s) of the wires of each wire film, indexed like the
    /// values of [`RunInput::wire_film`]: none (or a film past the end) keeps them
    /// still, one moves them all alike, otherwise one per wire in order.
    pub wire_velocity: Vec<Vec<DVec3>>,
    /// A foam's Plateau borders start as channels of this radius (scene units;
    /// cross-section `(√3 − π/2) r²`, see [`crate::thickness::BorderLiquid`]); `None`:
    /// a fifth of the remeshing target edge. Their liquid then follows the film flow.
    pub border_radius: Option<f64>,
    /// Films of different bubbles that come within this distance merge into a wall
    /// ([`crate::foam::merge`]); `None`: bubbles pass through each other. With it,
    /// a run of two or more separate closed bubbles simulates them as one labelled
    /// foam (bubble `k` is region `k + 1`; pops then burst walls).
    pub merge: Option<crate::foam::merge::MergeParams>,
    /// An open film pinches off once its neck (the shortest level curve of the
    /// distance from a rim, [`crate::pinch`]) is shorter than this many remeshing
    /// target edges; `None`: [`crate::pinch::DEFAULT_PINCH_LOOP_EDGES`], 0: never.
    pub pinch_loop_edges: Option<f64>,
    /// Blowing into the film on one ring of each wire film, indexed like the values
    /// of [`RunInput::wire_film`] (none, or a film past the end: not blown); see
    /// [`super::BlowConfig`].
    pub blow: Vec<Option<super::BlowConfig>>,
}

/// The initial geometry of a run, as flat arrays. Vertex `i` belongs to component
/// `component[i]`; each closed component is a bubble that keeps its own volume, each
/// open one a film on wires. With [`RunInput::labels`] the mesh is a foam: its
/// bubbles are the labelled regions, which share walls; components are still the
/// connected pieces ([`TriangleSoup::vertex_components`]), so a cluster is one
/// component with one entry in `ior`.
#[derive(Clone, Debug, Default)]
pub struct RunInput {
    pub soup: TriangleSoup,
    pub component: Vec<u32>,
    /// Per-vertex initial film thickness in nm.
    pub thickness_nm: Vec<f64>,
    /// Film refractive index per component (its length is the number of bubbles).
    pub ior: Vec<f64>,
    /// The wires the open films span, in world space (what the remesher keeps their
    /// boundary vertices on).
    pub wires: Vec<Wire>,
    /// Which wire film each wire belongs to (wire films numbered from 0).
    pub wire_film: Vec<usize>,
    /// Per face of `soup`, the regions on its two sides (a foam); `None`: every
    /// closed component is one bubble, as before foams.
    pub labels: Option<FaceLabels>,
    /// Per-vertex initial velocity (scene units/s); empty: at rest.
    pub velocities: Vec<DVec3>,
}
