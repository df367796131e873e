//! `bubble render`: simulate a scene and path-trace it as an image sequence.
//!
//! Frame `i` shows the simulation after `i × steps_per_frame` steps (frame 0 is the
//! initial shape). `--frame-range A..B` replays the simulation from the start up to frame
//! A without rendering: the dynamics are deterministic, so machines that split one job
//! by frame ranges produce the same frames a single machine would.

use super::args::{parse_vec3, BackendArg, FilmModelArg, OutputFormat};
use crate::scene::Scene;
use crate::sim_setup::{self, SimRun};
use anyhow::{anyhow, bail, Context, Result};
use bubble_render::env::{EnvSpec, Environment};
use bubble_render::film::FilmLut;
use bubble_render::image_out::{save_exr, save_png, Tonemap};
use bubble_render::tracer::{
    open_tracer, BubbleMesh, Camera, GroundPlane, Material, PropMesh, RenderSettings, SceneGeometry,
};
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
    /// Bounces that follow both reflection and transmission (0: choose one, as the seed).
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

/// Opaque props and the ground plane of a scene, loaded once.
pub(crate) fn load_props(scene: &Scene) -> Result<(Vec<PropMesh>, Option<GroundPlane>)> {
    let mut props = Vec::new();
    for p in &scene.file.props {
        let source = scene.resolve(&p.mesh);
        let mut soup = crate::world::load_soup(&source)?;
        let s = glam::DVec3::from(p.scale.axes());
        let t = glam::DVec3::from(p.translate);
        for v in &mut soup.positions {
            *v = *v * s + t;
        }
        props.push(PropMesh {
            positions: soup.positions.iter().map(|p| p.as_vec3()).collect(),
            triangles: soup.triangles,
            material: material(&p.material, &scene.name)?,
        });
    }
    let ground = match &scene.file.ground {
        Some(g) => Some(GroundPlane {
            height: g.height as f32,
            material: material(&g.material, &scene.name)?,
        }),
        None => None,
    };
    Ok((props, ground))
}

/// The wires of the scene's films as tube props, where the simulation has them now.
pub fn wire_props(scene: &Scene, sim: &SimRun) -> Result<Vec<PropMesh>> {
    let mut props = Vec::new();
    for (wire, &f) in sim.wires().iter().zip(sim.wire_films()) {
        let film = &scene.file.wire_films[f];
        let radius = film.wire_radius.unwrap_or_else(|| 0.015 * wire.frame().2);
        let soup = bubble_sim::wire_tube::tube(wire, radius, 12);
        if soup.triangles.is_empty() {
            continue;
        }
        let m = film
            .wire_material
            .clone()
            .unwrap_or_else(crate::scene::BubbleSection::default_wire_material);
        props.push(PropMesh {
            positions: soup.positions.iter().map(|p| p.as_vec3()).collect(),
            triangles: soup.triangles,
            material: material(&m, &scene.name)?,
        });
    }
    Ok(props)
}

fn material(m: &crate::scene::MaterialSection, name: &str) -> Result<Material> {
    let albedo = glam::Vec3::from(m.albedo);
    Ok(match m.kind.as_str() {
        "diffuse" => Material::Diffuse { albedo },
        "ggx" => Material::Ggx {
            albedo,
            roughness: m.roughness,
            metallic: m.metallic,
        },
        other => bail!("{name}: unknown material kind '{other}' (diffuse or ggx)"),
    })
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

/// The bubbles of the running simulation as the tracer's meshes (one per component),
/// plus the films of popped bubbles whose rupture hole is still opening. A popped bubble
/// is simply absent: its pop bumped `topology_version`, so the caller rebuilds the BVH.
pub fn bubble_geometry(run: &SimRun) -> Vec<BubbleMesh> {
    let pos = run.positions();
    let comp = run.component_of_vertex();
    let mut meshes: Vec<BubbleMesh> = (0..run.bubble_ids().len())
        .map(|_| BubbleMesh::default())
        .collect();
    let mut local = vec![0u32; pos.len()];
    for (i, p) in pos.iter().enumerate() {
        let m = &mut meshes[comp[i] as usize];
        local[i] = m.positions.len() as u32;
        m.positions.push(p.as_vec3());
        m.thickness_nm.push(run.thickness_nm[i] as f32);
    }
    for t in run.triangles() {
        meshes[comp[t[0] as usize] as usize]
            .triangles
            .push(t.map(|v| local[v as usize]));
    }
    for h in run.hole_meshes() {
        meshes.push(BubbleMesh {
            positions: h.positions.iter().map(|p| p.as_vec3()).collect(),
            triangles: h.triangles,
            thickness_nm: h.thickness_nm.iter().map(|&h| h as f32).collect(),
        });
    }
    meshes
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
    let mut sim = SimRun::from_scene(&scene)?;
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
    let pb = sim_setup::progress_bar(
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
        geometry.bubbles = bubble_geometry(&sim);
        // Rebuild only when remeshing changed the triangles or a wire moved;
        // otherwise refit.
        let version = (sim.topology_version, sim.wires_version);
        if built_for == Some(version) {
            renderer.update_positions(&geometry)?;
        } else {
            if built_for.is_none_or(|b| b.1 != version.1) {
                geometry.props.truncate(static_props);
                geometry.props.extend(wire_props(&scene, &sim)?);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene_text;

    fn scene(text: &str) -> Scene {
        Scene {
            file: parse_scene_text(text, "t.toml").unwrap(),
            base_dir: ".".into(),
            name: "t.toml".into(),
        }
    }

    /// Each wire of a film is drawn as a steel tube around it, of the default or the
    /// given radius; radius 0 hides it.
    #[test]
    fn wires_are_drawn_as_tubes_around_them() {
        let s = scene("[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"rings:1,0.8,24\"\n");
        let sim = SimRun::from_scene(&s).unwrap();
        let props = wire_props(&s, &sim).unwrap();
        assert_eq!(props.len(), 2);
        for (prop, wire) in props.iter().zip(sim.wires()) {
            assert!(matches!(prop.material, Material::Ggx { .. }));
            for p in &prop.positions {
                let d = wire.distance(p.as_dvec3());
                assert!((d - 0.015).abs() < 1e-3 * 0.015 + 1e-6, "{d}");
            }
        }
        let thick = scene("[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"wand:2,24\"\nwire_radius = 0.1\nwire_material = { kind = \"diffuse\", albedo = [1, 0, 0] }\n");
        let sim = SimRun::from_scene(&thick).unwrap();
        let props = wire_props(&thick, &sim).unwrap();
        assert_eq!(props.len(), 1);
        assert!(matches!(props[0].material, Material::Diffuse { .. }));
        let d = sim.wires()[0].distance(props[0].positions[0].as_dvec3());
        assert!((d - 0.1).abs() < 1e-5, "{d}");
        let hidden = scene(
            "[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"wand:1\"\nwire_radius = 0\n",
        );
        let sim = SimRun::from_scene(&hidden).unwrap();
        assert!(wire_props(&hidden, &sim).unwrap().is_empty());
        // Only films have wires to draw.
        let e = parse_scene_text(
            "[[bubble]]\nmesh = \"icosphere:1\"\nwire_radius = 0.1\n",
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("belong to [[wire_film]]"), "{e}");
    }
}
