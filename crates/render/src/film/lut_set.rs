//! One film table per distinct film of a scene: each `[[bubble]]` carries its own film
//! refractive index, and a bubble's colour is that film's, not the first bubble's.
//!
//! All tables share one size (the column count the densest film needs, see
//! [`FilmLut::for_stack`]), so the GPU reads them as one texture with the tables stacked
//! by rows (`film_rt_lut_layer` in shaders/film_lut.wgsl) and the CPU reads each table as
//! that texture's rows. Films of equal index share a table: a scene of many bubbles of
//! one liquid holds one table, as before (≈ 0.8 MB per table at the default size).

use super::lut::{path_count_for, FilmLut, LUT_COS_COUNT};
use super::optics::FilmStack;
use super::FilmError;

/// The most distinct films a scene may have (the stacked texture stays within 8192 rows).
pub const MAX_FILMS: usize = 128;

/// The tables of a scene's distinct films, in order of first appearance; a film's index
/// in this list is what the tracer stores per triangle.
#[derive(Clone, Debug)]
pub struct FilmLuts {
    luts: Vec<FilmLut>,
}

impl FilmLuts {
    /// One table per distinct value of `film_iors` (each a film in `outer_ior` on both
    /// sides, as a bubble is in air); none given means the default film, n = 1.33.
    pub fn build(film_iors: &[f64], outer_ior: f64) -> Result<FilmLuts, FilmError> {
        let mut distinct: Vec<f64> = Vec::new();
        for &n in film_iors {
            if !distinct.contains(&n) {
                distinct.push(n);
            }
        }
        if distinct.is_empty() {
            distinct.push(1.33);
        }
        if distinct.len() > MAX_FILMS {
            return Err(FilmError::TooManyFilms {
                count: distinct.len(),
                max: MAX_FILMS,
            });
        }
        let stacks = distinct
            .iter()
            .map(|&n| FilmStack::new(outer_ior, n, outer_ior))
            .collect::<Result<Vec<_>, _>>()?;
        let cols = stacks.iter().map(path_count_for).max().unwrap_or(2);
        let luts = stacks
            .into_iter()
            .map(|s| FilmLut::build_stack(s, LUT_COS_COUNT, cols))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(FilmLuts { luts })
    }

    /// Tables of equal size, one per film index.
    pub fn luts(&self) -> &[FilmLut] {
        &self.luts
    }

    /// The film refractive index of each table.
    pub fn film_iors(&self) -> Vec<f32> {
        self.luts
            .iter()
            .map(|l| l.stack().film_ior as f32)
            .collect()
    }
}

/// A single table: the one film every bubble gets.
impl From<FilmLut> for FilmLuts {
    fn from(lut: FilmLut) -> Self {
        FilmLuts { luts: vec![lut] }
    }
}
