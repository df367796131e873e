//! The `spectral` colour model's pieces for a hero-wavelength path tracer: which
//! wavelengths a path carries, how a wavelength sample becomes CIE XYZ (what the tracer
//! accumulates: the colour-matching functions are non-negative, so the sums are too; the
//! image becomes working-space AP1 once, when it is read), and how an RGB input becomes a
//! spectrum (the uplift).
//!
//! Uplift: s(λ) = Σ_j c_j b_j(λ), with three smooth bands b_blue, b_green, b_red that sum to
//! 1 at every λ (a partition of unity, so white (1, 1, 1) becomes a flat spectrum), and
//! c = A⁻¹·rgb where A_ij is the working-space (AP1) channel i of band j under the same
//! observer and D65 normalisation as the colour tables. Inputs reach the working space from
//! linear sRGB by one matrix M, and A_AP1 = M·A_sRGB, so an sRGB colour gets exactly the
//! band coefficients (and spectrum) it had when the tracer worked in sRGB. The round trip rgb → s(λ) → rgb is therefore
//! exact on the 5 nm grid (and to ~1e-3 for a continuous λ), and the spectral render of a
//! white environment converges to exactly the `lut` model's colour. Saturated colours can
//! give slightly negative spectra; the estimator stays unbiased because it is linear in s.

use std::sync::OnceLock;

use super::cie::{observer, CIE_COUNT, CIE_END_NM, CIE_START_NM, CIE_STEP_NM};

/// Wavelengths a path carries (Wilkie et al. 2014, hero-wavelength sampling).
pub const HERO_COUNT: usize = 4;

/// Band edges of the uplift: blue→green centred at 490 nm, green→red at 590 nm, each a
/// smoothstep 40 nm wide.
pub const UPLIFT_EDGES_NM: [f64; 2] = [490.0, 590.0];
pub const UPLIFT_RAMP_NM: f64 = 40.0;

/// The hero wavelength 380 + 400u and three more spaced a quarter of the range apart,
/// wrapping: each is uniform on [380, 780) with density 1/400 nm⁻¹.
pub fn hero_wavelengths(u: f64) -> [f64; HERO_COUNT] {
    let span = CIE_END_NM - CIE_START_NM;
    [0.0, 0.25, 0.5, 0.75].map(|o: f64| CIE_START_NM + ((u + o).rem_euclid(1.0)) * span)
}

/// Working-space (AP1) weight of one uniformly sampled wavelength: E[weight(λ)·f(λ)] over
/// λ uniform on [380, 780] is the 5 nm colour sum Σ_k w_k f(λ_k). It is the 5 nm table,
/// linearly interpolated, times 400/5. Negative for wavelengths outside AP1, so the tracer
/// accumulates [`spectral_xyz_weight`] instead; this is its colour after conversion.
pub fn spectral_weight(lambda_nm: f64) -> [f64; 3] {
    interpolate(&observer().ap1_weight, lambda_nm)
}

/// CIE XYZ weight of one uniformly sampled wavelength (non-negative), interpolated like
/// [`spectral_weight`]; `Observer::xyz_to_working` turns its sums into AP1.
pub fn spectral_xyz_weight(lambda_nm: f64) -> [f64; 3] {
    interpolate(&observer().xyz_weight, lambda_nm)
}

fn interpolate(w: &[[f64; 3]; CIE_COUNT], lambda_nm: f64) -> [f64; 3] {
    let x = ((lambda_nm - CIE_START_NM) / CIE_STEP_NM).clamp(0.0, (CIE_COUNT - 1) as f64);
    let i = (x.floor() as usize).min(CIE_COUNT - 2);
    let f = x - i as f64;
    let scale = (CIE_END_NM - CIE_START_NM) / CIE_STEP_NM;
    // written out: `[0, 1, 2].map(..)` stayed an out-of-line call, per tracer sample
    let (a, b) = (&w[i], &w[i + 1]);
    [
        (a[0] * (1.0 - f) + b[0] * f) * scale,
        (a[1] * (1.0 - f) + b[1] * f) * scale,
        (a[2] * (1.0 - f) + b[2] * f) * scale,
    ]
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The three uplift bands at λ, in (red, green, blue) order; they sum to 1.
pub fn uplift_basis(lambda_nm: f64) -> [f64; 3] {
    let h = 0.5 * UPLIFT_RAMP_NM;
    let t1 = smoothstep(UPLIFT_EDGES_NM[0] - h, UPLIFT_EDGES_NM[0] + h, lambda_nm);
    let t2 = smoothstep(UPLIFT_EDGES_NM[1] - h, UPLIFT_EDGES_NM[1] + h, lambda_nm);
    [t2, t1 - t2, 1.0 - t1]
}

/// A⁻¹: band coefficients from working-space (AP1) RGB, row-major (coefficient j = Σ_i M[j][i] rgb[i]).
pub fn uplift_matrix() -> [[f64; 3]; 3] {
    static M: OnceLock<[[f64; 3]; 3]> = OnceLock::new();
    *M.get_or_init(|| {
        let obs = observer();
        let mut a = [[0.0; 3]; 3];
        for k in 0..CIE_COUNT {
            let b = uplift_basis(obs.wavelength_nm[k]);
            for (i, row) in a.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v += obs.ap1_weight[k][i] * b[j];
                }
            }
        }
        crate::colour::spaces::invert(&a)
    })
}

/// The uplift at λ as weights on the working-space channels: `uplift(rgb, λ)` is their dot
/// product with `rgb` (to rounding). A path carries its wavelengths from start to end, so
/// a tracer computes these once per path and uplifts every colour it meets with 3 products.
pub fn uplift_weights(lambda_nm: f64) -> [f64; 3] {
    let m = uplift_matrix();
    let b = uplift_basis(lambda_nm);
    let w = |k: usize| b[0] * m[0][k] + b[1] * m[1][k] + b[2] * m[2][k];
    [w(0), w(1), w(2)]
}

/// The uplifted spectrum of a working-space (AP1) colour at λ.
pub fn uplift(rgb: [f64; 3], lambda_nm: f64) -> f64 {
    let m = uplift_matrix();
    let b = uplift_basis(lambda_nm);
    (0..3)
        .map(|j| b[j] * (m[j][0] * rgb[0] + m[j][1] * rgb[1] + m[j][2] * rgb[2]))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uplift_weights_are_the_uplift_as_a_dot_product() {
        for k in 0..=80 {
            let lambda = 380.0 + 5.0 * k as f64 + 0.37;
            let w = uplift_weights(lambda);
            for rgb in [[1.0, 1.0, 1.0], [0.9, 0.1, 0.05], [0.02, 0.3, 2.5]] {
                let dot = w[0] * rgb[0] + w[1] * rgb[1] + w[2] * rgb[2];
                assert!(
                    (dot - uplift(rgb, lambda)).abs() < 1e-12,
                    "λ {lambda} {rgb:?}"
                );
            }
        }
    }
}
