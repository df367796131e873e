//! From R(λ), T(λ) to the RGB a renderer multiplies by: the three-wavelength shortcut of Sun, Hu & Lyu's CS184 bubble demo (2025)
//! and the full spectral integral it approximates.

use std::fmt;
use std::str::FromStr;

use super::cie::{observer, CIE_COUNT};
use super::optics::{FilmResponse, FilmStack};
use super::FilmError;
use crate::colour::{film_pair_to_gamut, AP1_LUMINANCE};

/// The `rgb3` wavelengths (red, green, blue), nm. They are the usual laser-line-like
/// picks near the peaks of the sRGB primaries' spectral sensitivities; any such trio
/// aliases once the film is thicker than a few hundred nm.
pub const RGB3_WAVELENGTHS_NM: [f64; 3] = [650.0, 550.0, 450.0];

/// How a film's spectral response becomes colour. Every place that renders a film takes one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColourModel {
    /// R and T at [`RGB3_WAVELENGTHS_NM`] used directly as RGB (Sun, Hu & Lyu's CS184 bubble demo (2025)).
    Rgb3,
    /// R and T integrated over 380–780 nm against CIE 1931 2° under D65, from a table.
    #[default]
    Lut,
    /// Per-wavelength evaluation, for a hero-wavelength spectral path tracer.
    Spectral,
}

impl ColourModel {
    pub const ALL: [ColourModel; 3] = [ColourModel::Rgb3, ColourModel::Lut, ColourModel::Spectral];

    pub fn name(self) -> &'static str {
        match self {
            ColourModel::Rgb3 => "rgb3",
            ColourModel::Lut => "lut",
            ColourModel::Spectral => "spectral",
        }
    }
}

impl fmt::Display for ColourModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ColourModel {
    type Err = FilmError;
    fn from_str(s: &str) -> Result<Self, FilmError> {
        ColourModel::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| FilmError::UnknownModel(s.to_string()))
    }
}

/// Reflectance and transmittance of a film in the working space (ACEScg / AP1 linear, see
/// `crate::colour`): the factors a path tracer applies to reflected and transmitted
/// radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilmRgb {
    pub r: [f64; 3],
    pub t: [f64; 3],
}

/// R(λ) and T(λ) on the 5 nm CIE grid: the spectrum the colour integrals use.
pub fn film_spectrum(
    stack: &FilmStack,
    thickness_nm: f64,
    cos_theta: f64,
) -> [FilmResponse; CIE_COUNT] {
    let obs = observer();
    obs.wavelength_nm
        .map(|lambda| stack.evaluate(thickness_nm, cos_theta, lambda))
}

/// The colour of reflected and transmitted D65 light as `shared/README.md` defines it (5 nm
/// sums from 380 to 780 nm, perfect reflector at Y = 1), in AP1 rather than linear sRGB
/// (XYZ → AP1 by `Observer::xyz_to_working`), before any gamut mapping.
pub fn film_ap1_unmapped(stack: &FilmStack, thickness_nm: f64, cos_theta: f64) -> FilmRgb {
    let obs = observer();
    let mut out = FilmRgb::default();
    for k in 0..CIE_COUNT {
        let res = stack.evaluate(thickness_nm, cos_theta, obs.wavelength_nm[k]);
        let (r, t) = (res.r(), res.t());
        for c in 0..3 {
            out.r[c] += r * obs.ap1_weight[k][c];
            out.t[c] += t * obs.ap1_weight[k][c];
        }
    }
    out
}

/// The working-space film colour the renderer uses: [`film_ap1_unmapped`] brought into the
/// physical range by [`to_gamut`].
pub fn film_rgb_integrated(stack: &FilmStack, thickness_nm: f64, cos_theta: f64) -> FilmRgb {
    to_gamut(film_ap1_unmapped(stack, thickness_nm, cos_theta))
}

/// A film colour with every channel of R and T ≥ 0 (so ≤ 1 for a lossless film): the
/// rare colour outside AP1 is desaturated toward the grey of the same luminance, R and T by
/// the same factor so that R + T = 1 still holds per channel
/// (`crate::colour::film_pair_to_gamut`). AP1 holds every colour in the shared
/// colour-science table, so this only ever touches near-grazing, near-spectral colours.
pub fn to_gamut(f: FilmRgb) -> FilmRgb {
    let (r, t) = film_pair_to_gamut(f.r, f.t, AP1_LUMINANCE);
    FilmRgb { r, t }
}

/// The three-wavelength model: R and T at three wavelengths taken as the three channels
/// (of the working space; they are reflectances in [0, 1], so no mapping is needed).
pub fn film_rgb_rgb3(stack: &FilmStack, thickness_nm: f64, cos_theta: f64) -> FilmRgb {
    let mut out = FilmRgb::default();
    for (c, lambda) in RGB3_WAVELENGTHS_NM.into_iter().enumerate() {
        let res = stack.evaluate(thickness_nm, cos_theta, lambda);
        out.r[c] = res.r();
        out.t[c] = res.t();
    }
    out
}

/// A film's colour under a chosen model, holding the table when the model needs one.
pub struct FilmColourer {
    model: ColourModel,
    stack: FilmStack,
    lut: Option<super::lut::FilmLut>,
}

impl FilmColourer {
    pub fn new(model: ColourModel, stack: FilmStack) -> Result<Self, FilmError> {
        let stack = FilmStack::new(stack.outer_ior, stack.film_ior, stack.inner_ior)?;
        let lut = match model {
            ColourModel::Lut => Some(super::lut::FilmLut::for_stack(stack)?),
            _ => None,
        };
        Ok(Self { model, stack, lut })
    }

    pub fn model(&self) -> ColourModel {
        self.model
    }

    /// Working-space (AP1) R and T. `spectral` gives what a converged spectral render gives: the
    /// full integral.
    pub fn rgb(&self, thickness_nm: f64, cos_theta: f64) -> FilmRgb {
        match (&self.lut, self.model) {
            (Some(lut), _) => lut.lookup(cos_theta, thickness_nm),
            (None, ColourModel::Rgb3) => film_rgb_rgb3(&self.stack, thickness_nm, cos_theta),
            (None, _) => film_rgb_integrated(&self.stack, thickness_nm, cos_theta),
        }
    }

    /// [`FilmColourer::rgb`] in linear Rec.709 (sRGB primaries), exactly (a colour outside
    /// Rec.709 keeps its negative channel): what `bubble film --rgb` prints and the film
    /// plot draws.
    pub fn rgb_rec709(&self, thickness_nm: f64, cos_theta: f64) -> FilmRgb {
        let f = self.rgb(thickness_nm, cos_theta);
        let m = crate::colour::ap1_to_rec709();
        FilmRgb {
            r: crate::colour::spaces::apply(m, f.r),
            t: crate::colour::spaces::apply(m, f.t),
        }
    }
}
