//! The viewport's orbit camera: yaw/pitch about a target at a distance, so orbiting never
//! rolls and zoom never passes through the target.

use bubble_render::tracer::Camera;
use glam::Vec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrbitCamera {
    pub target: [f32; 3],
    /// Radians about +Y, 0 looking along −Z (the default camera at +Z).
    pub yaw: f32,
    /// Radians above the horizon, kept inside ±89°.
    pub pitch: f32,
    pub distance: f32,
    pub fov_y_deg: f32,
}

const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

impl Default for OrbitCamera {
    fn default() -> Self {
        Self::looking_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 40.0)
    }
}

impl OrbitCamera {
    /// The orbit that puts the eye at `position` looking at `target`.
    pub fn looking_at(position: Vec3, target: Vec3, fov_y_deg: f32) -> Self {
        let d = position - target;
        let distance = d.length().max(1e-3);
        let pitch = (d.y / distance)
            .clamp(-1.0, 1.0)
            .asin()
            .clamp(-MAX_PITCH, MAX_PITCH);
        let yaw = d.x.atan2(d.z);
        Self {
            target: target.into(),
            yaw,
            pitch,
            distance,
            fov_y_deg,
        }
    }

    pub fn position(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::from(self.target) + self.distance * Vec3::new(sy * cp, sp, cy * cp)
    }

    pub fn camera(&self) -> Camera {
        Camera {
            position: self.position(),
            target: self.target.into(),
            up: Vec3::Y,
            fov_y_deg: self.fov_y_deg,
            aperture_radius: 0.0,
            focus_distance: 0.0,
        }
    }

    /// Drag by (dx, dy) pixels with the primary button: 0.01 rad per pixel.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target in the view plane so the scene follows the pointer
    /// (`viewport_height` in pixels sets the scale at the target's depth).
    pub fn pan(&mut self, dx: f32, dy: f32, viewport_height: f32) {
        let c = self.camera();
        let fwd = (c.target - c.position).normalize();
        let right = fwd.cross(Vec3::Y).normalize();
        let up = right.cross(fwd);
        let per_px = 2.0 * self.distance * (self.fov_y_deg.to_radians() * 0.5).tan()
            / viewport_height.max(1.0);
        let t = Vec3::from(self.target) + (-dx * right + dy * up) * per_px;
        self.target = t.into();
    }

    /// Scroll zoom: each unit of `amount` scales the distance by 0.999^amount (about 10 %
    /// per mouse-wheel notch of 100 points), limited so the target is never reached.
    pub fn zoom(&mut self, amount: f32) {
        self.distance = (self.distance * 0.999f32.powf(amount)).clamp(1e-3, 1e4);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looking_at_round_trips_the_position() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let t = Vec3::new(0.5, -0.5, 0.0);
        let c = OrbitCamera::looking_at(p, t, 40.0);
        assert!((c.position() - p).length() < 1e-5);
        assert!((OrbitCamera::default().position() - Vec3::new(0.0, 0.0, 4.0)).length() < 1e-6);
    }

    #[test]
    fn orbit_keeps_distance_and_clamps_pitch() {
        let mut c = OrbitCamera::default();
        c.orbit(123.0, 10_000.0);
        assert!((c.position().length() - 4.0).abs() < 1e-4);
        assert!(c.pitch <= MAX_PITCH);
        // Still a valid camera (up not parallel to the view direction).
        assert!(c.camera().position.y > 3.9);
    }

    #[test]
    fn pan_moves_target_sideways_and_zoom_scales_distance() {
        let mut c = OrbitCamera::default();
        c.pan(100.0, 0.0, 720.0);
        let t = Vec3::from(c.target);
        assert!(t.x < 0.0 && t.y.abs() < 1e-6 && t.z.abs() < 1e-6, "{t}");
        c.zoom(100.0);
        assert!((c.distance - 4.0 * 0.999f32.powf(100.0)).abs() < 1e-5);
        c.zoom(-1e9);
        assert!(c.distance <= 1e4);
    }
}
