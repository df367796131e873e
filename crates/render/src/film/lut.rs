//! The default colour model as a table: spectral film colour over (cos θ, path thickness).
//!
//! The table's second axis is the *path thickness* p = d·|cos θ_f| rather than d. The
//! interference phase depends on d and θ only through that product, so along the cos θ axis
//! only the slowly varying Fresnel amplitudes change and 64 rows suffice; tabulating over d
//! directly would need hundreds of rows to follow the fringes of a 2 µm film.

use rayon::prelude::*;

use super::cie::{observer, CIE_COUNT};
use super::colour::{film_rgb_integrated, FilmRgb};
use super::complex::C64;
use super::optics::{airy, FilmResponse, FilmStack};
use super::FilmError;
use crate::colour::{film_pair_to_gamut, AP1_LUMINANCE};

/// Films up to this thickness are tabulated (thicker ones are clamped to it).
pub const LUT_MAX_THICKNESS_NM: f64 = 2000.0;
/// Rows: cos θ0 from [`LUT_MIN_COS`] to 1 in equal steps.
pub const LUT_COS_COUNT: usize = 48;
/// Columns: p = j · 2 nm (for n_f ≤ 1.33; see [`FilmLut::for_stack`]).
pub const LUT_PATH_COUNT: usize = 1001;
/// Below this cos θ (beyond 84.3°) the lookup integrates directly instead. Near grazing
/// incidence both interfaces reflect almost everything, the film becomes a high-finesse
/// etalon, and its fringes in thickness get narrower than any affordable table spacing
/// (at cos θ = 0.01 a 0.4 nm spacing would be needed). Such hits are a thin rim of a
/// bubble's silhouette, so the exact 81-wavelength sum there costs little.
pub const LUT_MIN_COS: f64 = 0.1;

/// The default column count for `stack` (see [`FilmLut::for_stack`]).
pub(crate) fn path_count_for(stack: &FilmStack) -> usize {
    let scale = (stack.film_ior / 1.33).max(1.0);
    if scale.is_finite() {
        (((LUT_PATH_COUNT - 1) as f64 * scale).ceil() as usize + 1).min(8192)
    } else {
        LUT_PATH_COUNT
    }
}

/// AP1 luminance weights: the alpha channel holds Y, which a BSDF uses to choose between
/// reflection and transmission.
const LUMA: [f64; 3] = AP1_LUMINANCE;

/// Reflected and transmitted working-space colour (ACEScg / AP1, gamut-mapped by
/// [`super::colour::to_gamut`]; plus Y in the fourth channel) on the
/// (cos θ, path thickness) grid, row-major with cos θ along rows, as uploaded to the GPU.
#[derive(Clone, Debug)]
pub struct FilmLut {
    stack: FilmStack,
    cos_count: usize,
    path_count: usize,
    r: Vec<[f32; 4]>,
    t: Vec<[f32; 4]>,
}

impl FilmLut {
    /// The table for a film of `film_ior` with `outer_ior` on both sides (a bubble: 1.0).
    pub fn build(film_ior: f64, outer_ior: f64) -> Result<FilmLut, FilmError> {
        Self::for_stack(FilmStack::new(outer_ior, film_ior, outer_ior)?)
    }

    /// The table for any stack at the default resolution: [`LUT_COS_COUNT`] rows and
    /// [`LUT_PATH_COUNT`] columns for n_f ≤ 1.33, more for denser films, whose fringes are
    /// closer together (column spacing × n_f is held at 2.66 nm).
    pub fn for_stack(stack: FilmStack) -> Result<FilmLut, FilmError> {
        Self::build_stack(stack, LUT_COS_COUNT, path_count_for(&stack))
    }

    /// Any stack and resolution (at least 2×2).
    pub fn build_stack(
        stack: FilmStack,
        cos_count: usize,
        path_count: usize,
    ) -> Result<FilmLut, FilmError> {
        let stack = FilmStack::new(stack.outer_ior, stack.film_ior, stack.inner_ior)?;
        if cos_count < 2 || path_count < 2 || cos_count > 8192 || path_count > 8192 {
            return Err(FilmError::LutSize {
                cos_count,
                path_count,
            });
        }
        let obs = observer();
        let h = LUT_MAX_THICKNESS_NM / (path_count - 1) as f64;
        // Phase advance of e^{2iδ} per column, per wavelength: 4π n_f h / λ.
        let step: Vec<f64> = obs
            .wavelength_nm
            .iter()
            .map(|l| 4.0 * std::f64::consts::PI * stack.film_ior * h / l)
            .collect();
        let rows: Vec<Row> = (0..cos_count)
            .into_par_iter()
            .map(|i| {
                let c = row_cos(i as f64 / (cos_count - 1) as f64);
                build_row(&stack, c, path_count, &step)
            })
            .collect();
        let mut r = Vec::with_capacity(cos_count * path_count);
        let mut t = Vec::with_capacity(cos_count * path_count);
        for (rr, tt) in rows {
            r.extend(rr);
            t.extend(tt);
        }
        Ok(FilmLut {
            stack,
            cos_count,
            path_count,
            r,
            t,
        })
    }

