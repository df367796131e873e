use std::path::PathBuf;
use thiserror::Error;

/// Why an environment could not be made. Every message is one line that names the
/// file (or spec) and the problem, so the CLI can print it as is.
#[derive(Debug, Error)]
pub enum EnvError {
    #[error("environment '{}': file not found", path.display())]
    Missing { path: PathBuf },
    #[error("environment '{}': cannot read it: {reason}", path.display())]
    Unreadable { path: PathBuf, reason: String },
    #[error(
        "environment '{}': unsupported extension '{ext}' (use .exr, .hdr, .png, .jpg or skybox:DIR)",
        path.display()
    )]
    UnknownFormat { path: PathBuf, ext: String },
    #[error("environment '{}': needs R, G and B channels, found [{found}]", path.display())]
    Channels { path: PathBuf, found: String },
    #[error("environment '{}': pixel ({x}, {y}) is not a finite number", path.display())]
    NonFinite { path: PathBuf, x: usize, y: usize },
    #[error("environment '{}': image is empty (0 pixels)", path.display())]
    Empty { path: PathBuf },
    #[error("skybox '{}': no face image '{face}' (.png, .jpg, .exr or .hdr)", dir.display())]
    MissingFace { dir: PathBuf, face: String },
    #[error("skybox '{}': {reason}", dir.display())]
    BadSkybox { dir: PathBuf, reason: String },
    #[error("environment spec '{spec}': {reason}")]
    BadSpec { spec: String, reason: String },
    #[error("environment: {reason}")]
    Invalid { reason: String },
}
