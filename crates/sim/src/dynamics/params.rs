//! Simulation parameters.

use glam::DVec3;

/// Time step choice; in a scene file `dt = "auto"` or `dt = 0.001`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dt {
    /// A fixed step in seconds.
    Fixed(f64),
    /// Half the semi-implicit stability limit `2/√(σ λ_max)` (×10 for the implicit
    /// integrator), re-estimated every step; see [`crate::dynamics::Simulation::stable_dt`].
    Auto,
}

/// Time integrator for `M ẍ = σ L x`; named in scene files and on the command line by
/// its kebab-case name ([`Integrator::NAMES`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Symplectic (semi-implicit) Euler on `M ẍ = σ L x`: `V += dt σ M⁻¹ L X`,
    /// `X += dt V`. Cheap, but only stable below `2/√(σ λ_max)`, and `λ_max ~ 6/h²`
    /// shrinks that with the edge length.
    #[default]
    SemiImplicit,
    /// Backward Euler on the velocity with the Laplacian frozen at the current
    /// positions (as in HGF): `((1+γdt) M − dt² σ L) V' = M V + dt σ L X + dt M g`,
    /// solved matrix-free by Jacobi-preconditioned conjugate gradients.
    Implicit,
}

/// How the enclosed volume of each bubble is restored after every step; named like
/// [`Integrator`] ([`VolumeCorrection::NAMES`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VolumeCorrection {
    /// Uniform scaling about the vertex centroid by `(V_target/V)^⅓`, as in Sun, Hu &
    /// Lyu's CS184 bubble demo (2025); exact in one pass because volume is homogeneous
    /// of degree 3.
    Scale,
    /// Displacement along the vertex normals by `ΔV/A` per bubble (Müller 2009),
    /// repeated until the relative error is below the tolerance. Each vertex moves
    /// by `δ M⁻¹∇ᵢV` (its unit normal times a factor ≤ 1 that is ≈ 1 on smooth
    /// parts). The volume along `x + δ M⁻¹∇V` is an exact cubic in `δ` whose
    /// coefficients come out of the same face pass that checks for blow-ups, so the
    /// Müller iteration `δ += ΔV/A` becomes Newton's method on that cubic (exact
    /// slope `dV/dδ ≈ A`), converging in 2–3 iterations without re-measuring. This is the mass-weighted projection onto
    /// the volume constraint: damped runs come to rest at the discrete area minimiser,
    /// where scaling (which acts like a force growing with the distance from the
    /// centroid) lets the mesh creep and, without remeshing, degenerate.
    #[default]
    Normal,
}

impl Integrator {
    /// Every integrator, in the order of [`Self::NAMES`].
    pub const ALL: [Integrator; 2] = [Integrator::SemiImplicit, Integrator::Implicit];
    /// Every integrator by name, in the order of the variants.
    pub const NAMES: [&'static str; 2] = ["semi-implicit", "implicit"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

impl std::str::FromStr for Integrator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("unknown integrator '{s}' (semi-implicit or implicit)"))
    }
}

impl VolumeCorrection {
    /// Every volume correction, in the order of [`Self::NAMES`].
    pub const ALL: [VolumeCorrection; 2] = [VolumeCorrection::Scale, VolumeCorrection::Normal];
    /// Every volume correction by name, in the order of the variants.
    pub const NAMES: [&'static str; 2] = ["scale", "normal"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

impl std::str::FromStr for VolumeCorrection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("unknown volume correction '{s}' (scale or normal)"))
    }
}

impl std::str::FromStr for Dt {
    type Err = String;
    /// `auto` (any case) or a number; whether the number is usable is
    /// [`SimParams::validate`]'s call.
    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Dt::Auto);
        }
        s.trim()
            .parse::<f64>()
            .map(Dt::Fixed)
            .map_err(|_| format!("'{s}' is neither 'auto' nor a number"))
    }
}

