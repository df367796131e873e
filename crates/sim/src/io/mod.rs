//! Mesh files in and out: Wavefront OBJ, glTF 2.0 (`.gltf`/`.glb`) and COLLADA (`.dae`),
//! and foams as HGF's labelled OBJ (`NAME.obj` + `NAME_flabel.txt`).
//!
//! Readers turn a file into a [`TriangleSoup`] as faithfully as possible: they apply
//! the scene's transforms (so what you load is what a DCC tool shows) but never weld,
//! re-orient or repair; that is the halfedge mesh builder's job, which can then report
//! topological problems with full knowledge of the surface. Every reader returns
//! [`MeshIoError`] on bad input and never panics.
//!
//! Writers go through a temporary file in the destination directory followed by a
//! rename, so a crash or error never leaves a half-written mesh behind.

pub mod atomic;
mod collada;
mod error;
mod film_glb;
mod gltf_read;
mod gltf_write;
mod hgf;
mod obj;
pub mod usd;

use std::path::Path;

use glam::DVec3;

pub use error::MeshIoError;
pub use film_glb::{save_film_glb, vertex_film_ior, FilmFields, FILM_IOR_FIELD, THICKNESS_FIELD};
pub use hgf::{label_path, load_labelled_obj, save_labelled_obj};

use crate::TriangleSoup;

/// `path`'s extension in lower case ("" when it has none): formats are chosen by
/// extension, case-insensitively, everywhere in the product.
pub fn extension_lower(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// File formats the readers and writers know, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    /// Both `.gltf` (JSON) and `.glb` (binary); the reader sniffs the content.
    Gltf,
    Collada,
}

impl MeshFormat {
    /// The format implied by `path`'s extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self, MeshIoError> {
        let ext = extension_lower(path);
        match ext.as_str() {
            "obj" => Ok(Self::Obj),
            "gltf" | "glb" => Ok(Self::Gltf),
            "dae" => Ok(Self::Collada),
            _ => Err(MeshIoError::UnknownExtension {
                path: path.to_path_buf(),
                ext,
            }),
        }
    }
}

/// Reads a mesh file into a triangle soup, choosing the reader by extension.
///
/// The result has at least one triangle, only finite positions and only in-range
/// indices; duplicate positions, degenerate triangles and inconsistent orientation are
/// passed through untouched.
pub fn load_mesh(path: &Path) -> Result<TriangleSoup, MeshIoError> {
    let format = MeshFormat::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|e| MeshIoError::io(path, e))?;
    if bytes.is_empty() {
        return Err(MeshIoError::Empty {
            path: path.to_path_buf(),
        });
    }
    let soup = match format {
        MeshFormat::Obj => obj::read(path, &bytes)?,
        MeshFormat::Gltf => gltf_read::read(path, &bytes)?,
        MeshFormat::Collada => collada::read(path, &bytes)?,
    };
    check_soup(path, &soup)?;
    Ok(soup)
}

