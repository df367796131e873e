//! Pinch-off inside the run: every step, each open film between two rims (a
//! catenoid) — and each blown film on one rim — is probed for a neck shorter than
//! [`RunConfig::pinch_loop_edges`](super::RunConfig::pinch_loop_edges) target edges
//! ([`crate::pinch::find_neck`]); the first one found is cut there
//! ([`crate::pinch::cut_at_level`]). Velocity and film thickness follow the kept
//! vertices, a cap's centre takes its loop's means; the simulation gets the new
//! components (the far side after the last), the flow solver the new mesh, and the
//! pinch is a `pinch` event naming the two components. Its `liquid_removed` is the
//! removed band's `∫h dA`; each piece fills its new cap from its own liquid, so the
//! film liquid drops by exactly that.
//!
//! The probe runs every step: a neck moves at most a quarter edge per step
//! (`Dt::Auto`'s displacement limit), so a threshold of a few edges cannot be
//! skipped over, and it costs a Dijkstra per probed film (measured in the README's
//! figures for the catenoid).

use super::error::{Context, RunError};
use super::{SimRun, TopologyEvent, TopologyKind, TopologyReason};
use crate::geometry::component_volumes;
use crate::pinch::{cut_at_level, find_neck, rim_distances, Origin};
use crate::TriangleSoup;
use glam::DVec3;

/// Most steps after a pinch that remesh every step. The two stubs retract fast (their
/// tips are as curved as the neck was), crushing the triangles behind the tips within
/// a few steps: remeshing only every `remesh_every` steps let slivers form and the
/// step fell to 4e-7 s on the 96-vertex rings. So after a pinch the film is remeshed
/// every step for at least [`RETRACTION_MIN_STEPS`], and then for as long as a vertex
/// would travel more than a quarter edge before the next regular remesh.
const RETRACTION_MAX_STEPS: u32 = 2000;
const RETRACTION_MIN_STEPS: u32 = 10;

/// Whether this step remeshes because a pinch is still retracting (`left`: the
/// steps the window has left, counted down here).
pub(super) fn remesh_soon(
    left: &mut u32,
    sim: &crate::dynamics::Simulation,
    dt: f64,
    every: usize,
    edge: f64,
) -> bool {
    if *left == 0 || every == 0 {
        return false;
    }
    *left -= 1;
    let vmax = sim
        .velocities()
        .iter()
        .map(|v| v.length_squared())
        .fold(0.0, f64::max)
        .sqrt();
    let fast = vmax * dt * every as f64 > 0.25 * edge;
    if !fast && *left < RETRACTION_MAX_STEPS - RETRACTION_MIN_STEPS {
        *left = 0;
    }
    true
}

/// `∫h dA` of face `t` on its barycentric vertex shares (a third of its area each).
fn face_liquid(x: &[DVec3], t: [u32; 3], h: &[f64]) -> f64 {
    let [a, b, c] = t.map(|v| x[v as usize]);
    (b - a).cross(c - a).length() / 6.0 * t.iter().map(|&v| h[v as usize]).sum::<f64>()
}

/// One film to probe: its component, the rim the distance starts from, and the far
/// end (the other rim's vertices, or none for a blown film on one ring).
struct Probe {
    component: u32,
    sources: Vec<u32>,
    far_rim: Option<Vec<u32>>,
}

impl SimRun {
    /// The films that may pinch now: open components spanning exactly two wires,
    /// and those on one wire whose volume is held (blown).
    fn pinch_probes(&self) -> Vec<Probe> {
        let Some(sim) = &self.sim else {
            return Vec::new();
        };
        let wires = self.wires();
        let mut rims: Vec<Vec<(usize, Vec<u32>)>> = vec![Vec::new(); sim.num_components()];
        for &v in sim.pinned() {
            let c = sim.component_of_vertex()[v as usize] as usize;
            let p = sim.positions()[v as usize];
            let w = (0..wires.len())
                .min_by(|&a, &b| wires[a].distance(p).total_cmp(&wires[b].distance(p)))
                .unwrap_or(0);
            match rims[c].iter_mut().find(|(x, _)| *x == w) {
                Some((_, vs)) => vs.push(v),
                None => rims[c].push((w, vec![v])),
            }
        }
        rims.into_iter()
            .enumerate()
            .filter_map(|(c, mut r)| match r.len() {
                2 => {
                    let (_, far) = r.pop()?;
                    let (_, near) = r.pop()?;
                    Some(Probe {
                        component: c as u32,
                        sources: near,
                        far_rim: Some(far),
                    })
                }
                1 if sim.held_open_volume(c).is_some() => Some(Probe {
                    component: c as u32,
                    sources: r.pop()?.1,
                    far_rim: None,
                }),
                _ => None,
            })
            .collect()
    }

    /// Probes the films and pinches the first neck found; true when one pinched.
    pub(super) fn pinch_due(&mut self) -> Result<bool, RunError> {
        let edges = self.pinch_loop_edges;
        let max_length = edges * self.target_edge();
        match &self.sim {
            Some(sim) if edges > 0.0 && !sim.pinned().is_empty() && sim.face_labels().is_none() => {
            }
            _ => return Ok(false),
        }
        for probe in self.pinch_probes() {
            let Some(sim) = &self.sim else {
                return Ok(false);
            };
            let (x, tris) = (sim.positions(), sim.triangles());
            let dist = rim_distances(x, tris, sim.topology(), &probe.sources);
            let comp = sim.component_of_vertex();
            let faces: Vec<usize> = (0..tris.len())
                .filter(|&f| comp[tris[f][0] as usize] == probe.component)
                .collect();
            let far = match &probe.far_rim {
                Some(rim) => rim
                    .iter()
                    .map(|&v| dist[v as usize])
                    .fold(f64::INFINITY, f64::min),
                None => faces
                    .iter()
                    .flat_map(|&f| tris[f])
                    .map(|v| dist[v as usize])
                    .fold(0.0, f64::max),
            };
            if let Some(neck) = find_neck(x, tris, &faces, &dist, far, max_length) {
                let closed = probe.far_rim.is_none();
                if self.pinch_at(probe.component, &dist, neck.level, closed)? {
                    return Ok(true);
                }
            }
        }
        Ok(false)
    }

