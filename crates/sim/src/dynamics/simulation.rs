//! The simulation state and its time step.

use super::chunks::{sum_blocks, ChunkFlags, Chunking};
use super::error::SimError;
use super::params::{Dt, Integrator, SimParams, VolumeCorrection};
use super::passes::{self, CgVectors, MeshView, StepCoeffs, FACE_STRIDE};
use super::pressure::region_pressures;
use super::region_volumes::{Foam, FoamFailure};
use super::report::StepReport;
use crate::contact::{ContactGuard, Verdict};
use crate::foam::{FaceLabels, LabelledSoup};
use crate::geometry::{component_volumes, Topology, VertexGeometry, NEXT};
use crate::soup::TriangleSoup;
use glam::DVec3;
use rayon::prelude::*;
use std::time::Instant;

/// Most Newton iterations the normal volume correction may take (it needs 2–3).
const MAX_VOLUME_ITERATIONS: u32 = 50;
/// Fraction of the semi-implicit stability limit `Dt::Auto` takes.
const AUTO_SAFETY: f64 = 0.5;
/// `Dt::Auto` for the implicit integrator, in units of the semi-implicit limit: it is
/// stable at any step, so this is an accuracy choice (about 20 × the auto step).
const AUTO_IMPLICIT_FACTOR: f64 = 10.0;
/// Largest displacement `Dt::Auto` lets a vertex make in one step, in units of its
/// local edge length `√mᵢ`. The stability limit only bounds the linearised
/// oscillation; at sharp features (the bunny's ears, slivers) the curvature force
/// `σ κ` is so large that a stable step still carries a vertex across its
/// neighbours and folds the film. A quarter edge cannot invert a triangle of
/// reasonable shape, and a smooth relaxing bubble moves far less than that. The
/// local scale matters: measured against the mean edge instead, slivers keep
/// folding and the halving retries drive the step far lower.
const AUTO_MAX_MOVE: f64 = 0.25;
/// Attempts `Dt::Auto` makes with a shorter step before reporting a blow-up.
const AUTO_RETRIES: u32 = 8;
/// How fast `Dt::Auto` returns to the full step after it had to shorten one.
const AUTO_GROWTH: f64 = 1.25;
/// A foam's automatic step stays this far below the last step that failed. Foams
/// are held back by their slivers (a step long enough to invert one fails after its
/// integration and face pass, most of a step's cost), not by stability, and
/// growing by [`AUTO_GROWTH`] after each halving failed every four steps or so on
/// HGF's sample and `cluster:20` (16% and 31% of steps retried); below a ceiling
/// that relaxes by [`AUTO_CEILING_RELAX`] per step, about one in twenty. Plain
/// meshes have no ceiling (their steps stay as they were).
const AUTO_CEILING_MARGIN: f64 = 0.8;
/// Growth per committed step of [`AUTO_CEILING_MARGIN`]'s ceiling.
const AUTO_CEILING_RELAX: f64 = 1.01;
/// `Dt::Auto` attempts a step beyond the contact allowances may make before it goes
/// back to its first length and has its offending vertices clamped (see
/// [`Simulation::step`]), the first attempt included: 0 clamps at once. It was 1,
/// which only computed every such step twice: the first attempt handed it back,
/// and the second, clamping, went back to the first's length (a shortened attempt
/// needs 2). On `cluster:20` that was about one whole step in vain every step (96
/// in 100) for the same committed states.
const CONTACT_RETRIES: u32 = 0;
/// Least factor one contact retry shortens the step by.
const CONTACT_MIN_FACTOR: f64 = 0.25;
/// The excess over the contact allowances below which an attempt is handed back to
/// be shortened: any, without `clamp`. (Going straight to the exact test and clamp
/// when even the shortest retry could not bring a step inside saved two attempts
/// per pressed step, but clamped more and left HGF's sample at 1.40° after 1000
/// steps against 1.31°, over `foam_physics`'s bound.)
fn shorten_below(clamp: bool) -> f64 {
    if clamp {
        0.0
    } else {
        f64::INFINITY
    }
}
/// Volume solves after a clamped foam step, each held to the allowances again.
const CONTACT_RESOLVES: usize = 4;

/// Soap-film dynamics on compact arrays: `M ẍ = σ L x + M g − γ M ẋ` with the
/// enclosed volume of every closed component held at its target.
///
/// A component with boundary edges (an edge of one triangle) is an open film
/// spanning a wire: it encloses nothing, so it has no volume constraint (its target
/// volume is 0 and ignored), and its boundary vertices are pinned — velocity 0,
/// position held bit for bit — until [`Simulation::move_pinned`] moves the wire.
///
/// A step writes the new positions into a scratch buffer and commits them only
/// after they passed the blow-up checks, so a failed step leaves the state exactly
/// as it was.
///
/// A foam ([`Simulation::with_labels`]) is the same soup with a pair of regions per
/// face. Surface tension is unchanged (the cotangent Laplacian summed over every
/// incident face is the area gradient of a non-manifold surface too); the volume
/// constraint holds per region instead of per component, by HGF's area-matrix solve
/// (`region_volumes.rs`). Without labels none of that code runs.
#[derive(Clone, Debug)]
pub struct Simulation {
    positions: Vec<DVec3>,
    velocities: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    component_of_vertex: Vec<u32>,
    num_components: usize,
    /// Per component: has boundary edges (an open film, no volume constraint).
    open: Vec<bool>,
    /// Boundary vertices, ascending.
    pinned: Vec<u32>,
    /// Per vertex: in `pinned`. Empty when nothing is pinned (closed bubbles pay
    /// neither the byte per vertex nor the test in the passes).
    pinned_mask: Vec<bool>,
    target_volumes: Vec<f64>,
    /// Per component: the volume a blown open film is held at
    /// ([`Simulation::hold_open_volume`]); `None` for free films and closed bubbles.
    held_open: Vec<Option<f64>>,
    params: SimParams,
    time: f64,
    step: u64,
    topology: Topology,
    anchors: Vec<u32>,
    vertex_counts: Vec<f64>,
    /// Volumes and areas per component at the committed state.
    volumes: Vec<f64>,
    areas: Vec<f64>,
    /// Gershgorin bound of `M⁻¹ L` at (about) the current positions; `None` once
    /// positions were edited from outside.
    lambda_max: Option<f64>,
    /// Fraction of the `Dt::Auto` step to try next (≤ 1): remembers that the last
    /// step had to be shortened, so the next one does not start with a failure.
    auto_scale: f64,
    /// A foam's `Dt::Auto` step that last failed (∞: none), relaxed by
    /// [`AUTO_CEILING_RELAX`] per step: see [`AUTO_CEILING_MARGIN`].
    dt_ceiling: f64,
    scratch: Scratch,
    /// The face labels and region volumes of a foam; `None` for unlabelled meshes.
    foam: Option<Box<Foam>>,
    /// Reference positions and allowances of the collision-safe step
    /// (`SimParams::collision_safe`).
    contact: ContactGuard,
}

