//! Bursting in foams inside the run (issue 15): the surgery of
//! [`crate::foam::burst`] applied to the running simulation, with everything the run
//! carries per vertex brought across the way remeshing does it (velocities and film
//! thickness by the surgery's vertex [`crate::renumber::Renumbering`]: survivors keep
//! their values bit for bit; the border liquid re-fitted to the borders that are
//! left; the flow's edge lists rebuilt), the targets of the untouched regions kept
//! bit for bit, and one [`TopologyEvent`] per burst.
//!
//! Foam bubbles are numbered as the scene's closed surfaces are: bubble `k` is region
//! `k + 1` (each closed surface of a `[[bubble]]` one region, then each cell of a
//! foam in order, see `bubble_scene::world`), so `pop(k)` and `[[burst]] bubble = k`
//! burst region `k + 1`'s outer wall; `[[burst]] wall = [a, b]` and
//! [`SimRun::pop_wall`] name regions directly.

use super::bursting::is_due;
use super::config::ScheduledWallBurst;
use super::error::{Context, RunError};
use super::hole::Hole;
use super::topology_events::{TopologyEvent, TopologyKind, TopologyReason};
use super::{BurstReason, SimRun};
use crate::foam::burst::{burst_inner, burst_outer, Burst};
use crate::foam::FaceLabels;

/// The scheduled wall bursts, each fired once.
#[derive(Clone, Debug, Default)]
pub(super) struct WallSchedule {
    entries: Vec<(ScheduledWallBurst, bool)>,
}

impl WallSchedule {
    /// Checks every entry names a wall the foam has now (`labels`; `None`: not a foam,
    /// so any entry is an error).
    pub(super) fn new(
        walls: &[ScheduledWallBurst],
        labels: Option<&FaceLabels>,
    ) -> Result<Self, RunError> {
        for w in walls {
            let what = || format!("wall = [{}, {}]", w.wall[0], w.wall[1]);
            let Some(labels) = labels else {
                return Err(RunError::NoSuchWall {
                    what: what(),
                    why:
                        "walls burst only in foams (the scene has no [[cluster]] or labelled mesh)"
                            .into(),
                });
            };
            if let Some(why) = wall_problem(labels, w.wall) {
                return Err(RunError::NoSuchWall { what: what(), why });
            }
        }
        Ok(Self {
            entries: walls.iter().map(|&w| (w, false)).collect(),
        })
    }

    pub(super) fn due(&mut self, step: u64, time: f64, dt: f64) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for (w, done) in &mut self.entries {
            if !*done && is_due(w.at, step, time, dt) {
                *done = true;
                out.push(w.wall);
            }
        }
        out
    }
}

/// Why `wall` is not a wall of the foam, if it is not.
fn wall_problem(labels: &FaceLabels, [a, b]: [u32; 2]) -> Option<String> {
    if a == b {
        return Some(format!(
            "a wall separates two different regions, got {a} twice"
        ));
    }
    if let Some(r) = [a, b].into_iter().find(|&r| r >= labels.regions) {
        return Some(format!(
            "region {r} does not exist (the foam has regions 0..{}, 0 the air)",
            labels.regions
        ));
    }
    let shares = labels.labels.iter().any(|&l| l == [a, b] || l == [b, a]);
    (!shares).then(|| {
        if a == 0 || b == 0 {
            format!("region {} has no wall against the air", a.max(b))
        } else {
            format!("regions {a} and {b} share no wall")
        }
    })
}

/// Why a scheduled `[[burst]] bubble = k` cannot burst in this foam, if it cannot.
pub(super) fn bubble_problem(labels: &FaceLabels, bubble: usize) -> Option<String> {
    let region = bubble as u64 + 1;
    if region >= labels.regions as u64 {
        return Some(format!(
            "bubble {bubble} does not exist (the foam's bubbles are regions 1..{}, bubble k region k + 1)",
            labels.regions
        ));
    }
    wall_problem(labels, [region as u32, 0]).map(|why| {
        format!("bubble {bubble} (region {region}): {why}; burst an inner wall with wall = [a, b]")
    })
}

