//! Isotropic remeshing of foams: Botsch & Kobbelt's split / collapse / flip / smooth
//! loop (as in [`crate::remesh`]) on a non-manifold labelled soup, with the Plateau
//! borders kept as feature curves the way LosTopos does it (`edgesplitter.cpp`,
//! `edgecollapser.cpp`, `edgeflipper.cpp`, `meshsmoother.cpp` in HGF's vendored copy):
//!
//! - a split divides every face on the edge (three on a border) and copies the labels;
//!   the midpoint keeps every region's volume exactly;
//! - a collapse keeps the vertex of the higher [`VertexKind`] and refuses anything that
//!   would merge two borders, move a corner, change the border graph, fold or flatten a
//!   face, break the generalised link condition, create a long edge, or spend more than
//!   the run's volume budget of a region;
//! - flips act only inside a sheet (2-face edges whose faces carry the same labels);
//! - smoothing moves sheet vertices in their tangent plane and border vertices along
//!   their border; corners and rims stay put.
//!
//! Per-vertex channels travel as in the manifold remesher ([`VertexAttributes`]);
//! `Conserved` channels are rescaled at the end so that `Σ h·A` of each connected
//! component is what it was.

mod collapse;
mod collide;
mod flip;
mod sizing;
mod smooth;
mod split;
mod t1;
#[cfg(test)]
mod tests;
mod work;

pub use t1::{
    t1_transitions, t1_transitions_arrays, t1_transitions_remembering, T1Event, T1Kind, T1Memory,
    T1Params, T1Report, DEFAULT_T1_THRESHOLD,
};

use std::time::Instant;

use glam::DVec3;

use super::mesh::{FoamMesh, FoamMeshError};
use super::LabelledSoup;
use crate::mesh::{restoring_scales, MeshError, TransferRule, VertexAttributes, INVALID};
use crate::renumber::Renumbering;
use crate::TriangleSoup;
use collide::FaceGrid;
use sizing::BorderSizing;
use work::{VolumeBudget, Work};

/// Foam remeshing controls; `Default` mirrors [`crate::remesh::RemeshParams`].
#[derive(Clone, Debug, PartialEq)]
pub struct FoamRemeshParams {
    /// Outer iterations of split / collapse / flip / smooth.
    pub iterations: usize,
    /// Target edge length `L`; `None` uses the foam's mean edge length on entry.
    pub target_edge: Option<f64>,
    /// Tangential relaxation passes per outer iteration.
    pub smoothing_passes: usize,
    /// Fraction of the step toward the relaxed position taken per pass.
    pub smoothing_step: f64,
    /// Largest change of a triangle's normal a collapse, flip or smoothing move may
    /// cause (degrees); also the largest crease a flip may act across.
    pub max_normal_change_deg: f64,
    /// Largest relative change of any closed region's volume one outer iteration may
    /// cause (signed sum over its collapses, flips and moves; splits at midpoints
    /// change no volume), so the whole call changes a volume by at most
    /// `iterations ×` this. Operations that would exceed it are skipped.
    pub max_volume_change: f64,
    /// Target edge at the Plateau borders as a fraction `f` of `L`, in (0, 1]; 1 is
    /// uniform. Plateau's angles are measured on the flat faces next to a border and
    /// are off by about `h/(2R)` for faces of size `h` there, so this is where the
    /// angles' accuracy comes from (see `sizing.rs`).
    pub border_refinement: f64,
    /// Distance from a border, in target edges `L`, over which the target grows back
    /// from `f·L` to `L` (linearly, so sizes change by `(1 − f)/g` per unit length:
    /// larger is gentler grading and more faces).
    pub border_grading: f64,
    /// Refuse every collapse and flip that would make two faces meet (`collide.rs`,
    /// as LosTopos does). Off by default, so the shape builders (which remesh
    /// states that still cross, to untangle them) and `bubble remesh` are as they
    /// were; the run sets it from `SimParams::collision_safe`.
    pub collision_safe: bool,
}

impl Default for FoamRemeshParams {
    fn default() -> Self {
        Self {
            iterations: 5,
            target_edge: None,
            smoothing_passes: 5,
            smoothing_step: 1.0,
            max_normal_change_deg: 40.0,
            max_volume_change: 1e-3,
            border_refinement: DEFAULT_BORDER_REFINEMENT,
            border_grading: DEFAULT_BORDER_GRADING,
            collision_safe: false,
        }
    }
}

