//! Multirate coupling: the film is advanced every few dynamics steps, over their
//! summed `dt`, when that interval still resolves it.
//!
//! The membrane's step is set by capillary waves on the finest edges, while liquid
//! crosses an edge in tenths of a second: per dynamics step a vertex typically
//! trades well under 1% of its liquid. Updating the film that often buys no
//! accuracy and costs about a third of a step on a 163k-vertex bubble, so the film
//! takes the longest interval (up to [`ThicknessParams::max_steps_per_update`] steps)
//! over which no vertex would exchange more than [`CADENCE_CFL`] of its liquid,
//! evaporation would remove at most [`CADENCE_EVAPORATION`] of the film, and the swirl
//! morphs by at most [`CADENCE_PHASE`] radians. Nothing is lost by
//! waiting: [`super::ThicknessSolver::step`] keeps the liquid `h·A` of the last
//! update and spreads it over the areas it finds, so the surface may stretch any
//! amount in between and `∫h dA` is still conserved exactly.

use super::{StepInfo, ThicknessParams};

/// Most liquid (fraction of a vertex's) that one multirate update may exchange:
/// half the explicit scheme's own bound (0.5, beyond which it substeps), so the
/// longer interval stays clear of the limiter. Upwinding is no less accurate for a
/// larger CFL number below 1 (its numerical diffusion shrinks as `1 − CFL`), so
/// the cost is only the coarser sampling of the surface's motion and the swirl's
/// morphing, which the tests bound against the every-step film.
pub const CADENCE_CFL: f64 = 0.25;

/// Most of the film that evaporation may remove per update: tighter than
/// [`CADENCE_CFL`] because evaporation thins every vertex at once towards a
/// rupture threshold, and a pop should not wait for the film to be advanced.
pub const CADENCE_EVAPORATION: f64 = 0.05;

/// Most the swirl pattern may morph (radians of `swirl_speed·t`) per update.
pub const CADENCE_PHASE: f64 = 0.05;

/// Decides at which dynamics steps the film is advanced and over what interval.
#[derive(Clone, Debug)]
pub struct FilmCadence {
    /// Steps per update allowed by the last update's CFL number.
    every: u32,
    /// Dynamics steps taken since the film was last advanced.
    since: u32,
    /// Their summed `dt` (s), the interval the next update covers.
    pending: f64,
}

impl Default for FilmCadence {
    /// Starts at one step per update: the first update measures the flow.
    fn default() -> Self {
        Self {
            every: 1,
            since: 0,
            pending: 0.0,
        }
    }
}

impl FilmCadence {
    /// Counts a dynamics step of `dt`; returns the interval to advance the film by
    /// now, or `None` to wait. `force` advances now regardless (before a remesh,
    /// which measures the liquid on the current areas).
    pub fn tick(&mut self, dt: f64, force: bool) -> Option<f64> {
        self.pending += dt;
        self.since += 1;
        if force || self.since >= self.every {
            self.take_pending()
        } else {
            None
        }
    }

    /// The interval not yet applied, if any, which the caller must now advance the
    /// film by (before anything that reads the liquid on the current areas).
    pub fn take_pending(&mut self) -> Option<f64> {
        if self.since == 0 {
            return None;
        }
        let t = self.pending;
        self.since = 0;
        self.pending = 0.0;
        Some(t)
    }

    /// Steps per update from now on.
    pub fn every(&self) -> u32 {
        self.every
    }

    /// Sizes the next interval from an update over `interval` seconds that reported
    /// `info`, for dynamics steps of `dt`.
    pub fn advanced(&mut self, info: &StepInfo, interval: f64, dt: f64, params: &ThicknessParams) {
        let mut every = params.max_steps_per_update.max(1);
        if interval > 0.0 && dt > 0.0 {
            // Per-second rates; NaN or ∞ (a vertex without liquid losing some)
            // leave `steps` below 1, hence one step per update.
            let mut limit = |rate: f64, bound: f64| {
                let steps = bound / (rate * dt);
                if steps.is_nan() || steps < 1.0 {
                    every = 1;
                } else if steps < every as f64 {
                    every = steps as u32;
                }
            };
            limit(info.cfl / interval, CADENCE_CFL);
            // Evaporation moves nothing but thins everywhere at once.
            if info.evaporated_volume > 0.0 {
                limit(
                    info.evaporated_volume / (info.liquid_volume * interval),
                    CADENCE_EVAPORATION,
                );
            }
            if params.swirl_strength != 0.0 {
                limit(params.swirl_speed.abs(), CADENCE_PHASE);
            }
        }
        self.every = every;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(cfl: f64) -> StepInfo {
        StepInfo {
            substeps: 1,
            cfl,
            liquid_volume: 1.0,
            evaporated_volume: 0.0,
            absorbed_volume: 0.0,
        }
    }

    #[test]
    fn waits_only_while_the_interval_resolves_the_flow() {
        let p = ThicknessParams {
            max_steps_per_update: 8,
            swirl_strength: 0.0,
            ..Default::default()
        };
        let mut c = FilmCadence::default();
        assert_eq!(c.tick(1e-3, false), Some(1e-3));
        // 0.002 of the liquid per ms: 125 steps would reach 0.25, capped at 8.
        c.advanced(&info(0.002), 1e-3, 1e-3, &p);
        assert_eq!(c.every(), 8);
        // 0.1 per ms: two steps reach 0.2, three 0.3.
        c.advanced(&info(0.1), 1e-3, 1e-3, &p);
        assert_eq!(c.every(), 2);
        assert_eq!(c.tick(1e-3, false), None);
        let t = c.tick(2e-3, false).unwrap();
        assert!((t - 3e-3).abs() < 1e-15);
        // Beyond the bound in one step, or a vertex emptying: every step.
        for cfl in [0.3, f64::INFINITY, f64::NAN] {
            c.advanced(&info(cfl), 1e-3, 1e-3, &p);
            assert_eq!(c.every(), 1, "cfl {cfl}");
        }
        // A still film waits the longest.
        c.advanced(&info(0.0), 1e-3, 1e-3, &p);
        assert_eq!(c.every(), 8);
        // ...unless it evaporates: 1.5% of the liquid per ms allows three steps.
        let evaporating = StepInfo {
            evaporated_volume: 0.015,
            ..info(0.0)
        };
        c.advanced(&evaporating, 1e-3, 1e-3, &p);
        assert_eq!(c.every(), 3);
    }

    #[test]
    fn a_fast_morphing_swirl_and_forcing_shorten_the_interval() {
        let p = ThicknessParams {
            max_steps_per_update: 8,
            swirl_speed: 10.0,
            ..Default::default()
        };
        let mut c = FilmCadence::default();
        // 10 rad/s × 1 ms = 0.01 rad per step: five steps to 0.05.
        c.advanced(&info(0.0), 1e-3, 1e-3, &p);
        assert_eq!(c.every(), 5);
        assert_eq!(c.tick(1e-3, false), None);
        assert_eq!(c.tick(1e-3, true), Some(2e-3));
        assert_eq!(c.take_pending(), None);
        c.tick(1e-3, false);
        assert_eq!(c.take_pending(), Some(1e-3));
        // One step per update when asked for.
        let every_step = ThicknessParams {
            max_steps_per_update: 1,
            ..p
        };
        c.advanced(&info(0.0), 1e-3, 1e-3, &every_step);
        assert_eq!(c.every(), 1);
    }
}