impl SimRun {
    /// Bursts the wall between regions `a` and `b` of a foam. With the air (0) on
    /// either side it is the other region's outer wall: that bubble joins the air and
    /// its walls with other bubbles become their outer walls (a [`TopologyKind::Burst`]
    /// of that region). Otherwise the inner wall bursts and the two cells coalesce
    /// into region `a` with the summed target volume (a [`TopologyKind::Coalesce`] of
    /// `[a, b]`). The removed films open as a rupture hole in renders, from their
    /// thinnest point, when the hole duration is positive.
    ///
    /// Returns the event (also queued for the next stats line), or `None` when the two
    /// regions share no wall now (one burst or coalesced already). Regions out of
    /// range, `a == b` and plain meshes are errors. `reason` is why it burst, the
    /// event's reason.
    pub fn pop_wall(
        &mut self,
        a: u32,
        b: u32,
        reason: BurstReason,
    ) -> Result<Option<TopologyEvent>, RunError> {
        let what = || format!("bursting wall [{a}, {b}] ({})", reason.as_str());
        let Some(labels) = self.face_labels() else {
            return Err(RunError::NoSuchWall {
                what: format!("wall = [{a}, {b}]"),
                why: "walls burst only in foams".into(),
            });
        };
        if a == b || a.max(b) >= labels.regions {
            return Err(RunError::NoSuchWall {
                what: format!("wall = [{a}, {b}]"),
                why: wall_problem(labels, [a, b]).unwrap_or_default(),
            });
        }
        if wall_problem(labels, [a, b]).is_some() {
            return Ok(None);
        }
        self.flush_film()?;
        let sim = self.sim.as_ref().expect("a foam has a simulation");
        let foam = sim.to_labelled_soup().expect("a foam has labels");
        let targets = sim.region_targets();
        let (burst, kind, regions) = if a == 0 || b == 0 {
            let r = a.max(b);
            (burst_outer(&foam, r, targets), TopologyKind::Burst, vec![r])
        } else {
            (
                burst_inner(&foam, a, b, targets),
                TopologyKind::Coalesce,
                vec![a, b],
            )
        };
        let burst = burst.map_err(|err| RunError::FoamBurst { what: what(), err })?;
        let event = self.install_burst(burst, kind, reason, regions, &what)?;
        Ok(Some(event))
    }

    /// A pop of bubble `bubble` in a foam: region `bubble + 1`'s outer wall bursts
    /// ([`Self::pop_wall`] with the air). An inner cell has no outer wall: an error.
    pub(super) fn pop_foam_bubble(
        &mut self,
        bubble: usize,
        reason: BurstReason,
    ) -> Result<(), RunError> {
        let Some(labels) = self.face_labels() else {
            return Ok(());
        };
        let region = bubble as u64 + 1;
        if region >= labels.regions as u64
            || !labels.labels.iter().any(|l| l.contains(&(region as u32)))
        {
            // Not (or no longer) there, as for plain pops.
            return Ok(());
        }
        if let Some(why) = wall_problem(labels, [region as u32, 0]) {
            return Err(RunError::NoSuchWall {
                what: format!("popping bubble {bubble} (region {region})"),
                why: format!("{why}; burst one of its walls instead"),
            });
        }
        self.pop_wall(region as u32, 0, reason)?;
        Ok(())
    }

    /// The rupture threshold in a foam: while some film is thinner than `threshold`,
    /// the wall of the thinnest face (by its mean corner thickness, among faces with a
    /// corner below it) bursts. True when anything burst.
    pub(super) fn foam_threshold_bursts(&mut self, threshold: f64) -> Result<bool, RunError> {
        let mut any = false;
        loop {
            let (Some(sim), Some(labels)) = (&self.sim, self.face_labels()) else {
                return Ok(any);
            };
            let h = &self.thickness_nm;
            let thinnest = sim
                .triangles()
                .iter()
                .zip(&labels.labels)
                .filter(|(t, _)| t.iter().any(|&v| h[v as usize] < threshold))
                .map(|(t, &l)| (t.iter().map(|&v| h[v as usize]).sum::<f64>(), l))
                .min_by(|x, y| x.0.total_cmp(&y.0));
            let Some((_, [a, b])) = thinnest else {
                return Ok(any);
            };
            // Coalescing keeps the smaller id; an outer wall is the bubble's.
            let (a, b) = if a == 0 || b == 0 {
                (a.max(b), 0)
            } else {
                (a.min(b), a.max(b))
            };
            if self.pop_wall(a, b, BurstReason::Threshold)?.is_none() {
                return Ok(any);
            }
            any = true;
        }
    }

    /// Scheduled wall bursts that fall due after this step; true when anything burst.
    pub(super) fn scheduled_wall_bursts(
        &mut self,
        step: u64,
        time: f64,
        dt: f64,
    ) -> Result<bool, RunError> {
        let mut any = false;
        for [a, b] in self.wall_schedule.due(step, time, dt) {
            any |= self.pop_wall(a, b, BurstReason::Scheduled)?.is_some();
        }
        Ok(any)
    }

