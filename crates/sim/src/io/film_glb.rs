//! A simulated film as binary glTF, the one layout every Bubble glb export shares
//! (`bubble simulate --export-format glb`, the window's mesh export): the mesh, or a
//! foam's region-pair sheets, with two per-vertex fields, the film thickness
//! (`_THICKNESS`, nm) and the refractive index of the vertex's bubble (`_FILM_IOR`).
//!
//! The index is per vertex rather than per file because a scene's bubbles each have
//! their own (the tracer shades each with its own table): written per vertex it
//! survives both layouts unchanged (a foam's sheets split vertices, not bubbles),
//! and a reader such as the Blender add-on groups faces by it into one material per
//! film.

use std::path::Path;

use glam::DVec3;

use super::MeshIoError;
use crate::foam::{FaceLabels, LabelledSoup};
use crate::TriangleSoup;

/// The field names (as [`super::custom_attribute_name`] spells them in the file:
/// `_THICKNESS`, `_FILM_IOR`).
pub const THICKNESS_FIELD: &str = "thickness";
pub const FILM_IOR_FIELD: &str = "film_ior";

/// The film over a mesh's vertices: its thickness, and which film (bubble) each
/// vertex belongs to with each film's refractive index, as the simulation keeps them
/// (a component per vertex, an index per component).
#[derive(Clone, Copy, Debug)]
pub struct FilmFields<'a> {
    /// Film thickness per vertex, nm.
    pub thickness_nm: &'a [f32],
    /// Film of each vertex, indexing `ior`.
    pub film_of_vertex: &'a [u32],
    /// Refractive index of each film.
    pub ior: &'a [f64],
}

impl FilmFields<'_> {
    /// The refractive index of each vertex's film ([`vertex_film_ior`]).
    pub fn vertex_ior(&self, path: &Path) -> Result<Vec<f32>, MeshIoError> {
        vertex_film_ior(path, self.film_of_vertex, self.ior)
    }
}

/// The refractive index of each vertex's film, for the file at `path`: a vertex
/// naming a film past the end of `ior` is an error (the file would otherwise claim
/// an index nobody set).
pub fn vertex_film_ior(
    path: &Path,
    film_of_vertex: &[u32],
    ior: &[f64],
) -> Result<Vec<f32>, MeshIoError> {
    film_of_vertex
        .iter()
        .enumerate()
        .map(|(v, &f)| {
            ior.get(f as usize)
                .map(|&n| n as f32)
                .ok_or_else(|| MeshIoError::InvalidOutput {
                    path: path.to_path_buf(),
                    detail: format!(
                        "vertex {v} is on film {f} of {} with a refractive index",
                        ior.len()
                    ),
                })
        })
        .collect()
}

/// Writes `soup` with its film as binary glTF: with `labels` (a foam) one primitive
/// per region pair ([`super::save_labelled_glb`], per-sheet normals, `normals`
/// unused), else one mesh ([`super::save_glb`]) with `normals` if given. Both carry
/// `_THICKNESS` and `_FILM_IOR` per vertex.
pub fn save_film_glb(
    path: &Path,
    soup: &TriangleSoup,
    labels: Option<&FaceLabels>,
    normals: Option<&[DVec3]>,
    film: &FilmFields,
) -> Result<(), MeshIoError> {
    let ior = film.vertex_ior(path)?;
    let fields: [(&str, &[f32]); 2] =
        [(THICKNESS_FIELD, film.thickness_nm), (FILM_IOR_FIELD, &ior)];
    match labels {
        Some(labels) => {
            let foam = LabelledSoup::from_parts(soup.clone(), labels.clone());
            super::save_labelled_glb(path, &foam, &fields)
        }
        None => super::save_glb(path, soup, normals, &fields),
    }
}