/// Why one attempt at a step was not committed.
enum Failure {
    Error(SimError),
    /// A vertex would move `distance` local edge lengths, more than allowed.
    TooFar {
        distance: f64,
        step: u64,
    },
    /// A vertex would leave its fresh contact allowance by this factor.
    Contact {
        ratio: f64,
    },
}

#[derive(Clone, Debug, Default)]
struct Scratch {
    xn: Vec<DVec3>,
    normals: Vec<DVec3>,
    p: Vec<DVec3>,
    ap: Vec<DVec3>,
    diag: Vec<f32>,
    acc: Vec<f64>,
    flags: Vec<ChunkFlags>,
    comp_sums: Vec<f64>,
    /// `[cx, cy, cz, scale, normal step]` per component.
    comp_corr: Vec<[f64; 5]>,
    comp_volumes: Vec<f64>,
    comp_areas: Vec<f64>,
}

struct Validated {
    topology: Topology,
    num_components: usize,
    open: Vec<bool>,
    pinned: Vec<u32>,
    pinned_mask: Vec<bool>,
    anchors: Vec<u32>,
    vertex_counts: Vec<f64>,
    volumes: Vec<f64>,
    areas: Vec<f64>,
}

/// With `labelled`, the per-component volumes are left at 0 for the foam's region
/// volumes to fill in: a foam's inner walls make the plain winding sum meaningless.
fn validate(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    component_of_vertex: &[u32],
    labelled: bool,
) -> Result<Validated, SimError> {
    let n = positions.len();
    if component_of_vertex.len() != n {
        return Err(SimError::LengthMismatch {
            what: "component_of_vertex",
            expected: n,
            got: component_of_vertex.len(),
        });
    }
    if triangles.is_empty() {
        return Err(SimError::EmptyMesh);
    }
    let topology = Topology::new(n, triangles)?;
    for (face, t) in triangles.iter().enumerate() {
        let a = component_of_vertex[t[0] as usize];
        for &v in &t[1..] {
            let b = component_of_vertex[v as usize];
            if a != b {
                return Err(SimError::FaceSpansComponents { face, a, b });
            }
        }
    }
    let num_components = component_of_vertex
        .iter()
        .map(|&c| c as usize + 1)
        .max()
        .unwrap_or(0);
    let mut anchors = vec![u32::MAX; num_components];
    let mut vertex_counts = vec![0.0; num_components];
    for (v, &c) in component_of_vertex.iter().enumerate() {
        if anchors[c as usize] == u32::MAX {
            anchors[c as usize] = v as u32;
        }
        vertex_counts[c as usize] += 1.0;
    }
    let pinned = boundary_vertices(triangles, &topology);
    let mut open = vec![false; num_components];
    for &v in &pinned {
        open[component_of_vertex[v as usize] as usize] = true;
    }
    // An open film's volume is measured from a rim vertex: with a flat wire that is
    // the volume between the film and the wire's disc (what blowing holds).
    let mut on_rim = vec![false; num_components];
    for &v in &pinned {
        let c = component_of_vertex[v as usize] as usize;
        if !on_rim[c] {
            on_rim[c] = true;
            anchors[c] = v;
        }
    }
    let mut pinned_mask = Vec::new();
    if !pinned.is_empty() {
        pinned_mask = vec![false; n];
        for &v in &pinned {
            pinned_mask[v as usize] = true;
        }
    }
    let mut volumes = if labelled {
        vec![0.0; num_components]
    } else {
        component_volumes(positions, triangles, component_of_vertex, num_components)
    };
    for (component, volume) in volumes.iter_mut().enumerate().filter(|_| !labelled) {
        if open[component] {
            *volume = 0.0;
        } else if !(*volume > 0.0 && volume.is_finite()) {
            return Err(SimError::NonPositiveVolume {
                component,
                volume: *volume,
            });
        }
    }
    let mut areas = vec![0.0; num_components];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        areas[component_of_vertex[t[0] as usize] as usize] += 0.5 * (b - a).cross(c - a).length();
    }
    Ok(Validated {
        topology,
        num_components,
        open,
        pinned,
        pinned_mask,
        anchors,
        vertex_counts,
        volumes,
        areas,
    })
}

impl Simulation {
    /// Starts at rest with default parameters; the target volumes are the
    /// initial volumes.
    pub fn new(soup: TriangleSoup, component_of_vertex: Vec<u32>) -> Result<Self, SimError> {
        Self::with_params(soup, component_of_vertex, SimParams::default())
    }

    pub fn with_params(
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        params: SimParams,
    ) -> Result<Self, SimError> {
        Self::build(soup, component_of_vertex, params, false)
    }

    /// A foam: `labels.labels[f]` are the regions on the two sides of triangle `f`
    /// (the normal points out of the first), checked against every invariant of
    /// [`LabelledSoup::validate`]. Every region ≥ 1 that bounds a face is a closed
    /// bubble held at its initial volume; region 0, the outside, is open. Components
    /// are the connected pieces of the surface as for plain meshes (a cluster is one);
    /// a region must not span two of them.
    pub fn with_labels(
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        labels: FaceLabels,
        params: SimParams,
    ) -> Result<Self, SimError> {
        let foam = LabelledSoup::from_parts(soup, labels);
        foam.validate()?;
        let (soup, labels) = foam.split();
        let mut sim = Self::build(soup, component_of_vertex, params, true)?;
        sim.attach_labels(labels, None)?;
        Ok(sim)
    }

    fn build(
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        params: SimParams,
        labelled: bool,
    ) -> Result<Self, SimError> {
        params.validate().map_err(SimError::InvalidParams)?;
        let v = validate(
            &soup.positions,
            &soup.triangles,
            &component_of_vertex,
            labelled,
        )?;
        let n = soup.positions.len();
        let mut sim = Self {
            velocities: vec![DVec3::ZERO; n],
            positions: soup.positions,
            triangles: soup.triangles,
            component_of_vertex,
            num_components: v.num_components,
            open: v.open,
            pinned: v.pinned,
            pinned_mask: v.pinned_mask,
            target_volumes: v.volumes.clone(),
            held_open: vec![None; v.num_components],
            params,
            time: 0.0,
            step: 0,
            topology: v.topology,
            anchors: v.anchors,
            vertex_counts: v.vertex_counts,
            volumes: v.volumes,
            areas: v.areas,
            lambda_max: None,
            auto_scale: 1.0,
            dt_ceiling: f64::INFINITY,
            scratch: Scratch::default(),
            foam: None,
            contact: ContactGuard::default(),
        };
        sim.size_scratch();
        Ok(sim)
    }

    /// Builds the foam state for the current mesh (region targets: `targets`, or the
    /// measured volumes) and derives the per-component figures from it.
    fn attach_labels(
        &mut self,
        labels: FaceLabels,
        targets: Option<Vec<f64>>,
    ) -> Result<(), SimError> {
        let foam = Foam::new(&self.view(), &self.positions, labels, targets)?;
        let (volumes, areas, component_targets) = foam.component_totals(self.num_components);
        self.volumes = volumes;
        self.areas = areas;
        self.target_volumes = component_targets;
        self.foam = Some(Box::new(foam));
        Ok(())
    }