impl FoamRemeshParams {
    /// The checks [`remesh_foam`] makes of its parameters, for callers that take them
    /// long before the first remeshing (the run driver).
    pub fn validate(&self) -> Result<(), FoamRemeshError> {
        for (name, value) in [
            ("max_volume_change", self.max_volume_change),
            ("smoothing_step", self.smoothing_step),
            ("border_grading", self.border_grading),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FoamRemeshError::Param { name, value });
            }
        }
        let f = self.border_refinement;
        if !(f > 0.0 && f <= 1.0) {
            return Err(FoamRemeshError::BorderRefinement(f));
        }
        Ok(())
    }
}

/// Default [`FoamRemeshParams::border_refinement`] (and of the run's
/// `RemeshConfig::border_refinement`): uniform. No one factor meets all of the issue's
/// checks (`tests/foam_physics.rs`): at 0.7 the triple bubble's corners come within
/// 0.51° (2.78° uniform) and HGF's sample's border angles to 1.51° (2.06°) at the same
/// automatic step, but the `double:1,2` wall radius moves from −0.71% to −1.2% (the
/// issue allows 1%); 0.4 brings `double:1,2`'s angles to 0.81° at rest but shortens
/// the step ~4.7× and tangles HGF's sample. Callers opt in.
pub const DEFAULT_BORDER_REFINEMENT: f64 = 1.0;
/// Default [`FoamRemeshParams::border_grading`] (size gradient `(1 − f)/g` = 0.2).
pub const DEFAULT_BORDER_GRADING: f64 = 3.0;

/// What foam remeshing did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FoamRemeshReport {
    pub splits: usize,
    pub collapses: usize,
    pub flips: usize,
    /// Smoothing moves skipped (fold, or over the volume budget).
    pub smoothing_refused: usize,
    /// Collapses and flips refused by the volume budget alone.
    pub volume_refused: usize,
    /// Faces or vertices changed (rebuild connectivity-dependent data).
    pub topology_changed: bool,
    pub positions_changed: bool,
    /// Largest `|ΔV|/V` over the closed regions (region ≥ 1 with positive volume).
    pub max_region_volume_change: f64,
    /// The target edge length used.
    pub target_edge: f64,
    pub ms: f64,
    /// Collapses and flips refused because faces would have met
    /// ([`FoamRemeshParams::collision_safe`]).
    pub collision_refused: usize,
    /// The whole pass refused because its result would still have had faces
    /// meeting (`run::remesh_foam_simulation` with `SimParams::collision_safe`).
    pub pass_refused: bool,
}