    /// Cuts component `c` at `level` of `dist`; the far side becomes a new component,
    /// a closed bubble held at the volume it encloses when `closed`. False (nothing
    /// changed) when the level does not cut the film into two clean pieces.
    fn pinch_at(
        &mut self,
        c: u32,
        dist: &[f64],
        level: f64,
        closed: bool,
    ) -> Result<bool, RunError> {
        self.flush_film()?;
        self.feed_blown_films();
        let Some(sim) = self.sim.as_mut() else {
            return Ok(false);
        };
        let nc = sim.num_components() as u32;
        let cut = match cut_at_level(
            sim.positions(),
            sim.triangles(),
            sim.component_of_vertex(),
            nc,
            c,
            dist,
            level,
        ) {
            Ok(cut) => cut,
            Err(e) => {
                log::debug!("pinch of component {c} at level {level} refused: {e}");
                return Ok(false);
            }
        };
        let (step, time) = (sim.step_count(), sim.time());
        let carry = |values: &[f64]| -> Vec<f64> {
            cut.origin
                .iter()
                .map(|o| match o {
                    Origin::Kept(v) => values[*v as usize],
                    Origin::Cap(lp) => {
                        lp.iter().map(|&v| values[v as usize]).sum::<f64>() / lp.len() as f64
                    }
                })
                .collect()
        };
        let old_v = sim.velocities();
        let velocities: Vec<DVec3> = cut
            .origin
            .iter()
            .map(|o| match o {
                Origin::Kept(v) => old_v[*v as usize],
                Origin::Cap(lp) => {
                    lp.iter().map(|&v| old_v[v as usize]).sum::<DVec3>() / lp.len() as f64
                }
            })
            .collect();
        let mut thickness = carry(&self.thickness_nm);
        // The band's film leaves the simulation: its liquid on the barycentric areas
        // the stats use (what the kept vertices' lumped areas lose with it).
        let old_x = sim.positions();
        let liquid_removed: f64 = cut
            .removed
            .iter()
            .map(|&t| face_liquid(old_x, t, &self.thickness_nm))
            .sum();
        let far = cut.far_component;
        let mut triangles = cut.triangles;
        let mut volumes =
            component_volumes(&cut.positions, &triangles, &cut.component, nc as usize + 1);
        if closed && volumes[far as usize] < 0.0 {
            // The bubble's faces face inwards (blown against the film's normals).
            for t in triangles.iter_mut() {
                if cut.component[t[0] as usize] == far {
                    t.swap(1, 2);
                }
            }
            volumes[far as usize] = -volumes[far as usize];
        }
        // The caps are new film: each piece fills its cap from its own liquid (one
        // uniform dilution), so it keeps exactly what its kept faces held and
        // `liquid_removed` is the band's, never negative.
        let is_cap: Vec<bool> = cut
            .origin
            .iter()
            .map(|o| matches!(o, Origin::Cap(_)))
            .collect();
        let pieces = nc as usize + 1;
        let (mut kept, mut all) = (vec![0.0; pieces], vec![0.0; pieces]);
        for &t in &triangles {
            let k = cut.component[t[0] as usize] as usize;
            let q = face_liquid(&cut.positions, t, &thickness);
            all[k] += q;
            if !t.iter().any(|&v| is_cap[v as usize]) {
                kept[k] += q;
            }
        }
        for (h, &k) in thickness.iter_mut().zip(&cut.component) {
            let k = k as usize;
            if (k == c as usize || k == far as usize) && all[k] > 0.0 {
                *h *= kept[k] / all[k];
            }
        }
        let mut targets = sim.target_volumes().to_vec();
        targets[c as usize] = 0.0;
        targets.push(if closed { volumes[far as usize] } else { 0.0 });
        let faces_removed = cut.removed.len();
        sim.replace_mesh(
            TriangleSoup::new(cut.positions, triangles),
            cut.component,
            velocities,
            Some(targets),
        )
        .at(|| format!("pinching film {c}"))?;
        self.thickness_nm = thickness;
        self.bubble_ids.push(self.next_bubble_id);
        self.next_bubble_id += 1;
        let ior = self.ior[c as usize];
        self.ior.push(ior);
        if self.remesh_every > 0 {
            // The caps are fans of long thin triangles: even them out now.
            self.remesh.run(sim, &mut self.thickness_nm)?;
        }
        if let Some(flow) = &mut self.flow {
            flow.solver
                .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                .at(|| format!("pinching film {c}"))?;
        }
        self.topology_version += 1;
        self.remesh_soon = RETRACTION_MAX_STEPS;
        if closed {
            self.blown_pinched(c);
        }
        self.push_topology_event(TopologyEvent {
            kind: TopologyKind::Pinch,
            reason: TopologyReason::Neck,
            regions: vec![c, far],
            step,
            time,
            liquid_removed,
            faces_removed,
            faces_added: cut.faces_added,
        });
        Ok(true)
    }
}
