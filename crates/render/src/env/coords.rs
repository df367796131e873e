//! The single definition of how a direction maps onto the equirectangular image.
//! `shaders/environment.wgsl` repeats these formulas; change both together.
//!
//! World frame: right-handed, +Y up, the default camera looks along −Z.
//! * `u = 0.5 + atan2(x, −z) / 2π`: the image centre column looks along −Z, u grows toward +X
//!   (so +X is at u = 0.75, +Z at the left/right seam u = 0 ≡ 1).
//! * `v = θ / π` with θ the angle from +Y (`acos(y)`); row 0 is the zenith.
//!
//! θ is computed as `atan2(|xz|, y)` instead of `acos(y)` because acos loses precision
//! near the poles, in f32 and in WGSL alike.

use glam::{Vec2, Vec3};
use std::f32::consts::{PI, TAU};

/// Equirect coordinates in [0, 1]² of a unit direction.
pub fn dir_to_uv(d: Vec3) -> Vec2 {
    let u = 0.5 + d.x.atan2(-d.z) / TAU;
    let theta = (d.x * d.x + d.z * d.z).sqrt().atan2(d.y);
    Vec2::new(u, theta / PI)
}

/// The unit direction at equirect coordinates `uv`; inverse of [`dir_to_uv`].
pub fn uv_to_dir(uv: Vec2) -> Vec3 {
    let (sin_p, cos_p) = ((uv.x - 0.5) * TAU).sin_cos();
    let (sin_t, cos_t) = (uv.y * PI).sin_cos();
    Vec3::new(sin_t * sin_p, cos_t, -sin_t * cos_p)
}

/// Rotation about +Y by the angle whose cosine and sine are given (counter-clockwise seen
/// from above), the rotation an environment's `rotation_deg` applies.
pub fn rotate_y(d: Vec3, cos_a: f32, sin_a: f32) -> Vec3 {
    Vec3::new(d.x * cos_a + d.z * sin_a, d.y, -d.x * sin_a + d.z * cos_a)
}

/// Linear luminance of linear sRGB (Rec. 709 primaries), the weight for importance sampling.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}
