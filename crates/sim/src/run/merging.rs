//! Merging inside a run (issue 15): after each dynamics step, two bubbles whose
//! films came within the merge distance join into a double bubble
//! ([`crate::foam::merge`]). Velocity and film thickness are carried to the new
//! vertices as the remesher carries them (mass-weighted; blended and not rescaled).
//! The event's `liquid_removed` is the film liquid before less after: the two
//! contact patches' less the new wall's and strips'. The strips span the gap, so on
//! a small first contact (strip area ≈ perimeter × gap, comparable to the patch) the
//! carried thickness would hold more liquid than before; a merge makes no liquid, so
//! then the film is scaled back to what it held and `liquid_removed` is 0. The
//! new Plateau border starts with the configured border radius, as the borders of a
//! foam that is loaded do.
//!
//! Separate bubbles merge only when the run simulates them as one labelled foam
//! (bubble `k` is region `k + 1`): [`labels_for_merging`] decides that at the start.

use super::error::Context;
use super::{RunError, SimRun, TopologyEvent, TopologyKind, TopologyReason};
use crate::foam::merge::{components_near, merge_films};
use crate::foam::FaceLabels;
use crate::mesh::{Channel, TransferRule, VertexAttributes};
use crate::thickness::BorderLiquid;
use crate::TriangleSoup;

/// The labels that make separate closed bubbles one foam, so that they can merge:
/// component `k` is region `k + 1` against the outside 0. `None` unless there are two
/// or more components and every one is closed (each edge has exactly two faces; wire
/// films stay plain meshes).
pub(super) fn labels_for_merging(soup: &TriangleSoup, component: &[u32]) -> Option<FaceLabels> {
    let n_comp = component.iter().map(|&c| c + 1).max().unwrap_or(0);
    if n_comp < 2 || soup.triangles.is_empty() {
        return None;
    }
    let mut edges: Vec<(u32, u32)> = soup
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        if j - i != 2 {
            return None;
        }
        i = j;
    }
    Some(FaceLabels {
        labels: soup
            .triangles
            .iter()
            .map(|t| [component[t[0] as usize] + 1, 0])
            .collect(),
        regions: n_comp + 1,
    })
}

/// Steps after a region pair's last merge during which its wall's border is
/// searched for sheets to zip (the zipping of a thrown pair takes a few merges
/// within some tens of steps; a settled wall's sheets meet at 120° and never do).
const ZIP_PATIENCE: u64 = 200;

