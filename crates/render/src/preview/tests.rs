//! GPU tests of the raster preview on lavapipe, against the CPU environment and film table.

use super::*;
use crate::env::Environment;
use crate::film::FilmLut;
use crate::gpu::GpuContext;
use crate::tracer::Camera;
use glam::Vec3;

const W: u32 = 96;
const H: u32 = 64;

/// A preview renderer drawing into the tests' RGBA8 target.
fn renderer(ctx: &GpuContext) -> PreviewRenderer {
    PreviewRenderer::new(&ctx.device, &ctx.queue, wgpu::TextureFormat::Rgba8Unorm).unwrap()
}

/// The test adapter and a renderer on it; `None` where there is no adapter (which
/// `GpuContext::for_tests` allows only outside CI).
fn preview() -> Option<(GpuContext, PreviewRenderer)> {
    let ctx = GpuContext::for_tests()?;
    let r = renderer(&ctx);
    Some((ctx, r))
}

fn render(
    ctx: &GpuContext,
    r: &PreviewRenderer,
    camera: &Camera,
    settings: &PreviewSettings,
) -> Vec<u8> {
    let tex = create_target(&ctx.device, wgpu::TextureFormat::Rgba8Unorm, W, H);
    let view = tex.create_view(&Default::default());
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    r.render(&mut enc, &view, (W, H), camera, settings).unwrap();
    ctx.queue.submit([enc.finish()]);
    read_rgba8(&ctx.device, &ctx.queue, &tex).unwrap()
}

fn pixel(img: &[u8], x: u32, y: u32) -> Vec3 {
    let i = ((y * W + x) * 4) as usize;
    Vec3::new(img[i] as f32, img[i + 1] as f32, img[i + 2] as f32) / 255.0
}

/// The direction through pixel centre (x, y), from the camera basis alone (not the
/// matrices under test).
fn pixel_dir(c: &Camera, x: u32, y: u32) -> Vec3 {
    let f = (c.target - c.position).normalize();
    let right = f.cross(c.up).normalize();
    let up = right.cross(f);
    let th = (c.fov_y_deg.to_radians() * 0.5).tan();
    let sx = ((x as f32 + 0.5) / W as f32 * 2.0 - 1.0) * th * W as f32 / H as f32;
    let sy = (1.0 - (y as f32 + 0.5) / H as f32 * 2.0) * th;
    (f + sx * right + sy * up).normalize()
}

/// A smooth, non-symmetric environment below 1 so 8-bit readback does not clip.
fn gradient_env() -> Environment {
    let (w, h) = (64, 32);
    let texels = (0..w * h)
        .map(|k| {
            let (u, v) = ((k % w) as f32 / w as f32, (k / w) as f32 / h as f32);
            Vec3::new(
                0.5 + 0.4 * (u * std::f32::consts::TAU).sin(),
                0.1 + 0.8 * v,
                0.5 + 0.4 * (u * std::f32::consts::TAU).cos(),
            )
        })
        .collect();
    Environment::from_equirect(w, h, texels)
        .unwrap()
        .with_rotation_deg(30.0)
        .with_intensity(0.9)
}

#[test]
fn background_matches_the_cpu_environment_and_ignores_camera_translation() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    let env = gradient_env();
    r.set_environment(&env);
    let cam = Camera {
        position: Vec3::new(1.0, 0.5, 3.0),
        target: Vec3::new(-0.3, 0.2, 0.0),
        ..Camera::default()
    };
    let img = render(&ctx, &r, &cam, &PreviewSettings::default());
    let mut worst = 0.0f32;
    for y in (2..H).step_by(7) {
        for x in (2..W).step_by(9) {
            let want =
                crate::colour::spaces::ap1_to_rec709_vec3(env.radiance(pixel_dir(&cam, x, y)));
            let got = pixel(&img, x, y);
            worst = worst.max((want - got).abs().max_element());
        }
    }
    assert!(
        worst < 0.03,
        "background differs from Environment::radiance by {worst}"
    );

    // Same orientation, camera moved: the background must not change (infinitely far).
    let offset = Vec3::new(5.0, -2.0, 7.0);
    let moved = Camera {
        position: cam.position + offset,
        target: cam.target + offset,
        ..cam
    };
    let img2 = render(&ctx, &r, &moved, &PreviewSettings::default());
    let diff = img
        .iter()
        .zip(&img2)
        .map(|(a, b)| a.abs_diff(*b))
        .max()
        .unwrap();
    assert!(
        diff <= 1,
        "background moved with the camera translation by {diff}/255"
    );
}

