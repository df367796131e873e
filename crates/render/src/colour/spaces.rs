//! RGB colour spaces by their primaries and white point, and the matrices between them.
//!
//! RGB → XYZ is the normalised primary matrix of SMPTE RP 177-1993; a change of white point
//! is the Bradford chromatic adaptation (Lam 1985; the linearised form used by ACES
//! TB-2014-004 and by colour-science's `RGB_to_RGB(..., "Bradford")`). The tests hold the
//! results to the published AP1 → XYZ matrix of ACES S-2014-004 and the linear sRGB →
//! ACEScg matrix of the ACES OCIO configuration.

use glam::Vec3;
use std::sync::OnceLock;

/// Row-major 3×3 matrix: `out[i] = Σ_j m[i][j] v[j]`.
pub type M3 = [[f64; 3]; 3];

/// CIE 1931 xy of the three primaries and the white point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chromaticities {
    pub red: [f64; 2],
    pub green: [f64; 2],
    pub blue: [f64; 2],
    pub white: [f64; 2],
}

/// CIE D65 as ITU-R BT.709 and IEC 61966-2-1 round it.
pub const D65_XY: [f64; 2] = [0.3127, 0.3290];
/// The ACES white point (≈ D60), ACES S-2014-004.
pub const ACES_WHITE_XY: [f64; 2] = [0.32168, 0.33767];

/// ITU-R BT.709 / sRGB primaries, D65 white: the default output space.
pub const REC709: Chromaticities = Chromaticities {
    red: [0.64, 0.33],
    green: [0.30, 0.60],
    blue: [0.15, 0.06],
    white: D65_XY,
};

/// ACES AP1 (ACEScg, S-2014-004), ACES white: the working space of the RGB film models.
pub const AP1: Chromaticities = Chromaticities {
    red: [0.713, 0.293],
    green: [0.165, 0.830],
    blue: [0.128, 0.044],
    white: ACES_WHITE_XY,
};

/// ITU-R BT.2020, D65 white: the space AgX forms its image in.
pub const REC2020: Chromaticities = Chromaticities {
    red: [0.708, 0.292],
    green: [0.170, 0.797],
    blue: [0.131, 0.046],
    white: D65_XY,
};

/// Y of linear Rec.709 (BT.709 item 3.2).
pub const REC709_LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];
/// Y of linear AP1: the middle row of its RGB → XYZ matrix (S-2014-004).
pub const AP1_LUMINANCE: [f64; 3] = [0.272_228_716_8, 0.674_081_765_8, 0.053_689_517_4];

pub fn mul(a: &M3, b: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

pub fn apply(m: &M3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// `m · v` in f32, for per-pixel work.
pub fn apply_f32(m: &[[f32; 3]; 3], v: Vec3) -> Vec3 {
    Vec3::new(
        m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
        m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
        m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
    )
}

pub fn to_f32(m: &M3) -> [[f32; 3]; 3] {
    m.map(|r| r.map(|v| v as f32))
}

pub fn invert(m: &M3) -> M3 {
    let c = |r: usize, s: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
        m[r1][s1] * m[r2][s2] - m[r1][s2] * m[r2][s1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    out
}

/// XYZ with Y = 1 of chromaticity xy.
pub fn xy_to_xyz(xy: [f64; 2]) -> [f64; 3] {
    [xy[0] / xy[1], 1.0, (1.0 - xy[0] - xy[1]) / xy[1]]
}

/// Linear RGB → XYZ (white at Y = 1), SMPTE RP 177-1993 §3.3.
pub fn rgb_to_xyz(c: &Chromaticities) -> M3 {
    let cols = [c.red, c.green, c.blue].map(|p| [p[0], p[1], 1.0 - p[0] - p[1]]);
    let p: M3 = [0, 1, 2].map(|i| [cols[0][i], cols[1][i], cols[2][i]]);
    let s = apply(&invert(&p), xy_to_xyz(c.white));
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| p[i][j] * s[j]))
}

/// Bradford cone response matrix (Lam 1985).
const BRADFORD: M3 = [
    [0.8951, 0.2664, -0.1614],
    [-0.7502, 1.7135, 0.0367],
    [0.0389, -0.0685, 1.0296],
];

/// XYZ under white `src` → XYZ under white `dst`, linearised Bradford (von Kries in the
/// Bradford cone space).
pub fn bradford(src: [f64; 2], dst: [f64; 2]) -> M3 {
    let (s, d) = (
        apply(&BRADFORD, xy_to_xyz(src)),
        apply(&BRADFORD, xy_to_xyz(dst)),
    );
    let scale: M3 = [0, 1, 2].map(|i| [0, 1, 2].map(|j| if i == j { d[i] / s[i] } else { 0.0 }));
    mul(&invert(&BRADFORD), &mul(&scale, &BRADFORD))
}

/// Linear RGB in `src` → linear RGB in `dst`, adapting the white by Bradford.
pub fn rgb_to_rgb(src: &Chromaticities, dst: &Chromaticities) -> M3 {
    let to_xyz = rgb_to_xyz(src);
    let from_xyz = invert(&rgb_to_xyz(dst));
    if src.white == dst.white {
        return mul(&from_xyz, &to_xyz);
    }
    mul(&from_xyz, &mul(&bradford(src.white, dst.white), &to_xyz))
}

/// XYZ relative to D65 (what the CIE tables under D65 give) → linear RGB in `dst`.
pub fn xyz_d65_to_rgb(dst: &Chromaticities) -> M3 {
    let from_xyz = invert(&rgb_to_xyz(dst));
    if dst.white == D65_XY {
        return from_xyz;
    }
    mul(&from_xyz, &bradford(D65_XY, dst.white))
}

fn cached(cell: &'static OnceLock<M3>, f: impl FnOnce() -> M3) -> &'static M3 {
    cell.get_or_init(f)
}

/// Linear Rec.709 / sRGB → AP1: how every RGB input (environment maps, albedos, tints,
/// sky colours) enters the working space. sRGB lies inside AP1 and the rows are
/// non-negative, so non-negative inputs stay non-negative and white stays white.
pub fn rec709_to_ap1() -> &'static M3 {
    static M: OnceLock<M3> = OnceLock::new();
    cached(&M, || rgb_to_rgb(&REC709, &AP1))
}

/// AP1 → linear Rec.709 (negative for colours outside Rec.709; see `gamut`).
pub fn ap1_to_rec709() -> &'static M3 {
    static M: OnceLock<M3> = OnceLock::new();
    cached(&M, || rgb_to_rgb(&AP1, &REC709))
}

