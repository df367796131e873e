//! One error type for every reader and writer, so callers (CLI, GUI) can show a
//! single line that says which file is wrong and why, without knowing the format.

use std::path::{Path, PathBuf};

/// Why a mesh file could not be read or written. `Display` is always one line that
/// starts with the file path.
#[derive(Debug, thiserror::Error)]
pub enum MeshIoError {
    #[error("{}: no such file", .path.display())]
    NotFound { path: PathBuf },
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: file is empty", .path.display())]
    Empty { path: PathBuf },
    #[error("{}: unknown mesh file extension {ext:?} (expected .obj, .gltf, .glb or .dae)", .path.display())]
    UnknownExtension { path: PathBuf, ext: String },
    #[error("{}: Draco-compressed glTF is not supported; re-export without Draco compression", .path.display())]
    Draco { path: PathBuf },
    #[error("{}: truncated or corrupt GLB: {detail}", .path.display())]
    CorruptGlb { path: PathBuf, detail: String },
    #[error("{}: invalid glTF: {detail}", .path.display())]
    Gltf { path: PathBuf, detail: String },
    #[error("{}: invalid COLLADA: {detail}", .path.display())]
    Collada { path: PathBuf, detail: String },
    /// `line` is 1-based, the first line of a `\`-continued logical line.
    #[error("{}: line {line}: {detail}", .path.display())]
    Obj {
        path: PathBuf,
        line: usize,
        detail: String,
    },
    #[error("{}: unsupported: {detail}", .path.display())]
    Unsupported { path: PathBuf, detail: String },
    #[error("{}: no triangles", .path.display())]
    NoTriangles { path: PathBuf },
    /// `vertex` is the 0-based index into the loaded soup (for OBJ: the `v` line
    /// count minus one), i.e. after any multi-primitive concatenation.
    #[error("{}: vertex {vertex} has a non-finite coordinate", .path.display())]
    NonFinite { path: PathBuf, vertex: usize },
    #[error("{}: triangle {triangle} refers to vertex {index} but there are only {count} vertices", .path.display())]
    IndexOutOfRange {
        path: PathBuf,
        triangle: usize,
        index: u64,
        count: usize,
    },
    #[error("{}: cannot write: {detail}", .path.display())]
    InvalidOutput { path: PathBuf, detail: String },
    /// HGF's `NAME_flabel.txt` is required beside a labelled `NAME.obj`; `path` is the
    /// label file that is missing.
    #[error("{}: no such file (region labels for {})", .path.display(), .obj.display())]
    LabelsMissing { path: PathBuf, obj: PathBuf },
    /// A malformed label file; `line` is 1-based.
    #[error("{}: line {line}: {detail}", .path.display())]
    Labels {
        path: PathBuf,
        line: usize,
        detail: String,
    },
    /// Well-formed labels that break a foam invariant; `line` is the label line of the
    /// face to blame, where the invariant names one.
    #[error("{}: {}{source}", .path.display(), at_line(.line))]
    Foam {
        path: PathBuf,
        line: Option<usize>,
        #[source]
        source: crate::foam::FoamError,
    },
}

fn at_line(line: &Option<usize>) -> String {
    line.map(|l| format!("line {l}: ")).unwrap_or_default()
}

impl MeshIoError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::NotFound { path }
            | Self::Io { path, .. }
            | Self::Empty { path }
            | Self::UnknownExtension { path, .. }
            | Self::Draco { path }
            | Self::CorruptGlb { path, .. }
            | Self::Gltf { path, .. }
            | Self::Collada { path, .. }
            | Self::Obj { path, .. }
            | Self::Unsupported { path, .. }
            | Self::NoTriangles { path }
            | Self::NonFinite { path, .. }
            | Self::IndexOutOfRange { path, .. }
            | Self::InvalidOutput { path, .. }
            | Self::LabelsMissing { path, .. }
            | Self::Labels { path, .. }
            | Self::Foam { path, .. } => path,
        }
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        if source.kind() == std::io::ErrorKind::NotFound {
            Self::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            Self::Io {
                path: path.to_path_buf(),
                source,
            }
        }
    }
}

/// Third-party messages sometimes span lines; the one-line `Display` promise
/// would break without this.
pub(crate) fn one_line(s: impl std::fmt::Display) -> String {
    s.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}
