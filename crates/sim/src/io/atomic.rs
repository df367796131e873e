//! Write-then-rename, so readers (and users) only ever see complete files and a failed
//! write leaves the previous file as it was. The one implementation every output of the
//! product goes through (meshes here, images in bubble-render, stats and screenshots in
//! the app).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::MeshIoError;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Why [`write_via`] failed: the caller's writer, or the file system around it.
#[derive(Debug)]
pub enum AtomicWriteError<E> {
    /// The target's folder is missing, or the rename failed.
    Io(std::io::Error),
    /// The writer given to [`write_via`] failed.
    Write(E),
}

/// A hidden, unique sibling of `path`. It lives in the same directory because rename is
/// only atomic within one file system.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let unique = format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    );
    path.with_file_name(unique)
}

/// Runs `write` on a temporary sibling of `path`, then renames it over `path`. On any
/// failure the temporary file is removed and `path` is untouched.
pub fn write_via<E>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), AtomicWriteError<E>> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(AtomicWriteError::Io(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("folder '{}' does not exist", dir.display()),
        )));
    }
    let tmp = temp_path(path);
    let result = write(&tmp)
        .map_err(AtomicWriteError::Write)
        .and_then(|()| std::fs::rename(&tmp, path).map_err(AtomicWriteError::Io));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically, synced to disk before the rename.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_via(path, |tmp| write_synced(tmp, bytes)).map_err(|e| match e {
        AtomicWriteError::Io(e) | AtomicWriteError::Write(e) => e,
    })
}

pub(crate) fn write(path: &Path, bytes: &[u8]) -> Result<(), MeshIoError> {
    write_bytes(path, bytes).map_err(|e| MeshIoError::io(path, e))
}

fn write_synced(tmp: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)?;
    file.write_all(bytes)?;
    file.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_bytes(&path, b"old").unwrap();
        let r = write_via(&path, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err::<(), _>(std::io::Error::other("encoder failed"))
        });
        assert!(matches!(r, Err(AtomicWriteError::Write(_))));
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        write_bytes(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let missing = dir.path().join("no/such/dir/b.txt");
        assert!(write_bytes(&missing, b"x").is_err());
    }
}
