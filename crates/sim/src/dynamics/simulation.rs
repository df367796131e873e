//! The simulation state and its time step.

use super::chunks::{sum_blocks, ChunkFlags, Chunking};
use super::error::SimError;
use super::params::{Dt, Integrator, SimParams, VolumeCorrection};
use super::passes::{self, CgVectors, MeshView, StepCoeffs};
use super::report::StepReport;
use crate::geometry::{component_volumes, Topology};
use crate::soup::TriangleSoup;
use glam::DVec3;
use std::time::Instant;

/// Most volume-measuring passes the normal-displacement correction may take.
const MAX_VOLUME_ITERATIONS: u32 = 50;
/// Fraction of the semi-implicit stability limit `Dt::Auto` takes.
const AUTO_SAFETY: f64 = 0.5;
/// `Dt::Auto` for the implicit integrator, in units of the semi-implicit limit: it is
/// stable at any step, so this is an accuracy choice (about 20 × the auto step).
const AUTO_IMPLICIT_FACTOR: f64 = 10.0;

/// Soap-film dynamics on compact arrays: `M ẍ = σ L x + M g − γ M ẋ` with the
/// enclosed volume of every component held at its target.
///
/// A step writes the new positions into a scratch buffer and commits them only
/// after they passed the blow-up checks, so a failed step leaves the state exactly
/// as it was.
#[derive(Clone, Debug)]
pub struct Simulation {
    positions: Vec<DVec3>,
    velocities: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    component_of_vertex: Vec<u32>,
    num_components: usize,
    target_volumes: Vec<f64>,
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
    scratch: Scratch,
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
    comp_scale: Vec<[f64; 4]>,
    comp_delta: Vec<f64>,
    comp_gain: Vec<f64>,
}

struct Validated {
    topology: Topology,
    num_components: usize,
    anchors: Vec<u32>,
    vertex_counts: Vec<f64>,
    volumes: Vec<f64>,
    areas: Vec<f64>,
}

