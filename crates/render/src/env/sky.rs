//! A simple analytic daylight sky: a zenith-to-horizon gradient, a dim ground, a glow
//! around the sun and a sun disc. Not a physical sky model (no Preetham/Hosek fit): it only
//! has to give bubbles a plausible bright, coloured surround with one strong light.

use super::{coords, EnvError, Environment};
use glam::{Vec2, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkyParams {
    /// Sun height above the horizon, degrees.
    pub sun_elevation_deg: f32,
    /// Sun bearing in degrees from −Z (straight ahead of the default camera) toward +X.
    pub sun_azimuth_deg: f32,
}

impl Default for SkyParams {
    fn default() -> Self {
        Self {
            sun_elevation_deg: 35.0,
            sun_azimuth_deg: 30.0,
        }
    }
}

const ZENITH: Vec3 = Vec3::new(0.12, 0.26, 0.70);
const HORIZON: Vec3 = Vec3::new(0.65, 0.76, 0.92);
const GROUND: Vec3 = Vec3::new(0.22, 0.20, 0.18);
/// Disc radiance: its irradiance (≈ 6 at normal incidence) is about 4× the sky's, as in daylight.
const SUN: Vec3 = Vec3::new(6300.0, 6000.0, 5500.0);
/// Angular radius of the sun disc: about 4× the real sun so the 1024×512 map resolves it.
const SUN_RADIUS_DEG: f32 = 1.0;
const SKY_WIDTH: usize = 1024;

impl SkyParams {
    /// Unit direction toward the sun.
    pub fn sun_dir(&self) -> Vec3 {
        let (se, ce) = self.sun_elevation_deg.to_radians().sin_cos();
        let (sa, ca) = self.sun_azimuth_deg.to_radians().sin_cos();
        Vec3::new(ce * sa, se, -ce * ca)
    }

    /// Sky radiance toward unit direction `d`.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let sun = self.sun_dir();
        let cos_sun = d.dot(sun).clamp(-1.0, 1.0);
        let above = d.y.max(0.0);
        let sky = HORIZON.lerp(ZENITH, above.powf(0.5));
        // Soft blend over the last ~1° so the horizon line does not alias.
        let ground_mix = ((-d.y) / 0.02).clamp(0.0, 1.0);
        let base = sky.lerp(GROUND, ground_mix);
        let angle = cos_sun.acos();
        let glow = Vec3::new(1.0, 0.85, 0.6) * (2.0 * (-angle / 0.12).exp()) * (1.0 - ground_mix);
        let disc = if angle < SUN_RADIUS_DEG.to_radians() && d.y > 0.0 {
            SUN
        } else {
            Vec3::ZERO
        };
        base + glow + disc
    }
}

impl Environment {
    /// The procedural sky rendered into a 1024×512 equirect map, 3×3 samples per texel so
    /// the sun disc keeps its energy.
    pub fn sky(params: SkyParams) -> Result<Self, EnvError> {
        let (w, h) = (SKY_WIDTH, SKY_WIDTH / 2);
        let mut texels = Vec::with_capacity(w * h);
        for j in 0..h {
            for i in 0..w {
                let mut acc = Vec3::ZERO;
                for a in 0..3 {
                    for b in 0..3 {
                        let uv = Vec2::new(
                            (i as f32 + (a as f32 + 0.5) / 3.0) / w as f32,
                            (j as f32 + (b as f32 + 0.5) / 3.0) / h as f32,
                        );
                        acc += params.radiance(coords::uv_to_dir(uv));
                    }
                }
                texels.push(acc / 9.0);
            }
        }
        Self::from_equirect(w, h, texels)
    }
}
