//! The one conversion from the tracer's working space (ACEScg / AP1 linear, see
//! `crate::colour`) to what an image file holds, and the view transforms for 8-bit output.
//!
//! Linear outputs ([`OutputSpace`]): Rec.709 (the default; the primaries of sRGB) or ACEScg
//! itself. Either way a colour the output gamut cannot hold is desaturated toward the grey
//! of the same luminance until no channel is negative
//! (`crate::colour::desaturate_to_gamut`): luminance and hue are kept, nothing is clipped,
//! and no written value is negative, NaN or infinite.

use super::tonemap::{linear_to_srgb, tonemap_to_srgb8, Tonemap};
use super::HdrImage;
use crate::colour::agx::agx_display_linear;
use crate::colour::spaces::{apply_f32, to_f32};
use crate::colour::{
    ap1_to_rec709, desaturate_to_gamut, Chromaticities, AP1, AP1_LUMINANCE, REC709,
    REC709_LUMINANCE,
};
use glam::Vec3;
use std::fmt;
use std::str::FromStr;

/// Primaries (and white) of a linear output file; spelled `srgb` (or `rec709`) and `acescg`
/// in scene files.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum OutputSpace {
    /// Linear Rec.709 / sRGB primaries, D65 white.
    #[default]
    #[serde(rename = "srgb", alias = "rec709")]
    Rec709,
    /// Linear AP1 (ACEScg), ACES white: the working space unchanged.
    #[serde(alias = "ap1")]
    Acescg,
}

impl OutputSpace {
    pub const ALL: [OutputSpace; 2] = [OutputSpace::Rec709, OutputSpace::Acescg];

    pub fn name(self) -> &'static str {
        match self {
            OutputSpace::Rec709 => "rec709",
            OutputSpace::Acescg => "acescg",
        }
    }

    /// What an EXR's `chromaticities` attribute says for this space.
    pub fn chromaticities(self) -> Chromaticities {
        match self {
            OutputSpace::Rec709 => REC709,
            OutputSpace::Acescg => AP1,
        }
    }
}

impl fmt::Display for OutputSpace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for OutputSpace {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "rec709" | "srgb" | "linear-srgb" | "linear-rec709" => Ok(OutputSpace::Rec709),
            "acescg" | "ap1" => Ok(OutputSpace::Acescg),
            _ => Err(format!(
                "unknown colour space '{s}' (use srgb/rec709 or acescg)"
            )),
        }
    }
}

/// How linear light becomes 8-bit display sRGB; `standard` or `agx` in scene files.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// Rec.709 gamut-mapped, then the `--tonemap` curve and the sRGB encoding: clips
    /// saturated highlights.
    #[default]
    Standard,
    /// AgX (`crate::colour::agx`): highlights roll off toward white.
    Agx,
}

impl View {
    pub const ALL: [View; 2] = [View::Standard, View::Agx];

    pub fn name(self) -> &'static str {
        match self {
            View::Standard => "standard",
            View::Agx => "agx",
        }
    }
}

impl fmt::Display for View {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for View {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        View::ALL
            .into_iter()
            .find(|v| v.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("unknown view '{s}' (use standard or agx)"))
    }
}

/// One working-space colour in `space`, gamut-mapped (never negative or non-finite).
pub fn working_to_output(c: [f32; 3], space: OutputSpace) -> [f32; 3] {
    use std::sync::OnceLock;
    static TO_709: OnceLock<[[f32; 3]; 3]> = OnceLock::new();
    match space {
        OutputSpace::Rec709 => {
            let m = TO_709.get_or_init(|| to_f32(ap1_to_rec709()));
            let v = apply_f32(m, Vec3::from(c));
            desaturate_to_gamut(v.into(), REC709_LUMINANCE.map(|v| v as f32))
        }
        OutputSpace::Acescg => desaturate_to_gamut(c, AP1_LUMINANCE.map(|v| v as f32)),
    }
}

/// The working-space image in `space` (alpha kept).
pub fn to_output(img: &HdrImage, space: OutputSpace) -> HdrImage {
    HdrImage {
        width: img.width,
        height: img.height,
        pixels: img
            .pixels
            .iter()
            .map(|p| {
                let c = working_to_output([p[0], p[1], p[2]], space);
                [c[0], c[1], c[2], p[3]]
            })
            .collect(),
    }
}

/// RGB8 display sRGB of a working-space image: `2^exposure_ev` gain, then the view
/// (`tonemap` is the curve of [`View::Standard`]; AgX has its own).
pub fn view_to_srgb8(img: &HdrImage, exposure_ev: f32, view: View, tonemap: Tonemap) -> Vec<u8> {
    match view {
        View::Standard => {
            tonemap_to_srgb8(&to_output(img, OutputSpace::Rec709), exposure_ev, tonemap)
        }
        View::Agx => {
            let gain = exposure_ev.exp2();
            let mut out = Vec::with_capacity(img.pixels.len() * 3);
            for p in &img.pixels {
                let c = agx_display_linear([p[0], p[1], p[2]].map(|v| v * gain));
                out.extend(
                    c.map(|v| (linear_to_srgb(v) * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8),
                );
            }
            out
        }
    }
}