impl SimRun {
    /// Merges one contact that is within the merge distance, if any; true when the
    /// mesh changed.
    pub(super) fn merge_due(&mut self) -> Result<bool, RunError> {
        let Some(params) = self.merge else {
            return Ok(false);
        };
        let d = params.distance * self.target_edge();
        let Some(sim) = &self.sim else {
            return Ok(false);
        };
        let Some(labels) = sim.face_labels() else {
            return Ok(false);
        };
        // Cheaply: bubbles apart, and no wall merged lately whose sheets could zip
        // further.
        let step_now = sim.step_count();
        self.zipping
            .retain(|&(_, last)| step_now.saturating_sub(last) <= ZIP_PATIENCE);
        let zip: Vec<[u32; 2]> = self.zipping.iter().map(|z| z.0).collect();
        if zip.is_empty()
            && components_near(sim.positions(), sim.component_of_vertex(), d).is_empty()
        {
            return Ok(false);
        }
        let labels = labels.clone();
        let Some(sim) = self.sim.as_mut() else {
            return Ok(false);
        };
        let old_comp = sim.component_of_vertex().to_vec();
        let liquid_before = total_liquid(sim.positions(), sim.triangles(), &self.thickness_nm);
        let mut soup = sim.to_soup();
        let mut face_labels = labels.labels.clone();
        let mut velocities = sim.velocities().to_vec();
        let mut thickness = self.thickness_nm.clone();
        let report = {
            let mut attrs = VertexAttributes::new()
                .with(Channel::new(
                    "velocity",
                    &mut velocities,
                    TransferRule::MassWeighted,
                ))
                .with(Channel::new(
                    "thickness",
                    &mut thickness,
                    TransferRule::Conserved,
                ));
            merge_films(
                &mut soup.positions,
                &mut soup.triangles,
                &mut face_labels,
                labels.regions,
                &old_comp,
                &mut attrs,
                d,
                &zip,
            )
        };
        let Some(report) = report else {
            return Ok(false);
        };
        // Each new piece keeps the scene index and IOR of the first old piece in it.
        let comp = soup.vertex_components();
        let n_new = comp.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        let mut from = vec![usize::MAX; n_new];
        for (new, &old) in report.vertices.new_to_old().iter().enumerate() {
            if let Some(&c) = old_comp.get(old as usize) {
                let slot = &mut from[comp[new] as usize];
                *slot = (*slot).min(c as usize);
            }
        }
        share_momentum(&mut velocities, &report.vertices, &old_comp, &comp);
        let (step, time) = (sim.step_count(), sim.time());
        sim.replace_foam_mesh(
            soup,
            comp,
            FaceLabels {
                labels: face_labels,
                regions: labels.regions,
            },
            velocities,
            None,
        )
        .at(|| format!("merging regions {:?}", report.regions))?;
        self.bubble_ids = from.iter().map(|&c| self.bubble_ids[c]).collect();
        self.ior = from.iter().map(|&c| self.ior[c]).collect();
        self.thickness_nm = thickness;
        let mut liquid_after = total_liquid(sim.positions(), sim.triangles(), &self.thickness_nm);
        if liquid_after > liquid_before {
            let scale = liquid_before / liquid_after;
            self.thickness_nm.iter_mut().for_each(|h| *h *= scale);
            liquid_after = liquid_before;
        }
        if self.borders.is_some() {
            // Old borders keep nothing of a merge's region pair; the new border is
            // filled as a loaded foam's is.
            self.borders = Some(BorderLiquid::new(
                sim.positions(),
                sim.triangles(),
                self.border_radius0,
            ));
        }
        if let Some(flow) = &mut self.flow {
            flow.solver
                .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                .at(|| format!("merging regions {:?}", report.regions))?;
        }
        self.topology_version += 1;
        if let [[a, b]] = report.walls[..] {
            let pair = [a.min(b), a.max(b)];
            self.zipping.retain(|z| z.0 != pair);
            self.zipping.push((pair, step));
        }
        // A merge across a foam's border (two walls) has none to zip: its walls meet
        // the border of three bubbles, which a zip's patch may not reach.
        let mut regions: Vec<u32> = report.walls.iter().flatten().copied().collect();
        if report.walls.len() > 1 {
            regions.sort_unstable();
            regions.dedup();
        }
        self.push_topology_event(TopologyEvent {
            kind: TopologyKind::Merge,
            reason: if report.zipped {
                TopologyReason::Zip
            } else {
                TopologyReason::Contact
            },
            regions,
            step,
            time,
            liquid_removed: liquid_before - liquid_after,
            faces_removed: report.faces_removed,
            faces_added: report.faces_added,
        });
        Ok(true)
    }
}

/// Merging is inelastic: the films joined, the two bubbles move on with their
/// common mean velocity (each vertex keeps its own motion relative to its bubble's
/// mean). Without this the rest of both sheets keeps closing in on the small new
/// wall and crosses outside it before the border can spread (the films beyond the
/// wall are no longer separate pieces, which is all the merge check compares).
/// Means are over vertices (the bubbles' meshes have the same edge length).
fn share_momentum(
    velocities: &mut [glam::DVec3],
    map: &crate::renumber::Renumbering,
    old_comp: &[u32],
    comp: &[u32],
) {
    let n_old = old_comp.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let n_new = comp.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let mut old_sum = vec![(glam::DVec3::ZERO, 0.0); n_old];
    let mut new_sum = vec![(glam::DVec3::ZERO, 0.0); n_new];
    for (new, &old) in map.new_to_old().iter().enumerate() {
        let Some(&c) = old_comp.get(old as usize) else {
            continue;
        };
        let v = velocities[new];
        old_sum[c as usize].0 += v;
        old_sum[c as usize].1 += 1.0;
        new_sum[comp[new] as usize].0 += v;
        new_sum[comp[new] as usize].1 += 1.0;
    }
    let mean = |s: &(glam::DVec3, f64)| {
        if s.1 > 0.0 {
            s.0 / s.1
        } else {
            glam::DVec3::ZERO
        }
    };
    for (new, &old) in map.new_to_old().iter().enumerate() {
        let common = mean(&new_sum[comp[new] as usize]);
        velocities[new] = match old_comp.get(old as usize) {
            Some(&c) => velocities[new] - mean(&old_sum[c as usize]) + common,
            None => common,
        };
    }
}

/// `Σ h·A` with `A` the barycentric vertex areas (a third of each face), the
/// measure of the thickness stats' `liquid_volume`.
fn total_liquid(positions: &[glam::DVec3], triangles: &[[u32; 3]], h: &[f64]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [p, q, r] = t.map(|v| positions[v as usize]);
            let third = (q - p).cross(r - p).length() / 6.0;
            third * t.iter().map(|&v| h[v as usize]).sum::<f64>()
        })
        .sum()
}
