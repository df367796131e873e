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

/// Which path tracer `bubble render` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendArg {
    /// The GPU tracer on a real GPU, the CPU tracer where the only adapter is a software
    /// rasteriser (lavapipe runs the WGSL tracer several times slower than the same cores
    /// run the CPU tracer).
    Auto,
    Gpu,
    Cpu,
}

pub fn parse_backend(s: &str) -> Result<BackendArg, String> {
    match s.to_ascii_lowercase().as_str() {
        "auto" => Ok(BackendArg::Auto),
        "gpu" => Ok(BackendArg::Gpu),
        "cpu" => Ok(BackendArg::Cpu),
        _ => Err(format!("'{s}' is not a backend (auto, gpu or cpu)")),
    }
}
