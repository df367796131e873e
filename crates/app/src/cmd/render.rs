//! `bubble render`: simulate a scene and path-trace it as an image sequence.
//!
//! Frame `i` shows the simulation after `i × steps_per_frame` steps (frame 0 is the
//! initial shape). `--frame-range A..B` replays the simulation from the start up to frame
//! A without rendering: the dynamics are deterministic, so machines that split one job
//! by frame ranges produce the same frames a single machine would.

use super::args::{parse_vec3, BackendArg, FilmModelArg, OutputFormat};
use anyhow::{bail, Context, Result};
use bubble_render::image_out::{save_exr_in, save_png_view, OutputSpace, Tonemap, View};
use bubble_scene::frames::{FrameRenderer, FrameTotals};
use bubble_scene::scene::Scene;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Clone, Debug)]
pub struct RenderArgs {
    /// Scene file (.toml), mesh file or built-in shape; default: the built-in scene.
    pub scene: Option<String>,
    /// Output directory for frame_NNNNN.png / .exr.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Number of frames (default: the scene's).
    #[arg(long, conflicts_with = "frame_range")]
    pub frames: Option<usize>,
    /// Render only frames A..B (end exclusive), e.g. for splitting a job over machines.
    #[arg(long = "frame-range", value_parser = parse_range)]
    pub frame_range: Option<(usize, usize)>,
    /// Simulation steps between frames.
    #[arg(long = "steps-per-frame")]
    pub steps_per_frame: Option<usize>,
    /// Samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    #[arg(long = "max-depth")]
    pub max_depth: Option<u32>,
    #[arg(long = "film-model", value_enum)]
    pub film_model: Option<FilmModelArg>,
    /// Environment: an .exr/.hdr file, skybox:DIR, uniform:R,G,B or sky.
    #[arg(long)]
    pub env: Option<String>,
    #[arg(long, value_enum, default_value_t = OutputFormat::Png)]
    pub format: OutputFormat,
    /// Primaries of the EXR output: srgb (linear Rec.709, default) or acescg (linear AP1);
    /// the file's `chromaticities` attribute says which.
    #[arg(long)]
    pub colorspace: Option<OutputSpace>,
    /// View transform of the PNG output: standard (sRGB, tone curve, clip) or agx.
    #[arg(long)]
    pub view: Option<View>,
    /// Exposure in stops for the PNG output.
    #[arg(long, allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Bounces that follow both reflection and transmission (0: choose one with probability ∝ luminance).
    #[arg(long = "split-bounces")]
    pub split_bounces: Option<u32>,
    /// Random seed: the same seed gives the same bytes.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Skip frames whose files already exist.
    #[arg(long)]
    pub resume: bool,
    /// Also encode the frames into a video with ffmpeg (if it is on PATH).
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// Write render statistics as JSON to FILE (`-` for stdout).
    #[arg(long)]
    pub stats: Option<String>,
    /// Camera position as X,Y,Z (overrides the scene).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub camera: Option<[f64; 3]>,
    /// Path tracer: auto (the GPU, or the CPU tracer when the only adapter is a software
    /// one such as lavapipe), gpu or cpu (needs no adapter). Same estimator either way.
    #[arg(long, value_enum, ignore_case = true, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
}

fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected A..B, got '{s}'"))?;
    let a: usize = a
        .trim()
        .parse()
        .map_err(|_| format!("bad range start in '{s}'"))?;
    let b: usize = b
        .trim()
        .parse()
        .map_err(|_| format!("bad range end in '{s}'"))?;
    if b <= a {
        return Err(format!("empty range '{s}'"));
    }
    Ok((a, b))
}

