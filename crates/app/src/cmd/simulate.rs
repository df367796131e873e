//! `bubble simulate`: run the soap-film dynamics, with per-step stats and mesh exports.

use super::args::parse_vec3;
use anyhow::{Context, Result};
use bubble_scene::scene::Scene;
use bubble_sim::dynamics::{Dt, Integrator, VolumeCorrection};
use bubble_sim::run::SimRun;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Clone, Debug)]
pub struct SimulateArgs {
    /// Scene file (.toml), mesh file (.glb/.gltf/.dae/.obj) or built-in shape
    /// (icosphere:N, cube:N); default: the built-in scene.
    pub scene: Option<String>,
    /// Number of steps (default: the scene's, else 200).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Time step in seconds, or `auto` for a stable step from the shortest edge.
    #[arg(long, value_parser = <Dt as std::str::FromStr>::from_str)]
    pub dt: Option<Dt>,
    #[arg(long, value_parser = PossibleValuesParser::new(Integrator::NAMES)
        .map(|s| s.parse::<Integrator>().expect("one of Integrator::NAMES")))]
    pub integrator: Option<Integrator>,
    #[arg(long = "volume-correction", value_parser = PossibleValuesParser::new(VolumeCorrection::NAMES)
        .map(|s| s.parse::<VolumeCorrection>().expect("one of VolumeCorrection::NAMES")))]
    pub volume_correction: Option<VolumeCorrection>,
    /// Surface tension σ.
    #[arg(long = "surface-tension")]
    pub surface_tension: Option<f64>,
    /// Velocity damping rate in 1/s.
    #[arg(long)]
    pub damping: Option<f64>,
    /// Gravity as X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub gravity: Option<[f64; 3]>,
    /// Remesh every K steps (0 turns remeshing off).
    #[arg(long = "remesh-every")]
    pub remesh_every: Option<usize>,
    /// Outer iterations per remeshing.
    #[arg(long = "remesh-iterations")]
    pub remesh_iterations: Option<usize>,
    /// Target edge length for remeshing (default: the initial mean edge length).
    #[arg(long = "target-edge")]
    pub target_edge: Option<f64>,
    /// Directory for mesh exports (`frame_NNNNN.obj` or `.glb`, with a foam's
    /// borders and a film's wires as `frame_NNNNN_borders.glb`/`_wires.glb`, or one
    /// `sequence.usda` with a time sample per exported frame).
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Export every K steps (the final state is always exported).
    #[arg(long = "export-every", default_value_t = 10)]
    pub export_every: usize,
    #[arg(long = "export-format", value_parser = ["obj", "glb", "usd"], default_value = "obj")]
    pub export_format: String,
    /// Write one JSON object per step to FILE (`-` for stdout).
    #[arg(long)]
    pub stats: Option<String>,
}

impl SimulateArgs {
    /// Command-line options override the scene file's [simulation] table.
    pub fn apply_to(&self, scene: &mut Scene) {
        let s = &mut scene.file.simulation;
        if let Some(dt) = self.dt {
            s.dt = dt;
        }
        if let Some(v) = self.integrator {
            s.integrator = v;
        }
        if let Some(v) = self.volume_correction {
            s.volume_correction = v;
        }
        if let Some(v) = self.surface_tension {
            s.surface_tension = v;
        }
        if let Some(v) = self.damping {
            s.damping = v;
        }
        if let Some(v) = self.gravity {
            s.gravity = v;
        }
        if let Some(v) = self.remesh_every {
            s.remesh_every = v;
        }
        if let Some(v) = self.remesh_iterations {
            s.remesh_iterations = v;
        }
        if let Some(v) = self.target_edge {
            s.target_edge = Some(v);
        }
        if let Some(v) = self.steps {
            s.steps = Some(v);
        }
    }
}

/// Stats go to a temporary file that is renamed when the run ends, so a reader never
/// sees a half-written file from a run that is still going or was killed.
enum StatsSink {
    Stdout,
    File {
        tmp: PathBuf,
        dest: PathBuf,
        out: std::io::BufWriter<std::fs::File>,
    },
}

impl StatsSink {
    fn open(spec: &str) -> Result<Self> {
        if spec == "-" {
            return Ok(Self::Stdout);
        }
        let dest = PathBuf::from(spec);
        let tmp = bubble_sim::io::atomic::temp_path(&dest);
        let f = std::fs::File::create(&tmp)
            .with_context(|| format!("{}: cannot create stats file", dest.display()))?;
        Ok(Self::File {
            tmp,
            dest,
            out: std::io::BufWriter::new(f),
        })
    }

