//! `bubble view`: the interactive window.

use crate::window;
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Default, Clone)]
pub struct ViewArgs {
    /// Scene file (.toml), mesh file or built-in shape; default: the built-in scene.
    pub scene: Option<String>,
    /// Scripted session for tests and benchmarks: play, toggle the wireframe and path
    /// tracing over SECONDS, print frame rates, save --screenshot and exit.
    #[arg(long, value_name = "SECONDS")]
    pub autotest: Option<f32>,
    /// Where --autotest saves its screenshot (PNG).
    #[arg(long, value_name = "FILE", requires = "autotest")]
    pub screenshot: Option<PathBuf>,
    /// Initial window size as WIDTHxHEIGHT (points).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<[f32; 2]>,
}

fn parse_size(s: &str) -> Result<[f32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got '{s}'"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| *x >= 64.0 && *x <= 16384.0)
            .ok_or_else(|| format!("bad size '{s}' (each side 64..16384)"))
    };
    Ok([p(w)?, p(h)?])
}

pub fn run(args: &ViewArgs) -> Result<()> {
    window::run(window::Options {
        scene: args.scene.clone(),
        autotest: args.autotest,
        screenshot: args.screenshot.clone(),
        size: args.size,
    })
}
