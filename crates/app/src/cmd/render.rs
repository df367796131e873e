//! `bubble render`: simulate a scene and path-trace it as an image sequence.
//!
//! Frame `i` shows the simulation after `i × steps_per_frame` steps (frame 0 is the
//! initial shape). `--frame-range A..B` replays the simulation from the start up to frame
//! A without rendering: the dynamics are deterministic, so machines that split one job
//! by frame ranges produce the same frames a single machine would.

use super::args::{parse_vec3, BackendArg, FilmModelArg, OutputFormat};
use anyhow::{anyhow, bail, Context, Result};
use bubble_render::env::{EnvSpec, Environment};
use bubble_render::film::FilmLut;
use bubble_render::image_out::{save_exr, save_png, Tonemap};
use bubble_render::sim_geometry::bubble_meshes;
use bubble_render::tracer::{open_tracer, Camera, RenderSettings, SceneGeometry};
use bubble_scene::scene::Scene;
use bubble_scene::world::{dynamic_props, load_props, props_move_every_step};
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

pub fn load_environment(scene: &Scene) -> Result<Environment> {
    let e = &scene.file.environment;
    let source = scene.resolve(&e.source);
    let spec = EnvSpec::parse(&source)?
        .with_rotation_deg(e.rotation_deg)
        .with_intensity(e.intensity);
    Ok(Environment::from_spec(&spec)?)
}

pub fn camera(scene: &Scene) -> Camera {
    let c = &scene.file.camera;
    let position = glam::DVec3::from(c.position).as_vec3();
    let target = glam::DVec3::from(c.target).as_vec3();
    Camera {
        position,
        target,
        up: glam::DVec3::from(c.up).as_vec3(),
        fov_y_deg: c.fov_deg as f32,
        aperture_radius: c.aperture as f32,
        focus_distance: c.focus_distance.unwrap_or(0.0) as f32,
    }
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
    let env = load_environment(&scene)?;
    let (props, ground) = load_props(&scene)?;
    let camera = camera(&scene);
    // One colour table for all films: the first bubble's IOR.
    let ior = sim.bubble_ior().first().copied().unwrap_or(1.33);
    let lut = FilmLut::build(ior, 1.0).map_err(|e| anyhow!("{}: {e}", scene.name))?;

    let mut gpu = None;
    let mut renderer = open_tracer(args.backend.into(), &mut gpu, Some(&env), lut)?;
    super::args::ensure_dir(&args.out)?;

    let frames_to_render = end - first;
    let pb = crate::progress::progress_bar(
        frames_to_render as u64 * r.spp as u64,
        "rendering",
        args.stats.as_deref() == Some("-"),
    );
    let static_props = props.len();
    let mut geometry = SceneGeometry {
        bubbles: Vec::new(),
        props,
        ground,
    };
    // The topology and wire versions the renderer's BVH was built for; None before
    // the first frame.
    let mut built_for: Option<(u64, u64)> = None;
    let (mut rays, mut render_seconds, mut rendered) = (0u64, 0.0f64, 0usize);
    let (mut bvh_ms, mut sim_ms) = (0.0f64, 0.0f64);
    let started = Instant::now();
    for frame in 0..end {
        if frame > 0 {
            let t = Instant::now();
            for _ in 0..r.steps_per_frame {
                sim.step().with_context(|| format!("frame {frame}"))?;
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
        let t = Instant::now();
        geometry.bubbles = bubble_meshes(&sim);
        // Rebuild only when remeshing changed the triangles or a wire moved;
        // otherwise refit.
        // A foam's border tubes follow its films every step.
        let version = (sim.topology_version, sim.wires_version);
        let moving = props_move_every_step(&scene, &sim);
        if built_for == Some(version) && !moving {
            renderer.update_positions(&geometry)?;
        } else {
            if moving || built_for.is_none_or(|b| b.1 != version.1) {
                geometry.props.truncate(static_props);
                geometry.props.extend(dynamic_props(&scene, &sim)?);
            }
            renderer.set_geometry(&geometry)?;
            built_for = Some(version);
        }
        bvh_ms += t.elapsed().as_secs_f64() * 1e3;
        let settings = RenderSettings {
            width: r.width,
            height: r.height,
            spp: r.spp,
            max_depth: r.max_depth,
            film_model: r.film_model,
            // A different stream per frame, so noise does not freeze in a sequence.
            seed: (r.seed as u32).wrapping_add(frame as u32),
            split_bounces: r.split_bounces,
        };
        renderer.reset();
        // A few samples per submission keeps the progress bar moving and lavapipe
        // clear of device timeouts.
        let chunk = 4u32;
        let mut done = 0;
        while done < r.spp {
            let n = chunk.min(r.spp - done);
            let s = renderer.accumulate_stats(&camera, &settings, n)?;
            rays += s.rays;
            render_seconds += s.seconds;
            done += n;
            pb.inc(n as u64);
        }
        let img = renderer.read_image()?;
        if want_exr {
            save_exr(&exr, &img)?;
        }
        if want_png {
            save_png(&png, &img, r.exposure, Tonemap::default())?;
        }
        rendered += 1;
    }
    pb.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    if let Some(video) = &args.video {
        encode_video(&args.out, video, want_png)?;
    }
    if let Some(spec) = &args.stats {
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
            "adapter": renderer.adapter(),
            "backend": renderer.kind().name(),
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
