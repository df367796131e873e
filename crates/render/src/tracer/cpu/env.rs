//! The environment as the CPU tracer reads it: [`EnvLight`] over the environment module's
//! map with a fast `atan2` and integer texel wrapping (read like `Environment::radiance`,
//! `sample` and `pdf`), and [`UniformEnv`], the GPU's `EnvBinding::uniform` sky.

use crate::env::coords::rotate_y;
use crate::env::Environment;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Light from infinitely far away, as the tracer needs it.
pub trait EnvLight: Sync {
    fn radiance(&self, dir: Vec3) -> Vec3;
    /// (direction, radiance, solid-angle pdf) for `u` uniform in [0, 1)².
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32);
    fn pdf(&self, dir: Vec3) -> f32;
}

/// The environment module's map, read as `Environment::radiance`, `sample` and `pdf` read
/// it (same rotation, same bilinear filter, same distribution) but with [`atan2_fast`]
/// and integer texel wrapping: libm's `atan2f` twice per escaping ray and two integer
/// divisions per lookup were an eighth of the frame.
impl EnvLight for Environment {
    fn radiance(&self, dir: Vec3) -> Vec3 {
        let (c, s) = self.rotation_cos_sin();
        env_bilinear(self, dir_to_uv_fast(rotate_y(dir, c, -s))) * self.intensity()
    }
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32) {
        let s = self.distribution().sample(u);
        let (c, sn) = self.rotation_cos_sin();
        let dir = rotate_y(s.dir, c, sn);
        (dir, EnvLight::radiance(self, dir), s.pdf)
    }
    fn pdf(&self, dir: Vec3) -> f32 {
        let (c, s) = self.rotation_cos_sin();
        self.distribution()
            .pdf_local(dir_to_uv_fast(rotate_y(dir, c, -s)))
    }
}

/// `atan2(y, x)` to about 1e-7 rad (Cephes' `atanf` polynomial after reduction to
/// |t| <= tan(π/8)); zero denominators go to libm.
pub(super) fn atan2_fast(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if den.is_nan() || den <= 0.0 || den.is_infinite() {
        return y.atan2(x);
    }
    let t = num / den;
    let (base, z) = if t > 0.414_213_57 {
        (FRAC_PI_4, (t - 1.0) / (t + 1.0))
    } else {
        (0.0, t)
    };
    let z2 = z * z;
    let mut r = base
        + (((8.053_744_5e-2 * z2 - 1.387_768_6e-1) * z2 + 1.997_771_1e-1) * z2 - 3.333_295e-1)
            * z2
            * z
        + z;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x.is_sign_negative() {
        r = PI - r;
    }
    if y.is_sign_negative() {
        r = -r;
    }
    r
}

/// `env::coords::dir_to_uv` with [`atan2_fast`].
fn dir_to_uv_fast(d: Vec3) -> Vec2 {
    let u = 0.5 + atan2_fast(d.x, -d.z) / std::f32::consts::TAU;
    let theta = atan2_fast((d.x * d.x + d.z * d.z).sqrt(), d.y);
    Vec2::new(u, theta / PI)
}

/// `Environment`'s bilinear read between texel centres (wrapping in u, clamping in v),
/// with the wrap done by comparison: `uv` lies in [0, 1]², so a texel index is at most
/// one width out of range.
fn env_bilinear(env: &Environment, uv: Vec2) -> Vec3 {
    let (w, h) = (env.width() as i64, env.height() as i64);
    let texels = env.texels();
    let x = uv.x * w as f32 - 0.5;
    let y = uv.y * h as f32 - 0.5;
    let (x0f, y0f) = (floor_fast(x), floor_fast(y));
    let (fx, fy) = (x - x0f, y - y0f);
    let wrap = |i: i64| {
        if i < 0 {
            i + w
        } else if i >= w {
            i - w
        } else {
            i
        }
        .clamp(0, w - 1)
    };
    let x0 = wrap(x0f as i64);
    let x1 = wrap(x0 + 1);
    let y0 = (y0f as i64).clamp(0, h - 1);
    let y1 = (y0f as i64 + 1).clamp(0, h - 1);
    let t = |x: i64, y: i64| texels[(y * w + x) as usize];
    let top = t(x0, y0) * (1.0 - fx) + t(x1, y0) * fx;
    let bottom = t(x0, y1) * (1.0 - fx) + t(x1, y1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// `f32::floor` for |x| < 2²³ without the libm call that baseline x86-64 (no SSE4.1)
/// makes for it.
pub(super) fn floor_fast(x: f32) -> f32 {
    if x.is_nan() || x.abs() >= 8_388_608.0 {
        return x.floor();
    }
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// The same sky as `EnvBinding::uniform`.
pub struct UniformEnv(pub Vec3);

impl EnvLight for UniformEnv {
    fn radiance(&self, _dir: Vec3) -> Vec3 {
        self.0
    }
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32) {
        let z = 1.0 - 2.0 * u.x;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        (
            Vec3::new(r * phi.cos(), r * phi.sin(), z),
            self.0,
            1.0 / (4.0 * PI),
        )
    }
    fn pdf(&self, _dir: Vec3) -> f32 {
        1.0 / (4.0 * PI)
    }
}