/// A camera-facing square filling the view, film of constant thickness.
fn square(z: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let p = vec![
        Vec3::new(-10.0, -10.0, z),
        Vec3::new(10.0, -10.0, z),
        Vec3::new(10.0, 10.0, z),
        Vec3::new(-10.0, 10.0, z),
    ];
    (p, vec![[0, 1, 2], [0, 2, 3]])
}

#[test]
fn film_is_reflection_plus_transmission_from_the_lut() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    let sky = 0.5;
    r.set_environment(&Environment::uniform(Vec3::splat(sky)));
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    r.set_film(&lut);
    let (p, t) = square(0.0);
    let d = 450.0;
    r.set_mesh(&p, &t, &[d]).unwrap();
    let cam = Camera::default();
    let img = render(&ctx, &r, &cam, &PreviewSettings::default());
    let (cx, cy) = (W / 2, H / 2);
    let cos = pixel_dir(&cam, cx, cy).dot(Vec3::Z).abs() as f64;
    let want = film_pixel(&lut, cos, d as f64, sky);
    let got = pixel(&img, cx, cy);
    assert!(
        (want - got).abs().max_element() < 0.015,
        "film pixel {got}, expected {want}"
    );
    // A film far thinner than a wavelength reflects almost nothing (the "black film"):
    // the LUT is really consulted per vertex thickness.
    r.update_thickness(&[5.0]).unwrap();
    let img2 = render(&ctx, &r, &cam, &PreviewSettings::default());
    let thin = lut.lookup(cos, 5.0);
    assert!(thin.r.iter().all(|&x| x < 0.01), "{:?}", thin.r);
    assert!(
        (pixel(&img2, cx, cy) - got).abs().max_element() > 0.015,
        "thickness made no difference"
    );
}

/// What a film pixel shows in a uniform sky: the table's reflection plus the sky
/// through the film's luminous transmittance, in Rec.709. A reflection outside
/// Rec.709 (a negative channel, as 1.45 at 450 nm has in red off normal incidence)
/// is clamped to 0 first, as a fixed-point target clamps the film's colour before
/// blending it over the sky.
fn film_pixel(lut: &FilmLut, cos: f64, d_nm: f64, sky: f32) -> Vec3 {
    let film = lut.lookup(cos, d_nm);
    let r =
        crate::colour::spaces::apply(crate::colour::ap1_to_rec709(), film.r).map(|v| v.max(0.0));
    let w = crate::colour::AP1_LUMINANCE; // the table's alpha: Y of the working space
    let yt = w[0] * film.t[0] + w[1] * film.t[1] + w[2] * film.t[2];
    Vec3::new((r[0] + yt) as f32, (r[1] + yt) as f32, (r[2] + yt) as f32) * sky
}

/// Two films side by side, of index 1.33 (left) and 1.45 (right), with the tables of
/// both stacked: each half shows its own film's table (the CPU lookup of a table built
/// for that index alone), not the first one's, at normal incidence (by the seam) and
/// off it (a quarter of the view in, where the table's geometric rows matter).
#[test]
fn each_film_shows_the_table_of_its_own_index() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    let sky = 0.9;
    r.set_environment(&Environment::uniform(Vec3::splat(sky)));
    r.set_films(&crate::film::FilmLuts::build(&[1.33, 1.45], 1.0).unwrap());
    let half = |x0: f32, x1: f32| {
        [
            Vec3::new(x0, -10.0, 0.0),
            Vec3::new(x1, -10.0, 0.0),
            Vec3::new(x1, 10.0, 0.0),
            Vec3::new(x0, 10.0, 0.0),
        ]
    };
    let p = [half(-10.0, 0.0), half(0.0, 10.0)].concat();
    let t = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
    let d = 450.0;
    r.set_mesh(&p, &t, &[d]).unwrap();
    r.set_vertex_film_ior(&[1.33, 1.33, 1.33, 1.33, 1.45, 1.45, 1.45, 1.45])
        .unwrap();
    assert!(
        r.set_vertex_film_ior(&[1.33; 3]).is_err(),
        "3 indices for 8 vertices"
    );
    let cam = Camera::default();
    let img = render(&ctx, &r, &cam, &PreviewSettings::default());
    for (left, right) in [(W / 2 - 2, W / 2 + 1), (W / 8, 7 * W / 8)] {
        let want = [(1.33, left), (1.45, right)].map(|(n, x)| {
            let y = H / 2;
            let cos = pixel_dir(&cam, x, y).dot(Vec3::Z).abs() as f64;
            let lut = FilmLut::build(n, 1.0).unwrap();
            (
                n,
                cos,
                film_pixel(&lut, cos, d as f64, sky),
                pixel(&img, x, y),
            )
        });
        assert!(
            (want[0].2 - want[1].2).abs().max_element() > 0.04,
            "the two films must look different: {want:?}"
        );
        for (n, cos, want, got) in want {
            assert!(
                (want - got).abs().max_element() < 0.015,
                "film {n} at cos {cos:.3}: pixel {got}, expected {want}"
            );
        }
    }
}