    /// Swaps in a new mesh (after remeshing) and rebuilds the topology cache.
    /// Target volumes are kept when `target_volumes` is `None` and the number of
    /// components did not change. Open films and their pinned boundary vertices
    /// are found afresh from the new triangles (velocities of pinned vertices are
    /// zeroed), so whatever the remesher put on the boundary is held from now on.
    pub fn replace_mesh(
        &mut self,
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        velocities: Vec<DVec3>,
        target_volumes: Option<Vec<f64>>,
    ) -> Result<(), SimError> {
        if self.foam.is_some() {
            return Err(SimError::LabelsRequired("replace_mesh"));
        }
        let n = soup.positions.len();
        if velocities.len() != n {
            return Err(SimError::LengthMismatch {
                what: "velocities",
                expected: n,
                got: velocities.len(),
            });
        }
        let v = validate(
            &soup.positions,
            &soup.triangles,
            &component_of_vertex,
            false,
        )?;
        let targets = match target_volumes {
            Some(t) => t,
            None => self.target_volumes.clone(),
        };
        check_targets(&targets, &v.open)?;
        // Blown films stay blown when the components are the same ones.
        if self.held_open.len() != v.num_components {
            self.held_open = vec![None; v.num_components];
        }
        for (held, &open) in self.held_open.iter_mut().zip(&v.open) {
            if !open {
                *held = None;
            }
        }
        self.install_mesh(soup, component_of_vertex, velocities, v);
        self.target_volumes = targets;
        self.size_scratch();
        Ok(())
    }

    /// Takes a validated mesh: its arrays, the structure derived from it and its
    /// measured volumes, with pinned vertices at rest. What [`Self::replace_mesh`] and
    /// [`Self::replace_foam_mesh`] share; targets and scratch are theirs to set.
    fn install_mesh(
        &mut self,
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        velocities: Vec<DVec3>,
        v: Validated,
    ) {
        self.positions = soup.positions;
        self.triangles = soup.triangles;
        self.velocities = velocities;
        for &i in &v.pinned {
            self.velocities[i as usize] = DVec3::ZERO;
        }
        self.component_of_vertex = component_of_vertex;
        self.num_components = v.num_components;
        self.open = v.open;
        self.pinned = v.pinned;
        self.pinned_mask = v.pinned_mask;
        self.topology = v.topology;
        self.anchors = v.anchors;
        self.vertex_counts = v.vertex_counts;
        self.volumes = v.volumes;
        self.areas = v.areas;
        self.lambda_max = None;
        self.contact.invalidate();
    }

    /// [`Simulation::replace_mesh`] for a foam (the remesher's): the new mesh comes
    /// with its face labels. Region targets are kept when `region_targets` is `None`
    /// (the region count must then be unchanged; a simulation that had no labels
    /// takes the measured volumes). The labels are checked per face (count, ranges,
    /// two distinct sides) and every closed region must enclose a positive volume;
    /// the full closure check of [`Simulation::with_labels`] is the remesher's to
    /// keep, as it runs every few steps.
    pub fn replace_foam_mesh(
        &mut self,
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        labels: FaceLabels,
        velocities: Vec<DVec3>,
        region_targets: Option<Vec<f64>>,
    ) -> Result<(), SimError> {
        let n = soup.positions.len();
        if velocities.len() != n {
            return Err(SimError::LengthMismatch {
                what: "velocities",
                expected: n,
                got: velocities.len(),
            });
        }
        let checked = LabelledSoup::from_parts(soup, labels);
        checked.check_labels()?;
        let (soup, labels) = checked.split();
        let targets = match (region_targets, &self.foam) {
            (Some(t), _) => Some(t),
            (None, Some(foam)) => Some(foam.targets.clone()),
            (None, None) => None,
        };
        let v = validate(&soup.positions, &soup.triangles, &component_of_vertex, true)?;
        // Build everything before touching `self`, so an error leaves it as it was.
        let mut next = self.clone_without_mesh();
        next.held_open = vec![None; v.num_components];
        next.install_mesh(soup, component_of_vertex, velocities, v);
        next.attach_labels(labels, targets)?;
        next.size_scratch();
        *self = next;
        Ok(())
    }

    /// A copy of the parameters, clock and step control with empty mesh arrays and
    /// scratch, for [`Simulation::replace_foam_mesh`] to fill.
    fn clone_without_mesh(&self) -> Self {
        Self {
            positions: Vec::new(),
            velocities: Vec::new(),
            triangles: Vec::new(),
            component_of_vertex: Vec::new(),
            num_components: 0,
            open: Vec::new(),
            pinned: Vec::new(),
            pinned_mask: Vec::new(),
            target_volumes: Vec::new(),
            held_open: Vec::new(),
            params: self.params,
            time: self.time,
            step: self.step,
            topology: Topology::default(),
            anchors: Vec::new(),
            vertex_counts: Vec::new(),
            volumes: Vec::new(),
            areas: Vec::new(),
            lambda_max: None,
            auto_scale: self.auto_scale,
            dt_ceiling: f64::INFINITY,
            scratch: Scratch::default(),
            foam: None,
            contact: ContactGuard::default(),
        }
    }

