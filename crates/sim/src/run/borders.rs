//! A foam run's Plateau border liquid ([`BorderLiquid`]): started at the configured
//! radius, advanced with the film flow, carried across remeshes, measured for the
//! stats lines and handed to renderers as tubes whose radius follows the liquid.

use super::SimRun;
use crate::dynamics::Simulation;
use crate::foam::borders::border_curves;
use crate::foam::{FoamMesh, LabelledSoup};
use crate::thickness::{BorderLiquid, BorderSnapshot};
use glam::DVec3;

/// One Plateau border to draw: its points in order and the radius of the liquid's
/// cross-section at each (scene units). A closed loop does not repeat its first point.
#[derive(Clone, Debug, PartialEq)]
pub struct BorderTube {
    pub points: Vec<DVec3>,
    pub radii: Vec<f64>,
    pub closed: bool,
}

/// A foam's border liquid in a stats line.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BorderStats {
    /// Liquid held by the borders (scene units³).
    pub liquid: f64,
    /// Films plus borders (scene units³): what the flow conserves.
    pub total_liquid: f64,
    /// Film liquid the borders have sucked in since the start (scene units³).
    pub absorbed: f64,
    pub radius_min: f64,
    /// Length-weighted mean radius.
    pub radius_mean: f64,
    pub radius_max: f64,
}

/// The borders of a remeshed simulation filled from what they held before: when the
/// remesh only moved vertices (the same border vertices and edges), each keeps its
/// liquid; otherwise it is transferred by nearest border vertex
/// ([`BorderLiquid::transferred`]).
pub(super) fn after_remesh(
    before: &BorderSnapshot,
    old: BorderLiquid,
    sim: &Simulation,
    topology_changed: bool,
) -> BorderLiquid {
    if !topology_changed {
        let fresh = BorderLiquid::new(sim.positions(), sim.triangles(), 0.0);
        if fresh.vertices() == old.vertices() && fresh.edges() == old.edges() {
            return old;
        }
    }
    BorderLiquid::transferred(
        before,
        sim.positions(),
        sim.triangles(),
        sim.component_of_vertex(),
    )
}

impl SimRun {
    /// The Plateau borders' liquid, for a foam.
    pub fn border_liquid(&self) -> Option<&BorderLiquid> {
        self.borders.as_ref()
    }

    /// The radius the borders started with (scene units): `RunConfig::border_radius`,
    /// by default a fifth of the remeshing target edge.
    pub fn initial_border_radius(&self) -> f64 {
        self.border_radius0
    }

    /// Every Plateau border as a tube to draw, its radius from the liquid at each
    /// vertex; empty for a single bubble.
    pub fn border_tubes(&self) -> Vec<BorderTube> {
        let (Some(borders), Some(labels)) = (&self.borders, self.face_labels()) else {
            return Vec::new();
        };
        let foam = LabelledSoup::from_parts(self.soup(), labels.clone());
        let Ok(mesh) = FoamMesh::new(&foam) else {
            return Vec::new();
        };
        let positions = self.positions();
        let mut radius = vec![0.0; positions.len()];
        for (&v, r) in borders.vertices().iter().zip(borders.radii(positions)) {
            radius[v as usize] = r;
        }
        border_curves(&mesh)
            .into_iter()
            .map(|c| BorderTube {
                points: c.vertices.iter().map(|&v| positions[v as usize]).collect(),
                radii: c.vertices.iter().map(|&v| radius[v as usize]).collect(),
                closed: c.closed,
            })
            .collect()
    }

    /// The borders' figures for a stats line, `film_liquid` the films' `∫h dA`.
    pub(super) fn border_stats(&self, film_liquid: f64) -> Option<BorderStats> {
        let b = self.borders.as_ref()?;
        let positions = self.positions();
        let (scale, absorbed) = self.flow.as_ref().map_or_else(
            || {
                (
                    crate::thickness::ThicknessParams::default().nm_to_units(),
                    0.0,
                )
            },
            |f| (f.params.nm_to_units(), f.border_absorbed),
        );
        let liquid = b.total();
        let mut s = BorderStats {
            liquid,
            total_liquid: film_liquid * scale + liquid,
            absorbed: absorbed * scale,
            radius_min: f64::INFINITY,
            radius_max: 0.0,
            ..BorderStats::default()
        };
        let (mut length, mut weighted) = (0.0, 0.0);
        for (r, l) in b
            .radii(positions)
            .into_iter()
            .zip(b.half_lengths(positions))
        {
            s.radius_min = s.radius_min.min(r);
            s.radius_max = s.radius_max.max(r);
            length += l;
            weighted += r * l;
        }
        if b.vertices().is_empty() {
            s.radius_min = 0.0;
        }
        if length > 0.0 {
            s.radius_mean = weighted / length;
        }
        Some(s)
    }
}
