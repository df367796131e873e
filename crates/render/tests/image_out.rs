//! Image output: EXR round trip at half precision, PNG transfer curve against values
//! computed from the IEC 61966-2-1 formula, and atomic writes.

use bubble_render::image_out::{
    linear_to_srgb, save_exr, save_exr_in, save_image, save_png, to_output, tonemap_to_srgb8,
    view_to_srgb8, HdrImage, ImageOutError, OutputSpace, Tonemap, View,
};

fn ramp(w: usize, h: usize) -> HdrImage {
    HdrImage::from_fn(w, h, |x, y| {
        let t = (x + w * y) as f32;
        [
            1e-3 * (1.0 + t).powf(1.7),
            0.5 + 0.01 * t,
            (t * 0.37).sin().abs() * 40.0,
            ((x % 3) as f32) / 2.0,
        ]
    })
}

fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn exr_round_trips_within_half_precision() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("out.exr");
    let img = ramp(37, 23);
    save_exr(&path, &img).unwrap();
    // The file holds the working-space image converted to Rec.709.
    let img = to_output(&img, OutputSpace::Rec709);

    // Read back with the image crate's decoder: an independent reader of the file.
    let back = image::open(&path).unwrap().to_rgba32f();
    assert_eq!((back.width(), back.height()), (37, 23));
    for (k, p) in back.pixels().enumerate() {
        for c in 0..4 {
            let (a, b) = (img.pixels[k][c], p.0[c]);
            // Half float: 11 significant bits, relative error ≤ 2^-11.
            assert!(
                (a - b).abs() <= a.abs() * 4.9e-4 + 1e-7,
                "pixel {k} channel {c}: {a} vs {b}"
            );
        }
    }
    // Half float is really what is stored (2 bytes per channel), not f32.
    let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
    let chans = &meta.headers[0].channels.list;
    assert_eq!(chans.len(), 4);
    assert!(chans
        .iter()
        .all(|c| c.sample_type == exr::meta::attribute::SampleType::F16));
}

#[test]
fn exr_clamps_values_beyond_half_range() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("bright.exr");
    let img = HdrImage::from_fn(2, 1, |x, _| [1e6 * x as f32, 1.0, 1.0, 1.0]);
    save_exr(&path, &img).unwrap();
    let back = image::open(&path).unwrap().to_rgba32f();
    assert_eq!(back.get_pixel(1, 0).0[0], 65504.0);
}

#[test]
fn srgb_transfer_matches_known_values() {
    // (linear, 8-bit code) from 255 · (1.055 · L^(1/2.4) − 0.055), or 255 · 12.92 · L.
    let cases = [
        (0.0, 0u8),
        (0.001, 3),
        (0.0031308, 10),
        (0.18, 118),
        (0.2, 124),
        (0.5, 188),
        (1.0, 255),
        (2.0, 255),
    ];
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("ramp.png");
    let img = HdrImage::from_fn(cases.len(), 1, |x, _| {
        let v = cases[x].0;
        [v, v, v, 1.0]
    });
    save_png(&path, &img, 0.0, Tonemap::Clamp).unwrap();
    let png = image::open(&path).unwrap();
    assert_eq!(png.color(), image::ColorType::Rgb8);
    let png = png.to_rgb8();
    for (x, (lin, code)) in cases.iter().enumerate() {
        assert_eq!(png.get_pixel(x as u32, 0).0, [*code; 3], "linear {lin}");
    }
    assert!((linear_to_srgb(0.5) - 0.735_357).abs() < 1e-5);
}