    /// Puts the foam after `burst` into the run: simulation, per-vertex fields,
    /// border liquid, flow, rupture hole, components, event.
    fn install_burst(
        &mut self,
        burst: Burst,
        kind: TopologyKind,
        reason: BurstReason,
        regions: Vec<u32>,
        what: &dyn Fn() -> String,
    ) -> Result<TopologyEvent, RunError> {
        let sim = self.sim.as_mut().expect("a foam has a simulation");
        let (step, time) = (sim.step_count(), sim.time());
        let old_positions = sim.positions();
        let old_triangles = sim.triangles();
        let removed = burst.removed_faces();
        // ∫h dA of the removed faces on the barycentric areas the film stats use: the
        // survivors' lumped areas lose exactly these shares.
        let liquid_removed: f64 = removed
            .iter()
            .map(|&f| {
                let t = old_triangles[f as usize];
                let [p0, p1, p2] = t.map(|v| old_positions[v as usize]);
                let area = 0.5 * (p1 - p0).cross(p2 - p0).length();
                area / 3.0
                    * t.iter()
                        .map(|&v| self.thickness_nm[v as usize])
                        .sum::<f64>()
            })
            .sum();
        // A foam is one component; its film index is the burst wall's.
        let ior = removed
            .first()
            .map(|&f| sim.component_of_vertex()[old_triangles[f as usize][0] as usize] as usize)
            .and_then(|c| self.ior.get(c).copied())
            .unwrap_or(1.33);
        let hole = (self.hole_duration > 0.0 && !removed.is_empty()).then(|| {
            let mut remap = vec![u32::MAX; old_positions.len()];
            let (mut pos, mut tris, mut h) = (Vec::new(), Vec::new(), Vec::new());
            for &f in &removed {
                tris.push(old_triangles[f as usize].map(|v| {
                    if remap[v as usize] == u32::MAX {
                        remap[v as usize] = pos.len() as u32;
                        pos.push(old_positions[v as usize]);
                        h.push(self.thickness_nm[v as usize]);
                    }
                    remap[v as usize]
                }));
            }
            let seed = (0..h.len())
                .min_by(|&i, &j| h[i].total_cmp(&h[j]))
                .unwrap_or(0);
            Hole::new(pos, tris, h, ior, seed, time, self.hole_duration)
        });
        let faces_removed = removed.len();
        let old_component = sim.component_of_vertex().to_vec();
        let velocities = burst.vertices.apply(sim.velocities());
        let thickness = burst.vertices.apply(&self.thickness_nm);
        let (soup, labels) = burst.foam.split();
        let component = soup.vertex_components();
        // Each new piece is the old piece its vertices came from (a piece splits when
        // the burst bubble held its neighbours together).
        let pieces = component.iter().map(|&c| c + 1).max().unwrap_or(0) as usize;
        let mut origin = vec![usize::MAX; pieces];
        for (new, &c) in component.iter().enumerate() {
            if origin[c as usize] == usize::MAX {
                let old = burst.vertices.new_to_old()[new] as usize;
                origin[c as usize] = old_component[old] as usize;
            }
        }
        let before_borders = self.borders.as_ref().map(|b| {
            // The border liquid goes with the piece each old vertex ends up in.
            let mapped: Vec<u32> = (0..old_positions.len() as u32)
                .map(|v| {
                    burst
                        .vertices
                        .new_id(v)
                        .map_or(0, |n| component[n as usize])
                })
                .collect();
            b.snapshot(old_positions, &mapped)
        });
        if soup.triangles.is_empty() {
            self.sim = None;
            self.thickness_nm.clear();
            self.bubble_ids.clear();
            self.ior.clear();
            self.borders = None;
        } else {
            sim.replace_foam_mesh(soup, component, labels, velocities, Some(burst.targets))
                .at(what)?;
            self.thickness_nm = thickness;
            self.bubble_ids = origin.iter().map(|&o| self.bubble_ids[o]).collect();
            self.ior = origin.iter().map(|&o| self.ior[o]).collect();
            if let Some(before) = before_borders {
                self.borders = Some(crate::thickness::BorderLiquid::transferred(
                    &before,
                    sim.positions(),
                    sim.triangles(),
                    sim.component_of_vertex(),
                ));
            }
            if let Some(flow) = &mut self.flow {
                flow.solver
                    .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                    .at(what)?;
            }
        }
        self.holes.extend(hole);
        self.topology_version += 1;
        let event = TopologyEvent {
            kind,
            reason: TopologyReason::Burst(reason),
            regions,
            step,
            time,
            liquid_removed,
            faces_removed,
            faces_added: 0,
        };
        self.push_topology_event(event.clone());
        Ok(event)
    }
}
