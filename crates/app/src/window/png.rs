//! Window screenshots as PNG, through the `image` crate, written to a temporary file and
//! renamed so a failed save never leaves a truncated picture.

use std::path::Path;

pub fn save_rgba(path: &Path, width: u32, height: u32, rgba: &[u8]) -> std::io::Result<()> {
    use bubble_sim::io::atomic::{write_via, AtomicWriteError};
    write_via(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            rgba,
            width,
            height,
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .map_err(std::io::Error::other)
    })
    .map_err(|e| match e {
        AtomicWriteError::Io(e) | AtomicWriteError::Write(e) => e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("shot.png");
        let px: Vec<u8> = (0..4 * 3 * 2).map(|i| (i * 10) as u8).collect();
        save_rgba(&p, 3, 2, &px).unwrap();
        let back = image::open(&p).unwrap().to_rgba8();
        assert_eq!(back.dimensions(), (3, 2));
        assert_eq!(back.into_raw(), px);
    }
}