#[test]
fn exposure_and_tonemaps_behave() {
    let img = HdrImage::from_fn(1, 1, |_, _| [0.25, 0.25, 0.25, 1.0]);
    // +1 EV doubles radiance: 0.25 → 0.5 → 188.
    assert_eq!(tonemap_to_srgb8(&img, 1.0, Tonemap::Clamp), vec![188; 3]);
    // Reinhard maps 1 to 1/2.
    assert_eq!(tonemap_to_srgb8(&img, 2.0, Tonemap::Reinhard), vec![188; 3]);
    // ACES (Hill's fit) keeps grey grey, is monotonic and rolls off instead of clipping.
    let mut prev = 0u8;
    for ev in -8..=8 {
        let v = tonemap_to_srgb8(&img, ev as f32, Tonemap::Aces);
        assert!(
            v[0] == v[1] && v[1] == v[2] && (v[0] as i32 - v[2] as i32).abs() <= 1,
            "{v:?}"
        );
        assert!(v[0] >= prev, "ACES not monotonic at {ev} EV");
        prev = v[0];
    }
    let at = |ev: f32| tonemap_to_srgb8(&img, ev, Tonemap::Aces)[0];
    assert!(
        at(2.0) < 255 && at(2.0) > 200,
        "ACES at linear 1.0 gives {}",
        at(2.0)
    );
    assert_eq!(at(10.0), 255);
    // Bad radiance must not poison the output.
    let bad = HdrImage::from_fn(1, 1, |_, _| [f32::NAN, -1.0, 0.0, 1.0]);
    assert_eq!(tonemap_to_srgb8(&bad, 0.0, Tonemap::Aces), [0, 0, 0]);
    let inf = HdrImage::from_fn(1, 1, |_, _| [f32::INFINITY, 0.0, 0.0, 1.0]);
    assert_eq!(tonemap_to_srgb8(&inf, 0.0, Tonemap::Clamp), [255, 0, 0]);
    assert_eq!("reinhard".parse::<Tonemap>().unwrap(), Tonemap::Reinhard);
    assert!("filmic".parse::<Tonemap>().is_err());
}

#[test]
fn writes_are_atomic_and_leave_no_temporary_files() {
    let tmp = tempfile::tempdir().unwrap();
    let img = ramp(8, 4);
    for name in ["a.exr", "b.png", "c.hdr"] {
        save_image(tmp.path().join(name), &img, 0.0, Tonemap::Aces).unwrap();
    }
    assert_eq!(files_in(tmp.path()), ["a.exr", "b.png", "c.hdr"]);

    // A failure after the temporary file was written (the target is a folder, so the rename
    // fails) must clean up and leave the folder untouched.
    let blocker = tmp.path().join("d.png");
    std::fs::create_dir(&blocker).unwrap();
    std::fs::write(blocker.join("keep"), "x").unwrap();
    let e = save_png(&blocker, &img, 0.0, Tonemap::Aces).unwrap_err();
    assert!(matches!(e, ImageOutError::Io { .. }), "{e}");
    assert!(e.to_string().contains("d.png"), "{e}");
    assert_eq!(files_in(tmp.path()), ["a.exr", "b.png", "c.hdr", "d.png"]);
    assert_eq!(files_in(&blocker), ["keep"]);

    // Overwriting replaces the old file completely.
    let small = HdrImage::new(2, 2);
    save_image(tmp.path().join("b.png"), &small, 0.0, Tonemap::Clamp).unwrap();
    assert_eq!(image::open(tmp.path().join("b.png")).unwrap().width(), 2);
    assert_eq!(files_in(tmp.path()).len(), 4);
}

#[test]
fn bad_requests_are_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let img = ramp(4, 4);
    let e = save_image(tmp.path().join("x.tiff"), &img, 0.0, Tonemap::Aces).unwrap_err();
    assert!(
        e.to_string().contains("x.tiff") && e.to_string().contains("'tiff'"),
        "{e}"
    );
    let e = save_exr(tmp.path().join("no/such/dir/x.exr"), &img).unwrap_err();
    assert!(e.to_string().contains("does not exist"), "{e}");
    let broken = HdrImage {
        width: 3,
        height: 3,
        pixels: vec![[0.0; 4]; 4],
    };
    let e = save_png(tmp.path().join("x.png"), &broken, 0.0, Tonemap::Aces).unwrap_err();
    assert!(
        e.to_string().contains("3×3") && !e.to_string().contains('\n'),
        "{e}"
    );
    assert!(files_in(tmp.path()).is_empty());
}

fn read_chromaticities(path: &std::path::Path) -> [f32; 8] {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let c = meta.headers[0]
        .shared_attributes
        .chromaticities
        .expect("the EXR names its primaries");
    [
        c.red.0, c.red.1, c.green.0, c.green.1, c.blue.0, c.blue.1, c.white.0, c.white.1,
    ]
}