/// AP1 → linear Rec.2020 (for AgX).
pub fn ap1_to_rec2020() -> &'static M3 {
    static M: OnceLock<M3> = OnceLock::new();
    cached(&M, || rgb_to_rgb(&AP1, &REC2020))
}

/// Linear Rec.709 → AP1 for one colour in f32.
pub fn rec709_to_ap1_vec3(c: Vec3) -> Vec3 {
    static M: OnceLock<[[f32; 3]; 3]> = OnceLock::new();
    apply_f32(M.get_or_init(|| to_f32(rec709_to_ap1())), c)
}

/// AP1 → linear Rec.709 for one colour in f32 (exact: negative outside Rec.709).
pub fn ap1_to_rec709_vec3(c: Vec3) -> Vec3 {
    static M: OnceLock<[[f32; 3]; 3]> = OnceLock::new();
    apply_f32(M.get_or_init(|| to_f32(ap1_to_rec709())), c)
}

/// Asserts that two matrices agree element by element within `tol` (tests of the
/// colour spaces and of the AgX matrices built from them).
#[cfg(test)]
pub(crate) fn assert_close(a: &M3, b: &M3, tol: f64) {
    for i in 0..3 {
        for j in 0..3 {
            assert!((a[i][j] - b[i][j]).abs() < tol, "{a:?} vs {b:?}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ap1_to_xyz_matches_aces_s_2014_004() {
        // ACES S-2014-004 §4.1.1 (AP1 → XYZ).
        let want = [
            [0.662_454_181_1, 0.134_004_206_5, 0.156_187_687_0],
            [0.272_228_716_8, 0.674_081_765_8, 0.053_689_517_4],
            [-0.005_574_649_5, 0.004_060_733_5, 1.010_339_100_3],
        ];
        assert_close(&rgb_to_xyz(&AP1), &want, 1e-9);
        assert_eq!(
            rgb_to_xyz(&AP1)[1].map(|v| (v * 1e9).round()),
            AP1_LUMINANCE.map(|v| (v * 1e9).round())
        );
    }

    #[test]
    fn srgb_to_acescg_matches_the_aces_ocio_config() {
        // "Utility - Linear - sRGB" → ACEScg of the ACES 1.x OCIO configuration (Bradford).
        let want = [
            [0.613_097_402, 0.339_523_146, 0.047_379_451],
            [0.070_193_722, 0.916_353_879, 0.013_452_398],
            [0.020_615_593, 0.109_569_773, 0.869_814_634],
        ];
        assert_close(rec709_to_ap1(), &want, 2e-6);
        assert_close(
            &mul(rec709_to_ap1(), ap1_to_rec709()),
            &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            1e-12,
        );
        // White stays white.
        for row in rec709_to_ap1() {
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn rec709_matrix_matches_iec_61966_2_1() {
        let want = [
            [0.4124, 0.3576, 0.1805],
            [0.2126, 0.7152, 0.0722],
            [0.0193, 0.1192, 0.9505],
        ];
        assert_close(&rgb_to_xyz(&REC709), &want, 1e-4);
    }
}