/// A film turned 60° from the view: its colour is the table's at cos θ = 0.5, whose
/// rows are geometric in cos θ (rows read as if linear would show the colour of
/// cos θ ≈ 0.32 there).
#[test]
fn an_oblique_film_shows_the_table_at_its_angle() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    let sky = 0.9;
    r.set_environment(&Environment::uniform(Vec3::splat(sky)));
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    r.set_film(&lut);
    let (s, c) = 60f32.to_radians().sin_cos();
    let n = Vec3::new(s, 0.0, c);
    let (p, t) = square(0.0);
    let turned: Vec<Vec3> = p
        .iter()
        .map(|q| Vec3::new(q.x * c, q.y, -q.x * s))
        .collect();
    assert!(
        turned.iter().all(|q| q.dot(n).abs() < 1e-5),
        "the plane is turned"
    );
    let d = 450.0;
    r.set_mesh(&turned, &t, &[d]).unwrap();
    let cam = Camera::default();
    let img = render(&ctx, &r, &cam, &PreviewSettings::default());
    let (x, y) = (W / 2, H / 2);
    let cos = pixel_dir(&cam, x, y).dot(n).abs() as f64;
    assert!((cos - 0.5).abs() < 0.02, "cos {cos}");
    let want = film_pixel(&lut, cos, d as f64, sky);
    let linear_rows = film_pixel(&lut, 0.1f64.powf(1.0 - cos), d as f64, sky);
    assert!(
        (want - linear_rows).abs().max_element() > 0.04,
        "the test must tell the rows apart: {want} against {linear_rows}"
    );
    let got = pixel(&img, x, y);
    assert!(
        (want - got).abs().max_element() < 0.015,
        "pixel {got}, expected {want}"
    );
}

#[test]
fn exposure_scales_by_powers_of_two() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    r.set_environment(&Environment::uniform(Vec3::new(0.2, 0.1, 0.05)));
    let s = PreviewSettings {
        exposure: 1.0,
        ..Default::default()
    };
    let img = render(&ctx, &r, &Camera::default(), &s);
    let got = pixel(&img, 3, 3);
    assert!(
        (got - Vec3::new(0.4, 0.2, 0.1)).abs().max_element() < 0.01,
        "{got}"
    );
}

#[test]
fn position_updates_keep_buffers_and_topology_changes_rebuild() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    r.set_environment(&Environment::uniform(Vec3::splat(0.5)));
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    r.set_film(&lut);
    // A small square in the middle of the view.
    let small: Vec<Vec3> = square(0.0).0.iter().map(|p| *p * 0.05).collect();
    r.set_mesh(&small, &square(0.0).1, &[450.0]).unwrap();
    let cam = Camera::default();
    let before = render(&ctx, &r, &cam, &PreviewSettings::default());
    // Moved off to the side: the centre shows the bare sky again.
    let moved: Vec<Vec3> = small
        .iter()
        .map(|p| *p + Vec3::new(1.0, 0.0, 0.0))
        .collect();
    r.update_positions(&moved).unwrap();
    let after = render(&ctx, &r, &cam, &PreviewSettings::default());
    let c = |img: &[u8]| pixel(img, W / 2, H / 2);
    assert!((c(&before) - c(&after)).abs().max_element() > 0.01);
    assert!((c(&after) - Vec3::splat(0.5)).abs().max_element() < 0.01);
    assert_eq!(
        r.counters(),
        UploadCounters {
            rebuilds: 1,
            position_updates: 1
        }
    );
    // A different vertex count is a topology change and must go through set_mesh.
    let err = r.update_positions(&moved[..3]).unwrap_err();
    assert!(
        matches!(
            err,
            PreviewError::VertexCount {
                expected: 4,
                got: 3
            }
        ),
        "{err}"
    );
    assert!(r.set_mesh(&moved, &[[0, 1, 7]], &[1.0]).is_err());
    assert!(r.set_mesh(&moved, &[[0, 1, 2]], &[1.0, 2.0]).is_err());
}

