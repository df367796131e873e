//! Blowing into a wand's film (issue 15): the film on one ring grows into a bubble
//! that pinches off and drifts away, leaving a disc on the wand.
//!
//! The model has two parts, both on the film's component while it is blown:
//! - **Volume inflow.** The film's volume — the signed volume between it and the
//!   flat disc of its ring ([`Simulation::open_volume`]) — is held
//!   ([`Simulation::hold_open_volume`], by the same normal volume correction that
//!   holds a bubble) at a target that grows by `volume_rate` per second from the
//!   volume the film had when blowing started.
//! - **The jet's push.** Inflow alone leaves a stable spherical cap on the ring (a
//!   cap of any volume is an equilibrium), and a drag along the axis on the faces the
//!   jet meets (`push · (n·a)²`, tried first) only stretches it into a sausage wider
//!   than the ring: the held volume keeps every cross-section open. What makes a neck
//!   is a pressure that rises along the axis, as the weight of a pendant drop does:
//!   the jet's momentum, stopped inside the bubble, presses harder on the far film
//!   than on the film near the ring. So every free vertex of the film is pushed
//!   along its unit normal `n` by `push · h`, `h` its height above the ring's plane
//!   on the side the film bulges to (`a` the axis that way): an extra pressure
//!   `push · h` on a film of unit areal mass (the dynamics' mass is the lumped
//!   area), whose total on the film is `push · V` along `a` (Archimedes). The ring
//!   holds the film back with at most `σ · 2πR`, so past Tate's law,
//!   `push · V > 2πσR`, no attached shape exists: the film near the ring narrows
//!   into a neck and the neck pinches ([`crate::pinch`]). The far part is capped
//!   into a closed bubble held at the volume it encloses, keeping its velocity, and
//!   the ring's part into a disc that is free again (its volume no longer held).
//!
//! The push is applied as a velocity kick before each step (`v += dt a_push`, the
//! previous step's `dt`), operator-split from the dynamics' passes so closed bubbles
//! and unblown films run exactly the code they ran before.
//!
//! While it grows the film is fed from the wand's meniscus at Frankel's thickness
//! ([`super::meniscus`]), so blowing does not dilute its liquid over the new area.
//!
//! A scene's `blow` stops once its bubble has pinched off; the window's `i` key
//! blows while held ([`SimRun::set_blowing`]).

use super::error::{Context, RunError};
use super::SimRun;
use crate::dynamics::Simulation;
use glam::DVec3;

/// How a wire film is blown into.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlowConfig {
    /// Volume blown in per second (scene units³/s).
    pub volume_rate: f64,
    /// The jet's pressure gradient along the ring's axis: a film vertex `h` above
    /// the ring's plane is accelerated along its normal by `push · h` (1/s²; a
    /// pressure per unit height on a film of unit areal mass, as the dynamics
    /// measure mass). A bubble leaves the ring once `push · V > 2πσR`.
    pub push: f64,
    /// Thickness (nm) of the film the wand's meniscus gives as the film grows;
    /// `None`: Frankel's law at the speed the film leaves the ring
    /// ([`super::meniscus`]). Either is capped at the flow's `wire_thickness_nm`.
    pub film_nm: Option<f64>,
}

impl Default for BlowConfig {
    /// What the window's `i` key blows into a ring of radius 1: Tate's volume
    /// `2πσR/push` ≈ 3.1 (a bubble of radius 0.9) in about two seconds at σ = 1;
    /// [`BlowConfig::scaled`] sizes it for other rings.
    fn default() -> Self {
        Self {
            volume_rate: 1.5,
            push: 2.0,
            film_nm: None,
        }
    }
}

impl BlowConfig {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.volume_rate.is_finite() && self.volume_rate >= 0.0) {
            return Err(format!(
                "blow.volume_rate must be >= 0, got {}",
                self.volume_rate
            ));
        }
        if !(self.push.is_finite() && self.push >= 0.0) {
            return Err(format!("blow.push must be >= 0, got {}", self.push));
        }
        if let Some(h) = self.film_nm {
            if !(h.is_finite() && h >= 0.0) {
                return Err(format!("blow.film_nm must be >= 0, got {h}"));
            }
        }
        Ok(())
    }

    /// The default sized for a ring of `radius`: volume ∝ R³ and, so that Tate's
    /// volume `2πσR/push` is too, push ∝ 1/R².
    pub fn scaled(radius: f64) -> Self {
        let d = Self::default();
        Self {
            volume_rate: d.volume_rate * radius.powi(3),
            push: d.push / (radius * radius),
            film_nm: d.film_nm,
        }
    }
}

