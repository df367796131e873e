//! Moving the wires open films span: scripted velocities, nudges (the window's keys)
//! applied a little per step, and the film's pinned rim vertices carried along.

use super::error::{Context, RunError};
use crate::dynamics::Simulation;
use crate::remesh::RemeshParams;
use crate::wire::Wire;
use glam::DVec3;

/// Largest part of a nudge applied in one step, in target edge lengths: the film
/// needs a step to follow its wire, and a jump of a whole edge can fold the
/// triangles along it first.
pub const NUDGE_PER_STEP: f64 = 0.05;

/// The scripted velocity of each wire: its film's entry of `per_film` (none: still,
/// one: all its wires alike, else one per wire, numbered from the film's first).
pub(super) fn wire_velocities(wire_film: &[usize], per_film: &[Vec<DVec3>]) -> Vec<DVec3> {
    wire_film
        .iter()
        .enumerate()
        .map(|(w, &f)| {
            let v = per_film.get(f).map_or(&[][..], |v| &v[..]);
            let first = wire_film.iter().position(|&g| g == f).unwrap_or(0);
            match v.len() {
                0 => DVec3::ZERO,
                1 => v[0],
                _ => v[w - first],
            }
        })
        .collect()
}

/// This step's share of each wire's motion (its velocity over `dt` plus part of any
/// nudge): the wire and the film vertices pinned to it move together. Returns whether
/// anything moved.
pub(super) fn move_wires(
    sim: &mut Simulation,
    remesh: &mut RemeshParams,
    velocity: &[DVec3],
    nudge: &mut [DVec3],
    dt: f64,
) -> Result<bool, RunError> {
    let max_nudge = NUDGE_PER_STEP * remesh.target_edge.unwrap_or(0.0);
    let moves: Vec<DVec3> = velocity
        .iter()
        .zip(nudge.iter_mut())
        .map(|(&v, n)| {
            let part = if n.length() <= max_nudge {
                *n
            } else {
                *n * (max_nudge / n.length())
            };
            *n -= part;
            v * dt + part
        })
        .collect();
    if moves.iter().all(|m| *m == DVec3::ZERO) {
        return Ok(false);
    }
    let wires = &remesh.wires;
    sim.move_pinned(|_, p| {
        let nearest = wires
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.distance(p).total_cmp(&b.1.distance(p)));
        match nearest {
            Some((w, _)) => p + moves[w],
            None => p,
        }
    })
    .at(|| "moving the wires".into())?;
    for (w, m) in remesh.wires.iter_mut().zip(&moves) {
        if *m != DVec3::ZERO {
            *w = w.transformed(|p| p + *m);
        }
    }
    Ok(true)
}

/// The nudge of each wire that spreads them along their axes by 2.5% of their size,
/// away from the other wires' centres (a lone wire: along its axis), or towards them
/// (`apart` false).
pub(super) fn spread(wires: &[Wire], apart: bool) -> Vec<DVec3> {
    let frames: Vec<_> = wires.iter().map(|w| w.frame()).collect();
    frames
        .iter()
        .enumerate()
        .map(|(i, &(center, axis, size))| {
            let others: Vec<DVec3> = frames
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, f)| f.0)
                .collect();
            let mut dir = axis;
            if !others.is_empty() {
                let mid = others.iter().sum::<DVec3>() / others.len() as f64;
                if axis.dot(center - mid) < 0.0 {
                    dir = -axis;
                }
            }
            if !apart {
                dir = -dir;
            }
            dir * (0.025 * size)
        })
        .collect()
}