    fn size_scratch(&mut self) {
        // Producers grow their vectors by doubling; the state should hold no slack.
        self.positions.shrink_to_fit();
        self.velocities.shrink_to_fit();
        self.triangles.shrink_to_fit();
        self.component_of_vertex.shrink_to_fit();
        self.pinned.shrink_to_fit();
        self.pinned_mask.shrink_to_fit();
        let n = self.positions.len();
        let nc = self.num_components.max(1);
        let s = &mut self.scratch;
        s.xn.resize(n, DVec3::ZERO);
        s.normals.resize(n, DVec3::ZERO);
        if self.params.integrator == Integrator::Implicit {
            s.p.resize(n, DVec3::ZERO);
            s.ap.resize(n, DVec3::ZERO);
            s.diag.resize(n, 1.0);
        } else {
            s.p = Vec::new();
            s.ap = Vec::new();
            s.diag = Vec::new();
        }
        let cv = Chunking::new(n, nc);
        let cf = Chunking::new(self.triangles.len(), nc);
        s.acc
            .resize((cv.count * nc * 4).max(cf.count * nc * FACE_STRIDE), 0.0);
        s.flags.resize(
            cv.count.max(cf.count).max(Chunking::new(n, 1).count),
            ChunkFlags::default(),
        );
        s.comp_sums.resize(nc * FACE_STRIDE, 0.0);
        s.comp_corr.resize(nc, [0.0; 5]);
        s.comp_volumes.resize(self.num_components, 0.0);
        s.comp_areas.resize(self.num_components, 0.0);
        for buf in [&mut s.xn, &mut s.normals, &mut s.p, &mut s.ap] {
            buf.shrink_to_fit();
        }
        s.diag.shrink_to_fit();
    }

    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }
    pub fn velocities(&self) -> &[DVec3] {
        &self.velocities
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    pub fn component_of_vertex(&self) -> &[u32] {
        &self.component_of_vertex
    }
    pub fn num_components(&self) -> usize {
        self.num_components
    }
    /// Per component; 0 (and ignored) for open films.
    pub fn target_volumes(&self) -> &[f64] {
        &self.target_volumes
    }
    /// Whether `component` is an open film (has boundary edges): no volume
    /// constraint, boundary pinned. `false` for ids past the last component.
    pub fn is_open(&self, component: usize) -> bool {
        self.open.get(component).copied().unwrap_or(false)
    }
    /// [`Simulation::is_open`] for every component.
    pub fn open_components(&self) -> &[bool] {
        &self.open
    }
    /// The pinned vertices (the boundary vertices of open films), ascending.
    pub fn pinned(&self) -> &[u32] {
        &self.pinned
    }
    pub fn is_pinned(&self, vertex: usize) -> bool {
        self.pinned_mask.get(vertex).copied().unwrap_or(false)
    }

    /// Moves the pinned vertices (a scripted wire): vertex `v` goes to
    /// `f(v, position)`, velocities stay 0. The film follows through the next
    /// steps; to keep them stable, move the wire by a small fraction of the edge
    /// length per step (a jump of a whole edge can fold the triangles at the wire
    /// before the film has had a step to respond). `Err` if `f` returns a
    /// non-finite position, leaving everything as it was. Carry the remesher's
    /// wires along with the same map ([`crate::wire::Wire::transformed`]).
    pub fn move_pinned(&mut self, mut f: impl FnMut(u32, DVec3) -> DVec3) -> Result<(), SimError> {
        let moved: Vec<DVec3> = self
            .pinned
            .iter()
            .map(|&v| f(v, self.positions[v as usize]))
            .collect();
        if let Some(k) = moved.iter().position(|p| !p.is_finite()) {
            return Err(SimError::NonFinitePinned {
                vertex: self.pinned[k],
            });
        }
        for (&v, p) in self.pinned.iter().zip(moved) {
            self.positions[v as usize] = p;
        }
        self.lambda_max = None;
        Ok(())
    }

    /// Volume per component at the committed state (0 for open films).
    pub fn volumes(&self) -> &[f64] {
        &self.volumes
    }
    /// Area per component at the committed state.
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn step_count(&self) -> u64 {
        self.step
    }
    pub fn params(&self) -> &SimParams {
        &self.params
    }
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// Positions and triangles as a soup (a copy, e.g. for remeshing or export).
    pub fn to_soup(&self) -> TriangleSoup {
        TriangleSoup::new(self.positions.clone(), self.triangles.clone())
    }

    pub fn set_params(&mut self, params: SimParams) -> Result<(), SimError> {
        params.validate().map_err(SimError::InvalidParams)?;
        self.params = params;
        self.size_scratch();
        Ok(())
    }

    /// One per component; entries of open films are ignored (any value). A foam's
    /// targets are per region: [`Simulation::set_region_targets`].
    pub fn set_target_volumes(&mut self, targets: Vec<f64>) -> Result<(), SimError> {
        if self.foam.is_some() {
            return Err(SimError::LabelsRequired("set_target_volumes"));
        }
        check_targets(&targets, &self.open)?;
        self.target_volumes = targets;
        Ok(())
    }

    /// Holds open film `component` at `target` volume (`None`: free again), measured
    /// between the film and the flat disc of its wire ([`Simulation::open_volume`]):
    /// a film being blown into. Only with the normal volume correction (scaling
    /// about a centroid would move the rim); kept through remeshing while the
    /// components stay the same, dropped when they change.
    pub fn hold_open_volume(
        &mut self,
        component: usize,
        target: Option<f64>,
    ) -> Result<(), SimError> {
        if self.foam.is_some() {
            return Err(SimError::LabelsRequired("hold_open_volume"));
        }
        if !self.is_open(component) {
            return Err(SimError::InvalidParams(format!(
                "component {component} is not an open film"
            )));
        }
        if self.params.volume_correction != VolumeCorrection::Normal {
            return Err(SimError::InvalidParams(
                "blowing into a film needs volume_correction = normal".into(),
            ));
        }
        if target.is_some_and(|t| !t.is_finite()) {
            return Err(SimError::InvalidParams(format!(
                "blown volume {target:?} is not finite"
            )));
        }
        self.held_open[component] = target;
        Ok(())
    }

    /// The volume open film `component` is held at, when it is blown.
    pub fn held_open_volume(&self, component: usize) -> Option<f64> {
        self.held_open.get(component).copied().flatten()
    }

    /// The signed volume between open film `component` and the cone from one of its
    /// rim vertices over the rim (for a flat wire: the wire's disc), positive on the
    /// side the film's normals face; at the committed positions.
    pub fn open_volume(&self, component: usize) -> f64 {
        let Some(&anchor) = self.anchors.get(component) else {
            return 0.0;
        };
        let o = self.positions[anchor as usize];
        self.triangles
            .iter()
            .filter(|t| self.component_of_vertex[t[0] as usize] as usize == component)
            .map(|t| {
                let [a, b, c] = t.map(|v| self.positions[v as usize] - o);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Direct edit of the positions (e.g. to perturb a shape). The cached volumes
    /// are stale until the next step; the stable-step estimate is recomputed.
    pub fn positions_mut(&mut self) -> &mut [DVec3] {
        self.lambda_max = None;
        self.contact.invalidate();
        &mut self.positions
    }

    pub fn velocities_mut(&mut self) -> &mut [DVec3] {
        &mut self.velocities
    }

    /// The face labels of a foam (`None` for a plain mesh).
    pub fn face_labels(&self) -> Option<&FaceLabels> {
        self.foam.as_ref().map(|f| &f.labels)
    }

    /// The mesh with its labels (a copy, e.g. for export); `None` for a plain mesh.
    pub fn to_labelled_soup(&self) -> Option<LabelledSoup> {
        self.face_labels()
            .map(|l| LabelledSoup::from_parts(self.to_soup(), l.clone()))
    }

    /// Volume per region id at the committed state: bubbles positive, entry 0 the
    /// outside's (minus their sum), 0 for ids that bound no face. Empty for a plain
    /// mesh.
    pub fn region_volumes(&self) -> &[f64] {
        self.foam.as_ref().map_or(&[], |f| &f.volumes)
    }

    /// Target volume per region id (0 for the outside and unused ids). Empty for a
    /// plain mesh.
    pub fn region_targets(&self) -> &[f64] {
        self.foam.as_ref().map_or(&[], |f| &f.targets)
    }

    /// Whether region `region` is a bubble held at a volume (id ≥ 1, bounds a face).
    pub fn is_closed_region(&self, region: u32) -> bool {
        self.foam
            .as_ref()
            .is_some_and(|f| f.is_closed(region as usize))
    }

    /// Vertices on a Plateau border (or where two sheets touch), ascending; empty
    /// for a plain mesh.
    pub fn border_vertices(&self) -> &[u32] {
        self.foam.as_ref().map_or(&[], |f| &f.topo.border)
    }

    /// How many border vertices are corners (three or more borders, four in a
    /// relaxed foam).
    pub fn corner_count(&self) -> usize {
        self.foam.as_ref().map_or(0, |f| f.topo.num_corners())
    }

    /// One target per region id; entries of the outside and unused ids are ignored.
    /// Each bubble's must be positive and finite.
    pub fn set_region_targets(&mut self, targets: Vec<f64>) -> Result<(), SimError> {
        let nc = self.num_components;
        let foam = self
            .foam
            .as_mut()
            .ok_or(SimError::NotAFoam("set_region_targets"))?;
        foam.set_targets(targets)?;
        self.target_volumes = foam.component_totals(nc).2;
        Ok(())
    }

    /// Pressure of each bubble relative to the outside, per region id (0 for the
    /// outside and unused ids), at the current positions: the least-squares Lagrange
    /// multipliers of the volume constraints (`pressure.rs`), `2σ/R` for a sphere of
    /// radius `R`. Costs one pass over the vertices. Empty for a plain mesh; NaN for
    /// every bubble in the (degenerate) case that a bubble has no free vertex.
    pub fn region_pressures(&self) -> Vec<f64> {
        let Some(foam) = &self.foam else {
            return Vec::new();
        };
        let sigma = self.params.surface_tension;
        region_pressures(&self.view(), &foam.topo, &self.positions, sigma).unwrap_or_else(|_| {
            (0..foam.topo.regions as usize)
                .map(|r| if foam.is_closed(r) { f64::NAN } else { 0.0 })
                .collect()
        })
    }

    fn view(&self) -> MeshView<'_> {
        MeshView {
            triangles: &self.triangles,
            topology: &self.topology,
            component_of_vertex: &self.component_of_vertex,
            anchors: &self.anchors,
            num_components: self.num_components,
            pinned: &self.pinned_mask,
        }
    }

    fn lambda(&mut self) -> f64 {
        match self.lambda_max {
            Some(l) => l,
            None => {
                let l = passes::lambda_max(&self.positions, &self.view());
                self.lambda_max = Some(l);
                l
            }
        }
    }

    /// The semi-implicit stability limit `2/√(σ λ_max)` at the current positions.
    ///
    /// Symplectic Euler on `ẍ = −ω² x` is stable iff `ω dt ≤ 2`, and the fastest
    /// mode of `M ẍ = σ L x` has `ω² = σ λ_max(−M⁻¹L)`. We bound `λ_max` by
    /// Gershgorin's theorem on `M⁻¹L` (row `i`: `(|L_ii| + Σ_j |L_ij|)/m_i`), which
    /// is rigorous for any mesh and tight for good ones: on an equilateral mesh of
    /// edge `h` it gives `8/h²` against the true `6/h²`, i.e. `dt ≈ 0.71 h/√σ`.
    /// Unlike a plain shortest-edge rule it also sees slivers (large cotangents).
    pub fn stable_dt(&mut self) -> f64 {
        let l = self.lambda();
        2.0 / (self.params.surface_tension * l).sqrt()
    }

    /// The step the next [`Simulation::step`] will take.
    pub fn next_dt(&mut self) -> f64 {
        match self.params.dt {
            Dt::Fixed(dt) => dt,
            Dt::Auto => {
                let limit = self.stable_dt() * AUTO_SAFETY;
                match self.params.integrator {
                    Integrator::SemiImplicit => limit,
                    Integrator::Implicit => limit * AUTO_IMPLICIT_FACTOR,
                }
            }
        }
    }

    /// Bytes held on the heap by the mesh and all simulation state, including the
    /// topology and scratch buffers.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let s = &self.scratch;
        self.positions.capacity() * size_of::<DVec3>()
            + self.velocities.capacity() * size_of::<DVec3>()
            + self.triangles.capacity() * size_of::<[u32; 3]>()
            + self.component_of_vertex.capacity() * 4
            + (self.target_volumes.capacity()
                + self.vertex_counts.capacity()
                + self.volumes.capacity()
                + self.areas.capacity())
                * 8
            + self.anchors.capacity() * 4
            + self.held_open.capacity() * std::mem::size_of::<Option<f64>>()
            + self.open.capacity()
            + self.pinned.capacity() * 4
            + self.pinned_mask.capacity()
            + self.topology.heap_bytes()
            + (s.xn.capacity() + s.normals.capacity() + s.p.capacity() + s.ap.capacity())
                * size_of::<DVec3>()
            + s.diag.capacity() * 4
            + (s.acc.capacity()
                + s.comp_sums.capacity()
                + s.comp_volumes.capacity()
                + s.comp_areas.capacity())
                * 8
            + s.comp_corr.capacity() * 40
            + s.flags.capacity() * size_of::<ChunkFlags>()
            + self.foam.as_ref().map_or(0, |f| f.heap_bytes())
    }

    /// Advances one time step. On `Err` the state is unchanged.
    ///
    /// With `Dt::Auto` an attempt that would move a vertex more than
    /// [`AUTO_MAX_MOVE`] local edge lengths (a CFL-like limit measured on this
    /// step's own predicted velocities, inside the integration pass) or that fails
    /// the blow-up checks is discarded and retried with a shorter step, up to
    /// [`AUTO_RETRIES`] times; only then is the blow-up reported.
    ///
    /// With `collision_safe`, the step's end state (after the volume correction) must
    /// keep every vertex inside its contact allowance and every close pair apart
    /// (`crate::contact::clearance`); if the allowances kept from an earlier step
    /// reject it, they are measured anew around the vertices that left them and
    /// asked again. A step still rejected may be shortened like a blow-up (`Dt::Auto`
    /// retries with the step scaled by `0.9 / excess`, at least
    /// ×[`CONTACT_MIN_FACTOR`], while fewer than [`CONTACT_RETRIES`] attempts were
    /// made, none by default); after that it goes back to the step it first tried
    /// (so films pressed together do not drive the step to zero), and that step, or
    /// at once a fixed `dt`, has its end state tested exactly and committed if no
    /// faces meet there that did not at the start (the bound is conservative: a
    /// long step can leave it with nothing near); else the vertices that would
    /// leave their allowance, or bring a close pair too near, are pulled back along
    /// their own step (an inelastic stop where two films close in: the time step
    /// stays, no face can cross). A foam solves its region volumes again after
    /// that, held to the same test; a plain mesh commits the pulled-back step with
    /// the solve's volumes, off by what the few clamped vertices would have moved,
    /// and the next step restores them.
    pub fn step(&mut self) -> Result<StepReport, SimError> {
        let start = Instant::now();
        let limit = self.next_dt();
        if !(limit.is_finite() && limit > 0.0) {
            return Err(SimError::InvalidParams(format!(
                "time step {limit} is not usable"
            )));
        }
        let auto = self.params.dt == Dt::Auto;
        let (mut dt, max_move) = if auto {
            let dt = limit * self.auto_scale;
            (dt.min(AUTO_CEILING_MARGIN * self.dt_ceiling), AUTO_MAX_MOVE)
        } else {
            (limit, f64::INFINITY)
        };
        let mut retries = 0;
        let dt_first = dt;
        let mut contact_retries = 0;
        // The step before contact shortened it: where shortening does not help
        // (films pressed together), the clamped attempt goes back to it, and the
        // next step starts from it, so contact does not stall the clock.
        let mut dt_free = None;
        let refreshes = self.contact.refreshes;
        let contact_s = self.contact.seconds;
        let measures = self.contact.measures;
        loop {
            // No shortened attempts left (the form keeps a constant 0 readable).
            let clamp = !auto || CONTACT_RETRIES.saturating_sub(contact_retries) == 0;
            if clamp {
                if let Some(d) = dt_free.take() {
                    dt = d;
                }
            }
            let attempt = if self.foam.is_some() {
                // A foam's step is a dozen small parallel passes: run it on a pool
                // thread, so each pass forks there instead of handing its work from
                // this thread to the pool and back (a wake-up per pass, a sizeable
                // share of a step on foams of a few thousand faces).
                rayon::scope(|_| self.try_step(dt, max_move, clamp))
            } else {
                self.try_step(dt, max_move, clamp)
            };
            match attempt {
                Ok(mut report) => {
                    report.contact_refreshes = (self.contact.refreshes - refreshes) as u32;
                    report.contact_retries = contact_retries;
                    report.contact_ms = (self.contact.seconds - contact_s) * 1e3;
                    report.contact_measures = (self.contact.measures - measures) as u32;
                    if auto {
                        self.auto_scale = (dt / limit * AUTO_GROWTH).min(1.0);
                        if contact_retries > 0 {
                            self.auto_scale = self.auto_scale.max(dt_first / limit);
                        }
                        self.dt_ceiling *= AUTO_CEILING_RELAX;
                    }
                    report.step_ms = start.elapsed().as_secs_f64() * 1e3;
                    return Ok(report);
                }
                Err(Failure::Contact { ratio }) => {
                    contact_retries += 1;
                    dt_free.get_or_insert(dt);
                    dt *= (0.9 / ratio).clamp(CONTACT_MIN_FACTOR, 0.9);
                }
                Err(failure) if auto && retries < AUTO_RETRIES => {
                    retries += 1;
                    if self.foam.is_some() {
                        self.dt_ceiling = self.dt_ceiling.min(dt);
                    }
                    dt *= match failure {
                        // Displacement is v dt + a dt², so shrinking dt by s
                        // shrinks it by at least s.
                        Failure::TooFar { distance, .. } => {
                            (0.9 * max_move / distance).clamp(0.05, 0.9)
                        }
                        Failure::Error(_) | Failure::Contact { .. } => 0.5,
                    };
                }
                Err(Failure::Error(e)) => return Err(e),
                Err(Failure::TooFar { distance, step }) => {
                    return Err(SimError::BlowUp {
                        step,
                        reason: format!(
                            "a vertex would move {distance:.3} edge lengths even at dt {dt:e}"
                        ),
                    })
                }
            }
        }
    }

    /// One attempt at a step of `dt`; `max_move` as in [`Simulation::step`]; with
    /// `clamp`, a step the contact check rejects is clamped instead of failing.
    fn try_step(&mut self, dt: f64, max_move: f64, clamp: bool) -> Result<StepReport, Failure> {
        let step = self.step + 1;
        let p = self.params;
        let k = StepCoeffs {
            dt,
            sigma: p.surface_tension,
            decay: (-p.damping * dt).exp(),
            implicit_damping: 1.0 + p.damping * dt,
            gravity: p.gravity,
        };
        let blow_up = |reason: String| Failure::Error(SimError::BlowUp { step, reason });
        let nc = self.num_components;
        let mut report = StepReport {
            step,
            dt,
            ..Default::default()
        };

        // 1. Integrate into scratch.xn.
        let view = MeshView {
            triangles: &self.triangles,
            topology: &self.topology,
            component_of_vertex: &self.component_of_vertex,
            anchors: &self.anchors,
            num_components: nc,
            pinned: &self.pinned_mask,
        };
        let s = &mut self.scratch;
        let (ch, lambda) = match p.integrator {
            Integrator::SemiImplicit => {
                let ch = passes::integrate_semi_implicit(
                    &view,
                    k,
                    &self.positions,
                    &self.velocities,
                    &mut s.xn,
                    &mut s.normals,
                    &mut s.acc,
                    &mut s.flags,
                );
                (ch, ChunkFlags::merge(&s.flags[..ch.count]).lambda_max)
            }
            Integrator::Implicit => {
                let lambda = solve_implicit(
                    &view,
                    k,
                    p,
                    &self.positions,
                    &self.velocities,
                    s,
                    &mut report,
                );
                let ch = passes::implicit_positions(
                    &view,
                    dt,
                    p.volume_correction == VolumeCorrection::Normal || self.foam.is_some(),
                    &self.positions,
                    &mut s.xn,
                    &mut s.normals,
                    &mut s.acc,
                    &mut s.flags,
                );
                (ch, lambda)
            }
        };
        let flags = ChunkFlags::merge(&s.flags[..ch.count]);
        if flags.first_bad != usize::MAX {
            return Err(blow_up(format!(
                "non-finite position at vertex {}",
                flags.first_bad
            )));
        }
        if flags.max_move > max_move {
            return Err(Failure::TooFar {
                distance: flags.max_move,
                step,
            });
        }
        if self.foam.is_some() {
            return self.finish_foam_step(report, lambda, clamp);
        }
        sum_blocks(
            &s.acc[..ch.count * nc * 4],
            nc * 4,
            &mut s.comp_sums[..nc * 4],
        );
        let normal = p.volume_correction == VolumeCorrection::Normal;
        for c in 0..nc {
            let inv = 1.0 / self.vertex_counts[c];
            let q = &s.comp_sums[c * 4..c * 4 + 3];
            // An open film is committed as integrated: x' = 0 + (xn − 0)·1 + d·0 is
            // xn bit for bit, so its pinned vertices stay exactly where they were.
            s.comp_corr[c] = if normal || self.open[c] {
                [0.0, 0.0, 0.0, 1.0, 0.0]
            } else {
                [q[0] * inv, q[1] * inv, q[2] * inv, 1.0, 0.0]
            };
        }

        // 2. One pass over the faces: blow-up checks, areas, volumes (as a cubic
        //    along the correction directions for the normal correction).
        let volume_start = Instant::now();
        let ch = passes::measure_faces(
            &view,
            &self.positions,
            &s.xn,
            normal.then_some(&s.normals[..]),
            &mut s.acc,
            &mut s.flags,
        );
        let bad_face = ChunkFlags::merge(&s.flags[..ch.count]).first_bad;
        if bad_face != usize::MAX {
            return Err(blow_up(format!(
                "triangle {bad_face} inverted or degenerate"
            )));
        }
        let stride = nc * FACE_STRIDE;
        sum_blocks(
            &s.acc[..ch.count * stride],
            stride,
            &mut s.comp_sums[..stride],
        );

        // 3. Volume correction per component.
        let mut iterations = 0;
        for c in 0..nc {
            let q = &s.comp_sums[c * FACE_STRIDE..(c + 1) * FACE_STRIDE];
            let target = self.target_volumes[c];
            let (v0, area) = (q[0], q[4]);
            // A blown open film is held like a bubble, its error measured against
            // a volume of its own size (its target may be 0: a flat disc).
            let (target, scale) = match (self.open[c], self.held_open[c]) {
                (false, _) => (target, target),
                (true, Some(held)) if normal => (held, held.abs().max(0.1 * area * area.sqrt())),
                (true, _) => {
                    s.comp_volumes[c] = 0.0;
                    s.comp_areas[c] = area;
                    continue;
                }
            };
            let usable = v0 > 0.0 && v0.is_finite();
            if !self.open[c] && !usable {
                return Err(blow_up(format!("component {c} volume {v0} collapsed")));
            }
            if normal {
                // Newton on the exact cubic V(t) = V0 + V1 t + V2 t² + V3 t³.
                let poly = |t: f64| q[0] + t * (q[1] + t * (q[2] + t * q[3]));
                let (mut t, mut vol, mut k) = (0.0, v0, 0);
                while ((vol - target) / scale).abs() >= p.volume_tolerance
                    && k < MAX_VOLUME_ITERATIONS
                {
                    let slope = q[1] + t * (2.0 * q[2] + 3.0 * t * q[3]);
                    if !(slope > 0.0 && slope.is_finite()) {
                        return Err(blow_up(format!(
                            "component {c}: volume does not grow along the normals"
                        )));
                    }
                    t -= (vol - target) / slope;
                    vol = poly(t);
                    k += 1;
                }
                iterations = iterations.max(k);
                s.comp_corr[c][4] = t;
                s.comp_volumes[c] = vol;
                // Measured before the final displacement, which changes the area
                // only by about |t| · 2H · A (t is tiny once relaxed).
                s.comp_areas[c] = area;
            } else {
                let k = (target / v0).cbrt();
                s.comp_corr[c][3] = k;
                // Volume is homogeneous of degree 3, area of degree 2.
                s.comp_volumes[c] = v0 * k * k * k;
                s.comp_areas[c] = area * k * k;
            }
        }
        report.volume_iterations = iterations;
        report.volume_ms = volume_start.elapsed().as_secs_f64() * 1e3;

        // 4. Commit (collision-safe: the same positions, bit for bit, written
        //    into xn first so the contact check sees the end state).
        if p.collision_safe {
            passes::correct_in_place(
                &self.component_of_vertex,
                &s.comp_corr[..nc],
                &s.normals,
                &mut s.xn,
            );
            match self.contact.check(
                &self.positions,
                &self.triangles,
                &mut s.xn,
                shorten_below(clamp),
            ) {
                Verdict::Safe => {}
                Verdict::Clamped(n) => report.contact_clamped = n as u32,
                Verdict::Unsafe(ratio) => return Err(Failure::Contact { ratio }),
            }
            passes::commit_positions(dt, &mut self.positions, &mut self.velocities, &s.xn);
        } else {
            passes::commit(
                &self.component_of_vertex,
                &s.comp_corr[..nc],
                &s.normals,
                dt,
                &mut self.positions,
                &mut self.velocities,
                &s.xn,
            );
        }
        std::mem::swap(&mut self.volumes, &mut s.comp_volumes);
        std::mem::swap(&mut self.areas, &mut s.comp_areas);
        self.lambda_max = Some(lambda);
        self.time += dt;
        self.step = step;

        report.time = self.time;
        report.volume = self.volumes.iter().sum();
        report.component_volumes = self.volumes.clone();
        report.area = self.areas.iter().sum();
        report.volume_error = (0..nc)
            .filter(|&c| !self.open[c])
            .map(|c| ((self.volumes[c] - self.target_volumes[c]) / self.target_volumes[c]).abs())
            .fold(0.0, f64::max);
        Ok(report)
    }
}

impl Simulation {
    /// Moves a foam's vertices back onto its region volumes (the step's region solve
    /// without integrating): for after remeshing, whose flips and border moves change
    /// volumes by up to their budget, so a stats line after a remesh still shows every
    /// bubble at its target. Velocities are left alone. Returns the solves made; a
    /// plain mesh is left as it is (0).
    pub fn project_region_volumes(&mut self) -> Result<u32, SimError> {
        let view = MeshView {
            triangles: &self.triangles,
            topology: &self.topology,
            component_of_vertex: &self.component_of_vertex,
            anchors: &self.anchors,
            num_components: self.num_components,
            pinned: &self.pinned_mask,
        };
        let Some(foam) = self.foam.as_mut() else {
            return Ok(0);
        };
        let x = &self.positions;
        // The integrator's unoriented directions M⁻¹∇V at x; none for pinned vertices.
        let mut dirs: Vec<DVec3> = (0..x.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                if !view.pinned.is_empty() && view.pinned[i] {
                    return DVec3::ZERO;
                }
                let g = VertexGeometry::gather(i, x, view.triangles, view.topology);
                if g.mass > 0.0 {
                    g.area_vector / (6.0 * g.mass)
                } else {
                    DVec3::ZERO
                }
            })
            .collect();
        let mut xn = x.clone();
        let correction = foam
            .correct(
                &view,
                x,
                &mut xn,
                &mut dirs,
                self.params.volume_tolerance,
                MAX_VOLUME_ITERATIONS,
                None,
            )
            .map_err(|f| match f {
                FoamFailure::BadFace(face) => SimError::BlowUp {
                    step: self.step,
                    reason: format!("triangle {face} inverted or degenerate"),
                },
                FoamFailure::Collapsed { region, volume } => SimError::BlowUp {
                    step: self.step,
                    reason: format!("region {region} volume {volume} collapsed"),
                },
                FoamFailure::Singular { region } => SimError::DetachedRegion { region },
            })?;
        if self.params.collision_safe {
            // Not a step, but it moves vertices: held to the same allowances (a
            // projection that would bring two films into contact is clamped there).
            self.contact
                .check(&self.positions, &self.triangles, &mut xn, 0.0);
        }
        self.positions = xn;
        foam.swap_measured();
        let (volumes, areas, _) = foam.component_totals(self.num_components);
        self.volumes = volumes;
        self.areas = areas;
        Ok(correction.iterations)
    }

    /// Steps 2–4 of [`Simulation::try_step`] for a foam: the region volume solve on
    /// the integrated positions in `scratch.xn` (directions in `scratch.normals`),
    /// then the commit. Whatever the [`VolumeCorrection`] parameter says: scaling
    /// about a centroid has no meaning for walls shared by several bubbles.
    fn finish_foam_step(
        &mut self,
        mut report: StepReport,
        lambda: f64,
        clamp: bool,
    ) -> Result<StepReport, Failure> {
        let (step, dt) = (report.step, report.dt);
        let blow_up = |reason: String| Failure::Error(SimError::BlowUp { step, reason });
        let view = MeshView {
            triangles: &self.triangles,
            topology: &self.topology,
            component_of_vertex: &self.component_of_vertex,
            anchors: &self.anchors,
            num_components: self.num_components,
            pinned: &self.pinned_mask,
        };
        let Some(foam) = self.foam.as_mut() else {
            unreachable!("finish_foam_step runs only for foams");
        };
        let failure = |f: FoamFailure| match f {
            FoamFailure::BadFace(face) => {
                blow_up(format!("triangle {face} inverted or degenerate"))
            }
            FoamFailure::Collapsed { region, volume } => {
                blow_up(format!("region {region} volume {volume} collapsed"))
            }
            FoamFailure::Singular { region } => Failure::Error(SimError::DetachedRegion { region }),
        };
        let s = &mut self.scratch;
        let start = Instant::now();
        // The contact checks between the solves have their own figure
        // (`StepReport::contact_ms`): `volume_ms` is the solves alone.
        let contact_s = self.contact.seconds;
        let mut correction = foam
            .correct(
                &view,
                &self.positions,
                &mut s.xn,
                &mut s.normals,
                self.params.volume_tolerance,
                MAX_VOLUME_ITERATIONS,
                Some(dt),
            )
            .map_err(failure)?;
        if self.params.collision_safe {
            match self.contact.check(
                &self.positions,
                &self.triangles,
                &mut s.xn,
                shorten_below(clamp),
            ) {
                Verdict::Safe => {}
                Verdict::Clamped(n) => {
                    report.contact_clamped = n as u32;
                    // The pulled-back vertices changed the volumes the solve had
                    // made exact: solve again from there (a correction along the
                    // normals, far smaller than the step) and hold that to the
                    // allowances too, until nothing more is pulled back.
                    for _ in 0..CONTACT_RESOLVES {
                        correction = foam
                            .correct(
                                &view,
                                &self.positions,
                                &mut s.xn,
                                &mut s.normals,
                                self.params.volume_tolerance,
                                MAX_VOLUME_ITERATIONS,
                                Some(dt),
                            )
                            .map_err(failure)?;
                        let again =
                            self.contact
                                .check(&self.positions, &self.triangles, &mut s.xn, 0.0);
                        if again == Verdict::Safe {
                            break;
                        }
                    }
                }
                Verdict::Unsafe(ratio) => return Err(Failure::Contact { ratio }),
            }
        }
        report.volume_ms =
            (start.elapsed().as_secs_f64() - (self.contact.seconds - contact_s)).max(0.0) * 1e3;
        passes::commit_positions(dt, &mut self.positions, &mut self.velocities, &s.xn);
        foam.swap_measured();
        let (volumes, areas, _) = foam.component_totals(self.num_components);
        self.volumes = volumes;
        self.areas = areas;
        self.lambda_max = Some(lambda);
        self.time += dt;
        self.step = step;

        report.time = self.time;
        report.volume = self.volumes.iter().sum();
        report.component_volumes = self.volumes.clone();
        report.region_volumes = foam.volumes.clone();
        report.area = self.areas.iter().sum();
        report.volume_error = correction.error;
        report.volume_iterations = correction.iterations;
        Ok(report)
    }
}