/// One wire film that may be blown into.
#[derive(Clone, Debug)]
pub(super) struct Blower {
    /// The wire film (its index among the scene's `[[wire_film]]`s).
    film: usize,
    /// The scene's `blow` for this film, if any.
    scene: Option<BlowConfig>,
    /// What it blows with now.
    config: BlowConfig,
    active: bool,
    /// A scene's blow: stops after its bubble pinched off (the window's key: blows
    /// on while held).
    once: bool,
    /// The volume the film is held at now (`None`: not yet measured).
    target: Option<f64>,
    /// The film's component in the last step it was blown.
    pub(super) component: Option<u32>,
    /// The largest area (units²) the meniscus has fed the film for, and when it
    /// was last measured (`None`: not yet).
    fed: Option<(f64, f64)>,
}

/// One blower per wire film, active where `per_film` blows into it.
pub(super) fn blowers(wire_film: &[usize], per_film: &[Option<BlowConfig>]) -> Vec<Blower> {
    let films = wire_film.iter().map(|&f| f + 1).max().unwrap_or(0);
    (0..films)
        .map(|film| {
            let config = per_film.get(film).copied().flatten();
            Blower {
                film,
                scene: config,
                config: config.unwrap_or_default(),
                active: config.is_some(),
                once: true,
                target: None,
                component: None,
                fed: None,
            }
        })
        .collect()
}

/// After a step of `dt`: each blown film's target grows by its inflow.
pub(super) fn after_step(blowers: &mut [Blower], dt: f64) {
    for b in blowers.iter_mut().filter(|b| b.active) {
        if let Some(t) = &mut b.target {
            *t += b.config.volume_rate * dt;
        }
    }
}

/// The component of the open film whose rim is on `wire` (`None`: none is).
fn film_on(sim: &Simulation, wire: &crate::wire::Wire) -> Option<u32> {
    let (_, _, size) = wire.frame();
    sim.pinned()
        .iter()
        .find(|&&v| wire.distance(sim.positions()[v as usize]) <= 1e-6 * size.max(1e-300))
        .map(|&v| sim.component_of_vertex()[v as usize])
}

/// Kicks the free vertices of component `c` by `dt · push · h · n`: `h` the height
/// above the ring's plane (through `centre`, normal `axis`) on the side the film
/// bulges to, `n` the unit normal.
fn push(sim: &mut Simulation, c: u32, centre: DVec3, axis: DVec3, push: f64, dt: f64) {
    let comp = sim.component_of_vertex();
    // The side the film bulges to: its area vector (that of the ring's disc, by
    // Stokes, whatever the film's shape), which is also the side its normals face.
    let area: DVec3 = sim
        .triangles()
        .iter()
        .filter(|t| comp[t[0] as usize] == c)
        .map(|t| {
            let [a, b, d] = t.map(|v| sim.positions()[v as usize]);
            (b - a).cross(d - a)
        })
        .sum();
    let a = if area.dot(axis) < 0.0 { -axis } else { axis };
    let normals = crate::geometry::vertex_normals(sim.positions(), sim.triangles(), sim.topology());
    let x = sim.positions();
    let kicks: Vec<(usize, DVec3)> = (0..normals.len())
        .filter(|&v| comp[v] == c && !sim.is_pinned(v))
        .map(|v| {
            let h = (x[v] - centre).dot(a).max(0.0);
            (v, normals[v] * (push * h * dt))
        })
        .collect();
    let vel = sim.velocities_mut();
    for (v, dv) in kicks {
        vel[v] += dv;
    }
}

