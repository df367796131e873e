//! Importance sampling of an equirect image: a piecewise-constant 2D distribution with
//! a marginal CDF over rows and one conditional CDF per row.
//!
//! Each texel is sampled uniformly in *solid angle* (φ uniform, cos θ uniform within the
//! texel), not uniformly in (u, v). The texel's probability is `f·Ω / Σ f·Ω` with Ω its exact
//! solid angle, so the solid-angle density inside it is simply `f / Σ f·Ω`: proportional to
//! the radiance, without the 1/sin θ spike at the poles that (u, v)-uniform sampling has, and
//! exactly 1/4π for a uniform environment of any resolution (1×1 included).
//!
//! `f` is the luminance plus a small floor: radiance is looked up bilinearly, so a black texel
//! next to a bright one has non-zero radiance inside it, and a zero pdf there would bias
//! every estimator that relies on the pdf covering the integrand.

use glam::{Vec2, Vec3};
use std::f32::consts::TAU;
use std::f64::consts::PI as PI64;

/// Fraction of the mean luminance added to every texel so the pdf covers the bilinear support.
const FLOOR_FRACTION: f64 = 1e-3;

#[derive(Debug, Clone)]
pub struct EnvDistribution {
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// `height + 1` entries: (CDF over rows at the top edge of row j, cos θ of that edge).
    pub(crate) marginal: Vec<[f32; 2]>,
    /// `height` rows of `width + 1` CDF entries each, 0 first and 1 last.
    pub(crate) conditional: Vec<f32>,
    /// Solid-angle pdf inside each texel, row-major.
    pub(crate) pdf: Vec<f32>,
}

/// A direction drawn in the environment's own (unrotated) frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LocalSample {
    pub dir: Vec3,
    pub pdf: f32,
}

impl EnvDistribution {
    /// `luminance` is row-major, `width * height` values; negative values count as 0.
    pub fn new(width: usize, height: usize, luminance: &[f32]) -> Self {
        assert_eq!(luminance.len(), width * height, "luminance size");
        let edge_cos: Vec<f64> = (0..=height)
            .map(|j| (PI64 * j as f64 / height as f64).cos())
            .collect();
        // Solid angle of one texel in row j.
        let omega: Vec<f64> = (0..height)
            .map(|j| (edge_cos[j] - edge_cos[j + 1]) * 2.0 * PI64 / width as f64)
            .collect();
        let lum = |i: usize| {
            let l = luminance[i] as f64;
            if l.is_finite() && l > 0.0 {
                l
            } else {
                0.0
            }
        };
        let weighted: f64 = (0..height)
            .map(|j| (0..width).map(|i| lum(j * width + i)).sum::<f64>() * omega[j])
            .sum();
        let mean = weighted / (4.0 * PI64);
        // An all-black environment still needs a valid pdf: make it uniform.
        let floor = if mean > 0.0 {
            FLOOR_FRACTION * mean
        } else {
            1.0
        };

        let mut conditional = Vec::with_capacity(height * (width + 1));
        let mut row_mass = Vec::with_capacity(height);
        let mut running = vec![0.0f64; width + 1];
        for (j, &omega_j) in omega.iter().enumerate() {
            for i in 0..width {
                running[i + 1] = running[i] + lum(j * width + i) + floor;
            }
            let sum = running[width];
            conditional.extend(running[..width].iter().map(|&c| (c / sum) as f32));
            conditional.push(1.0);
            row_mass.push(sum * omega_j);
        }
        let total: f64 = row_mass.iter().sum();
        let mut marginal = Vec::with_capacity(height + 1);
        let mut acc = 0.0f64;
        marginal.push([0.0, 1.0]);
        for (mass, &cos_edge) in row_mass.iter().zip(&edge_cos[1..]) {
            acc += mass;
            marginal.push([(acc / total) as f32, cos_edge as f32]);
        }
        marginal[height][0] = 1.0;

        let pdf = (0..width * height)
            .map(|k| ((lum(k) + floor) / total) as f32)
            .collect();
        Self {
            width,
            height,
            marginal,
            conditional,
            pdf,
        }
    }

    /// Draws a direction for `u` in [0, 1)².
    pub(crate) fn sample(&self, u: Vec2) -> LocalSample {
        let (w, h) = (self.width, self.height);
        let j = find_interval(h, |k| self.marginal[k][0], u.y);
        let (m0, m1) = (self.marginal[j][0], self.marginal[j + 1][0]);
        let fy = offset_in(u.y, m0, m1);
        let row = &self.conditional[j * (w + 1)..(j + 1) * (w + 1)];
        let i = find_interval(w, |k| row[k], u.x);
        let fx = offset_in(u.x, row[i], row[i + 1]);

        let phi = ((i as f32 + fx) / w as f32 - 0.5) * TAU;
        let (c0, c1) = (self.marginal[j][1], self.marginal[j + 1][1]);
        let cos_t = (c0 + fy * (c1 - c0)).clamp(-1.0, 1.0);
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (sin_p, cos_p) = phi.sin_cos();
        LocalSample {
            dir: Vec3::new(sin_t * sin_p, cos_t, -sin_t * cos_p),
            pdf: self.pdf[j * w + i],
        }
    }

    /// Solid-angle pdf of a direction given in the environment's own frame.
    pub(crate) fn pdf_local(&self, uv: Vec2) -> f32 {
        let i = texel_index(uv.x, self.width);
        let j = texel_index(uv.y, self.height);
        self.pdf[j * self.width + i]
    }
}

/// Index of the texel containing coordinate `t` in [0, 1] on an axis of `n` texels.
pub(crate) fn texel_index(t: f32, n: usize) -> usize {
    let k = (t * n as f32).floor();
    if k >= 0.0 {
        (k as usize).min(n - 1)
    } else {
        0
    }
}

/// Largest `k` in `[0, n)` with `cdf(k) <= u`, for a CDF of `n + 1` entries starting at 0.
/// The same bisection runs in WGSL, so CPU and GPU pick the same bin.
fn find_interval(n: usize, cdf: impl Fn(usize) -> f32, u: f32) -> usize {
    let (mut lo, mut hi) = (0usize, n);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if cdf(mid) <= u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn offset_in(u: f32, c0: f32, c1: f32) -> f32 {
    if c1 > c0 {
        ((u - c0) / (c1 - c0)).clamp(0.0, 1.0)
    } else {
        0.5
    }
}
