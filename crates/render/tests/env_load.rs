//! Loading environment files and parsing `--env` specs, including every error path.

use bubble_render::colour::spaces::rec709_to_ap1_vec3;
use bubble_render::env::{EnvError, EnvSource, EnvSpec, Environment};
use glam::Vec3;
use std::path::Path;

const HDRI: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/hdri");

#[test]
fn shipped_hdris_load_as_512_by_256_linear_float() {
    for name in ["studio.exr", "city.exr"] {
        let env = Environment::load_equirect(Path::new(HDRI).join(name)).unwrap();
        assert_eq!((env.width(), env.height()), (512, 256), "{name}");
        let t = env.texels();
        assert!(t.iter().all(|c| c.is_finite() && c.min_element() >= 0.0));
        let max = t.iter().map(|c| c.max_element()).fold(0.0, f32::max);
        // HDR: some texels brighter than display white, which an 8-bit file could not hold.
        assert!(max > 1.0, "{name}: max {max}");
    }
}

#[test]
fn exr_texels_match_an_independent_decoder() {
    // The image crate has its own EXR decoder: the two must agree texel for texel.
    let path = Path::new(HDRI).join("studio.exr");
    let env = Environment::load_equirect(&path).unwrap();
    let other = image::open(&path).unwrap().to_rgb32f();
    for (k, p) in other.pixels().enumerate().step_by(97) {
        let a = env.texels()[k];
        // The file is linear Rec.709; the environment holds the working space (AP1).
        let b = rec709_to_ap1_vec3(Vec3::from_array(p.0).max(Vec3::ZERO));
        assert!(
            (a - b).abs().max_element() <= 1e-6 * b.max_element().max(1.0),
            "texel {k}"
        );
    }
}

#[test]
fn hdr_and_png_equirects_load_png_as_srgb() {
    let tmp = tempfile::tempdir().unwrap();
    let hdr = tmp.path().join("e.hdr");
    let img = image::Rgb32FImage::from_fn(8, 4, |x, y| image::Rgb([x as f32, y as f32 * 0.5, 4.0]));
    img.save(&hdr).unwrap();
    let env = Environment::load_equirect(&hdr).unwrap();
    assert_eq!((env.width(), env.height()), (8, 4));
    // RGBE keeps 8 bits of mantissa per pixel.
    let t = env.texels()[3 * 8 + 5];
    assert!(
        (t - rec709_to_ap1_vec3(Vec3::new(5.0, 1.5, 4.0)))
            .abs()
            .max_element()
            < 0.04,
        "{t}"
    );

    let png = tmp.path().join("e.png");
    image::RgbImage::from_pixel(4, 2, image::Rgb([188, 255, 0]))
        .save(&png)
        .unwrap();
    let env = Environment::load_equirect(&png).unwrap();
    let t = env.texels()[0];
    let want = rec709_to_ap1_vec3(Vec3::new(0.5029, 1.0, 0.0));
    assert!((t - want).abs().max_element() < 1e-3, "{t}");
}

#[test]
fn bad_files_give_one_line_errors_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let check = |e: EnvError, file: &Path, what: &str| {
        let msg = e.to_string();
        assert!(!msg.contains('\n'), "multi-line: {msg}");
        assert!(
            msg.contains(&*file.to_string_lossy()),
            "no file name: {msg}"
        );
        assert!(msg.contains(what), "expected '{what}' in: {msg}");
    };

    let missing = tmp.path().join("missing.exr");
    check(
        Environment::load_equirect(&missing).unwrap_err(),
        &missing,
        "not found",
    );

    let txt = tmp.path().join("env.txt");
    std::fs::write(&txt, "hello").unwrap();
    check(
        Environment::load_equirect(&txt).unwrap_err(),
        &txt,
        "unsupported extension",
    );

    let garbage = tmp.path().join("garbage.exr");
    std::fs::write(&garbage, b"not an exr at all").unwrap();
    check(
        Environment::load_equirect(&garbage).unwrap_err(),
        &garbage,
        "cannot read",
    );

    let nan = tmp.path().join("nan.exr");
    exr::prelude::write_rgb_file(&nan, 4, 2, |x, y| {
        let v = if (x, y) == (2, 1) { f32::NAN } else { 1.0 };
        (v, 1.0f32, 1.0f32)
    })
    .unwrap();
    check(
        Environment::load_equirect(&nan).unwrap_err(),
        &nan,
        "pixel (2, 1)",
    );

    let grey = tmp.path().join("grey.exr");
    {
        use exr::prelude::*;
        let channels = SpecificChannels::build()
            .with_channel("Y")
            .with_pixel_fn(|_| (0.5f32,));
        Image::from_channels((4, 2), channels)
            .write()
            .to_file(&grey)
            .unwrap();
    }
    check(
        Environment::load_equirect(&grey).unwrap_err(),
        &grey,
        "found [Y]",
    );
}

#[test]
fn specs_parse_and_reject_nonsense() {
    assert_eq!(
        EnvSpec::parse("uniform:1,0.5,0").unwrap().source,
        EnvSource::Uniform(Vec3::new(1.0, 0.5, 0.0))
    );
    match EnvSpec::parse("sky:10,-45").unwrap().source {
        EnvSource::Sky(p) => assert_eq!((p.sun_elevation_deg, p.sun_azimuth_deg), (10.0, -45.0)),
        s => panic!("{s:?}"),
    }
    assert!(matches!(
        EnvSpec::parse("sky").unwrap().source,
        EnvSource::Sky(_)
    ));
    assert_eq!(
        EnvSpec::parse("skybox:some/dir").unwrap().source,
        EnvSource::Skybox("some/dir".into())
    );
    assert_eq!(
        EnvSpec::parse("assets/hdri/city.exr").unwrap().source,
        EnvSource::Equirect("assets/hdri/city.exr".into())
    );
    for bad in [
        "",
        "uniform:1,2",
        "uniform:a,b,c",
        "uniform:-1,0,0",
        "sky:95,0",
        "sky:1",
        "skybox:",
    ] {
        let e = EnvSpec::parse(bad).unwrap_err();
        assert!(e.to_string().contains(&format!("'{bad}'")), "{e}");
    }
    let spec = EnvSpec::parse(&format!("{HDRI}/city.exr"))
        .unwrap()
        .with_rotation_deg(45.0)
        .with_intensity(2.0);
    let env = Environment::from_spec(&spec).unwrap();
    assert_eq!((env.rotation_deg(), env.intensity()), (45.0, 2.0));
}