/// After the film flow advanced (its areas are the surface's now): the wand's
/// meniscus feeds each blown film for the area it grew past the largest it was fed
/// for, at [`super::meniscus::drawn_thickness_nm`], as one uniform thickness
/// increment over the film; the liquid added goes to `liquid_supplied`.
pub(super) fn feed(
    blowers: &mut [Blower],
    sim: &Simulation,
    flow: &mut super::flow::Flow,
    thickness_nm: &mut [f64],
    wire_film: &[usize],
    wires: &[crate::wire::Wire],
) {
    let areas = flow.solver.areas();
    if areas.len() != thickness_nm.len() {
        return;
    }
    let (comp, time) = (sim.component_of_vertex(), sim.time());
    for b in blowers.iter_mut() {
        let Some(c) = b.component.filter(|_| b.active) else {
            b.fed = None;
            continue;
        };
        let area: f64 = areas
            .iter()
            .zip(comp)
            .filter(|(_, &cv)| cv == c)
            .map(|(a, _)| a)
            .sum();
        let Some((fed_area, fed_time)) = b.fed else {
            b.fed = Some((area, time));
            continue;
        };
        let Some(w) = wire_film.iter().position(|&f| f == b.film) else {
            continue;
        };
        if area <= fed_area {
            b.fed = Some((fed_area, time));
            continue;
        }
        let grown = area - fed_area;
        let h = super::meniscus::drawn_thickness_nm(
            b.config.film_nm,
            grown,
            time - fed_time,
            super::meniscus::wire_length(&wires[w]),
            flow.params.scene_unit_m,
            flow.params.wire_thickness_nm,
        );
        let dh = h * grown / area;
        for ((hv, &cv), a) in thickness_nm.iter_mut().zip(comp).zip(areas) {
            if cv == c {
                *hv += dh;
                flow.supplied += dh * a;
            }
        }
        b.fed = Some((area, time));
    }
}

impl SimRun {
    /// Before a step: hold each blown film at its target and give it the jet's push.
    pub(super) fn blow_before_step(&mut self) -> Result<(), RunError> {
        let Some(sim) = self.sim.as_mut() else {
            return Ok(());
        };
        let dt = self.clock.dt;
        for b in self.blowers.iter_mut() {
            b.component = None;
            if !b.active {
                continue;
            }
            let mut on_film = self
                .wire_film
                .iter()
                .enumerate()
                .filter(|(_, &f)| f == b.film);
            let (Some((w, _)), None) = (on_film.next(), on_film.next()) else {
                continue; // a film on several wires is not a wand
            };
            let wire = &self.remesh.params.wires[w];
            let Some(c) = film_on(sim, wire) else {
                continue;
            };
            if !sim.is_open(c as usize) {
                continue;
            }
            let target = *b.target.get_or_insert_with(|| sim.open_volume(c as usize));
            sim.hold_open_volume(c as usize, Some(target))
                .at(|| format!("blowing into wire film {}", b.film))?;
            if b.config.push > 0.0 {
                let (centre, axis, _) = wire.frame();
                push(sim, c, centre, axis, b.config.push, dt);
            }
            b.component = Some(c);
        }
        Ok(())
    }

    /// [`feed`] with the run's fields (after a flush of the film flow).
    pub(super) fn feed_blown_films(&mut self) {
        if let (Some(sim), Some(flow)) = (self.sim.as_ref(), self.flow.as_mut()) {
            feed(
                &mut self.blowers,
                sim,
                flow,
                &mut self.thickness_nm,
                &self.wire_film,
                &self.remesh.params.wires,
            );
        }
    }

    /// After a blown film `c` pinched off: its volume starts afresh from the disc's,
    /// and a scene's blow is done.
    pub(super) fn blown_pinched(&mut self, c: u32) {
        for b in self.blowers.iter_mut().filter(|b| b.component == Some(c)) {
            b.target = None;
            b.component = None;
            b.fed = None;
            if b.once {
                b.active = false;
            }
        }
    }

    /// The window's `i` key: blows into every film on a single wire while `on`
    /// (with its scene's `blow`, else [`BlowConfig::scaled`] to its ring), and lets
    /// the film go (its volume no longer held) when released. Returns whether any
    /// film can be blown into.
    pub fn set_blowing(&mut self, on: bool) -> bool {
        let mut any = false;
        for b in self.blowers.iter_mut() {
            let wires: Vec<usize> = (0..self.wire_film.len())
                .filter(|&w| self.wire_film[w] == b.film)
                .collect();
            let [w] = wires[..] else {
                continue;
            };
            any = true;
            if on && !b.active {
                b.config = b
                    .scene
                    .unwrap_or_else(|| BlowConfig::scaled(self.remesh.params.wires[w].frame().2));
                b.active = true;
                b.once = false;
            } else if !on && b.active && !b.once {
                b.active = false;
                b.target = None;
                if let (Some(sim), Some(c)) = (self.sim.as_mut(), b.component.take()) {
                    // Released: the film is free to flatten again.
                    let _ = sim.hold_open_volume(c as usize, None);
                }
            }
        }
        any
    }

    /// Whether any film is being blown into now.
    pub fn is_blowing(&self) -> bool {
        self.blowers.iter().any(|b| b.active)
    }
}