/// Vertices on an edge that only one triangle uses, ascending.
fn boundary_vertices(triangles: &[[u32; 3]], topology: &Topology) -> Vec<u32> {
    (0..topology.num_vertices())
        .into_par_iter()
        .with_min_len(4096)
        .filter(|&i| on_boundary(i, triangles, topology))
        .map(|i| i as u32)
        .collect()
}

/// Each edge `(i, j)` puts `j` once into the neighbour list of `i` per triangle
/// that has it, so `i` is on a boundary edge iff some neighbour occurs exactly
/// once (this also holds for inconsistently oriented input, unlike pairing
/// directed edges). Sorting the short list on the stack keeps this to a few
/// hundred instructions per vertex: it runs on every `replace_mesh`.
#[inline]
fn on_boundary(i: usize, triangles: &[[u32; 3]], topology: &Topology) -> bool {
    let corners = topology.corners(i);
    let mut stack = [0u32; 32];
    let mut heap = Vec::new();
    let list: &mut [u32] = if corners.len() * 2 <= stack.len() {
        &mut stack[..corners.len() * 2]
    } else {
        heap.resize(corners.len() * 2, 0);
        &mut heap
    };
    for (pair, &c) in list.chunks_exact_mut(2).zip(corners) {
        let (face, k) = Topology::unpack(c);
        let t = triangles[face];
        pair[0] = t[NEXT[k]];
        pair[1] = t[NEXT[NEXT[k]]];
    }
    list.sort_unstable();
    list.chunk_by(|a, b| a == b).any(|run| run.len() == 1)
}