    pub fn stack(&self) -> FilmStack {
        self.stack
    }

    /// (width = path columns, height = cos θ rows), the texture's size.
    pub fn dims(&self) -> (usize, usize) {
        (self.path_count, self.cos_count)
    }

    /// Reflected colour + Y, row-major (rows = cos θ).
    pub fn reflect_texels(&self) -> &[[f32; 4]] {
        &self.r
    }

    /// Transmitted colour + Y, row-major (rows = cos θ).
    pub fn transmit_texels(&self) -> &[[f32; 4]] {
        &self.t
    }

    /// p = d·|cos θ_f|: the coordinate of the table's second axis.
    pub fn path_thickness(&self, cos_theta: f64, thickness_nm: f64) -> f64 {
        let c = cos_theta.clamp(0.0, 1.0);
        let k = self.stack.outer_ior / self.stack.film_ior;
        let cf = (1.0 - k * k * (1.0 - c * c)).abs().sqrt();
        (thickness_nm.max(0.0) * cf).min(LUT_MAX_THICKNESS_NM)
    }

    /// The table's colour: linear in cos θ, Catmull-Rom in path thickness, and the direct
    /// integral below [`LUT_MIN_COS`]; the same arithmetic as `film_rt_lut` in
    /// shaders/film_lut.wgsl.
    pub fn lookup(&self, cos_theta: f64, thickness_nm: f64) -> FilmRgb {
        let c = if cos_theta.is_nan() {
            1.0
        } else {
            cos_theta.clamp(0.0, 1.0)
        };
        if c < LUT_MIN_COS {
            return film_rgb_integrated(&self.stack, thickness_nm.max(0.0), c);
        }
        let p = self.path_thickness(c, thickness_nm);
        let p = if p.is_nan() { 0.0 } else { p };
        let u = cos_row(c) * (self.cos_count - 1) as f64;
        let v = p / LUT_MAX_THICKNESS_NM * (self.path_count - 1) as f64;
        let (i0, fu) = split(u, self.cos_count);
        let (j0, fv) = split(v, self.path_count);
        let wts = catmull_rom(fv);
        let last = self.path_count as isize - 1;
        let at = |tex: &[[f32; 4]], ch: usize| -> f64 {
            let row = |i: usize| -> f64 {
                (0..4)
                    .map(|m| {
                        let j = (j0 as isize - 1 + m as isize).clamp(0, last) as usize;
                        wts[m] * tex[i * self.path_count + j][ch] as f64
                    })
                    .sum()
            };
            row(i0) * (1.0 - fu) + row(i0 + 1) * fu
        };
        FilmRgb {
            r: [0, 1, 2].map(|ch| at(&self.r, ch)),
            t: [0, 1, 2].map(|ch| at(&self.t, ch)),
        }
    }
}

/// Row coordinate t ∈ [0, 1] → cos θ, geometric from [`LUT_MIN_COS`] to 1: the colour's
/// curvature in cos θ grows like 1/cos²θ towards grazing, so equal ratios keep the
/// interpolation error even across the rows.
pub fn row_cos(t: f64) -> f64 {
    LUT_MIN_COS.powf(1.0 - t)
}

/// Inverse of [`row_cos`].
pub fn cos_row(cos_theta: f64) -> f64 {
    (1.0 - cos_theta.max(LUT_MIN_COS).ln() / LUT_MIN_COS.ln()).clamp(0.0, 1.0)
}

/// Catmull-Rom weights for the four taps around a fraction t. Along the thickness axis the
/// fringes are smooth but tightly packed; a cubic cuts the interpolation error about
/// fourfold over linear for the same table, which keeps the table small enough to build
/// in a few tens of milliseconds.
pub fn catmull_rom(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// One table row: reflected and transmitted texels.
type Row = (Vec<[f32; 4]>, Vec<[f32; 4]>);

/// Cell index and fraction, kept inside the grid (NaN lands on cell 0).
fn split(x: f64, n: usize) -> (usize, f64) {
    let x = if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, (n - 1) as f64)
    };
    let i = (x.floor() as usize).min(n - 2);
    (i, x - i as f64)
}