#[test]
fn exr_chromaticities_name_rec709_or_ap1() {
    let tmp = tempfile::tempdir().unwrap();
    let img = ramp(5, 4);
    let (a, b) = (tmp.path().join("709.exr"), tmp.path().join("cg.exr"));
    save_exr(&a, &img).unwrap();
    save_exr_in(&b, &img, OutputSpace::Acescg).unwrap();
    // BT.709 primaries and D65; ACES S-2014-004 AP1 primaries and the ACES white.
    assert_eq!(
        read_chromaticities(&a),
        [0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290]
    );
    assert_eq!(
        read_chromaticities(&b),
        [0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767]
    );
    // ACEScg output is the working space itself.
    let back = image::open(&b).unwrap().to_rgba32f();
    for (k, p) in back.pixels().enumerate() {
        for c in 0..3 {
            let a = img.pixels[k][c];
            assert!((a - p.0[c]).abs() <= a.abs() * 4.9e-4 + 1e-7);
        }
    }
    assert_eq!(
        "acescg".parse::<OutputSpace>().unwrap(),
        OutputSpace::Acescg
    );
    assert_eq!("sRGB".parse::<OutputSpace>().unwrap(), OutputSpace::Rec709);
    assert!("p3".parse::<OutputSpace>().unwrap_err().contains("p3"));
}

/// Saturated AP1 colours (outside Rec.709), negative and non-finite values: no written
/// channel is negative or non-finite in either space, and in-gamut colours keep their
/// luminance.
#[test]
fn output_is_never_negative_or_non_finite() {
    let cases: [[f32; 3]; 7] = [
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 5.0],
        [0.02, 0.9, 0.9],
        [-0.5, 0.2, 0.2],
        [f32::NAN, 1.0, 1.0],
        [f32::INFINITY, 0.0, 0.0],
    ];
    let img = HdrImage::from_fn(cases.len(), 1, |x, _| {
        let c = cases[x];
        [c[0], c[1], c[2], 1.0]
    });
    for space in OutputSpace::ALL {
        let out = to_output(&img, space);
        for p in &out.pixels {
            assert!(
                p.iter().all(|v| v.is_finite() && *v >= 0.0),
                "{space}: {p:?}"
            );
        }
    }
    // Pure AP1 green is outside Rec.709 (a negative red and blue there) and comes out
    // desaturated at the luminance it had.
    let g = to_output(&img, OutputSpace::Rec709).pixels[0];
    let y709 = 0.2126 * g[0] + 0.7152 * g[1] + 0.0722 * g[2];
    let m = bubble_render::colour::ap1_to_rec709();
    let want = 0.2126 * m[0][1] + 0.7152 * m[1][1] + 0.0722 * m[2][1];
    assert!(
        (y709 as f64 - want).abs() < 1e-5,
        "{g:?}: Y {y709} vs {want}"
    );
    assert!(g[0].min(g[2]) < 1e-6, "{g:?}");
}

#[test]
fn png_views_clip_or_roll_off() {
    let img = HdrImage::from_fn(2, 1, |x, _| {
        if x == 0 {
            [0.18, 0.18, 0.18, 1.0]
        } else {
            [40.0, 0.5, 0.5, 1.0]
        }
    });
    let std = view_to_srgb8(&img, 0.0, View::Standard, Tonemap::Clamp);
    let agx = view_to_srgb8(&img, 0.0, View::Agx, Tonemap::Clamp);
    // Middle grey stays grey in both.
    assert_eq!(std[0], std[1]);
    assert!(
        (agx[0] as i32 - agx[1] as i32).abs() <= 1 && (agx[1] as i32 - agx[2] as i32).abs() <= 1
    );
    // A hot red clips to a flat primary in the standard view; AgX moves it toward white.
    assert_eq!(std[3], 255);
    assert!(std[4] < 200, "{std:?}");
    assert!(agx[3..].iter().all(|v| *v > 180), "{agx:?} vs {std:?}");
    assert_eq!("AgX".parse::<View>().unwrap(), View::Agx);
    assert!("filmic".parse::<View>().is_err());
}
