//! The wand's meniscus feeding a blown film (issue 15).
//!
//! The film flow conserves `∫h dA`, so a film blown from a disc of area `A₀` into a
//! bubble of area `A` would thin as `A₀/A`, whatever it started with. A real wand
//! film does not: the liquid in the wand's meniscus (the Plateau border along the
//! ring) is pulled out as new film while the film grows, at the thickness of a film
//! drawn out of a meniscus at speed `U`, Frankel's law
//!
//! `h_F = 1.89 l_c Ca^(2/3)`, `l_c = √(σ/ρg)` (capillary length), `Ca = μU/σ`,
//!
//! with soap water's σ, μ, ρ ([`SOAP_SURFACE_TENSION`], [`SOAP_VISCOSITY`],
//! [`SOAP_DENSITY`]). `U` is the speed at which film leaves the ring: the growth
//! rate of the film's area over the ring's length, `U = (dA/dt)/L`. A film thicker
//! than [`crate::thickness::ThicknessParams::wire_thickness_nm`] at its rim gives the
//! excess back to the meniscus (that cap is the flow's own rim law), so the film is
//! drawn at `min(h_F, wire_thickness_nm)`; a scene may give the drawn thickness
//! outright (`blow.film_nm`).
//!
//! The source term: each time the flow advances, a blown film whose area `A` has
//! grown past the largest area it was fed for, `A_fed`, gets `h_s (A − A_fed)` of
//! liquid, added as one uniform thickness increment over the film (the mesh's
//! vertices do not follow the liquid tangentially, so where the new film lies is
//! not tracked; mixing it in evenly keeps `∫h dA` exact in the stats' measure). A
//! film that shrinks is not drained back, and growth it regains is not fed twice.
//! What is added is counted in `liquid_supplied`, so initial + supplied − removed =
//! current stays checkable.

/// Surface tension of soap water (N/m): water's 0.072 lowered by the surfactant.
pub const SOAP_SURFACE_TENSION: f64 = 0.025;
/// Dynamic viscosity of soap water (Pa·s), water's.
pub const SOAP_VISCOSITY: f64 = 1.0e-3;
/// Density of soap water (kg/m³).
pub const SOAP_DENSITY: f64 = 1000.0;
/// Gravity in the capillary length (m/s²): the meniscus forms under Earth's.
pub const EARTH_GRAVITY: f64 = 9.81;
/// Frankel's prefactor (Landau–Levich's 0.94 for each of the film's two faces, ×2).
pub const FRANKEL_PREFACTOR: f64 = 1.89;

/// Frankel's thickness (nm) of a soap film drawn out of its meniscus at `speed` m/s.
pub fn frankel_thickness_nm(speed: f64) -> f64 {
    let capillary_length = (SOAP_SURFACE_TENSION / (SOAP_DENSITY * EARTH_GRAVITY)).sqrt();
    let capillary_number = SOAP_VISCOSITY * speed.max(0.0) / SOAP_SURFACE_TENSION;
    FRANKEL_PREFACTOR * capillary_length * capillary_number.powf(2.0 / 3.0) * 1e9
}

/// The thickness (nm) at which the meniscus feeds a film whose area grew by
/// `grown` (units²) over `dt` seconds on a ring of `rim_length` units: `film_nm`
/// when given, else Frankel's at `U = grown/(L dt)` (scene units of `unit_m`
/// metres), at most `rim_cap_nm`.
pub fn drawn_thickness_nm(
    film_nm: Option<f64>,
    grown: f64,
    dt: f64,
    rim_length: f64,
    unit_m: f64,
    rim_cap_nm: Option<f64>,
) -> f64 {
    let h = film_nm.unwrap_or_else(|| {
        if dt > 0.0 && rim_length > 0.0 {
            frankel_thickness_nm(grown / (rim_length * dt) * unit_m)
        } else {
            0.0
        }
    });
    rim_cap_nm.map_or(h, |cap| h.min(cap))
}

/// Length (units) of a closed wire.
pub fn wire_length(wire: &crate::wire::Wire) -> f64 {
    match wire {
        crate::wire::Wire::Circle { radius, .. } => std::f64::consts::TAU * radius,
        crate::wire::Wire::Polyline { points } => (0..points.len())
            .map(|k| points[k].distance(points[(k + 1) % points.len()]))
            .sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frankel_follows_its_two_thirds_law_and_its_figure_at_a_centimetre_per_second() {
        // l_c = √(0.025/9810) = 1.596 mm, Ca = 1e-3·0.01/0.025 = 4e-4,
        // Ca^(2/3) = 5.429e-3: h = 1.89 · 1.596e-3 · 5.429e-3 m = 16.4 µm.
        let h = frankel_thickness_nm(0.01);
        let lc = (0.025f64 / 9810.0).sqrt();
        let want = 1.89 * lc * (4e-4f64).cbrt().powi(2) * 1e9;
        assert!((h - want).abs() < 1e-9 * want, "{h} vs {want}");
        assert!((h / 1e3 - 16.4).abs() < 0.1, "{h} nm");
        // Eight times slower: a quarter as thick.
        let slow = frankel_thickness_nm(0.01 / 8.0);
        assert!((slow / h - 0.25).abs() < 1e-12);
        assert_eq!(frankel_thickness_nm(0.0), 0.0);
        assert_eq!(frankel_thickness_nm(-1.0), 0.0);
    }

    #[test]
    fn the_drawn_film_is_capped_at_the_rim_and_may_be_given() {
        // 2π units² in 1 s on a ring of 2π: U = 1 unit/s = 1 cm/s.
        let tau = std::f64::consts::TAU;
        let h = drawn_thickness_nm(None, tau, 1.0, tau, 0.01, None);
        assert!((h - frankel_thickness_nm(0.01)).abs() < 1e-9 * h);
        assert_eq!(
            drawn_thickness_nm(None, tau, 1.0, tau, 0.01, Some(3000.0)),
            3000.0
        );
        assert_eq!(
            drawn_thickness_nm(Some(800.0), 0.0, 0.0, tau, 0.01, Some(3000.0)),
            800.0
        );
        assert_eq!(drawn_thickness_nm(None, 1.0, 0.0, tau, 0.01, None), 0.0);
        let ring = crate::wire::Wire::circle(glam::DVec3::ZERO, glam::DVec3::Z, 2.0);
        assert!((wire_length(&ring) - 2.0 * tau).abs() < 1e-12);
        let square = crate::wire::Wire::Polyline {
            points: vec![
                glam::DVec3::ZERO,
                glam::DVec3::X,
                glam::DVec3::new(1.0, 1.0, 0.0),
                glam::DVec3::Y,
            ],
        };
        assert!((wire_length(&square) - 4.0).abs() < 1e-12);
    }
}
