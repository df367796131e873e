//! What a run reports per step: the lines of `bubble simulate --stats` (README lists
//! the fields; their names and order are a file format).

use super::bursting::BurstEvent;
use super::topology_events::TopologyEvent;
use crate::dynamics::StepReport;
use crate::foam::measure::FoamMetrics;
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

/// Per-bubble figures of a foam's stats line, keyed by region id: the bubbles of a
/// foam are its closed regions, several per mesh component.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionStat {
    pub region: u32,
    pub volume: f64,
    pub target: f64,
    /// Pressure relative to the outside (`Simulation::region_pressures`).
    pub pressure: f64,
}

/// What a step did, before anything is measured for its stats line
/// ([`super::SimRun::advance`]; [`super::SimRun::record`] makes the line).
#[derive(Clone, Debug)]
pub struct StepOutcome {
    pub report: StepReport,
    pub remesh_ms: f64,
    pub topology_changed: bool,
    pub thickness_ms: f64,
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
    /// Liquid the wands' menisci have given blown films since the start
    /// ([`super::meniscus`]).
    pub liquid_supplied: f64,
    /// Liquid evaporated since the start.
    pub evaporated_volume: f64,
    /// Liquid that left with removed films since the start: pops and the topology
    /// events' `liquid_removed`. With the others, `liquid_volume` = initial +
    /// `liquid_supplied` − this − `wire_absorbed_volume` − `evaporated_volume`
    /// (foams: `total_liquid`, with the borders' share, in place of `liquid_volume`).
    pub liquid_removed: f64,
    pub thickness_ms: f64,
    /// Pops since the previous line (this step's, and user pops made between steps).
    pub events: Vec<BurstEvent>,
    /// Topology changes since the previous line (merge, t1, pinch, burst, coalesce),
    /// listed after the pops in the same `events` array.
    pub topology_events: Vec<TopologyEvent>,
    /// The live bubbles after the step: per mesh component (a foam's volume and
    /// target are the sums over its bubbles; see [`Self::regions`] for each).
    pub bubbles: Vec<BubbleStat>,
    /// The bubbles of a foam, by region; empty without labels (and then absent
    /// from the JSON, so single-bubble stats stay byte for byte as they were).
    pub regions: Vec<RegionStat>,
    /// Plateau's laws measured on a foam: border counts and their angles against
    /// 120° (films at a border) and 109.47° (borders at a vertex). `None` without
    /// labels, and then absent from the JSON.
    pub foam: Option<FoamMetrics>,
    /// A foam's Plateau border liquid; `None` without labels (absent from the JSON).
    pub borders: Option<super::BorderStats>,
}

impl StepRecord {
    pub fn to_json(&self) -> serde_json::Value {
        let r = &self.report;
        let mut json = serde_json::json!({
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
            "liquid_supplied": self.liquid_supplied,
            "evaporated_volume": self.evaporated_volume,
            "liquid_removed": self.liquid_removed,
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
            "events": self
                .events
                .iter()
                .map(BurstEvent::to_json)
                .chain(self.topology_events.iter().map(TopologyEvent::to_json))
                .collect::<Vec<_>>(),
        });
        if !self.regions.is_empty() {
            json["regions"] = self
                .regions
                .iter()
                .map(|g| {
                    serde_json::json!({
                        "region": g.region,
                        "volume": g.volume,
                        "target": g.target,
                        "pressure": g.pressure,
                    })
                })
                .collect();
        }
        if let Some(m) = &self.foam {
            json["border_edges"] = m.border_edges.into();
            json["border_edges_4plus"] = m.border_edges_4plus.into();
            json["border_angle_mean_dev_deg"] = m.border_angle_mean_dev_deg.into();
            json["border_angle_max_dev_deg"] = m.border_angle_max_dev_deg.into();
            json["border_vertices"] = m.border_vertices.into();
            json["border_vertex_angle_mean_dev_deg"] = m.corner_angle_mean_dev_deg.into();
            json["border_vertex_angle_max_dev_deg"] = m.corner_angle_max_dev_deg.into();
        }
        if let Some(b) = &self.borders {
            json["border_liquid"] = b.liquid.into();
            json["total_liquid"] = b.total_liquid.into();
            json["border_absorbed"] = b.absorbed.into();
            json["border_radius_min"] = b.radius_min.into();
            json["border_radius_mean"] = b.radius_mean.into();
            json["border_radius_max"] = b.radius_max.into();
        }
        json
    }
}