impl<'de> serde::Deserialize<'de> for Dt {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Dt;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"auto\" or a time step in seconds")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Dt, E> {
                Ok(Dt::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Dt, E> {
                Ok(Dt::Fixed(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Dt, E> {
                Ok(Dt::Fixed(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Dt, E> {
                if v == "auto" {
                    Ok(Dt::Auto)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// Everything that tunes [`crate::dynamics::Simulation::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimParams {
    pub dt: Dt,
    /// σ, the force per unit length pulling the film together.
    pub surface_tension: f64,
    /// Velocity decay rate γ in 1/s: without forces `v(t) = v₀ e^{−γ t}`.
    pub damping: f64,
    /// Uniform acceleration applied to every vertex.
    pub gravity: DVec3,
    pub integrator: Integrator,
    pub volume_correction: VolumeCorrection,
    /// Relative volume error `|V − V_target| / V_target` the correction must reach.
    pub volume_tolerance: f64,
    /// Conjugate gradients stop once `|r| ≤ cg_tolerance · |b|`.
    pub cg_tolerance: f64,
    pub cg_max_iterations: u32,
    /// Contact without interpenetration: no step may let two faces of the surface
    /// meet (`crate::contact`; how a step is shortened: [`crate::dynamics::Simulation::step`]).
    /// Off: the step is what the integrator gives, as before issue 15.
    pub collision_safe: bool,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt: Dt::Auto,
            surface_tension: 1.0,
            damping: 0.1,
            gravity: DVec3::ZERO,
            integrator: Integrator::SemiImplicit,
            volume_correction: VolumeCorrection::Normal,
            volume_tolerance: 1e-10,
            cg_tolerance: 1e-10,
            cg_max_iterations: 1000,
            collision_safe: true,
        }
    }
}

impl SimParams {
    /// `Err` names the first unusable field.
    pub fn validate(&self) -> Result<(), String> {
        if let Dt::Fixed(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(format!("dt must be finite and positive, got {dt}"));
            }
        }
        if !(self.surface_tension.is_finite() && self.surface_tension >= 0.0) {
            return Err(format!(
                "surface_tension must be finite and >= 0, got {}",
                self.surface_tension
            ));
        }
        if self.dt == Dt::Auto && self.surface_tension <= 0.0 {
            return Err(
                "Dt::Auto needs surface_tension > 0 (the stable step is infinite otherwise)".into(),
            );
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(format!(
                "damping must be finite and >= 0, got {}",
                self.damping
            ));
        }
        if !self.gravity.is_finite() {
            return Err(format!("gravity must be finite, got {}", self.gravity));
        }
        if !(self.volume_tolerance.is_finite() && self.volume_tolerance > 0.0) {
            return Err(format!(
                "volume_tolerance must be positive, got {}",
                self.volume_tolerance
            ));
        }
        if !(self.cg_tolerance.is_finite() && self.cg_tolerance > 0.0) {
            return Err(format!(
                "cg_tolerance must be positive, got {}",
                self.cg_tolerance
            ));
        }
        if self.cg_max_iterations == 0 {
            return Err("cg_max_iterations must be at least 1".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod names_tests {
    use super::*;

    /// `ALL`, `NAMES`, `FromStr` and serde's kebab-case names must agree: scenes parse
    /// with serde, the CLI with `NAMES` and `FromStr`.
    #[test]
    fn every_name_round_trips_through_both_parsers() {
        for v in Integrator::ALL {
            assert_eq!(v.name().parse::<Integrator>(), Ok(v));
            let json = format!("\"{}\"", v.name());
            assert_eq!(serde_json::from_str::<Integrator>(&json).unwrap(), v);
        }
        for v in VolumeCorrection::ALL {
            assert_eq!(v.name().parse::<VolumeCorrection>(), Ok(v));
            let json = format!("\"{}\"", v.name());
            assert_eq!(serde_json::from_str::<VolumeCorrection>(&json).unwrap(), v);
        }
        assert_eq!(
            "rk4".parse::<Integrator>(),
            Err("unknown integrator 'rk4' (semi-implicit or implicit)".to_string())
        );
        assert_eq!(
            "none".parse::<VolumeCorrection>(),
            Err("unknown volume correction 'none' (scale or normal)".to_string())
        );
    }
}
