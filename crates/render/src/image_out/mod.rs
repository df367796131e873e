//! Writing rendered images: linear half-float EXR for the raw radiance, view-transformed
//! 8-bit sRGB PNG for viewing. An [`HdrImage`] from the tracer is in the working space
//! (ACEScg / AP1 linear); every writer converts it once ([`output`]). Every writer goes through a temporary file in the target folder
//! and a rename, so a failed or interrupted write never leaves a partial image behind.

mod atomic;
pub mod output;
mod tonemap;

pub use output::{to_output, view_to_srgb8, OutputSpace, View};
pub use tonemap::{linear_to_srgb, tonemap_to_srgb8, Tonemap};

use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ImageOutError {
    #[error("cannot write '{}': unsupported extension '{ext}' (use .exr, .png or .hdr)", path.display())]
    UnknownFormat { path: PathBuf, ext: String },
    #[error("cannot write '{}': {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write '{}': {reason}", path.display())]
    Encode { path: PathBuf, reason: String },
    #[error("cannot write '{}': image is {width}×{height} but has {pixels} pixels", path.display())]
    BadImage {
        path: PathBuf,
        width: usize,
        height: usize,
        pixels: usize,
    },
}

/// A rendered image: linear RGB radiance in the working space (ACEScg / AP1) plus alpha
/// (coverage, 1 = opaque), row-major from the top row.
#[derive(Debug, Clone, PartialEq)]
pub struct HdrImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[f32; 4]>,
}

impl HdrImage {
    /// A black, opaque image.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0.0, 0.0, 0.0, 1.0]; width * height],
        }
    }

    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> [f32; 4]) -> Self {
        let pixels = (0..width * height)
            .map(|k| f(k % width, k / width))
            .collect();
        Self {
            width,
            height,
            pixels,
        }
    }

    pub fn pixel(&self, x: usize, y: usize) -> [f32; 4] {
        self.pixels[y * self.width + x]
    }

    fn check(&self, path: &Path) -> Result<(), ImageOutError> {
        if self.width == 0 || self.height == 0 || self.pixels.len() != self.width * self.height {
            return Err(ImageOutError::BadImage {
                path: path.to_owned(),
                width: self.width,
                height: self.height,
                pixels: self.pixels.len(),
            });
        }
        Ok(())
    }
}

/// Largest finite half-float: brighter values are clamped rather than written as infinity.
const HALF_MAX: f32 = 65504.0;

/// Linear Rec.709 RGBA ([`save_exr_in`] with the default space).
pub fn save_exr(path: impl AsRef<Path>, img: &HdrImage) -> Result<(), ImageOutError> {
    save_exr_in(path, img, OutputSpace::Rec709)
}

/// Linear RGBA in `space` (gamut-mapped, see [`output`]), half float, ZIP compressed
/// (lossless), with the `chromaticities` attribute naming the primaries and white so that
/// Blender, Nuke and OCIO read the colours right.
pub fn save_exr_in(
    path: impl AsRef<Path>,
    img: &HdrImage,
    space: OutputSpace,
) -> Result<(), ImageOutError> {
    use exr::prelude::*;
    let path = path.as_ref();
    img.check(path)?;
    let out = to_output(img, space);
    let c = space.chromaticities();
    let xy = |p: [f64; 2]| Vec2(p[0] as f32, p[1] as f32);
    atomic::write_atomic(path, |tmp| {
        let half = |v: f32| f16::from_f32(v.clamp(-HALF_MAX, HALF_MAX));
        let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let p = out.pixels[y * out.width + x];
            (half(p[0]), half(p[1]), half(p[2]), half(p[3]))
        });
        let mut image = Image::from_encoded_channels(
            (img.width, img.height),
            Encoding::SMALL_LOSSLESS,
            channels,
        );
        image.attributes.chromaticities = Some(exr::meta::attribute::Chromaticities {
            red: xy(c.red),
            green: xy(c.green),
            blue: xy(c.blue),
            white: xy(c.white),
        });
        image.write().to_file(tmp).map_err(|e| e.to_string())
    })
}

/// 8-bit sRGB RGB through the standard view ([`save_png_view`]).
pub fn save_png(
    path: impl AsRef<Path>,
    img: &HdrImage,
    exposure_ev: f32,
    tonemap: Tonemap,
) -> Result<(), ImageOutError> {
    save_png_view(path, img, exposure_ev, View::Standard, tonemap)
}

/// View-transformed 8-bit sRGB RGB (alpha dropped): `exposure_ev` stops of gain, then
/// `view` (the standard view applies `tonemap`), then the sRGB transfer curve.
pub fn save_png_view(
    path: impl AsRef<Path>,
    img: &HdrImage,
    exposure_ev: f32,
    view: View,
    tonemap: Tonemap,
) -> Result<(), ImageOutError> {
    let path = path.as_ref();
    img.check(path)?;
    let bytes = view_to_srgb8(img, exposure_ev, view, tonemap);
    atomic::write_atomic(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            &bytes,
            img.width as u32,
            img.height as u32,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| e.to_string())
    })
}

/// Linear Rec.709 Radiance RGBE (.hdr, gamut-mapped), for tools that do not read EXR.
pub fn save_hdr(path: impl AsRef<Path>, img: &HdrImage) -> Result<(), ImageOutError> {
    let path = path.as_ref();
    img.check(path)?;
    let img = &to_output(img, OutputSpace::Rec709);
    let rgb: Vec<image::Rgb<f32>> = img
        .pixels
        .iter()
        .map(|p| image::Rgb([p[0].max(0.0), p[1].max(0.0), p[2].max(0.0)]))
        .collect();
    atomic::write_atomic(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| e.to_string())?;
        image::codecs::hdr::HdrEncoder::new(std::io::BufWriter::new(file))
            .encode(&rgb, img.width, img.height)
            .map_err(|e| e.to_string())
    })
}

/// Writes by extension: `.exr` and `.hdr` linear (exposure and tonemap ignored), `.png`
/// tonemapped.
pub fn save_image(
    path: impl AsRef<Path>,
    img: &HdrImage,
    exposure_ev: f32,
    tonemap: Tonemap,
) -> Result<(), ImageOutError> {
    let path = path.as_ref();
    let ext = bubble_sim::io::extension_lower(path);
    match ext.as_str() {
        "exr" => save_exr(path, img),
        "png" => save_png(path, img, exposure_ev, tonemap),
        "hdr" => save_hdr(path, img),
        _ => Err(ImageOutError::UnknownFormat {
            path: path.to_owned(),
            ext,
        }),
    }
}