/// Reads a glTF mesh with one per-vertex scalar field stored as the custom attribute
/// [`custom_attribute_name`]`(name)` (as [`save_glb`] writes it, e.g. the film
/// thickness of `bubble simulate --export glb`): the soup and one value per soup
/// vertex. Other formats cannot carry such a field and are an error.
pub fn load_mesh_with_attribute(
    path: &Path,
    name: &str,
) -> Result<(TriangleSoup, Vec<f64>), MeshIoError> {
    if MeshFormat::from_path(path)? != MeshFormat::Gltf {
        return Err(MeshIoError::Unsupported {
            path: path.to_path_buf(),
            detail: format!(
                "a per-vertex {name} field can only be read from .glb/.gltf (write one with `bubble simulate --export glb`)"
            ),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| MeshIoError::io(path, e))?;
    if bytes.is_empty() {
        return Err(MeshIoError::Empty {
            path: path.to_path_buf(),
        });
    }
    let attr = custom_attribute_name(name);
    let (soup, values) = gltf_read::read_with(path, &bytes, Some(&attr))?;
    check_soup(path, &soup)?;
    Ok((soup, values))
}

/// Writes `soup` in the format implied by the extension (`.obj` or `.glb`).
pub fn save_mesh(
    path: &Path,
    soup: &TriangleSoup,
    normals: Option<&[DVec3]>,
) -> Result<(), MeshIoError> {
    let ext = extension_lower(path);
    match ext.as_str() {
        "obj" => save_obj(path, soup, normals),
        "glb" => save_glb(path, soup, normals, &[]),
        _ => Err(MeshIoError::UnknownExtension {
            path: path.to_path_buf(),
            ext: if ext == "gltf" || ext == "dae" {
                format!("{ext} (writing supports only .obj and .glb)")
            } else {
                ext
            },
        }),
    }
}

/// Writes a Wavefront OBJ (`v`, optional `vn`, `f`), positions at full f64 precision.
pub fn save_obj(
    path: &Path,
    soup: &TriangleSoup,
    normals: Option<&[DVec3]>,
) -> Result<(), MeshIoError> {
    check_output(path, soup, normals, &[])?;
    let text = obj::write(soup, normals);
    atomic::write(path, text.as_bytes())
}

/// Writes a binary glTF 2.0 file with one mesh in one node of the default scene.
///
/// `extra` holds per-vertex scalar fields (film thickness, ...) stored as custom
/// vertex attributes; a name is upper-cased and prefixed with `_` as glTF requires
/// for application-specific attributes (`"thickness"` → `_THICKNESS`).
pub fn save_glb(
    path: &Path,
    soup: &TriangleSoup,
    normals: Option<&[DVec3]>,
    extra: &[(&str, &[f32])],
) -> Result<(), MeshIoError> {
    check_output(path, soup, normals, extra)?;
    let bytes = gltf_write::write_glb(path, soup, normals, extra)?;
    atomic::write(path, &bytes)
}

/// Writes a labelled foam as binary glTF: one primitive per region pair, the pair
/// in the primitive's `extras` as `{"bubble_regions": [a, b]}` (normals from `a`
/// into `b`), the region count in the mesh's `extras` as `bubble_region_count`.
/// Each primitive has its own vertices with the sheet's normals and the per-vertex
/// `extra` fields (as in [`save_glb`]: `"thickness"` → `_THICKNESS`), since a border
/// vertex has one normal per sheet; [`load_labelled_gltf`] welds them back.
pub fn save_labelled_glb(
    path: &Path,
    foam: &crate::foam::LabelledSoup,
    extra: &[(&str, &[f32])],
) -> Result<(), MeshIoError> {
    check_output(path, &foam.soup, None, extra)?;
    let bytes = gltf_write::write_labelled_glb(path, foam, extra)?;
    atomic::write(path, &bytes)
}

/// Reads a `.glb`/`.gltf` written by [`save_labelled_glb`] as a validated foam, or
/// `None` when its primitives carry no `bubble_regions` (a plain mesh, for
/// [`load_mesh`]).
pub fn load_labelled_gltf(path: &Path) -> Result<Option<crate::foam::LabelledSoup>, MeshIoError> {
    let bytes = std::fs::read(path).map_err(|e| MeshIoError::io(path, e))?;
    if bytes.is_empty() {
        return Err(MeshIoError::Empty {
            path: path.to_path_buf(),
        });
    }
    gltf_read::read_labelled(path, &bytes)
}

/// Reads any mesh file as a foam, and whether it carried region labels: an OBJ with
/// HGF's `NAME_flabel.txt` beside it, or a glTF written by [`save_labelled_glb`];
/// otherwise the mesh [`load_mesh`] reads, as one bubble against the outside
/// ([`LabelledSoup::single_bubble`](crate::foam::LabelledSoup::single_bubble)).
/// Labelled files are validated; the unlabelled case is not, since an open film on
/// a wire is a legitimate mesh without being a closed bubble.
pub fn load_foam(path: &Path) -> Result<(crate::foam::LabelledSoup, bool), MeshIoError> {
    let ext = extension_lower(path);
    if ext == "obj" && label_path(path).is_file() {
        return Ok((load_labelled_obj(path)?, true));
    }
    if ext == "glb" || ext == "gltf" {
        if let Some(foam) = load_labelled_gltf(path)? {
            return Ok((foam, true));
        }
    }
    let soup = load_mesh(path)?;
    Ok((crate::foam::LabelledSoup::single_bubble(soup), false))
}

/// The glTF attribute name under which [`save_glb`] stores an extra field.
pub fn custom_attribute_name(name: &str) -> String {
    let upper = name.to_ascii_uppercase();
    if upper.starts_with('_') {
        upper
    } else {
        format!("_{upper}")
    }
}

/// Guarantees shared by all readers, checked once here rather than in each.
fn check_soup(path: &Path, soup: &TriangleSoup) -> Result<(), MeshIoError> {
    if soup.triangles.is_empty() {
        return Err(MeshIoError::NoTriangles {
            path: path.to_path_buf(),
        });
    }
    if let Some(vertex) = soup.positions.iter().position(|p| !p.is_finite()) {
        return Err(MeshIoError::NonFinite {
            path: path.to_path_buf(),
            vertex,
        });
    }
    let count = soup.positions.len();
    for (triangle, t) in soup.triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i as usize >= count) {
            return Err(MeshIoError::IndexOutOfRange {
                path: path.to_path_buf(),
                triangle,
                index: index as u64,
                count,
            });
        }
    }
    Ok(())
}

/// Refuses to write files that a reader (ours or Blender's) would reject.
fn check_output(
    path: &Path,
    soup: &TriangleSoup,
    normals: Option<&[DVec3]>,
    extra: &[(&str, &[f32])],
) -> Result<(), MeshIoError> {
    check_soup(path, soup)?;
    let invalid = |detail: String| MeshIoError::InvalidOutput {
        path: path.to_path_buf(),
        detail,
    };
    let n = soup.positions.len();
    if n > u32::MAX as usize {
        return Err(invalid(format!("{n} vertices do not fit 32-bit indices")));
    }
    if let Some(normals) = normals {
        if normals.len() != n {
            return Err(invalid(format!(
                "{} normals for {n} vertices",
                normals.len()
            )));
        }
        if let Some(i) = normals.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!("normal {i} is not finite")));
        }
    }
    let mut names = Vec::new();
    for (name, values) in extra {
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(invalid(format!(
                "attribute name {name:?} must be non-empty ASCII letters, digits or '_'"
            )));
        }
        let full = custom_attribute_name(name);
        if names.contains(&full) {
            return Err(invalid(format!("attribute {full} given twice")));
        }
        names.push(full);
        if values.len() != n {
            return Err(invalid(format!(
                "attribute {name:?} has {} values for {n} vertices",
                values.len()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "attribute {name:?} value {i} is not finite"
            )));
        }
    }
    Ok(())
}
