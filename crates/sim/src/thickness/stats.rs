//! Liquid volume and thickness extremes for the run statistics.

use super::{ThicknessError, BLACK_FILM_NM};

/// Thickness summary. Volumes are in nm × scene units².
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ThicknessStats {
    /// `∫h dA = Σ h_i A_i`.
    pub liquid_volume: f64,
    /// The same per connected component (index = component id).
    pub component_liquid_volumes: Vec<f64>,
    pub min_nm: f64,
    /// Area-weighted mean, `∫h dA / ∫dA` (vertex means over-weight dense regions).
    pub mean_nm: f64,
    pub max_nm: f64,
    /// Fraction of the area thinner than [`BLACK_FILM_NM`].
    pub black_area_fraction: f64,
}

/// Statistics of `thickness` with per-vertex `areas`; `component_of_vertex` may be
/// empty (then there is one component).
pub fn thickness_stats(
    thickness: &[f64],
    areas: &[f64],
    component_of_vertex: &[u32],
) -> Result<ThicknessStats, ThicknessError> {
    if areas.len() != thickness.len() {
        return Err(ThicknessError::LengthMismatch {
            what: "vertex areas",
            got: areas.len(),
            expected: thickness.len(),
        });
    }
    if !component_of_vertex.is_empty() && component_of_vertex.len() != thickness.len() {
        return Err(ThicknessError::LengthMismatch {
            what: "component_of_vertex",
            got: component_of_vertex.len(),
            expected: thickness.len(),
        });
    }
    let n_comp = component_of_vertex
        .iter()
        .max()
        .map_or(1, |&c| c as usize + 1);
    let mut s = ThicknessStats {
        component_liquid_volumes: vec![0.0; n_comp],
        min_nm: f64::INFINITY,
        max_nm: f64::NEG_INFINITY,
        ..Default::default()
    };
    let (mut area, mut black) = (0.0, 0.0);
    for (i, (&h, &a)) in thickness.iter().zip(areas).enumerate() {
        let c = component_of_vertex.get(i).map_or(0, |&c| c as usize);
        s.liquid_volume += h * a;
        s.component_liquid_volumes[c] += h * a;
        s.min_nm = s.min_nm.min(h);
        s.max_nm = s.max_nm.max(h);
        area += a;
        if h < BLACK_FILM_NM {
            black += a;
        }
    }
    if thickness.is_empty() {
        s.min_nm = 0.0;
        s.max_nm = 0.0;
    }
    if area > 0.0 {
        s.mean_nm = s.liquid_volume / area;
        s.black_area_fraction = black / area;
    }
    Ok(s)
}
