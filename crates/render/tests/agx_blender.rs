//! `--view agx` against Blender's own AgX: tests/data/agx_blender.csv holds linear Rec.709
//! inputs and the 8-bit sRGB that Blender 5.3 saved for them with view transform 'AgX'
//! (scripts/agx_reference.py, run with bpy; not part of the test command). The inputs cover
//! greys, saturated hues from -6 to +10 stops, colours outside Rec.709 (negative channels,
//! as thin-film colours have), light past the view's +15 stops and random colours.

use bubble_render::colour::spaces::rec709_to_ap1_vec3;
use bubble_render::image_out::{view_to_srgb8, HdrImage, Tonemap, View};
use glam::Vec3;

const CSV: &str = include_str!("data/agx_blender.csv");

/// What bubble's AgX achieves (measured; see the eprintln below). Blender's 8-bit output
/// is rounded from floats, so 1/255 is the floor; the mean is over all channels' worst.
const WORST: i32 = 1;
const MEAN: f64 = 0.015;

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
    assert!(rows.len() > 600);
    let img = HdrImage::from_fn(rows.len(), 1, |x, _| {
        let r = rows[x];
        let c = rec709_to_ap1_vec3(Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32));
        [c.x, c.y, c.z, 1.0]
    });
    let ours = view_to_srgb8(&img, 0.0, View::Agx, Tonemap::Clamp);
    let (mut worst, mut worst_grey, mut worst_wide, mut sum) = (0i32, 0i32, 0i32, 0i64);
    let (mut n_wide, mut exact) = (0usize, 0usize);
    for (k, r) in rows.iter().enumerate() {
        let e = (0..3)
            .map(|c| (ours[3 * k + c] as i32 - r[3 + c] as i32).abs())
            .max()
            .unwrap();
        if r[0] == r[1] && r[1] == r[2] {
            worst_grey = worst_grey.max(e);
        }
        if r[..3].iter().any(|v| *v < 0.0) {
            worst_wide = worst_wide.max(e);
            n_wide += 1;
        }
        if e > WORST {
            eprintln!("{:?}: ours {:?}", r, &ours[3 * k..3 * k + 3]);
        }
        worst = worst.max(e);
        sum += e as i64;
        exact += (e == 0) as usize;
    }
    let mean = sum as f64 / rows.len() as f64;
    eprintln!(
        "AgX vs Blender over {} colours: grey worst {worst_grey}/255, outside Rec.709 ({n_wide}) \
         worst {worst_wide}/255, all worst {worst}/255, mean {mean:.4}/255, {exact} exact",
        rows.len()
    );
    assert!(n_wide > 100, "the CSV covers colours outside Rec.709");
    assert!(worst_grey <= 1, "grey: {worst_grey}");
    assert!(worst <= WORST, "worst {worst}");
    assert!(mean <= MEAN, "mean {mean}");
}
