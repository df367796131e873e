//! Images go through the product's one write-then-rename helper
//! (`bubble_sim::io::atomic`), so readers never see a half-written frame and a failed
//! render does not clobber the previous output.

use super::ImageOutError;
use bubble_sim::io::atomic::{write_via, AtomicWriteError};
use std::path::Path;

/// Runs `write` on a temporary path next to `path`, then renames it over `path`; on any
/// failure the temporary file is removed and `path` is left as it was.
pub(super) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), ImageOutError> {
    write_via(path, write).map_err(|e| match e {
        AtomicWriteError::Io(source) => ImageOutError::Io {
            path: path.to_owned(),
            source,
        },
        AtomicWriteError::Write(reason) => ImageOutError::Encode {
            path: path.to_owned(),
            reason: reason.replace('\n', " "),
        },
    })
}
