//! The six-face skybox: the standard cube-map face table, continuity across face edges,
//! and loading face images from a folder.

use bubble_render::colour::spaces::rec709_to_ap1_vec3;
use bubble_render::env::skybox::{face_uv, face_uv_to_dir, CubeFace, Skybox};
use bubble_render::env::{srgb_to_linear, EnvError, Environment};
use glam::{Vec2, Vec3};

#[test]
fn axis_directions_hit_face_centres() {
    let cases = [
        (Vec3::X, CubeFace::PosX),
        (Vec3::NEG_X, CubeFace::NegX),
        (Vec3::Y, CubeFace::PosY),
        (Vec3::NEG_Y, CubeFace::NegY),
        // pz is straight ahead of the default camera, which looks along world −Z.
        (Vec3::NEG_Z, CubeFace::PosZ),
        (Vec3::Z, CubeFace::NegZ),
    ];
    for (d, face) in cases {
        let (f, st) = face_uv(d);
        assert_eq!(f, face, "{d}");
        assert!((st - Vec2::splat(0.5)).length() < 1e-6, "{d}: {st}");
    }
}

#[test]
fn faces_are_upright_and_not_mirrored() {
    // Looking along a horizontal axis, world up must be the top of the image (t < 0.5) and
    // the viewer's right (forward × up in a right-handed frame) the right side (s > 0.5).
    for fwd in [Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z] {
        let right = fwd.cross(Vec3::Y);
        let (f0, up) = face_uv(fwd + 0.3 * Vec3::Y);
        let (f1, rt) = face_uv(fwd + 0.3 * right);
        assert_eq!(f0, f1);
        assert!(
            (up.y - 0.35).abs() < 1e-6 && (up.x - 0.5).abs() < 1e-6,
            "{fwd}: up → {up}"
        );
        assert!(
            (rt.x - 0.65).abs() < 1e-6 && (rt.y - 0.5).abs() < 1e-6,
            "{fwd}: right → {rt}"
        );
    }
    // Looking up with the default camera's forward (−Z) at the bottom of the view, and
    // looking down with it at the top: the usual layout of the cross.
    let (_, st) = face_uv(Vec3::Y + 0.3 * Vec3::NEG_Z);
    assert!(
        st.y > 0.5,
        "py: forward should be toward the bottom edge, got {st}"
    );
    let (_, st) = face_uv(Vec3::NEG_Y + 0.3 * Vec3::NEG_Z);
    assert!(
        st.y < 0.5,
        "ny: forward should be toward the top edge, got {st}"
    );
}

#[test]
fn face_uv_round_trips() {
    for face in CubeFace::ALL {
        for &(s, t) in &[(0.1, 0.2), (0.5, 0.9), (0.77, 0.33), (0.01, 0.99)] {
            let st = Vec2::new(s, t);
            let d = face_uv_to_dir(face, st).normalize();
            let (f, back) = face_uv(d);
            assert_eq!(f, face);
            assert!((back - st).length() < 1e-5, "{face:?} {st} → {back}");
        }
    }
}

fn smooth(d: Vec3) -> Vec3 {
    let d = d.normalize();
    Vec3::new(
        0.5 + 0.5 * d.x,
        0.5 + 0.5 * d.y,
        0.5 + 0.5 * (d.z + d.x * d.y),
    )
}

/// Faces filled with a smooth function of direction at each texel centre.
fn smooth_skybox(n: usize) -> Skybox {
    let faces = CubeFace::ALL
        .iter()
        .map(|&f| {
            (0..n * n)
                .map(|k| {
                    let st = Vec2::new(
                        ((k % n) as f32 + 0.5) / n as f32,
                        ((k / n) as f32 + 0.5) / n as f32,
                    );
                    smooth(face_uv_to_dir(f, st))
                })
                .collect()
        })
        .collect();
    Skybox::new(n, faces).unwrap()
}

