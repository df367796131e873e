//! Film reflectance and transmittance as the CPU tracer reads them: [`FilmColour`] over
//! the film module's table (`film_rt_lut` of shaders/film_lut.wgsl in f32) and exact optics
//! (`rgb3`, `spectral`), and [`GreyFilm`], the GPU's `FilmBinding::grey`.

use super::super::FilmModel;
use crate::colour::{film_pair_to_gamut, AP1_LUMINANCE};
use crate::film::cie::{observer, CIE_COUNT};
use crate::film::{film_rgb_rgb3, FilmLut, FilmLuts, FilmStack, LUT_MAX_THICKNESS_NM, LUT_MIN_COS};
use glam::{Vec3, Vec4};
use std::sync::Arc;

/// Film reflectance and transmittance as the tracer needs it, for each of the films it
/// holds (`film` indexes [`FilmColour::film_iors`]).
pub trait FilmColour: Sync {
    /// The film refractive index of each film; a bubble gets the nearest to its `ior`.
    fn film_iors(&self) -> Vec<f32>;
    /// RGB (R, T) for the `Lut` or `Rgb3` model.
    fn rgb(&self, film: u32, model: FilmModel, cos_theta: f32, thickness_nm: f32) -> (Vec3, Vec3);
    /// Scalar (R, T) at one wavelength, for the `Spectral` model.
    fn spectral(&self, film: u32, cos_theta: f32, thickness_nm: f32, lambda_nm: f32) -> (f32, f32);
    /// [`FilmColour::spectral`] at the three wavelengths a path carries, as (R, T) per
    /// wavelength: one hit, one angle, so exact optics share the Fresnel amplitudes.
    fn spectral3(
        &self,
        film: u32,
        cos_theta: f32,
        thickness_nm: f32,
        lambda: Vec3,
    ) -> (Vec3, Vec3) {
        let [a, b, c] = lambda
            .to_array()
            .map(|l| self.spectral(film, cos_theta, thickness_nm, l));
        (Vec3::new(a.0, b.0, c.0), Vec3::new(a.1, b.1, c.1))
    }
}

fn rgb3(stack: &FilmStack, cos_theta: f32, thickness_nm: f32) -> (Vec3, Vec3) {
    let c = film_rgb_rgb3(stack, thickness_nm as f64, cos_theta as f64);
    (
        Vec3::from(c.r.map(|v| v as f32)),
        Vec3::from(c.t.map(|v| v as f32)),
    )
}

fn spectral(stack: &FilmStack, cos_theta: f32, thickness_nm: f32, lambda_nm: f32) -> (f32, f32) {
    let r = stack.evaluate(thickness_nm as f64, cos_theta as f64, lambda_nm as f64);
    (r.r() as f32, r.t() as f32)
}

/// [`spectral`] at three wavelengths with the amplitudes computed once: the Fresnel
/// amplitudes and square roots were two thirds of the spectral film's cost per hit.
fn spectral3(stack: &FilmStack, cos_theta: f32, thickness_nm: f32, lambda: Vec3) -> (Vec3, Vec3) {
    if thickness_nm <= 0.0 {
        // the bare interface: the same at every wavelength
        let (r, t) = spectral(stack, cos_theta, thickness_nm, lambda.x);
        return (Vec3::splat(r), Vec3::splat(t));
    }
    let (i, d) = (stack.interfaces(cos_theta as f64), thickness_nm as f64);
    let (a, b, c) = (
        i.rt(d, lambda.x as f64),
        i.rt(d, lambda.y as f64),
        i.rt(d, lambda.z as f64),
    );
    (
        Vec3::new(a.0 as f32, b.0 as f32, c.0 as f32),
        Vec3::new(a.1 as f32, b.1 as f32, c.1 as f32),
    )
}

/// The same film as `FilmBinding::grey`: grey `lut`, exact optics of n = 1.33 in air.
pub struct GreyFilm;

impl FilmColour for GreyFilm {
    fn film_iors(&self) -> Vec<f32> {
        vec![1.33]
    }
    fn rgb(&self, _: u32, m: FilmModel, c: f32, t: f32) -> (Vec3, Vec3) {
        match m {
            FilmModel::Rgb3 => rgb3(&FilmStack::in_air(1.33), c, t),
            _ => (Vec3::splat(0.04), Vec3::splat(0.96)),
        }
    }
    fn spectral(&self, _: u32, c: f32, t: f32, l: f32) -> (f32, f32) {
        spectral(&FilmStack::in_air(1.33), c, t, l)
    }
    fn spectral3(&self, _: u32, c: f32, t: f32, l: Vec3) -> (Vec3, Vec3) {
        spectral3(&FilmStack::in_air(1.33), c, t, l)
    }
}

/// The film module's table and optics: the same film as `FilmBinding::from_lut`, for
/// every bubble.
impl FilmColour for FilmLut {
    fn film_iors(&self) -> Vec<f32> {
        vec![self.stack().film_ior as f32]
    }
    fn rgb(&self, _: u32, m: FilmModel, c: f32, t: f32) -> (Vec3, Vec3) {
        match m {
            FilmModel::Rgb3 => rgb3(&self.stack(), c, t),
            _ => lut_rgb(self, c, t),
        }
    }
    fn spectral(&self, _: u32, c: f32, t: f32, l: f32) -> (f32, f32) {
        spectral(&self.stack(), c, t, l)
    }
    fn spectral3(&self, _: u32, c: f32, t: f32, l: Vec3) -> (Vec3, Vec3) {
        spectral3(&self.stack(), c, t, l)
    }
}

