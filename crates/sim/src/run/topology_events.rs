//! Changes of a film's topology (issue 15): two films merging into a wall, a T1
//! neighbour swap, a neck pinching off, a foam wall bursting to the air, an inner
//! wall bursting so two cells coalesce. Each is one line in the `events` array of a
//! stats line, beside the pops of [`super::BurstEvent`], so logs can follow a foam's
//! history the way they follow pops. Each names why it happened ([`TopologyReason`]),
//! so a log tells a wall that burst by itself (thinning) from one a scene or a user
//! burst, and a first contact from the zipping after it.

use super::BurstReason;

/// What changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TopologyKind {
    /// Two films closer than the merge distance joined into one wall.
    Merge,
    /// A short Plateau border collapsed and its vertex split the other way.
    T1,
    /// A neck pinched off (a catenoid into two discs, a blown bubble off its wand).
    Pinch,
    /// A foam's outer wall burst: that bubble's region joined the air.
    Burst,
    /// An inner wall burst: its two cells became one region.
    Coalesce,
}

impl TopologyKind {
    pub fn as_str(self) -> &'static str {
        match self {
            TopologyKind::Merge => "merge",
            TopologyKind::T1 => "t1",
            TopologyKind::Pinch => "pinch",
            TopologyKind::Burst => "burst",
            TopologyKind::Coalesce => "coalesce",
        }
    }
}

/// Why a topology change happened: its `reason` in the stats line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TopologyReason {
    /// Separate films came within the merge distance (a merge's first contact, or a
    /// bubble's sheet reaching another bubble of the foam it belongs to already).
    Contact,
    /// The sheets just beyond a wall merged lately closed in on each other: the wall
    /// spreading ("zipping", a merge).
    Zip,
    /// A Plateau border shorter than the T1 threshold collapsed (a T1).
    ShortBorder,
    /// A neck thinner than the pinch threshold was cut (a pinch).
    Neck,
    /// A wall burst (burst, coalesce) for this reason: its film thinner than the
    /// burst threshold, a `[[burst]]` entry, or the user (the window's key, or another
    /// caller of `pop`/`pop_wall`).
    Burst(BurstReason),
}

impl TopologyReason {
    pub fn as_str(self) -> &'static str {
        match self {
            TopologyReason::Contact => "contact",
            TopologyReason::Zip => "zip",
            TopologyReason::ShortBorder => "short_border",
            TopologyReason::Neck => "neck",
            TopologyReason::Burst(r) => r.as_str(),
        }
    }
}

/// One topology change, as the stats line reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct TopologyEvent {
    pub kind: TopologyKind,
    pub reason: TopologyReason,
    /// The regions involved, by id (for a coalesce: the kept region first, then the
    /// absorbed one; for a burst: the bubble that burst; for a merge: the two regions
    /// the new wall separates; for a T1: the regions around the border that vanished).
    pub regions: Vec<u32>,
    /// Steps done and simulated time when it happened.
    pub step: u64,
    pub time: f64,
    /// Film liquid (nm × scene area, as `liquid_volume`) that left the simulation with
    /// the removed faces, counted as it is for pops.
    pub liquid_removed: f64,
    /// Faces removed and added by the change.
    pub faces_removed: usize,
    pub faces_added: usize,
}

impl TopologyEvent {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "event": self.kind.as_str(),
            "reason": self.reason.as_str(),
            "regions": self.regions,
            "step": self.step,
            "time": self.time,
            "liquid_removed": self.liquid_removed,
            "faces_removed": self.faces_removed,
            "faces_added": self.faces_added,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_names_the_kind_and_regions() {
        let e = TopologyEvent {
            kind: TopologyKind::Coalesce,
            reason: TopologyReason::Burst(BurstReason::Threshold),
            regions: vec![1, 2],
            step: 7,
            time: 0.5,
            liquid_removed: 3.0,
            faces_removed: 10,
            faces_added: 0,
        };
        let j = e.to_json();
        assert_eq!(j["event"], "coalesce");
        assert_eq!(j["reason"], "threshold");
        assert_eq!(j["regions"], serde_json::json!([1, 2]));
        assert_eq!(j["step"], 7);
        assert_eq!(TopologyKind::T1.as_str(), "t1");
        let names: Vec<&str> = [
            TopologyReason::Contact,
            TopologyReason::Zip,
            TopologyReason::ShortBorder,
            TopologyReason::Neck,
            TopologyReason::Burst(BurstReason::Scheduled),
            TopologyReason::Burst(BurstReason::User),
        ]
        .map(TopologyReason::as_str)
        .to_vec();
        assert_eq!(
            names,
            [
                "contact",
                "zip",
                "short_border",
                "neck",
                "scheduled",
                "user"
            ]
        );
    }
}
