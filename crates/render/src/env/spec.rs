//! The `--env` argument: what environment to build, as one string.

use super::{EnvError, Environment, SkyParams};
use glam::Vec3;
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq)]
pub enum EnvSource {
    /// `uniform:R,G,B` (linear).
    Uniform(Vec3),
    /// `sky` or `sky:ELEVATION_DEG,AZIMUTH_DEG`.
    Sky(SkyParams),
    /// `skybox:DIR` with px/nx/py/ny/pz/nz images.
    Skybox(PathBuf),
    /// Any other string: an equirect image file.
    Equirect(PathBuf),
}

/// An environment source plus the rotation about +Y and radiance scale applied to it.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    pub source: EnvSource,
    pub rotation_deg: f32,
    pub intensity: f32,
}

impl EnvSpec {
    pub fn new(source: EnvSource) -> Self {
        Self {
            source,
            rotation_deg: 0.0,
            intensity: 1.0,
        }
    }

    /// Parses `uniform:R,G,B` | `sky` | `sky:elev_deg,azim_deg` | `skybox:DIR` | PATH.
    /// Files are not touched here; [`Environment::from_spec`] reports missing ones.
    pub fn parse(spec: &str) -> Result<Self, EnvError> {
        let bad = |reason: &str| EnvError::BadSpec {
            spec: spec.to_owned(),
            reason: reason.to_owned(),
        };
        let s = spec.trim();
        if s.is_empty() {
            return Err(bad(
                "empty; use uniform:R,G,B, sky[:ELEV,AZIM], skybox:DIR or a file path",
            ));
        }
        let source = if let Some(rest) = s.strip_prefix("uniform:") {
            let v = parse_floats(rest)
                .ok_or_else(|| bad("expected uniform:R,G,B with three numbers"))?;
            match v[..] {
                [r, g, b] if v.iter().all(|x| x.is_finite() && *x >= 0.0) => {
                    EnvSource::Uniform(Vec3::new(r, g, b))
                }
                [_, _, _] => return Err(bad("colour components must be finite and ≥ 0")),
                _ => return Err(bad("expected uniform:R,G,B with three numbers")),
            }
        } else if s == "uniform" {
            EnvSource::Uniform(Vec3::ONE)
        } else if s == "sky" {
            EnvSource::Sky(SkyParams::default())
        } else if let Some(rest) = s.strip_prefix("sky:") {
            let v =
                parse_floats(rest).ok_or_else(|| bad("expected sky:ELEVATION_DEG,AZIMUTH_DEG"))?;
            match v[..] {
                [e, a] if e.is_finite() && a.is_finite() && (-90.0..=90.0).contains(&e) => {
                    EnvSource::Sky(SkyParams {
                        sun_elevation_deg: e,
                        sun_azimuth_deg: a,
                    })
                }
                [_, _] => return Err(bad("sun elevation must be within −90..90 degrees")),
                _ => return Err(bad("expected sky:ELEVATION_DEG,AZIMUTH_DEG")),
            }
        } else if let Some(rest) = s.strip_prefix("skybox:") {
            if rest.is_empty() {
                return Err(bad("expected skybox:DIR"));
            }
            EnvSource::Skybox(PathBuf::from(rest))
        } else {
            EnvSource::Equirect(PathBuf::from(s))
        };
        Ok(Self::new(source))
    }

    pub fn with_rotation_deg(mut self, deg: f32) -> Self {
        self.rotation_deg = deg;
        self
    }

    pub fn with_intensity(mut self, k: f32) -> Self {
        self.intensity = k;
        self
    }
}

fn parse_floats(s: &str) -> Option<Vec<f32>> {
    s.split(',').map(|t| t.trim().parse::<f32>().ok()).collect()
}

impl Environment {
    /// Builds (loading files if needed) the environment a spec describes.
    pub fn from_spec(spec: &EnvSpec) -> Result<Self, EnvError> {
        let env = match &spec.source {
            EnvSource::Uniform(c) => Self::uniform(*c),
            EnvSource::Sky(p) => Self::sky(*p)?,
            EnvSource::Skybox(dir) => Self::load_skybox(dir)?,
            EnvSource::Equirect(path) => Self::load_equirect(path)?,
        };
        Ok(env
            .with_rotation_deg(spec.rotation_deg)
            .with_intensity(spec.intensity))
    }
}
