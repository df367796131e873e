//! Writing rendered images: linear half-float EXR for the raw radiance, tonemapped 8-bit
//! sRGB PNG for viewing. Every writer goes through a temporary file in the target folder
//! and a rename, so a failed or interrupted write never leaves a partial image behind.

mod atomic;
mod tonemap;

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

/// A rendered image: linear RGB radiance plus alpha (coverage, 1 = opaque), row-major from
/// the top row.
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

/// Linear RGBA, half float, ZIP compressed (lossless), readable by any EXR viewer.
pub fn save_exr(path: impl AsRef<Path>, img: &HdrImage) -> Result<(), ImageOutError> {
    use exr::prelude::*;
    let path = path.as_ref();
    img.check(path)?;
    atomic::write_atomic(path, |tmp| {
        let half = |v: f32| f16::from_f32(v.clamp(-HALF_MAX, HALF_MAX));
        let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let p = img.pixels[y * img.width + x];
            (half(p[0]), half(p[1]), half(p[2]), half(p[3]))
        });
        Image::from_encoded_channels((img.width, img.height), Encoding::SMALL_LOSSLESS, channels)
            .write()
            .to_file(tmp)
            .map_err(|e| e.to_string())
    })
}

/// Tonemapped 8-bit sRGB RGB (alpha dropped): `exposure_ev` stops of gain, then `tonemap`,
/// then the sRGB transfer curve.
pub fn save_png(
    path: impl AsRef<Path>,
    img: &HdrImage,
    exposure_ev: f32,
    tonemap: Tonemap,
) -> Result<(), ImageOutError> {
    let path = path.as_ref();
    img.check(path)?;
    let bytes = tonemap_to_srgb8(img, exposure_ev, tonemap);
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

/// Linear RGB Radiance RGBE (.hdr), for tools that do not read EXR.
pub fn save_hdr(path: impl AsRef<Path>, img: &HdrImage) -> Result<(), ImageOutError> {
    let path = path.as_ref();
    img.check(path)?;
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