#[test]
fn lookup_is_continuous_across_face_edges() {
    let n = 64;
    let sky = smooth_skybox(n);
    // Texel spacing is about 2/n in the face plane; the lookup error is at most a texel's
    // change of the function near an edge (clamped, not blended across faces).
    let tol = 3.0 / n as f32;
    let mut worst = 0.0f32;
    for a in [-1.0f32, 1.0] {
        for b in [-1.0f32, 1.0] {
            // The 12 edges: two coordinates at ±1, the third varying.
            for t in [-0.9f32, -0.4, 0.0, 0.35, 0.8] {
                for edge in [Vec3::new(a, b, t), Vec3::new(a, t, b), Vec3::new(t, a, b)] {
                    let e = edge.normalize();
                    // Step off the edge onto each of the two faces that meet there.
                    for k in 0..3 {
                        if edge[k].abs() == 1.0 {
                            let mut step = Vec3::ZERO;
                            step[k] = 1e-3 * edge[k];
                            let d = (e + step).normalize();
                            let err = (sky.lookup(d) - smooth(d)).abs().max_element();
                            worst = worst.max(err);
                        }
                    }
                }
            }
        }
    }
    assert!(
        worst < tol,
        "discontinuity {worst} at a face edge (tolerance {tol})"
    );
    // And everywhere, through the equirect resampling.
    let env = sky.to_environment().unwrap();
    for k in 0..2000 {
        let u = Vec2::new(
            (k as f32 * 0.618_034) % 1.0,
            (k as f32 * 0.414_214 + 0.01) % 1.0,
        );
        let d = bubble_render::env::coords::uv_to_dir(u);
        // The skybox is linear Rec.709; the environment holds the working space (AP1).
        let err = (env.radiance(d) - rec709_to_ap1_vec3(smooth(d)))
            .abs()
            .max_element();
        assert!(err < 2.0 * tol, "equirect resample off by {err} at {d}");
    }
}

fn write_face(dir: &std::path::Path, stem: &str, rgb: [u8; 3], size: u32) {
    let img = image::RgbImage::from_pixel(size, size, image::Rgb(rgb));
    img.save(dir.join(format!("{stem}.png"))).unwrap();
}

const COLOURS: [[u8; 3]; 6] = [
    [255, 0, 0],
    [0, 255, 0],
    [0, 0, 255],
    [255, 255, 0],
    [0, 255, 255],
    [128, 64, 32],
];

#[test]
fn skybox_folder_loads_faces_as_linear_colours() {
    let tmp = tempfile::tempdir().unwrap();
    for (face, c) in CubeFace::ALL.iter().zip(COLOURS) {
        write_face(tmp.path(), face.file_stem(), c, 16);
    }
    let env = Environment::load_skybox(tmp.path()).unwrap();
    let axes = [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::NEG_Z,
        Vec3::Z,
    ];
    for (d, c) in axes.iter().zip(COLOURS) {
        let want = rec709_to_ap1_vec3(Vec3::new(
            srgb_to_linear(c[0] as f32 / 255.0),
            srgb_to_linear(c[1] as f32 / 255.0),
            srgb_to_linear(c[2] as f32 / 255.0),
        ));
        let got = env.radiance(*d);
        assert!(
            (got - want).abs().max_element() < 1e-4,
            "{d}: {got} vs {want}"
        );
    }
    // 128/255 in sRGB is 0.2158605 linear.
    assert!((srgb_to_linear(128.0 / 255.0) - 0.215_860_5).abs() < 1e-6);
}

#[test]
fn skybox_errors_name_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    for (face, c) in CubeFace::ALL.iter().zip(COLOURS).take(5) {
        write_face(tmp.path(), face.file_stem(), c, 16);
    }
    let e = Environment::load_skybox(tmp.path()).unwrap_err();
    assert!(matches!(e, EnvError::MissingFace { .. }), "{e}");
    assert!(e.to_string().contains("'nz'"), "{e}");
    write_face(tmp.path(), "nz", [1, 2, 3], 8);
    let e = Environment::load_skybox(tmp.path()).unwrap_err();
    assert!(
        e.to_string().contains("nz.png") && e.to_string().contains("8×8"),
        "{e}"
    );
    let e = Environment::load_skybox(tmp.path().join("nope")).unwrap_err();
    assert!(matches!(e, EnvError::Missing { .. }), "{e}");
}
