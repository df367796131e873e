//! `--view agx` against Blender's own AgX: tests/data/agx_blender.csv holds linear Rec.709
//! inputs and the 8-bit sRGB that Blender 5.3 saved for them with view transform 'AgX'
//! (scripts/agx_reference.py, run with bpy; not part of the test command).

use bubble_render::colour::spaces::rec709_to_ap1_vec3;
use bubble_render::image_out::{view_to_srgb8, HdrImage, Tonemap, View};
use glam::Vec3;

const CSV: &str = include_str!("data/agx_blender.csv");

#[test]
fn agx_matches_blender() {
    let rows: Vec<[f64; 6]> = CSV
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3], v[4], v[5]]
        })
        .collect();
    assert!(rows.len() > 100);
    let img = HdrImage::from_fn(rows.len(), 1, |x, _| {
        let r = rows[x];
        let c = rec709_to_ap1_vec3(Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32));
        [c.x, c.y, c.z, 1.0]
    });
    let ours = view_to_srgb8(&img, 0.0, View::Agx, Tonemap::Clamp);
    let (mut worst, mut worst_grey, mut sum, mut within2) = (0i32, 0i32, 0i64, 0usize);
    for (k, r) in rows.iter().enumerate() {
        let grey = r[0] == r[1] && r[1] == r[2];
        let e = (0..3)
            .map(|c| (ours[3 * k + c] as i32 - r[3 + c] as i32).abs())
            .max()
            .unwrap();
        if grey {
            worst_grey = worst_grey.max(e);
        }
        worst = worst.max(e);
        sum += e as i64;
        within2 += (e <= 2) as usize;
    }
    let mean = sum as f64 / rows.len() as f64;
    eprintln!(
        "AgX vs Blender over {} colours: grey worst {worst_grey}/255, all worst {worst}/255, mean {mean:.2}/255, {within2} within 2/255",
        rows.len()
    );
    // The neutral axis is Blender's curve: within rounding.
    assert!(worst_grey <= 1, "grey: {worst_grey}");
    // Off the axis, the separable inset/outset approximates Blender's 3D formation LUT.
    assert!(worst <= WORST, "worst {worst}");
    assert!(mean <= MEAN, "mean {mean}");
}

/// What the approximation achieves (measured; see the eprintln above).
const WORST: i32 = 32;
const MEAN: f64 = 3.5;
