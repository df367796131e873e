//! CIE 1931 2° colour-matching functions and illuminant D65 (CIE 015:2004, 5 nm, 380–780 nm),
//! shipped in `assets/cie/` and embedded so the binary needs no data files at run time.

use std::sync::OnceLock;

use super::FilmError;
use crate::colour::spaces::{apply, xyz_d65_to_rgb, AP1};

/// First tabulated wavelength.
pub const CIE_START_NM: f64 = 380.0;
/// Table spacing: the reference colours in `shared/` are defined on this grid.
pub const CIE_STEP_NM: f64 = 5.0;
/// 380, 385, …, 780 nm.
pub const CIE_COUNT: usize = 81;
/// Last tabulated wavelength.
pub const CIE_END_NM: f64 = CIE_START_NM + CIE_STEP_NM * (CIE_COUNT - 1) as f64;

const CMF_CSV: &str = include_str!("../../../../assets/cie/cie1931_2deg_5nm.csv");
const D65_CSV: &str = include_str!("../../../../assets/cie/d65_5nm.csv");

/// XYZ → linear sRGB, IEC 61966-2-1 (D65 white, no chromatic adaptation needed).
pub const XYZ_TO_SRGB: [[f64; 3]; 3] = [
    [3.2406, -1.5372, -0.4986],
    [-0.9689, 1.8758, 0.0415],
    [0.0557, -0.2040, 1.0570],
];

/// The tables on the 5 nm grid, plus the weights that turn a reflectance spectrum into
/// linear sRGB in one dot product.
#[derive(Debug)]
pub struct Observer {
    pub wavelength_nm: [f64; CIE_COUNT],
    /// x̄, ȳ, z̄.
    pub cmf: [[f64; 3]; CIE_COUNT],
    pub d65: [f64; CIE_COUNT],
    /// sRGB(x̄ ȳ z̄ · D65) / Σ D65 ȳ: summing reflectance × these gives the linear sRGB of
    /// the reflected D65 light with a perfect reflector at Y = 1.
    pub rgb_weight: [[f64; 3]; CIE_COUNT],
    /// Σ D65 x̄, ȳ, z̄ with the same normalisation: the D65 white point.
    pub white_xyz: [f64; 3],
    /// x̄ ȳ z̄ · D65 / Σ D65 ȳ: the CIE XYZ of the reflected D65 light per sample. All
    /// non-negative, which is why the spectral tracer accumulates XYZ.
    pub xyz_weight: [[f64; 3]; CIE_COUNT],
    /// The working-space (ACEScg / AP1) weight of each sample: [`Observer::xyz_to_working`]
    /// applied to `xyz_weight`. A perfect reflector sums to exactly (1, 1, 1).
    pub ap1_weight: [[f64; 3]; CIE_COUNT],
    /// XYZ (D65-relative, the tables' normalisation) → AP1: Bradford D65 → ACES white and
    /// the AP1 matrix of S-2014-004, then each row rescaled so that the tables' own white
    /// (`white_xyz`, which differs from the xy-rounded D65 by ~1e-4) lands on (1, 1, 1),
    /// keeping a lossless film's R + T = 1 exact in every channel.
    pub xyz_to_working: [[f64; 3]; 3],
}

pub fn xyz_to_linear_srgb(xyz: [f64; 3]) -> [f64; 3] {
    let m = XYZ_TO_SRGB;
    [0, 1, 2].map(|i| m[i][0] * xyz[0] + m[i][1] * xyz[1] + m[i][2] * xyz[2])
}

/// The embedded tables, parsed once.
pub fn observer() -> &'static Observer {
    static OBS: OnceLock<Observer> = OnceLock::new();
    OBS.get_or_init(|| {
        // The CSVs are compiled in and checked by the tests; a failure here is a build defect.
        parse(CMF_CSV, D65_CSV).unwrap_or_else(|e| panic!("{e}"))
    })
}

fn parse_table<const N: usize>(
    text: &str,
    file: &'static str,
) -> Result<Vec<(f64, [f64; N])>, FilmError> {
    let mut rows = Vec::new();
    for (line_no, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let bad = || FilmError::BadTable {
            file,
            line: line_no + 1,
        };
        let mut it = line.split(',').map(|v| v.trim().parse::<f64>());
        let lambda = it.next().ok_or_else(bad)?.map_err(|_| bad())?;
        let mut vals = [0.0; N];
        for v in vals.iter_mut() {
            *v = it.next().ok_or_else(bad)?.map_err(|_| bad())?;
        }
        rows.push((lambda, vals));
    }
    Ok(rows)
}

pub(crate) fn parse(cmf_csv: &str, d65_csv: &str) -> Result<Observer, FilmError> {
    let cmf = parse_table::<3>(cmf_csv, "assets/cie/cie1931_2deg_5nm.csv")?;
    let d65 = parse_table::<1>(d65_csv, "assets/cie/d65_5nm.csv")?;
    let mut obs = Observer {
        wavelength_nm: [0.0; CIE_COUNT],
        cmf: [[0.0; 3]; CIE_COUNT],
        d65: [0.0; CIE_COUNT],
        rgb_weight: [[0.0; 3]; CIE_COUNT],
        white_xyz: [0.0; 3],
        xyz_weight: [[0.0; 3]; CIE_COUNT],
        ap1_weight: [[0.0; 3]; CIE_COUNT],
        xyz_to_working: [[0.0; 3]; 3],
    };
    for (file, n) in [
        ("assets/cie/cie1931_2deg_5nm.csv", cmf.len()),
        ("assets/cie/d65_5nm.csv", d65.len()),
    ] {
        if n != CIE_COUNT {
            return Err(FilmError::TableSize { file, rows: n });
        }
    }
    for k in 0..CIE_COUNT {
        let want = CIE_START_NM + CIE_STEP_NM * k as f64;
        if cmf[k].0 != want || d65[k].0 != want {
            return Err(FilmError::BadTable {
                file: "assets/cie",
                line: k + 2,
            });
        }
        obs.wavelength_nm[k] = want;
        obs.cmf[k] = cmf[k].1;
        obs.d65[k] = d65[k].1[0];
    }
    let norm: f64 = (0..CIE_COUNT).map(|k| obs.d65[k] * obs.cmf[k][1]).sum();
    for k in 0..CIE_COUNT {
        let xyz = obs.cmf[k].map(|c| c * obs.d65[k] / norm);
        for (w, x) in obs.white_xyz.iter_mut().zip(xyz) {
            *w += x;
        }
        obs.rgb_weight[k] = xyz_to_linear_srgb(xyz);
        obs.xyz_weight[k] = xyz;
    }
    let m = xyz_d65_to_rgb(&AP1);
    let white = apply(&m, obs.white_xyz);
    obs.xyz_to_working = [0, 1, 2].map(|i| m[i].map(|v| v / white[i]));
    for k in 0..CIE_COUNT {
        obs.ap1_weight[k] = apply(&obs.xyz_to_working, obs.xyz_weight[k]);
    }
    Ok(obs)
}