    fn line(&mut self, v: &serde_json::Value) -> Result<()> {
        match self {
            Self::Stdout => {
                let mut o = std::io::stdout().lock();
                writeln!(o, "{v}")?;
            }
            Self::File { out, dest, .. } => writeln!(out, "{v}")
                .with_context(|| format!("{}: cannot write stats", dest.display()))?,
        }
        Ok(())
    }

    fn finish(self) -> Result<()> {
        if let Self::File { tmp, dest, mut out } = self {
            out.flush()
                .with_context(|| format!("{}: cannot write stats", dest.display()))?;
            drop(out);
            std::fs::rename(&tmp, &dest)
                .with_context(|| format!("{}: cannot write stats", dest.display()))?;
        }
        Ok(())
    }

    /// Removes the temporary file of a run that produced nothing worth keeping.
    fn abandon(self) {
        if let Self::File { tmp, .. } = self {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    let mut scene = Scene::from_arg(args.scene.as_deref())?;
    args.apply_to(&mut scene);
    let steps = scene.file.simulation.steps.unwrap_or(200);
    // Everything that can fail on input is checked before any output exists.
    let mut run = bubble_scene::scene_run::build_run(&scene)?;
    if let Some(dir) = &args.export {
        super::args::ensure_dir(dir)?;
    }
    let mut exports = args
        .export
        .as_deref()
        .map(|dir| Exports::new(dir, &args.export_format, &scene, &run))
        .transpose()?;
    let mut stats = match &args.stats {
        Some(s) => Some(StatsSink::open(s)?),
        None => None,
    };
    let progress = crate::progress::progress_bar(
        steps as u64,
        "simulating",
        args.stats.as_deref() == Some("-"),
    );
    let export_every = args.export_every.max(1);
    let mut failure = None;
    for i in 0..steps {
        // An exported step's film belongs to its surface, and so does its stats line.
        if args.export.is_some() && ((i + 1) % export_every == 0 || i + 1 == steps) {
            run.advance_film_next_step();
        }
        // The stats line's measurements cost more than a foam's step: only when
        // one is written.
        let stepped = match stats.as_mut() {
            Some(s) => run.step().map(|record| s.line(&record.to_json())),
            None => run.advance().map(|_| Ok(())),
        };
        match stepped {
            Ok(written) => {
                written?;
                if let Some(e) = exports.as_mut() {
                    if (i + 1) % export_every == 0 && i + 1 != steps {
                        e.frame(&mut run)?;
                    }
                }
            }
            Err(e) => {
                failure = Some(anyhow::Error::from(e));
                break;
            }
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    // The final (or last good) state is always exported.
    if let Some(mut e) = exports {
        e.frame(&mut run)?;
        e.finish()?;
    }
    match (failure, stats) {
        (Some(e), Some(s)) if run.steps_done() == 0 => {
            s.abandon();
            Err(e)
        }
        (Some(e), s) => {
            if let Some(s) = s {
                s.finish()?;
            }
            Err(e)
        }
        (None, s) => {
            if let Some(s) = s {
                s.finish()?;
            }
            Ok(())
        }
    }
}

/// Where exported frames go: a file per frame (OBJ, glTF) or one USD layer that
/// collects them as time samples and is written at the end.
enum Exports<'a> {
    Files {
        dir: &'a Path,
        format: &'a str,
        scene: &'a Scene,
    },
    Usd(bubble_sim::io::usd::UsdSequence),
}

impl<'a> Exports<'a> {
    fn new(dir: &'a Path, format: &'a str, scene: &'a Scene, run: &SimRun) -> Result<Self> {
        Ok(if format == "usd" {
            Exports::Usd(bubble_sim::io::usd::UsdSequence::create(
                &dir.join(USD_SEQUENCE),
                run.is_foam(),
            )?)
        } else {
            Exports::Files { dir, format, scene }
        })
    }

    fn frame(&mut self, run: &mut SimRun) -> Result<()> {
        match self {
            Exports::Files { dir, format, scene } => {
                if run.export(dir, format)? && *format == "glb" {
                    // A foam's borders and a film's wires beside the frame, for importers.
                    for (part, soup) in bubble_scene::world::prop_exports(scene, run)? {
                        let path = dir.join(format!("frame_{:05}_{part}.glb", run.steps_done()));
                        bubble_sim::io::save_glb(&path, &soup, None, &[])?;
                    }
                }
            }
            Exports::Usd(seq) => {
                run.export_usd(seq)?;
            }
        };
        Ok(())
    }

    fn finish(self) -> Result<()> {
        if let Exports::Usd(seq) = self {
            // Every bubble popped before the first export: nothing to show.
            if seq.frames() > 0 {
                seq.finish()?;
            }
        }
        Ok(())
    }
}

/// The USD layer's name inside `--export DIR`.
pub const USD_SEQUENCE: &str = "sequence.usda";