/// Why a foam could not be remeshed. One line each.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FoamRemeshError {
    #[error("foam remesh: {0}")]
    Foam(#[from] FoamMeshError),
    #[error("foam remesh: {0}")]
    Attributes(#[from] MeshError),
    #[error("foam remesh: {name} must be positive and finite, not {value}")]
    Param { name: &'static str, value: f64 },
    #[error("foam remesh: border_refinement must be in (0, 1], not {0}")]
    BorderRefinement(f64),
}

/// Remeshes `foam` in place towards `params.target_edge`, keeping its Plateau borders
/// and corners (see the module notes), and compacts it: dead faces and collapsed
/// vertices are dropped, the survivors keep their relative order, new vertices follow.
/// `attrs` must have one value per vertex and comes back remapped. On error nothing
/// is changed.
pub fn remesh_foam(
    foam: &mut LabelledSoup,
    attrs: &mut VertexAttributes,
    params: &FoamRemeshParams,
) -> Result<FoamRemeshReport, FoamRemeshError> {
    let start = Instant::now();
    // Checks labels and faces; its mean edge is the default target.
    let mesh = FoamMesh::new(foam)?;
    attrs.check_len(foam.soup.positions.len())?;
    params.validate()?;
    let sizing = BorderSizing {
        refinement: params.border_refinement,
        grading: params.border_grading,
    };
    let target = params
        .target_edge
        .unwrap_or_else(|| mesh.mean_edge_length());
    drop(mesh);
    let mut report = FoamRemeshReport {
        target_edge: target,
        ..Default::default()
    };
    if !(target.is_finite() && target > 0.0) || foam.soup.triangles.is_empty() {
        report.ms = start.elapsed().as_secs_f64() * 1e3;
        return Ok(report);
    }
    let volumes_before = foam.region_volumes();
    let work = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let conserved_before = conserved_integrals(&work, attrs);
    let need_mass = attrs.needs_mass();
    let mut r = Remesher {
        w: work,
        attrs,
        target,
        cos_max: params.max_normal_change_deg.to_radians().cos(),
        budget: VolumeBudget::new(volumes_before.clone(), params.max_volume_change),
        need_mass,
        volume_refused: 0,
        sizing,
        size: Vec::new(),
        grid: None,
        collision_refused: 0,
    };
    for _ in 0..params.iterations {
        if params.collision_safe {
            // Rebuilt per iteration: purges the entries smoothing left stale.
            r.grid = Some(FaceGrid::new(&r.w, target));
        }
        r.budget.new_pass();
        r.update_sizes();
        report.splits += r.split_long();
        r.update_sizes();
        report.collapses += r.collapse_short();
        report.flips += r.flip_to_valence();
        r.update_sizes();
        let topo = r.smooth_topology();
        for _ in 0..params.smoothing_passes {
            let (moved, refused) = r.smooth(params.smoothing_step, &topo);
            report.positions_changed |= moved;
            report.smoothing_refused += refused;
        }
    }
    report.volume_refused = r.volume_refused;
    report.collision_refused = r.collision_refused;
    report.topology_changed = report.splits + report.collapses + report.flips > 0;
    report.positions_changed |= report.topology_changed;
    let Remesher { w: work, .. } = r;
    let (new_foam, map, component) = compact(work, foam.regions);
    attrs.renumber(&map);
    restore_conserved(&new_foam, &component, attrs, &conserved_before);
    let volumes_after = new_foam.region_volumes();
    report.max_region_volume_change = volumes_before
        .iter()
        .zip(&volumes_after)
        .skip(1)
        .filter(|(&b, _)| b > 0.0)
        .map(|(&b, &a)| ((a - b) / b).abs())
        .fold(0.0, f64::max);
    *foam = new_foam;
    report.ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(report)
}

/// [`remesh_foam`] on the simulation's arrays (positions, triangles, one label pair
/// per face), for callers that keep no [`LabelledSoup`]. On error the arrays are
/// untouched.
pub fn remesh_foam_arrays(
    positions: &mut Vec<DVec3>,
    triangles: &mut Vec<[u32; 3]>,
    labels: &mut Vec<[u32; 2]>,
    regions: u32,
    attrs: &mut VertexAttributes,
    params: &FoamRemeshParams,
) -> Result<FoamRemeshReport, FoamRemeshError> {
    let mut foam = LabelledSoup {
        soup: TriangleSoup::new(std::mem::take(positions), std::mem::take(triangles)),
        labels: std::mem::take(labels),
        regions,
    };
    let result = remesh_foam(&mut foam, attrs, params);
    *positions = foam.soup.positions;
    *triangles = foam.soup.triangles;
    *labels = foam.labels;
    result
}

pub(super) struct Remesher<'a, 'c> {
    w: Work,
    attrs: &'a mut VertexAttributes<'c>,
    target: f64,
    cos_max: f64,
    budget: VolumeBudget,
    need_mass: bool,
    volume_refused: usize,
    sizing: BorderSizing,
    /// Target edge length per vertex ([`BorderSizing::sizes`]), kept up to date
    /// through splits (new vertices take their edge's size) and recomputed before
    /// the splits and the collapses.
    size: Vec<f64>,
    /// The collision broad phase ([`FoamRemeshParams::collision_safe`]).
    grid: Option<FaceGrid>,
    collision_refused: usize,
}

impl Remesher<'_, '_> {
    /// Whether the faces `cands` an operation would leave (over the current
    /// positions) meet each other or any live face outside `skip`; counts a refusal.
    fn collides(&mut self, cands: &[[u32; 3]], skip: &[u32]) -> bool {
        let Some(grid) = self.grid.as_mut() else {
            return false;
        };
        let hit = grid.meets(&self.w, cands, skip);
        self.collision_refused += hit as usize;
        hit
    }

    /// Enters faces an operation changed at their new place in the broad phase.
    fn reinsert(&mut self, faces: &[u32]) {
        if let Some(grid) = self.grid.as_mut() {
            for &f in faces {
                grid.insert(&self.w, f);
            }
        }
    }

    fn update_sizes(&mut self) {
        self.size = self.sizing.sizes(&self.w, self.target);
    }

    /// The target length of edge `a–b`: the mean of its ends' sizes.
    #[inline]
    fn edge_size(&self, a: u32, b: u32) -> f64 {
        0.5 * (self.size[a as usize] + self.size[b as usize])
    }

    fn mass_weights(&self, a: u32, b: u32) -> (f64, f64) {
        if self.need_mass {
            self.w.mass_weights(a, b)
        } else {
            (0.5, 0.5)
        }
    }

    /// `new` is a usable replacement for triangle normal `old` (both unnormalised):
    /// not degenerate, not turned by more than the allowed angle.
    #[inline]
    fn normal_ok(&self, old: DVec3, new: DVec3) -> bool {
        let (lo, ln) = (old.length_squared(), new.length_squared());
        if ln <= 1e-24 * self.target.powi(4) {
            return false;
        }
        let d = old.dot(new);
        d > 0.0 && d * d >= self.cos_max * self.cos_max * lo * ln
    }
}

/// Drops dead faces and collapsed vertices; returns the foam, the vertex
/// renumbering and the surviving vertices' components.
fn compact(w: Work, regions: u32) -> (LabelledSoup, Renumbering, Vec<u32>) {
    let mut old_to_new = vec![INVALID; w.pos.len()];
    let mut positions = Vec::new();
    let mut component = Vec::new();
    for (v, &live) in w.vert_live.iter().enumerate() {
        if live {
            old_to_new[v] = positions.len() as u32;
            positions.push(w.pos[v]);
            component.push(w.component[v]);
        }
    }
    let mut triangles = Vec::new();
    let mut labels = Vec::new();
    for (f, t) in w.tris.iter().enumerate() {
        if w.face_live[f] {
            triangles.push(t.map(|v| old_to_new[v as usize]));
            labels.push(w.labels[f]);
        }
    }
    let foam = LabelledSoup {
        soup: TriangleSoup::new(positions, triangles),
        labels,
        regions,
    };
    (foam, Renumbering::from_old_to_new(old_to_new), component)
}

fn n_components(component: &[u32]) -> usize {
    component.iter().map(|&c| c as usize + 1).max().unwrap_or(0)
}

/// `Σ h·A` per (channel, component) for `Conserved` channels, `A` the barycentric
/// vertex area over every face (a border vertex's area sums all its sheets).
fn conserved_integrals(w: &Work, attrs: &VertexAttributes) -> Vec<Vec<f64>> {
    if !attrs
        .channels()
        .any(|c| c.rule() == TransferRule::Conserved)
    {
        return Vec::new();
    }
    let area = soup_vertex_areas(&w.pos, w.live_faces().map(|(t, _)| t));
    integrals(&area, &w.component, attrs)
}

fn integrals(area: &[f64], component: &[u32], attrs: &VertexAttributes) -> Vec<Vec<f64>> {
    attrs
        .channels()
        .map(|c| {
            let mut sums = vec![0.0; n_components(component)];
            if c.rule() == TransferRule::Conserved {
                if let Some(h) = c.densities() {
                    for (v, &a) in area.iter().enumerate() {
                        sums[component[v] as usize] += h[v] * a;
                    }
                }
            }
            sums
        })
        .collect()
}

fn restore_conserved(
    foam: &LabelledSoup,
    component: &[u32],
    attrs: &mut VertexAttributes,
    before: &[Vec<f64>],
) {
    if before.is_empty() {
        return;
    }
    let area = soup_vertex_areas(&foam.soup.positions, foam.soup.triangles.iter());
    let after = integrals(&area, component, attrs);
    for (ci, c) in attrs.channels_mut().enumerate() {
        if c.rule() != TransferRule::Conserved {
            continue;
        }
        let scale = restoring_scales(&before[ci], &after[ci]);
        if let Some(h) = c.densities_mut() {
            for (v, x) in h.iter_mut().enumerate() {
                *x *= scale[component[v] as usize];
            }
        }
    }
}

/// Barycentric vertex areas (a third of each incident face).
pub(crate) fn soup_vertex_areas<'t>(
    positions: &[DVec3],
    tris: impl Iterator<Item = &'t [u32; 3]>,
) -> Vec<f64> {
    let mut area = vec![0.0; positions.len()];
    for t in tris {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let third = (b - a).cross(c - a).length() / 6.0;
        for &v in t {
            area[v as usize] += third;
        }
    }
    area
}

/// Rejects slivers: area at least a tiny fraction of the longest edge squared.
#[inline]
fn not_needle(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let l2 = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    (b - a).cross(c - a).length() > 1e-3 * l2
}
