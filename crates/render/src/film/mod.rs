//! Thin-film interference for soap films.
//!
//! [`optics`] is the f64 reference (Fresnel coefficients summed by Airy's formula, Born &
//! Wolf); [`colour`]
//! turns spectra into the working space (ACEScg / AP1, `crate::colour`) with the CIE tables
//! in [`cie`].

pub mod cie;
pub mod colour;
mod complex;
pub mod gpu;
pub mod lut;
pub mod lut_set;
pub mod optics;
pub mod plot;
pub mod shaders;
pub mod spectral;

pub use colour::{
    film_ap1_unmapped, film_rgb_integrated, film_rgb_rgb3, ColourModel, FilmColourer, FilmRgb,
    RGB3_WAVELENGTHS_NM,
};
pub use gpu::{film_lut_bind_group_layout, FilmLutGpu, FilmLutParams, FILM_BIND_GROUP};
pub use lut::{FilmLut, LUT_COS_COUNT, LUT_MAX_THICKNESS_NM, LUT_MIN_COS, LUT_PATH_COUNT};
pub use lut_set::{FilmLuts, MAX_FILMS};
pub use optics::{FilmResponse, FilmStack};

use thiserror::Error;

#[derive(Debug, Error)]
pub enum FilmError {
    #[error("film: the {which} refractive index must be a positive finite number, got {value}")]
    BadIor { which: &'static str, value: f64 },
    #[error("{file}: line {line} is not `wavelength_nm,value…` on the 380–780 nm 5 nm grid")]
    BadTable { file: &'static str, line: usize },
    #[error("{file}: expected 81 rows (380–780 nm every 5 nm), found {rows}")]
    TableSize { file: &'static str, rows: usize },
    #[error("film: unknown colour model '{0}' (expected lut, rgb3 or spectral)")]
    UnknownModel(String),
    #[error("film LUT: {cos_count}×{path_count} is not a usable size (2 to 8192 each way)")]
    LutSize { cos_count: usize, path_count: usize },
    #[error("film: {count} distinct film refractive indices, at most {max} are supported")]
    TooManyFilms { count: usize, max: usize },
    #[error("film GPU evaluation failed: {0}")]
    Gpu(String),
    #[error("film plot: {0}")]
    BadPlot(String),
    #[error("{path}: cannot write the film plot: {message}")]
    PlotIo { path: String, message: String },
}
