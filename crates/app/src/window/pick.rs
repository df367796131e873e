//! Which bubble the `b` key pops: the one under the mouse cursor, else the one nearest
//! the camera (the panel button always takes that one, the cursor being on the button).
//! Picking runs on the UI's f32 copy of the mesh; one ray against every triangle is a
//! few milliseconds even at 300k faces, and happens once per key press.

use bubble_render::preview::view_matrices;
use bubble_render::tracer::Camera;
use glam::{Vec2, Vec3};

/// Marks vertices that belong to no live bubble (the film of a popped bubble whose hole
/// is still opening): never picked.
pub const NO_BUBBLE: u32 = bubble_render::sim_geometry::HOLE_COMPONENT;

/// The world-space ray through `cursor` (in the same units as `rect_min`/`rect_size`,
/// the viewport's rectangle), with the preview's projection.
pub fn cursor_ray(camera: &Camera, rect_min: Vec2, rect_size: Vec2, cursor: Vec2) -> (Vec3, Vec3) {
    let aspect = rect_size.x / rect_size.y.max(1e-6);
    let (pv, _) = view_matrices(camera, aspect);
    let inv = pv.inverse();
    let uv = (cursor - rect_min) / rect_size.max(Vec2::splat(1e-6));
    // Screen y grows downwards, clip y upwards.
    let ndc = Vec2::new(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    let near = inv.project_point3(ndc.extend(0.0));
    let far = inv.project_point3(ndc.extend(1.0));
    (near, (far - near).normalize_or_zero())
}

/// Distance along the ray to triangle `t` (Möller–Trumbore), if the ray hits it.
fn hit(positions: &[Vec3], t: &[u32; 3], origin: Vec3, dir: Vec3) -> Option<f32> {
    if t.iter().any(|&v| v as usize >= positions.len()) {
        return None;
    }
    let [a, b, cc] = t.map(|v| positions[v as usize]);
    let (e1, e2) = (b - a, cc - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let s = origin - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    let d = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && d > 0.0).then_some(d)
}

/// The first face the ray hits among those `accept` takes, if any: for a foam, its
/// labels name the wall the `b` key bursts.
pub fn pick_face(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    origin: Vec3,
    dir: Vec3,
    accept: impl Fn(usize) -> bool,
) -> Option<usize> {
    triangles
        .iter()
        .enumerate()
        .filter(|(f, _)| accept(*f))
        .filter_map(|(f, t)| hit(positions, t, origin, dir).map(|d| (d, f)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, f)| f)
}

/// Component of the first triangle the ray hits (Möller–Trumbore), if any.
pub fn pick_component(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    component: &[u32],
    origin: Vec3,
    dir: Vec3,
) -> Option<u32> {
    let mut best: Option<(f32, u32)> = None;
    for t in triangles {
        let Some(&c) = component.get(t[0] as usize) else {
            continue;
        };
        if c == NO_BUBBLE {
            continue;
        }
        let Some(d) = hit(positions, t, origin, dir) else {
            continue;
        };
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Component of the vertex nearest to `eye`.
pub fn nearest_component(positions: &[Vec3], component: &[u32], eye: Vec3) -> Option<u32> {
    positions
        .iter()
        .zip(component)
        .filter(|(_, &c)| c != NO_BUBBLE)
        .map(|(p, &c)| (p.distance_squared(eye), c))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bubble_sim::shapes::icosphere;

    /// Two unit spheres at x = ±1.5 (components 0 and 1), the second one nearer +Z.
    fn two_spheres() -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<u32>) {
        let s = icosphere(2);
        let n = s.positions.len() as u32;
        let mut pos = Vec::new();
        let mut comp = Vec::new();
        for (k, offset) in [Vec3::new(-1.5, 0.0, 0.0), Vec3::new(1.5, 0.0, 0.5)]
            .into_iter()
            .enumerate()
        {
            pos.extend(s.positions.iter().map(|p| p.as_vec3() + offset));
            comp.extend(std::iter::repeat_n(k as u32, s.positions.len()));
        }
        let mut tris = s.triangles.clone();
        tris.extend(s.triangles.iter().map(|t| t.map(|v| v + n)));
        (pos, tris, comp)
    }

    #[test]
    fn the_cursor_over_a_bubble_picks_it() {
        let (pos, tris, comp) = two_spheres();
        let camera = Camera::default(); // at +4 Z looking at the origin
        let (min, size) = (Vec2::new(10.0, 20.0), Vec2::new(800.0, 600.0));
        // Where each sphere's centre lands on screen, by the preview's own projection.
        let (pv, _) = view_matrices(&camera, size.x / size.y);
        for (c, centre) in [
            (0, Vec3::new(-1.5, 0.0, 0.0)),
            (1, Vec3::new(1.5, 0.0, 0.5)),
        ] {
            let ndc = pv.project_point3(centre);
            let px = min + Vec2::new((ndc.x + 1.0) / 2.0, (1.0 - ndc.y) / 2.0) * size;
            let (o, d) = cursor_ray(&camera, min, size, px);
            // The ray passes through the centre.
            let miss = (centre - o).cross(d).length();
            assert!(miss < 1e-3, "ray misses the centre by {miss}");
            assert_eq!(pick_component(&pos, &tris, &comp, o, d), Some(c));
        }
        // The top-left corner sees only the environment.
        let (o, d) = cursor_ray(&camera, min, size, min);
        assert_eq!(pick_component(&pos, &tris, &comp, o, d), None);
    }

    #[test]
    fn nearest_to_the_camera_and_hole_films_are_skipped() {
        let (pos, tris, mut comp) = two_spheres();
        let eye = Vec3::new(0.0, 0.0, 4.0);
        assert_eq!(nearest_component(&pos, &comp, eye), Some(1));
        for c in comp.iter_mut().filter(|c| **c == 1) {
            *c = NO_BUBBLE;
        }
        assert_eq!(nearest_component(&pos, &comp, eye), Some(0));
        let (o, d) = (Vec3::new(1.5, 0.0, 4.0), -Vec3::Z);
        assert_eq!(pick_component(&pos, &tris, &comp, o, d), None);
        assert_eq!(nearest_component(&[], &[], eye), None);
    }

    /// Along -Z through the nearer sphere: its front face first, its back face when the
    /// front ones are refused, nothing when every face is.
    #[test]
    fn the_first_accepted_face_is_picked() {
        let (pos, tris, _) = two_spheres();
        let (o, d) = (Vec3::new(1.5, 0.0, 4.0), -Vec3::Z);
        let front = pick_face(&pos, &tris, o, d, |_| true).unwrap();
        let z = |f: usize| tris[f].iter().map(|&v| pos[v as usize].z).sum::<f32>() / 3.0;
        assert!(z(front) > 1.0, "{}", z(front));
        let back = pick_face(&pos, &tris, o, d, |f| z(f) < 0.5).unwrap();
        assert!(z(back) < 0.0, "{}", z(back));
        assert_eq!(pick_face(&pos, &tris, o, d, |_| false), None);
    }
}
