//! Display transforms from linear radiance to 8-bit sRGB.

use super::HdrImage;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tonemap {
    /// Stephen Hill's fit of the ACES RRT+ODT (sRGB output): filmic shoulder, slight
    /// desaturation of highlights.
    #[default]
    Aces,
    /// `c / (1 + c)` per channel: never clips, flattens contrast.
    Reinhard,
    /// No curve, clip at 1: exact for values already in [0, 1] (tests, LDR inputs).
    Clamp,
}

impl FromStr for Tonemap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "aces" => Ok(Self::Aces),
            "reinhard" => Ok(Self::Reinhard),
            "clamp" | "none" => Ok(Self::Clamp),
            _ => Err(format!(
                "unknown tonemap '{s}' (use aces, reinhard or clamp)"
            )),
        }
    }
}

impl Tonemap {
    /// Maps linear RGB (already exposed) to display-linear RGB in [0, 1].
    pub fn apply(self, c: [f32; 3]) -> [f32; 3] {
        // NaN or negative radiance (a tracer bug) shows as black rather than poisoning output.
        let c = c.map(|v| {
            if v.is_finite() {
                v.max(0.0)
            } else if v > 0.0 {
                f32::MAX
            } else {
                0.0
            }
        });
        let out = match self {
            Tonemap::Clamp => c,
            Tonemap::Reinhard => c.map(|v| v / (1.0 + v)),
            Tonemap::Aces => aces_fitted(c),
        };
        out.map(|v| v.clamp(0.0, 1.0))
    }
}

fn mul(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// From BakingLab (MIT), Stephen Hill: sRGB → ACES AP1-ish input, RRT+ODT fit, back to sRGB.
fn aces_fitted(c: [f32; 3]) -> [f32; 3] {
    const INPUT: [[f32; 3]; 3] = [
        [0.59719, 0.35458, 0.04823],
        [0.07600, 0.90834, 0.01566],
        [0.02840, 0.13383, 0.83777],
    ];
    const OUTPUT: [[f32; 3]; 3] = [
        [1.60475, -0.53108, -0.07367],
        [-0.10208, 1.10813, -0.00605],
        [-0.00327, -0.07276, 1.07602],
    ];
    let v = mul(&INPUT, c).map(|v| {
        let v = v.min(1e6); // the rational fit overflows f32 far above any display value
        (v * (v + 0.024_578_6) - 0.000_090_537) / (v * (0.983_729 * v + 0.432_951) + 0.238_081)
    });
    mul(&OUTPUT, v)
}

/// The sRGB encoding curve (IEC 61966-2-1) for display-linear values in [0, 1].
pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// RGB8 bytes, row-major, after `2^exposure_ev` gain, `tonemap` and sRGB encoding; also what
/// a preview window can upload.
pub fn tonemap_to_srgb8(img: &HdrImage, exposure_ev: f32, tonemap: Tonemap) -> Vec<u8> {
    let gain = exposure_ev.exp2();
    let mut out = Vec::with_capacity(img.pixels.len() * 3);
    for p in &img.pixels {
        let c = tonemap.apply([p[0] * gain, p[1] * gain, p[2] * gain]);
        out.extend(c.map(|v| (linear_to_srgb(v) * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8));
    }
    out
}