impl RenderArgs {
    fn apply_to(&self, scene: &mut Scene) {
        let r = &mut scene.file.render;
        if let Some(v) = self.frames {
            r.frames = v;
        }
        if let Some(v) = self.steps_per_frame {
            r.steps_per_frame = v;
        }
        if let Some(v) = self.spp {
            r.spp = v;
        }
        if let Some(v) = self.width {
            r.width = v;
        }
        if let Some(v) = self.height {
            r.height = v;
        }
        if let Some(v) = self.max_depth {
            r.max_depth = v;
        }
        if let Some(v) = self.film_model {
            r.film_model = v.into();
        }
        if let Some(v) = self.exposure {
            r.exposure = v;
        }
        if let Some(v) = self.colorspace {
            r.colorspace = v;
        }
        if let Some(v) = self.view {
            r.view = v;
        }
        if let Some(v) = self.split_bounces {
            r.split_bounces = v;
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = &self.env {
            scene.file.environment.source = v.clone();
        }
        if let Some(v) = self.camera {
            scene.file.camera.position = v;
        }
    }
}

pub fn frame_path(dir: &Path, frame: usize, ext: &str) -> PathBuf {
    dir.join(format!("frame_{frame:05}.{ext}"))
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let mut scene = Scene::from_arg(args.scene.as_deref())?;
    args.apply_to(&mut scene);
    let r = scene.file.render.clone();
    let (first, end) = args.frame_range.unwrap_or((0, r.frames));
    if end == 0 {
        bail!("nothing to render: --frames is 0");
    }
    let want_png = args.format.png();
    let want_exr = args.format.exr();

    // All input is checked before the GPU is touched or any output exists.
    let mut sim = bubble_scene::scene_run::build_run(&scene)?;
    let mut gpu = None;
    let mut renderer = FrameRenderer::open(&scene, &sim, args.backend.into(), &mut gpu)?;
    super::args::ensure_dir(&args.out)?;

    let frames_to_render = end - first;
    let pb = crate::progress::progress_bar(
        frames_to_render as u64 * r.spp as u64,
        "rendering",
        args.stats.as_deref() == Some("-"),
    );
    let mut sim_ms = 0.0f64;
    let started = Instant::now();
    for frame in 0..end {
        if frame > 0 {
            let t = Instant::now();
            for _ in 0..r.steps_per_frame {
                sim.advance().with_context(|| format!("frame {frame}"))?;
            }
            sim_ms += t.elapsed().as_secs_f64() * 1e3;
        }
        if frame < first {
            continue;
        }
        let png = frame_path(&args.out, frame, "png");
        let exr = frame_path(&args.out, frame, "exr");
        if args.resume && (!want_png || png.exists()) && (!want_exr || exr.exists()) {
            pb.inc(r.spp as u64);
            continue;
        }
        let img = renderer.render(&sim, frame, |n| pb.inc(n as u64))?;
        if want_exr {
            save_exr_in(&exr, &img, r.colorspace)?;
        }
        if want_png {
            save_png_view(&png, &img, r.exposure, r.view, Tonemap::default())?;
        }
    }
    pb.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    if let Some(video) = &args.video {
        encode_video(&args.out, video, want_png)?;
    }
    if let Some(spec) = &args.stats {
        let FrameTotals {
            frames: rendered,
            rays,
            render_seconds,
            bvh_update_ms: bvh_ms,
        } = renderer.totals;
        let json = serde_json::json!({
            "frames": rendered,
            "width": r.width,
            "height": r.height,
            "spp": r.spp,
            "seconds": seconds,
            "render_seconds": render_seconds,
            "seconds_per_frame": if rendered > 0 { render_seconds / rendered as f64 } else { 0.0 },
            "rays": rays,
            "mrays_per_s": if render_seconds > 0.0 { rays as f64 / render_seconds / 1e6 } else { 0.0 },
            "bvh_update_ms": bvh_ms,
            "simulation_ms": sim_ms,
            "triangles": sim.triangles().len(),
            "adapter": renderer.tracer().adapter(),
            "backend": renderer.tracer().kind().name(),
        });
        write_json(spec, &json)?;
    }
    Ok(())
}

/// Writes a JSON document to FILE (atomically) or stdout (`-`).
pub fn write_json(spec: &str, json: &serde_json::Value) -> Result<()> {
    if spec == "-" {
        println!("{json}");
        return Ok(());
    }
    let dest = PathBuf::from(spec);
    bubble_sim::io::atomic::write_bytes(&dest, format!("{json}\n").as_bytes())
        .with_context(|| format!("{}: cannot write stats", dest.display()))
}

/// Encodes `frame_%05d.png` with ffmpeg if it is installed.
fn encode_video(dir: &Path, video: &Path, have_png: bool) -> Result<()> {
    if !have_png {
        bail!("--video needs PNG frames (use --format png or both)");
    }
    let probe = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output();
    if probe.is_err() {
        bail!(
            "{}: ffmpeg is not on PATH, so no video was made (the frames are in {}; install ffmpeg, e.g. `apt-get install ffmpeg`)",
            video.display(),
            dir.display()
        );
    }
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate", "24", "-i"])
        .arg(dir.join("frame_%05d.png"))
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p"])
        .arg(video)
        .status()
        .with_context(|| format!("{}: cannot run ffmpeg", video.display()))?;
    if !status.success() {
        bail!("{}: ffmpeg failed ({status})", video.display());
    }
    Ok(())
}
