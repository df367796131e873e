use super::coords::{dir_to_uv, luminance, rotate_y};
use super::distribution::EnvDistribution;
use super::EnvError;
use crate::colour::spaces::rec709_to_ap1_vec3;
use glam::{Vec2, Vec3};

/// Radiance arriving from infinitely far away, stored as one equirect float image
/// (see [`super::coords`] for the mapping) whatever its source, so the GPU has one code path.
#[derive(Debug, Clone)]
pub struct Environment {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
    rotation_deg: f32,
    cos_rot: f32,
    sin_rot: f32,
    intensity: f32,
    dist: EnvDistribution,
}

/// A direction drawn from [`Environment::sample`]: world-space unit direction, the radiance
/// arriving from it, and the solid-angle pdf of having drawn it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSample {
    pub dir: Vec3,
    pub radiance: Vec3,
    pub pdf: f32,
}

impl Environment {
    /// An environment from linear Rec.709 (sRGB-primary) texels, row-major, row 0 at the
    /// zenith. They are stored, sampled and returned in the tracer's working space (ACEScg
    /// / AP1, `crate::colour`): converted here, once. sRGB lies inside AP1, so non-negative
    /// texels stay non-negative.
    pub fn from_equirect(width: usize, height: usize, texels: Vec<Vec3>) -> Result<Self, EnvError> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return Err(EnvError::Invalid {
                reason: format!(
                    "equirect image of {width}×{height} needs {} texels, got {}",
                    width * height,
                    texels.len()
                ),
            });
        }
        if let Some(k) = texels.iter().position(|t| !t.is_finite()) {
            return Err(EnvError::Invalid {
                reason: format!("texel ({}, {}) is not finite", k % width, k / width),
            });
        }
        // Negative radiance is unphysical (lossy EXR compression makes tiny negatives);
        // clamping keeps the sampling pdf and the rendered light non-negative.
        let texels: Vec<Vec3> = texels.into_iter().map(|t| t.max(Vec3::ZERO)).collect();
        let lum: Vec<f32> = texels.iter().map(|&t| luminance(t)).collect();
        let texels: Vec<Vec3> = texels.into_iter().map(rec709_to_ap1_vec3).collect();
        let dist = EnvDistribution::new(width, height, &lum);
        Ok(Self {
            width,
            height,
            texels,
            rotation_deg: 0.0,
            cos_rot: 1.0,
            sin_rot: 0.0,
            intensity: 1.0,
            dist,
        })
    }

    /// The same radiance from every direction: the white-furnace test when `rgb` is 1.
    pub fn uniform(rgb: Vec3) -> Self {
        Self::from_equirect(1, 1, vec![rgb]).unwrap_or_else(|_| {
            Self::from_equirect(1, 1, vec![Vec3::ZERO]).expect("a 1×1 black image is valid")
        })
    }

    /// Rotates the environment about +Y by `deg` degrees (counter-clockwise seen from above).
    pub fn with_rotation_deg(mut self, deg: f32) -> Self {
        self.rotation_deg = deg;
        let (s, c) = deg.to_radians().sin_cos();
        self.cos_rot = c;
        self.sin_rot = s;
        self
    }

    /// Scales all radiance by `k`; the sampling pdf does not change.
    pub fn with_intensity(mut self, k: f32) -> Self {
        self.intensity = k;
        self
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    /// Unscaled, unrotated texels in the working space (AP1), row-major.
    pub fn texels(&self) -> &[Vec3] {
        &self.texels
    }
    pub fn rotation_deg(&self) -> f32 {
        self.rotation_deg
    }
    pub fn intensity(&self) -> f32 {
        self.intensity
    }
    pub(crate) fn rotation_cos_sin(&self) -> (f32, f32) {
        (self.cos_rot, self.sin_rot)
    }
    pub(crate) fn distribution(&self) -> &EnvDistribution {
        &self.dist
    }

    fn to_local(&self, world: Vec3) -> Vec3 {
        rotate_y(world, self.cos_rot, -self.sin_rot)
    }

    fn to_world(&self, local: Vec3) -> Vec3 {
        rotate_y(local, self.cos_rot, self.sin_rot)
    }

    /// Working-space (AP1) radiance arriving from direction `dir` (unit length, pointing away
    /// from the scene), bilinearly interpolated between texel centres, wrapping in u and clamping in v.
    pub fn radiance(&self, dir: Vec3) -> Vec3 {
        self.bilinear(dir_to_uv(self.to_local(dir))) * self.intensity
    }

    fn bilinear(&self, uv: Vec2) -> Vec3 {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv.x * w as f32 - 0.5;
        let y = uv.y * h as f32 - 0.5;
        let (x0f, y0f) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0f, y - y0f);
        let x0 = (x0f as i64).rem_euclid(w);
        let x1 = (x0 + 1) % w;
        let y0 = (y0f as i64).clamp(0, h - 1);
        let y1 = (y0f as i64 + 1).clamp(0, h - 1);
        let t = |x: i64, y: i64| self.texels[(y * w + x) as usize];
        let top = t(x0, y0) * (1.0 - fx) + t(x1, y0) * fx;
        let bottom = t(x0, y1) * (1.0 - fx) + t(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Draws a direction with density roughly proportional to the texel luminance,
    /// for `u` uniform in [0, 1)².
    pub fn sample(&self, u: Vec2) -> EnvSample {
        let s = self.dist.sample(u);
        let dir = self.to_world(s.dir);
        EnvSample {
            dir,
            radiance: self.radiance(dir),
            pdf: s.pdf,
        }
    }

    /// Solid-angle density with which [`Self::sample`] draws `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.dist.pdf_local(dir_to_uv(self.to_local(dir)))
    }
}
