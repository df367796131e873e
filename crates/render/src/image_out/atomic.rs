//! Write-to-temporary-then-rename, so readers never see a half-written image and a failed
//! render does not clobber the previous output.

use super::ImageOutError;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A hidden name in the target's own folder: rename is only atomic within one filesystem.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}-{k}.tmp", std::process::id()))
}

/// Runs `write` on a temporary path next to `path`, then renames it over `path`; on any
/// failure the temporary file is removed and `path` is left as it was.
pub(super) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), ImageOutError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(ImageOutError::Io {
            path: path.to_owned(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("folder '{}' does not exist", dir.display()),
            ),
        });
    }
    let tmp = temp_path(path);
    let result = write(&tmp)
        .map_err(|reason| ImageOutError::Encode {
            path: path.to_owned(),
            reason: reason.replace('\n', " "),
        })
        .and_then(|()| {
            std::fs::rename(&tmp, path).map_err(|source| ImageOutError::Io {
                path: path.to_owned(),
                source,
            })
        });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