/// Shared tables: the window builds its films' tables once for the raster preview and
/// the path tracer's thread.
impl<F: FilmColour + Send + ?Sized> FilmColour for Arc<F> {
    fn film_iors(&self) -> Vec<f32> {
        (**self).film_iors()
    }
    fn rgb(&self, film: u32, m: FilmModel, c: f32, t: f32) -> (Vec3, Vec3) {
        (**self).rgb(film, m, c, t)
    }
    fn spectral(&self, film: u32, c: f32, t: f32, l: f32) -> (f32, f32) {
        (**self).spectral(film, c, t, l)
    }
    fn spectral3(&self, film: u32, c: f32, t: f32, l: Vec3) -> (Vec3, Vec3) {
        (**self).spectral3(film, c, t, l)
    }
}

/// One table and film per index: the same films as `FilmBinding::from_luts`.
impl FilmColour for FilmLuts {
    fn film_iors(&self) -> Vec<f32> {
        FilmLuts::film_iors(self)
    }
    fn rgb(&self, film: u32, m: FilmModel, c: f32, t: f32) -> (Vec3, Vec3) {
        self.luts()[film as usize].rgb(0, m, c, t)
    }
    fn spectral(&self, film: u32, c: f32, t: f32, l: f32) -> (f32, f32) {
        self.luts()[film as usize].spectral(0, c, t, l)
    }
    fn spectral3(&self, film: u32, c: f32, t: f32, l: Vec3) -> (Vec3, Vec3) {
        self.luts()[film as usize].spectral3(0, c, t, l)
    }
}

/// `FilmLut::lookup` below `LUT_MIN_COS`: the 81-wavelength sum of `film_rgb_integrated`
/// with the Fresnel amplitudes (independent of the wavelength for these non-dispersive
/// films) computed once instead of once per wavelength, and, when they are real (no total
/// internal reflection: every film denser than its surroundings), the Airy sum in the real
/// form the table builder uses, which needs one cosine per wavelength instead of complex
/// exponentials and divisions.
fn rim_rgb(lut: &FilmLut, c: f32, thickness_nm: f32) -> (Vec3, Vec3) {
    let stack = lut.stack();
    let (c, d) = (c as f64, thickness_nm.max(0.0) as f64);
    if d <= 0.0 {
        let f = lut.lookup(c, d);
        return (
            Vec3::from(f.r.map(|v| v as f32)),
            Vec3::from(f.t.map(|v| v as f32)),
        );
    }
    let obs = observer();
    let i = stack.interfaces(c);
    let (mut r, mut t) = ([0.0f64; 3], [0.0f64; 3]);
    for k in 0..CIE_COUNT {
        let (rk, tk) = i.rt(d, obs.wavelength_nm[k]);
        for ch in 0..3 {
            r[ch] += rk * obs.ap1_weight[k][ch];
            t[ch] += tk * obs.ap1_weight[k][ch];
        }
    }
    let (r, t) = film_pair_to_gamut(r, t, AP1_LUMINANCE);
    (
        Vec3::from(r.map(|v| v as f32)),
        Vec3::from(t.map(|v| v as f32)),
    )
}

/// `film_rt_lut` of shaders/film_lut.wgsl in f32: linear between cos θ rows, Catmull-Rom
/// along path thickness, edge taps clamped. `FilmLut::lookup` is the same interpolation in
/// f64 with closures per tap, several times slower; below `LUT_MIN_COS` both integrate the
/// spectrum directly (a thin rim of each bubble), so that part is delegated to it.
pub(super) fn lut_rgb(lut: &FilmLut, cos_theta: f32, thickness_nm: f32) -> (Vec3, Vec3) {
    let c = if cos_theta.is_nan() {
        1.0
    } else {
        cos_theta.clamp(0.0, 1.0)
    };
    if c < LUT_MIN_COS as f32 {
        return rim_rgb(lut, c, thickness_nm);
    }
    let (cols, rows) = lut.dims();
    let st = lut.stack();
    let k = (st.outer_ior / st.film_ior) as f32;
    let max_path = LUT_MAX_THICKNESS_NM as f32;
    let cf = (1.0 - k * k * (1.0 - c * c)).abs().sqrt();
    let p = (thickness_nm.max(0.0) * cf).min(max_path);
    let row = (1.0 - c.ln() / (LUT_MIN_COS as f32).ln()).clamp(0.0, 1.0);
    let (x, y) = (p / max_path * (cols - 1) as f32, row * (rows - 1) as f32);
    // x, y >= 0, so truncation is floor (and inlines, unlike f32::floor without SSE4.1)
    let i = (x as usize).min(cols - 2);
    let j = (y as usize).min(rows - 2);
    let (fx, fy) = (x - i as f32, y - j as f32);
    let (t, t2, t3) = (fx, fx * fx, fx * fx * fx);
    let w = [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ];
    let taps = [i.saturating_sub(1), i, i + 1, (i + 2).min(cols - 1)];
    let fetch = |tex: &[[f32; 4]]| -> Vec3 {
        let row = |r: usize| -> Vec4 {
            let base = &tex[r * cols..(r + 1) * cols];
            (0..4).fold(Vec4::ZERO, |acc, m| acc + Vec4::from(base[taps[m]]) * w[m])
        };
        let (lo, hi) = (row(j), row(j + 1));
        lo.lerp(hi, fy).truncate()
    };
    (fetch(lut.reflect_texels()), fetch(lut.transmit_texels()))
}