#[test]
fn wireframe_draws_the_edges() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    r.set_environment(&Environment::uniform(Vec3::splat(0.1)));
    // The square's diagonal runs through the image centre.
    let (p, t) = square(0.0);
    let p: Vec<Vec3> = p.iter().map(|p| *p * 0.2).collect();
    r.set_mesh(&p, &t, &[0.0]).unwrap();
    let cam = Camera::default();
    let off = render(&ctx, &r, &cam, &PreviewSettings::default());
    let on = render(
        &ctx,
        &r,
        &cam,
        &PreviewSettings {
            wireframe: true,
            ..Default::default()
        },
    );
    let brighter = off
        .chunks(4)
        .zip(on.chunks(4))
        .filter(|(a, b)| b[1] as i32 - a[1] as i32 > 60)
        .count();
    // At least the diagonal's length in pixels lit up, but not the whole square.
    assert!(brighter >= H as usize / 2, "{brighter} wire pixels");
    assert!(brighter < (W * H / 4) as usize, "{brighter} wire pixels");
}

/// The background cache must follow the view: after looking elsewhere and back, and after
/// changing the exposure or the environment, the image equals a fresh renderer's.
#[test]
fn cached_background_follows_view_exposure_and_environment() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let fresh = |env: &Environment, cam: &Camera, s: &PreviewSettings| {
        let mut r = renderer(&ctx);
        r.set_environment(env);
        render(&ctx, &r, cam, s)
    };
    let env = gradient_env();
    let mut r = renderer(&ctx);
    r.set_environment(&env);
    let a = Camera {
        position: Vec3::new(1.0, 0.5, 3.0),
        ..Camera::default()
    };
    let b = Camera {
        position: Vec3::new(-3.0, 1.0, 0.5),
        ..Camera::default()
    };
    let plain = PreviewSettings::default();
    let bright = PreviewSettings {
        exposure: 1.0,
        ..plain
    };
    let first = render(&ctx, &r, &a, &plain);
    let looked_away = render(&ctx, &r, &b, &plain);
    assert_ne!(
        first, looked_away,
        "turning the camera must change the background"
    );
    assert_eq!(looked_away, fresh(&env, &b, &plain));
    assert_eq!(render(&ctx, &r, &a, &plain), first);
    assert_eq!(render(&ctx, &r, &a, &bright), fresh(&env, &a, &bright));
    let other = Environment::uniform(Vec3::new(0.2, 0.4, 0.6));
    r.set_environment(&other);
    assert_eq!(render(&ctx, &r, &a, &plain), fresh(&other, &a, &plain));

    // A target that cannot be copied into gets the cache by a blit, to the same bytes.
    r.set_environment(&env);
    let tex = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("no copy_dst"),
        size: wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = tex.create_view(&Default::default());
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    r.render(&mut enc, &view, (W, H), &b, &plain).unwrap();
    ctx.queue.submit([enc.finish()]);
    assert_eq!(
        read_rgba8(&ctx.device, &ctx.queue, &tex).unwrap(),
        looked_away
    );
}