fn pack(rgb: [f64; 3]) -> [f32; 4] {
    let y = LUMA[0] * rgb[0] + LUMA[1] * rgb[1] + LUMA[2] * rgb[2];
    [rgb[0] as f32, rgb[1] as f32, rgb[2] as f32, y as f32]
}

/// One cell's R and T, gamut-mapped together (so R + T = 1 survives), as texels.
fn push_cell(r_row: &mut Vec<[f32; 4]>, t_row: &mut Vec<[f32; 4]>, r: [f64; 3], t: [f64; 3]) {
    let (r, t) = film_pair_to_gamut(r, t, LUMA);
    r_row.push(pack(r));
    t_row.push(pack(t));
}

/// One row of the table. The Fresnel amplitudes are computed once; across the row only
/// e^{2iδ} changes, advanced by a rotation per column instead of a sin/cos per cell.
fn build_row(stack: &FilmStack, c: f64, path_count: usize, step: &[f64]) -> Row {
    let obs = observer();
    let w = &obs.ap1_weight;
    let mut r_row = Vec::with_capacity(path_count);
    let mut t_row = Vec::with_capacity(path_count);

    // p = 0 is d = 0: the bare interface (the Airy sum is 0/0 there at grazing incidence).
    let bare = stack.evaluate(0.0, c, 550.0);
    let wsum: [f64; 3] = [0, 1, 2].map(|ch| w.iter().map(|wk| wk[ch]).sum());
    push_cell(
        &mut r_row,
        &mut t_row,
        wsum.map(|s| s * bare.r()),
        wsum.map(|s| s * bare.t()),
    );

    let i = stack.interfaces(c);
    let evanescent = i.nf_cos_f.im != 0.0;
    let real = i.real;

    if real {
        // Real amplitudes a = r01, b = r13, τ = t01 t13 and |z| = 1 with Re z = cos 2δ:
        // R = (a² + b² + 2ab cos 2δ)/(1 + a²b² + 2ab cos 2δ), T = flux τ²/(same).
        let a = [i.r01[0].re, i.r01[1].re];
        let b = [i.r13[0].re, i.r13[1].re];
        let tau2 = [i.t01t13[0].re.powi(2), i.t01t13[1].re.powi(2)];
        let (cs, ss): (Vec<f64>, Vec<f64>) = step.iter().map(|s| (s.cos(), s.sin())).unzip();
        let mut zc = vec![1.0f64; CIE_COUNT];
        let mut zs = vec![0.0f64; CIE_COUNT];
        for _ in 1..path_count {
            let mut acc_r = [0.0f64; 3];
            let mut acc_t = [0.0f64; 3];
            for k in 0..CIE_COUNT {
                let (c0, s0) = (zc[k], zs[k]);
                let c1 = c0 * cs[k] - s0 * ss[k];
                zs[k] = s0 * cs[k] + c0 * ss[k];
                zc[k] = c1;
                let mut rr = 0.0;
                let mut tt = 0.0;
                for pol in 0..2 {
                    let ab2 = 2.0 * a[pol] * b[pol] * c1;
                    let inv = 1.0 / (1.0 + a[pol] * a[pol] * b[pol] * b[pol] + ab2);
                    rr += (a[pol] * a[pol] + b[pol] * b[pol] + ab2) * inv;
                    tt += tau2[pol] * inv;
                }
                rr *= 0.5;
                tt *= 0.5 * i.flux;
                for ch in 0..3 {
                    acc_r[ch] += rr * w[k][ch];
                    acc_t[ch] += tt * w[k][ch];
                }
            }
            push_cell(&mut r_row, &mut t_row, acc_r, acc_t);
        }
    } else {
        // Past a critical angle: complex amplitudes, and an evanescent film (n0 > n_f)
        // damps instead of rotating. Rare rows, so the general Airy sum per cell.
        let h = LUT_MAX_THICKNESS_NM / (path_count - 1) as f64;
        for j in 1..path_count {
            let p = j as f64 * h;
            let mut acc_r = [0.0f64; 3];
            let mut acc_t = [0.0f64; 3];
            for (k, lambda) in obs.wavelength_nm.iter().enumerate() {
                let phase = 4.0 * std::f64::consts::PI * stack.film_ior * p / lambda;
                let z = if evanescent {
                    C64::real((-phase).exp())
                } else {
                    C64::cis(phase)
                };
                let res: FilmResponse = airy(&i, z);
                for ch in 0..3 {
                    acc_r[ch] += res.r() * w[k][ch];
                    acc_t[ch] += res.t() * w[k][ch];
                }
            }
            push_cell(&mut r_row, &mut t_row, acc_r, acc_t);
        }
    }
    (r_row, t_row)
}