fn validate(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    component_of_vertex: &[u32],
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
    let volumes = component_volumes(positions, triangles, component_of_vertex, num_components);
    for (component, &volume) in volumes.iter().enumerate() {
        if !(volume > 0.0 && volume.is_finite()) {
            return Err(SimError::NonPositiveVolume { component, volume });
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
        params.validate().map_err(SimError::InvalidParams)?;
        let v = validate(&soup.positions, &soup.triangles, &component_of_vertex)?;
        let n = soup.positions.len();
        let mut sim = Self {
            velocities: vec![DVec3::ZERO; n],
            positions: soup.positions,
            triangles: soup.triangles,
            component_of_vertex,
            num_components: v.num_components,
            target_volumes: v.volumes.clone(),
            params,
            time: 0.0,
            step: 0,
            topology: v.topology,
            anchors: v.anchors,
            vertex_counts: v.vertex_counts,
            volumes: v.volumes,
            areas: v.areas,
            lambda_max: None,
            scratch: Scratch::default(),
        };
        sim.size_scratch();
        Ok(sim)
    }

    /// Swaps in a new mesh (after remeshing) and rebuilds the topology cache.
    /// Target volumes are kept when `target_volumes` is `None` and the number of
    /// components did not change.
    pub fn replace_mesh(
        &mut self,
        soup: TriangleSoup,
        component_of_vertex: Vec<u32>,
        velocities: Vec<DVec3>,
        target_volumes: Option<Vec<f64>>,
    ) -> Result<(), SimError> {
        let n = soup.positions.len();
        if velocities.len() != n {
            return Err(SimError::LengthMismatch {
                what: "velocities",
                expected: n,
                got: velocities.len(),
            });
        }
        let v = validate(&soup.positions, &soup.triangles, &component_of_vertex)?;
        let targets = match target_volumes {
            Some(t) => t,
            None => self.target_volumes.clone(),
        };
        check_targets(&targets, v.num_components)?;
        self.positions = soup.positions;
        self.triangles = soup.triangles;
        self.velocities = velocities;
        self.component_of_vertex = component_of_vertex;
        self.num_components = v.num_components;
        self.target_volumes = targets;
        self.topology = v.topology;
        self.anchors = v.anchors;
        self.vertex_counts = v.vertex_counts;
        self.volumes = v.volumes;
        self.areas = v.areas;
        self.lambda_max = None;
        self.size_scratch();
        Ok(())
    }

    fn size_scratch(&mut self) {
        // Producers grow their vectors by doubling; the state should hold no slack.
        self.positions.shrink_to_fit();
        self.velocities.shrink_to_fit();
        self.triangles.shrink_to_fit();
        self.component_of_vertex.shrink_to_fit();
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
            .resize((cv.count * nc * 4).max(cf.count * nc * 2), 0.0);
        s.flags.resize(
            cv.count.max(cf.count).max(Chunking::new(n, 1).count),
            ChunkFlags::default(),
        );
        s.comp_sums.resize(nc * 4, 0.0);
        s.comp_scale.resize(nc, [0.0; 4]);
        s.comp_delta.resize(nc, 0.0);
        s.comp_gain.resize(nc, 0.0);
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
    pub fn target_volumes(&self) -> &[f64] {
        &self.target_volumes
    }
    /// Volume per component at the committed state.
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

    pub fn set_target_volumes(&mut self, targets: Vec<f64>) -> Result<(), SimError> {
        check_targets(&targets, self.num_components)?;
        self.target_volumes = targets;
        Ok(())
    }

    /// Direct edit of the positions (e.g. to perturb a shape). The cached volumes
    /// are stale until the next step; the stable-step estimate is recomputed.
    pub fn positions_mut(&mut self) -> &mut [DVec3] {
        self.lambda_max = None;
        &mut self.positions
    }

    pub fn velocities_mut(&mut self) -> &mut [DVec3] {
        &mut self.velocities
    }

    fn view(&self) -> MeshView<'_> {
        MeshView {
            triangles: &self.triangles,
            topology: &self.topology,
            component_of_vertex: &self.component_of_vertex,
            anchors: &self.anchors,
            num_components: self.num_components,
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
            + self.topology.heap_bytes()
            + (s.xn.capacity() + s.normals.capacity() + s.p.capacity() + s.ap.capacity())
                * size_of::<DVec3>()
            + s.diag.capacity() * 4
            + (s.acc.capacity()
                + s.comp_sums.capacity()
                + s.comp_delta.capacity()
                + s.comp_gain.capacity())
                * 8
            + s.comp_scale.capacity() * 32
            + s.flags.capacity() * size_of::<ChunkFlags>()
    }

    /// Advances one time step. On `Err` the state is unchanged.
    pub fn step(&mut self) -> Result<StepReport, SimError> {
        let start = Instant::now();
        let dt = self.next_dt();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::InvalidParams(format!(
                "time step {dt} is not usable"
            )));
        }
        let step = self.step + 1;
        let p = self.params;
        let k = StepCoeffs {
            dt,
            sigma: p.surface_tension,
            decay: (-p.damping * dt).exp(),
            implicit_damping: 1.0 + p.damping * dt,
            gravity: p.gravity,
        };
        let blow_up = |reason: String| SimError::BlowUp { step, reason };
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
                    p.volume_correction == VolumeCorrection::Normal,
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
        sum_blocks(
            &s.acc[..ch.count * nc * 4],
            nc * 4,
            &mut s.comp_sums[..nc * 4],
        );
        for c in 0..nc {
            let inv = 1.0 / self.vertex_counts[c];
            let sums = &s.comp_sums[c * 4..c * 4 + 4];
            s.comp_scale[c] = [sums[0] * inv, sums[1] * inv, sums[2] * inv, 1.0];
            // Volume change per unit step along the directions; the area if they vanish.
            s.comp_gain[c] = sums[3];
        }

        // 2. Volume correction, then 3. checks on the corrected positions.
        let measure = |s: &mut Scratch, volumes: &mut [f64], areas: &mut [f64]| -> usize {
            let ch = passes::measure_faces(&view, &self.positions, &s.xn, &mut s.acc, &mut s.flags);
            sum_blocks(
                &s.acc[..ch.count * nc * 2],
                nc * 2,
                &mut s.comp_sums[..nc * 2],
            );
            for c in 0..nc {
                volumes[c] = s.comp_sums[2 * c];
                areas[c] = s.comp_sums[2 * c + 1];
            }
            ChunkFlags::merge(&s.flags[..ch.count]).first_bad
        };
        let mut volumes = std::mem::take(&mut self.volumes);
        let mut areas = std::mem::take(&mut self.areas);
        let restore = |sim: &mut Self, volumes, areas| {
            sim.volumes = volumes;
            sim.areas = areas;
        };
        let bad_face = measure(s, &mut volumes, &mut areas);
        let result: Result<(), String> = (|| {
            if bad_face != usize::MAX {
                return Err(format!("triangle {bad_face} inverted or degenerate"));
            }
            match p.volume_correction {
                VolumeCorrection::Scale => {
                    for c in 0..nc {
                        let ratio = self.target_volumes[c] / volumes[c];
                        let scale = ratio.cbrt();
                        if !(volumes[c] > 0.0 && scale.is_finite()) {
                            return Err(format!("component {c} volume {} collapsed", volumes[c]));
                        }
                        s.comp_scale[c][3] = scale;
                        // Volume is homogeneous of degree 3, area of degree 2.
                        volumes[c] *= scale * scale * scale;
                        areas[c] *= scale * scale;
                    }
                    report.volume_iterations = 1;
                }
                VolumeCorrection::Normal => {
                    let mut iterations = 1;
                    loop {
                        let worst = (0..nc)
                            .map(|c| {
                                ((volumes[c] - self.target_volumes[c]) / self.target_volumes[c])
                                    .abs()
                            })
                            .fold(0.0, f64::max);
                        if !worst.is_finite() {
                            return Err("volume became non-finite during correction".into());
                        }
                        if worst < p.volume_tolerance || iterations >= MAX_VOLUME_ITERATIONS {
                            break;
                        }
                        for c in 0..nc {
                            let g = if s.comp_gain[c] > 0.0 {
                                s.comp_gain[c]
                            } else {
                                areas[c]
                            };
                            s.comp_delta[c] = (self.target_volumes[c] - volumes[c]) / g;
                        }
                        passes::displace_along_normals(
                            &self.component_of_vertex,
                            &s.comp_delta[..nc],
                            &s.normals,
                            &mut s.xn,
                        );
                        let bad = measure(s, &mut volumes, &mut areas);
                        iterations += 1;
                        if bad != usize::MAX {
                            return Err(format!(
                                "triangle {bad} inverted during volume correction"
                            ));
                        }
                    }
                    report.volume_iterations = iterations;
                }
            }
            Ok(())
        })();
        if let Err(reason) = result {
            restore(self, volumes, areas);
            return Err(blow_up(reason));
        }

        // 4. Commit.
        let s = &mut self.scratch;
        match p.volume_correction {
            VolumeCorrection::Scale => passes::commit_scaled(
                &self.component_of_vertex,
                &s.comp_scale[..nc],
                dt,
                &mut self.positions,
                &mut self.velocities,
                &s.xn,
            ),
            VolumeCorrection::Normal => {
                std::mem::swap(&mut self.positions, &mut s.xn);
                passes::velocities_from_swap(dt, &self.positions, &s.xn, &mut self.velocities);
            }
        }
        self.volumes = volumes;
        self.areas = areas;
        self.lambda_max = Some(lambda);
        self.time += dt;
        self.step = step;

        report.time = self.time;
        report.volume = self.volumes.iter().sum();
        report.component_volumes = self.volumes.clone();
        report.area = self.areas.iter().sum();
        report.volume_error = (0..nc)
            .map(|c| ((self.volumes[c] - self.target_volumes[c]) / self.target_volumes[c]).abs())
            .fold(0.0, f64::max);
        report.step_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(report)
    }
}

fn check_targets(targets: &[f64], num_components: usize) -> Result<(), SimError> {
    if targets.len() != num_components {
        return Err(SimError::TargetVolumeCount {
            expected: num_components,
            got: targets.len(),
        });
    }
    for (component, &volume) in targets.iter().enumerate() {
        if !(volume > 0.0 && volume.is_finite()) {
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
