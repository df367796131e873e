//! Argument value parsers shared by several subcommands.

use anyhow::{anyhow, Result};

/// `X,Y,Z` → three finite numbers.
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z, got '{s}'"));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("'{p}' is not a finite number"))?;
    }
    Ok(v)
}

/// Makes sure a directory exists, with a one-line error naming it.
pub fn ensure_dir(dir: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow!("{}: cannot create directory: {e}", dir.display()))
}

/// Which path tracer `bubble render` runs (`bubble_render::tracer::Backend` on the
/// command line).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// The GPU tracer on a real GPU, the CPU tracer where the only adapter is a software
    /// rasteriser (lavapipe runs the WGSL tracer several times slower than the same cores
    /// run the CPU tracer).
    Auto,
    Gpu,
    Cpu,
}

impl From<BackendArg> for bubble_render::tracer::Backend {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Auto => Self::Auto,
            BackendArg::Gpu => Self::Gpu,
            BackendArg::Cpu => Self::Cpu,
        }
    }
}

/// `--film-model` (`bubble_render::tracer::FilmModel` on the command line).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FilmModelArg {
    Lut,
    Rgb3,
    Spectral,
}

impl From<FilmModelArg> for bubble_render::tracer::FilmModel {
    fn from(m: FilmModelArg) -> Self {
        match m {
            FilmModelArg::Lut => Self::Lut,
            FilmModelArg::Rgb3 => Self::Rgb3,
            FilmModelArg::Spectral => Self::Spectral,
        }
    }
}

/// `--format`: which image files each frame is written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OutputFormat {
    Png,
    Exr,
    Both,
}

impl OutputFormat {
    pub fn png(self) -> bool {
        self != OutputFormat::Exr
    }
    pub fn exr(self) -> bool {
        self != OutputFormat::Png
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bubble_render::tracer::FilmModel;
    use clap::ValueEnum;

    /// The render options are parsed once, into enums: a bad film model in a scene file is
    /// an error naming the file and line, and the CLI spellings map onto the library's.
    #[test]
    fn render_options_are_typed() {
        let e =
            bubble_scene::scene::parse_scene_text("[render]\nfilm_model = \"rgb4\"\n", "f.toml")
                .unwrap_err();
        let msg = format!("{e:#}");
        assert!(
            msg.starts_with("f.toml: malformed scene at line 2"),
            "{msg}"
        );
        assert!(msg.contains("rgb3"), "{msg}");
        let ok = bubble_scene::scene::parse_scene_text(
            "[render]\nfilm_model = \"spectral\"\n",
            "f.toml",
        );
        assert_eq!(ok.unwrap().render.film_model, FilmModel::Spectral);
        let film = |s| FilmModel::from(FilmModelArg::from_str(s, false).unwrap());
        assert_eq!(film("rgb3"), FilmModel::Rgb3);
        assert_eq!(
            bubble_render::tracer::Backend::from(BackendArg::from_str("GPU", true).unwrap()),
            bubble_render::tracer::Backend::Gpu
        );
        let f = |s| OutputFormat::from_str(s, false).unwrap();
        assert_eq!((f("png").png(), f("png").exr()), (true, false));
        assert_eq!((f("exr").png(), f("exr").exr()), (false, true));
        assert_eq!((f("both").png(), f("both").exr()), (true, true));
    }
}
