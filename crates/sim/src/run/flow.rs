//! The film flow of a run: its solver, advanced every few steps (see [`FilmCadence`])
//! and always before anything measures the liquid on the current areas (a remesh, a
//! pop, an export).

use super::error::{Context, RunError};
use crate::dynamics::Simulation;
use crate::thickness::{
    BorderLiquid, FilmCadence, ThicknessError, ThicknessParams, ThicknessSolver,
};

pub(super) struct Flow {
    pub(super) params: ThicknessParams,
    pub(super) solver: ThicknessSolver,
    pub(super) cadence: FilmCadence,
    /// Liquid the open films' rims have given their wires so far.
    pub(super) absorbed: f64,
    /// Film liquid (nm × units²) a foam's Plateau borders have sucked in so far.
    pub(super) border_absorbed: f64,
    /// Film liquid evaporated so far.
    pub(super) evaporated: f64,
    /// Film liquid the wands' menisci have given blown films so far
    /// ([`super::meniscus`]).
    pub(super) supplied: f64,
}

impl Flow {
    pub(super) fn new(params: ThicknessParams, sim: &Simulation) -> Result<Self, ThicknessError> {
        Ok(Self {
            params,
            solver: ThicknessSolver::new(sim.positions(), sim.triangles(), sim.topology())?,
            cadence: FilmCadence::default(),
            absorbed: 0.0,
            border_absorbed: 0.0,
            evaporated: 0.0,
            supplied: 0.0,
        })
    }

    /// Advances the film over `interval` seconds ending now, then sizes the next
    /// interval for steps of `dt`. A foam's `borders` then take the film liquid
    /// beyond [`ThicknessParams::border_thickness_nm`] and drain along their network
    /// over the same interval.
    pub(super) fn advance(
        &mut self,
        thickness_nm: &mut [f64],
        borders: Option<&mut BorderLiquid>,
        sim: &Simulation,
        interval: f64,
        dt: f64,
    ) -> Result<(), ThicknessError> {
        let p = &self.params;
        let gravity = p.gravity.map_or(sim.params().gravity, glam::DVec3::from);
        let info = self.solver.step(
            thickness_nm,
            sim.positions(),
            sim.triangles(),
            sim.topology(),
            gravity,
            interval,
            sim.time(),
            p,
        )?;
        self.cadence.advanced(&info, interval, dt, p);
        self.absorbed += info.absorbed_volume;
        self.evaporated += info.evaporated_volume;
        if let Some(b) = borders {
            if let Some(cap) = p.border_thickness_nm {
                self.border_absorbed +=
                    b.absorb(thickness_nm, self.solver.areas(), cap, p.nm_to_units());
            }
            b.drain(sim.positions(), gravity, interval, p);
        }
        Ok(())
    }

    /// Applies the interval still pending, so the thickness belongs to the current
    /// surface (`dt`: the dynamics' step size).
    pub(super) fn flush(
        &mut self,
        thickness_nm: &mut [f64],
        borders: Option<&mut BorderLiquid>,
        sim: &Simulation,
        dt: f64,
    ) -> Result<(), RunError> {
        if let Some(interval) = self.cadence.take_pending() {
            self.advance(thickness_nm, borders, sim, interval, dt)
                .at(|| "film thickness flow".into())?;
        }
        Ok(())
    }
}
