//! Image output: EXR round trip at half precision, PNG transfer curve against values
//! computed from the IEC 61966-2-1 formula, and atomic writes.

use bubble_render::image_out::{
    linear_to_srgb, save_exr, save_image, save_png, tonemap_to_srgb8, HdrImage, ImageOutError,
    Tonemap,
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