/// Per-vertex shading (what `Shading::Auto` picks for a simulated bubble) must look like
/// per-pixel shading on a dense mesh: the same colours to within a few 8-bit levels.
#[test]
fn per_vertex_shading_matches_per_pixel_on_a_dense_bubble() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    r.set_environment(&gradient_env());
    r.set_film(&FilmLut::build(1.33, 1.0).unwrap());
    let s = bubble_sim::shapes::icosphere(5);
    let p: Vec<Vec3> = s.positions.iter().map(|p| p.as_vec3()).collect();
    let h: Vec<f32> = p.iter().map(|q| 500.0 - 200.0 * q.y).collect();
    r.set_mesh(&p, &s.triangles, &h).unwrap();
    assert!(
        r.shades_per_vertex(),
        "a 10k-vertex bubble is shaded per vertex"
    );
    let cam = Camera {
        position: Vec3::new(0.0, 0.3, 3.0),
        ..Camera::default()
    };
    let settings = PreviewSettings::default();
    let per_vertex = render(&ctx, &r, &cam, &settings);
    r.set_shading(Shading::PerPixel);
    assert!(!r.shades_per_vertex());
    let per_pixel = render(&ctx, &r, &cam, &settings);
    let diffs: Vec<u8> = per_vertex
        .iter()
        .zip(&per_pixel)
        .map(|(a, b)| a.abs_diff(*b))
        .collect();
    let mean = diffs.iter().map(|&d| d as f64).sum::<f64>() / diffs.len() as f64;
    let changed = diffs.iter().filter(|&&d| d > 0).count();
    assert!(changed > 0, "the bubble must be in view");
    assert!(mean < 1.0, "mean difference {mean}/255 between shadings");
    let big = diffs.iter().filter(|&&d| d > 8).count();
    assert!(
        (big as f64) < 0.01 * diffs.len() as f64,
        "{big} of {} channels differ by more than 8/255",
        diffs.len()
    );
}

/// A camera-facing square of half-size `half` at depth `z`, centred on the view axis.
fn square_at(z: f32, half: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (p, t) = square(z);
    let p = p
        .into_iter()
        .map(|v| Vec3::new(v.x / 10.0 * half, v.y / 10.0 * half, z))
        .collect();
    (p, t)
}

fn close(got: Vec3, want: Vec3, tol: f32, what: &str) {
    assert!(
        (got - want).abs().max_element() < tol,
        "{what}: got {got}, expected {want}"
    );
}

/// Where the ray through pixel (x, y) of `cam` meets the plane z = `z`.
fn hit_z(cam: &Camera, x: u32, y: u32, z: f32) -> Vec3 {
    let d = pixel_dir(cam, x, y);
    cam.position + d * ((z - cam.position.z) / d.z)
}

#[test]
fn props_and_ground_are_albedo_times_a_uniform_sky_and_hide_the_film_behind_them() {
    let Some((ctx, mut r)) = preview() else {
        return;
    };
    let sky = 0.5;
    r.set_environment(&Environment::uniform(Vec3::splat(sky)));
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    r.set_film(&lut);
    let prop_albedo = Vec3::new(0.8, 0.4, 0.1);
    let ground_albedo = Vec3::new(0.2, 0.6, 0.9);
    let (qp, qt) = square_at(0.0, 0.5);
    let prop = crate::tracer::PropMesh {
        positions: qp,
        triangles: qt,
        material: crate::tracer::Material::Diffuse {
            albedo: prop_albedo,
        },
    };
    let ground = crate::tracer::GroundPlane {
        height: -1.0,
        material: crate::tracer::Material::Diffuse {
            albedo: ground_albedo,
        },
    };
    r.set_props(std::slice::from_ref(&prop), Some(ground))
        .unwrap();
    let cam = Camera::default();
    let img = render(&ctx, &r, &cam, &PreviewSettings::default());
    let (cx, cy) = (W / 2, H / 2);
    // A Lambertian surface under a uniform sky L has radiance albedo × L (what the path
    // tracer converges to).
    close(pixel(&img, cx, cy), prop_albedo * sky, 0.01, "prop");
    let mut ground_px = 0;
    for y in (1..H).step_by(3) {
        for x in (1..W).step_by(5) {
            let d = pixel_dir(&cam, x, y);
            let q = hit_z(&cam, x, y, 0.0);
            if d.y.abs() < 0.03 || (q.x.abs() < 0.56 && q.y.abs() < 0.56) {
                continue; // the horizon's and the prop's edges
            }
            let want = if d.y < 0.0 {
                ground_px += 1;
                ground_albedo * sky
            } else {
                Vec3::splat(sky)
            };
            close(pixel(&img, x, y), want, 0.01, &format!("pixel {x},{y}"));
        }
    }
    assert!(ground_px > 50, "only {ground_px} ground pixels checked");

    // A film behind the prop: hidden by it, seen over the sky beside it.
    let d_nm = 450.0;
    let (fp, ft) = square_at(-0.5, 2.0);
    r.set_mesh(&fp, &ft, &[d_nm]).unwrap();
    let img2 = render(&ctx, &r, &cam, &PreviewSettings::default());
    close(
        pixel(&img2, cx, cy),
        prop_albedo * sky,
        0.01,
        "prop over film",
    );
    let film_over = |x: u32, y: u32, behind: Vec3| {
        let cos = pixel_dir(&cam, x, y).dot(Vec3::Z).abs() as f64;
        let f = lut.lookup(cos, d_nm as f64);
        let f = crate::film::FilmRgb {
            r: crate::colour::spaces::apply(crate::colour::ap1_to_rec709(), f.r),
            t: f.t,
        };
        let w = crate::colour::AP1_LUMINANCE;
        let yt = (w[0] * f.t[0] + w[1] * f.t[1] + w[2] * f.t[2]) as f32;
        Vec3::new(f.r[0] as f32, f.r[1] as f32, f.r[2] as f32) * sky + behind * yt
    };
    // Above the prop, below the film's top edge, in the sky.
    let (sx, sy) = (
        cx,
        (0..cy)
            .rev()
            .find(|&y| hit_z(&cam, cx, y, 0.0).y > 0.6)
            .unwrap(),
    );
    assert!(hit_z(&cam, sx, sy, -0.5).y < 1.9);
    let want = film_over(sx, sy, Vec3::splat(sky));
    assert!((want - Vec3::splat(sky)).abs().max_element() > 0.02);
    close(pixel(&img2, sx, sy), want, 0.015, "film over sky");

    // Moved in front of the prop: the film blends over it.
    let front: Vec<Vec3> = fp.iter().map(|p| Vec3::new(p.x, p.y, 0.5)).collect();
    r.update_positions(&front).unwrap();
    let img3 = render(&ctx, &r, &cam, &PreviewSettings::default());
    close(
        pixel(&img3, cx, cy),
        film_over(cx, cy, prop_albedo * sky),
        0.015,
        "film over prop",
    );
}

