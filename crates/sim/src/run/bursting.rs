//! Bubbles popping: why a pop happened, the event a stats line reports, and the
//! schedule of `[[burst]]` entries (the threshold check lives in
//! [`super::SimRun::step`], the surgery in [`crate::dynamics::Simulation::remove_component`]).

use super::config::{BurstTrigger, ScheduledBurst};
use super::error::RunError;

/// Why a bubble popped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BurstReason {
    /// Its thinnest point fell below [`super::BurstingConfig::threshold_nm`].
    Threshold,
    /// A scheduled pop ([`super::RunConfig::bursts`]).
    Scheduled,
    /// The window's `b` key or button, or another caller of [`super::SimRun::pop`].
    User,
}

impl BurstReason {
    pub fn as_str(self) -> &'static str {
        match self {
            BurstReason::Threshold => "threshold",
            BurstReason::Scheduled => "scheduled",
            BurstReason::User => "user",
        }
    }
}

/// One pop, as the stats line and the window report it.
#[derive(Clone, Debug, PartialEq)]
pub struct BurstEvent {
    /// The bubble's index in the scene (closed surfaces counted from 0 in scene order);
    /// it never changes when other bubbles pop, so logs can follow a bubble.
    pub bubble: usize,
    pub reason: BurstReason,
    /// Steps done and simulated time when it popped.
    pub step: u64,
    pub time: f64,
    pub min_thickness_nm: f64,
    /// Vertices and faces the bubble had.
    pub vertices: usize,
    pub faces: usize,
    /// Its film liquid `∫h dA` (nm × scene area, as `liquid_volume`), which left
    /// the simulation with it.
    pub liquid_removed: f64,
}

impl BurstEvent {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "event": "burst",
            "bubble": self.bubble,
            "reason": self.reason.as_str(),
            "step": self.step,
            "time": self.time,
            "min_thickness_nm": self.min_thickness_nm,
            "vertices": self.vertices,
            "faces": self.faces,
            "liquid_removed": self.liquid_removed,
        })
    }
}

/// Whether a trigger is reached after a step ending at `step`, `time` (of size `dt`).
pub(super) fn is_due(at: BurstTrigger, step: u64, time: f64, dt: f64) -> bool {
    // Accumulated time may land a hair short of a round `time`.
    match at {
        BurstTrigger::Step(n) => step >= n,
        BurstTrigger::Time(t) => time >= t - 1e-6 * dt,
    }
}

/// The scheduled pops, each fired once.
#[derive(Clone, Debug, Default)]
pub(super) struct Schedule {
    entries: Vec<(ScheduledBurst, bool)>,
}

impl Schedule {
    /// Checks that every entry names one of the `bubbles` bubbles.
    pub(super) fn new(bursts: &[ScheduledBurst], bubbles: usize) -> Result<Self, RunError> {
        if let Some((entry, b)) = bursts.iter().enumerate().find(|(_, b)| b.bubble >= bubbles) {
            return Err(RunError::NoSuchBubble {
                entry,
                bubble: b.bubble,
                count: bubbles,
            });
        }
        Ok(Self {
            entries: bursts.iter().map(|&b| (b, false)).collect(),
        })
    }

    /// The bubbles whose entries fall due after a step ending at `step`, `time` (of
    /// size `dt`), in the schedule's order; each entry fires once.
    pub(super) fn due(&mut self, step: u64, time: f64, dt: f64) -> Vec<usize> {
        let mut out = Vec::new();
        for (s, done) in &mut self.entries {
            if is_due(s.at, step, time, dt) && !*done {
                *done = true;
                out.push(s.bubble);
            }
        }
        out
    }
}
