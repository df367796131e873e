//! Reading float or 8-bit images as linear RGB.

use super::{EnvError, Environment};
use glam::Vec3;
use std::path::Path;

/// A decoded image: width, height, linear RGB texels row-major from the top row.
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<Vec3>,
}

impl Environment {
    /// Loads an equirectangular environment map (.exr, .hdr; .png/.jpg are taken as sRGB).
    pub fn load_equirect(path: impl AsRef<Path>) -> Result<Self, EnvError> {
        let path = path.as_ref();
        let mut img = load_rgb(path)?;
        while img.width > MAX_EQUIRECT_WIDTH && img.height >= 2 {
            img = halve(&img);
            log::info!(
                "environment '{}' reduced to {}×{} to fit GPU buffers",
                path.display(),
                img.width,
                img.height
            );
        }
        if img.width != 2 * img.height {
            log::warn!(
                "environment '{}' is {}×{}, not 2:1: it is stretched over the sphere as an equirect map",
                path.display(),
                img.width,
                img.height
            );
        }
        Self::from_equirect(img.width, img.height, img.texels).map_err(|e| EnvError::Unreadable {
            path: path.to_owned(),
            reason: e.to_string(),
        })
    }
}

/// Widest map kept: 4096×2048 RGBA f32 is 128 MiB, wgpu's default storage-binding limit.
const MAX_EQUIRECT_WIDTH: usize = 4096;

/// Averages 2×2 blocks (a trailing odd row/column is dropped).
fn halve(img: &RgbImage) -> RgbImage {
    let (w, h) = (img.width / 2, img.height / 2);
    let t = |x: usize, y: usize| img.texels[y * img.width + x];
    let texels = (0..w * h)
        .map(|k| {
            let (x, y) = (2 * (k % w), 2 * (k / w));
            (t(x, y) + t(x + 1, y) + t(x, y + 1) + t(x + 1, y + 1)) * 0.25
        })
        .collect();
    RgbImage {
        width: w,
        height: h,
        texels,
    }
}

/// Decodes `path` by extension into linear RGB, rejecting NaN/∞ texels.
pub fn load_rgb(path: &Path) -> Result<RgbImage, EnvError> {
    if !path.is_file() {
        return Err(EnvError::Missing {
            path: path.to_owned(),
        });
    }
    let ext = bubble_sim::io::extension_lower(path);
    let img = match ext.as_str() {
        "exr" => load_exr(path)?,
        "hdr" => load_with_image(path, image::ImageFormat::Hdr, false)?,
        "png" => load_with_image(path, image::ImageFormat::Png, true)?,
        "jpg" | "jpeg" => load_with_image(path, image::ImageFormat::Jpeg, true)?,
        _ => {
            return Err(EnvError::UnknownFormat {
                path: path.to_owned(),
                ext,
            })
        }
    };
    if img.width == 0 || img.height == 0 {
        return Err(EnvError::Empty {
            path: path.to_owned(),
        });
    }
    if let Some(k) = img.texels.iter().position(|t| !t.is_finite()) {
        return Err(EnvError::NonFinite {
            path: path.to_owned(),
            x: k % img.width,
            y: k / img.width,
        });
    }
    Ok(img)
}

fn unreadable(path: &Path, e: impl std::fmt::Display) -> EnvError {
    EnvError::Unreadable {
        path: path.to_owned(),
        reason: e.to_string().replace('\n', " "),
    }
}

fn load_exr(path: &Path) -> Result<RgbImage, EnvError> {
    // Check the channels first: the reader's own error for a missing channel does not say which.
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| unreadable(path, e))?;
    let has_rgb = meta.headers.iter().any(|h| {
        ["R", "G", "B"]
            .iter()
            .all(|c| h.channels.list.iter().any(|d| d.name.eq(c)))
    });
    if !has_rgb {
        let found: Vec<String> = meta
            .headers
            .iter()
            .flat_map(|h| h.channels.list.iter().map(|d| d.name.to_string()))
            .collect();
        return Err(EnvError::Channels {
            path: path.to_owned(),
            found: found.join(", "),
        });
    }
    let image = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| RgbImage {
            width: res.width(),
            height: res.height(),
            texels: vec![Vec3::ZERO; res.width() * res.height()],
        },
        |img: &mut RgbImage, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = img.width;
            img.texels[pos.y() * w + pos.x()] = Vec3::new(r, g, b);
        },
    )
    .map_err(|e| unreadable(path, e))?;
    Ok(image.layer_data.channel_data.pixels)
}

fn load_with_image(
    path: &Path,
    format: image::ImageFormat,
    srgb: bool,
) -> Result<RgbImage, EnvError> {
    let file = std::fs::File::open(path).map_err(|e| unreadable(path, e))?;
    let decoded = image::ImageReader::with_format(std::io::BufReader::new(file), format)
        .decode()
        .map_err(|e| unreadable(path, e))?;
    let rgb = decoded.to_rgb32f();
    let (width, height) = (rgb.width() as usize, rgb.height() as usize);
    let texels = rgb
        .pixels()
        .map(|p| {
            let c = Vec3::from_array(p.0);
            if srgb {
                Vec3::new(
                    srgb_to_linear(c.x),
                    srgb_to_linear(c.y),
                    srgb_to_linear(c.z),
                )
            } else {
                c
            }
        })
        .collect();
    Ok(RgbImage {
        width,
        height,
        texels,
    })
}

/// The sRGB decoding curve (IEC 61966-2-1), for 8-bit images, which store encoded values.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halving_averages_blocks_and_keeps_energy() {
        let img = RgbImage {
            width: 4,
            height: 2,
            texels: (0..8).map(|k| Vec3::splat(k as f32)).collect(),
        };
        let h = halve(&img);
        assert_eq!((h.width, h.height), (2, 1));
        assert_eq!(h.texels, [Vec3::splat(2.5), Vec3::splat(4.5)]);
    }
}