#[test]
fn opaque_surfaces_are_lit_by_their_own_hemisphere() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    // Upper half of the sphere of directions one colour, lower half another.
    let (w, h) = (8, 8);
    let (top, bottom) = (Vec3::new(0.6, 0.5, 0.4), Vec3::new(0.1, 0.2, 0.05));
    let texels = (0..w * h)
        .map(|k| if k / w < h / 2 { top } else { bottom })
        .collect();
    let env = Environment::from_equirect(w, h, texels)
        .unwrap()
        .with_rotation_deg(70.0)
        .with_intensity(0.8);
    let (up, down) = hemisphere_means(&env);
    close(up, top * 0.8, 1e-5, "upper mean");
    close(down, bottom * 0.8, 1e-5, "lower mean");
    let uniform = hemisphere_means(&Environment::uniform(Vec3::new(0.3, 0.2, 0.1)));
    close(uniform.0, Vec3::new(0.3, 0.2, 0.1), 1e-6, "1×1 image");

    // A ground seen from above is lit by the sky half, not by the half below it.
    let mut r = renderer(&ctx);
    r.set_environment(&env);
    let albedo = Vec3::new(0.9, 0.5, 0.7);
    r.set_props(
        &[],
        Some(crate::tracer::GroundPlane {
            height: -1.0,
            material: crate::tracer::Material::Diffuse { albedo },
        }),
    )
    .unwrap();
    let cam = Camera {
        position: Vec3::new(0.0, 3.0, 0.5),
        target: Vec3::new(0.0, -1.0, 0.0),
        ..Camera::default()
    };
    let img = render(&ctx, &r, &cam, &PreviewSettings::default());
    close(
        pixel(&img, W / 2, H / 2),
        albedo * top * 0.8,
        0.01,
        "ground",
    );
}

#[test]
fn bad_props_are_errors_naming_the_prop() {
    let Some((_ctx, mut r)) = preview() else {
        return;
    };
    let (p, t) = square_at(0.0, 1.0);
    let good = crate::tracer::PropMesh {
        positions: p.clone(),
        triangles: t.clone(),
        material: Default::default(),
    };
    let bad_index = crate::tracer::PropMesh {
        triangles: vec![[0, 1, 9]],
        ..good.clone()
    };
    let e = r.set_props(&[good.clone(), bad_index], None).unwrap_err();
    assert!(
        e.to_string().contains("prop 1") && e.to_string().contains("vertex 9"),
        "{e}"
    );
    let mut nan = good.clone();
    nan.positions[2].x = f32::NAN;
    let e = r.set_props(&[nan], None).unwrap_err();
    assert!(
        e.to_string().contains("prop 0: vertex 2 is not finite"),
        "{e}"
    );
    assert!(r.set_props(&[good], None).is_ok());
}
