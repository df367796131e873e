//! What a run reports per step: the lines of `bubble simulate --stats` (README lists
//! the fields; their names and order are a file format).

use super::bursting::BurstEvent;
use crate::dynamics::StepReport;
use crate::geometry::quality::MeshQuality;
use crate::thickness::ThicknessStats;

/// Per-bubble figures of a stats line, keyed by the scene index.
#[derive(Clone, Debug, PartialEq)]
pub struct BubbleStat {
    pub bubble: usize,
    pub volume: f64,
    pub target_volume: f64,
    pub min_thickness_nm: f64,
}

/// Everything one step of `bubble simulate` reports.
pub struct StepRecord {
    pub report: StepReport,
    pub vertices: usize,
    pub faces: usize,
    pub quality: MeshQuality,
    pub remesh_ms: f64,
    pub topology_changed: bool,
    pub thickness: ThicknessStats,
    /// Liquid (nm × area) the open films have given their wires since the start.
    pub wire_absorbed_volume: f64,
    pub thickness_ms: f64,
    /// Pops since the previous line (this step's, and user pops made between steps).
    pub events: Vec<BurstEvent>,
    /// The live bubbles after the step.
    pub bubbles: Vec<BubbleStat>,
}

impl StepRecord {
    pub fn to_json(&self) -> serde_json::Value {
        let r = &self.report;
        serde_json::json!({
            "step": r.step,
            "time": r.time,
            "dt": r.dt,
            "vertices": self.vertices,
            "faces": self.faces,
            "volume": r.volume,
            "area": r.area,
            "volume_error": r.volume_error,
            "edge_length_mean": self.quality.edge_length_mean,
            "edge_length_cv": self.quality.edge_length_cv,
            "valence6_fraction": self.quality.valence6_fraction,
            "min_angle_deg": self.quality.min_angle_deg,
            "step_ms": r.step_ms,
            "remesh_ms": self.remesh_ms,
            "topology_changed": self.topology_changed,
            "liquid_volume": self.thickness.liquid_volume,
            "wire_absorbed_volume": self.wire_absorbed_volume,
            "thickness_min_nm": self.thickness.min_nm,
            "thickness_mean_nm": self.thickness.mean_nm,
            "thickness_max_nm": self.thickness.max_nm,
            "black_area_fraction": self.thickness.black_area_fraction,
            "thickness_ms": self.thickness_ms,
            "bubbles": self.bubbles.iter().map(|b| serde_json::json!({
                "bubble": b.bubble,
                "volume": b.volume,
                "target_volume": b.target_volume,
                "thickness_min_nm": b.min_thickness_nm,
            })).collect::<Vec<_>>(),
            "events": self.events.iter().map(BurstEvent::to_json).collect::<Vec<_>>(),
        })
    }
}