fn check_targets(targets: &[f64], open: &[bool]) -> Result<(), SimError> {
    if targets.len() != open.len() {
        return Err(SimError::TargetVolumeCount {
            expected: open.len(),
            got: targets.len(),
        });
    }
    for (component, &volume) in targets.iter().enumerate() {
        let usable = volume > 0.0 && volume.is_finite();
        if !(open[component] || usable) {
            return Err(SimError::NonPositiveVolume { component, volume });
        }
    }
    Ok(())
}

/// Jacobi-preconditioned CG for the implicit velocity; leaves `V'` in `s.xn`.
/// Returns the Gershgorin bound at the current positions.
fn solve_implicit(
    view: &MeshView,
    k: StepCoeffs,
    p: SimParams,
    x: &[DVec3],
    v: &[DVec3],
    s: &mut Scratch,
    report: &mut StepReport,
) -> f64 {
    let n = x.len();
    if s.p.len() != n {
        s.p.resize(n, DVec3::ZERO);
        s.ap.resize(n, DVec3::ZERO);
        s.diag.resize(n, 1.0);
    }
    let mut cg = CgVectors {
        x: &mut s.xn,
        r: &mut s.normals,
        p: &mut s.p,
        ap: &mut s.ap,
        diag: &mut s.diag,
    };
    let setup = passes::cg_setup(view, k, x, v, &mut cg, &mut s.flags);
    let lambda = setup.lambda_max;
    let (mut rz, bb) = (setup.sums[0], setup.sums[1]);
    let tol2 = p.cg_tolerance * p.cg_tolerance * bb;
    let mut rr = f64::INFINITY;
    let mut iterations = 0;
    while iterations < p.cg_max_iterations && rz > 0.0 && rz.is_finite() {
        let pap = passes::cg_matvec(view, k, x, cg.p, cg.ap, &mut s.flags);
        if !(pap > 0.0 && pap.is_finite()) {
            break;
        }
        let alpha = rz / pap;
        let (rz_new, rr_new) = passes::cg_update(alpha, &mut cg, &mut s.flags);
        iterations += 1;
        rr = rr_new;
        if rr <= tol2 {
            break;
        }
        passes::cg_direction(rz_new / rz, &mut cg);
        rz = rz_new;
    }
    if rr.is_infinite() {
        rr = if rz == 0.0 { 0.0 } else { rz };
    }
    report.cg_iterations = iterations;
    report.cg_residual = if bb > 0.0 { (rr / bb).sqrt() } else { 0.0 };
    lambda
}
