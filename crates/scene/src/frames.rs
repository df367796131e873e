//! A run's frames path-traced as its scene describes them (camera, environment, props,
//! render settings): what `bubble render` writes to disk and the Python package returns
//! as arrays, from one implementation so both give the same pixels.
//!
//! The BVH is rebuilt only when remeshing changed the triangles or a wire moved, and
//! refitted otherwise; a foam's Plateau-border tubes follow its films every frame.

use crate::scene::Scene;
use crate::world::{dynamic_props, load_props, props_move_every_step};
use anyhow::{anyhow, Result};
use bubble_render::env::{EnvSpec, Environment};
use bubble_render::film::FilmLuts;
use bubble_render::gpu::GpuContext;
use bubble_render::sim_geometry::bubble_meshes;
use bubble_render::tracer::{
    open_tracer, Backend, Camera, HdrImage, RenderSettings, SceneGeometry, Tracer,
};
use bubble_sim::run::SimRun;
use std::time::Instant;

/// The scene's camera in the tracer's terms.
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

/// The scene's environment, rotated and scaled as it says.
pub fn load_environment(scene: &Scene) -> Result<Environment> {
    let e = &scene.file.environment;
    let source = scene.resolve(&e.source);
    let spec = EnvSpec::parse(&source)?
        .with_rotation_deg(e.rotation_deg)
        .with_intensity(e.intensity);
    Ok(Environment::from_spec(&spec)?)
}

/// Totals over the frames rendered so far, for `--stats`.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTotals {
    pub frames: usize,
    pub rays: u64,
    /// Seconds spent tracing (excluding BVH updates).
    pub render_seconds: f64,
    pub bvh_update_ms: f64,
}

/// A tracer set up for one scene and kept across its frames.
pub struct FrameRenderer {
    scene: Scene,
    tracer: Tracer,
    camera: Camera,
    geometry: SceneGeometry,
    /// Props from the scene file; the ones after them follow the run (wires, borders).
    static_props: usize,
    /// The topology and wire versions the BVH was built for; None before the first frame.
    built_for: Option<(u64, u64)>,
    pub totals: FrameTotals,
}

impl FrameRenderer {
    /// Loads the environment and props and opens the tracer. Every input error comes
    /// out here, before any frame is traced. `gpu` is opened on demand and kept for the
    /// caller's next tracer.
    pub fn open(
        scene: &Scene,
        sim: &SimRun,
        backend: Backend,
        gpu: &mut Option<GpuContext>,
    ) -> Result<Self> {
        let env = load_environment(scene)?;
        let (props, ground) = load_props(scene)?;
        let camera = camera(scene);
        // One colour table per distinct film IOR; each bubble is shaded with its own.
        let films =
            FilmLuts::build(sim.bubble_ior(), 1.0).map_err(|e| anyhow!("{}: {e}", scene.name))?;
        let tracer = open_tracer(backend, gpu, Some(&env), films)?;
        Ok(Self {
            scene: scene.clone(),
            tracer,
            camera,
            static_props: props.len(),
            geometry: SceneGeometry {
                bubbles: Vec::new(),
                props,
                ground,
            },
            built_for: None,
            totals: FrameTotals::default(),
        })
    }

    pub fn tracer(&self) -> &Tracer {
        &self.tracer
    }

    /// Traces `sim`'s current state as frame number `frame` (which picks the frame's
    /// random stream, so a sequence's noise does not freeze and a frame rendered alone
    /// equals the same frame of a whole run). `on_samples(n)` reports progress.
    pub fn render(
        &mut self,
        sim: &SimRun,
        frame: usize,
        mut on_samples: impl FnMut(u32),
    ) -> Result<HdrImage> {
        let r = &self.scene.file.render;
        let t = Instant::now();
        self.geometry.bubbles = bubble_meshes(sim);
        let version = (sim.topology_version, sim.wires_version);
        let moving = props_move_every_step(&self.scene, sim);
        if self.built_for == Some(version) && !moving {
            self.tracer.update_positions(&self.geometry)?;
        } else {
            if moving || self.built_for.is_none_or(|b| b.1 != version.1) {
                self.geometry.props.truncate(self.static_props);
                self.geometry.props.extend(dynamic_props(&self.scene, sim)?);
            }
            self.tracer.set_geometry(&self.geometry)?;
            self.built_for = Some(version);
        }
        self.totals.bvh_update_ms += t.elapsed().as_secs_f64() * 1e3;
        let settings = RenderSettings {
            width: r.width,
            height: r.height,
            spp: r.spp,
            max_depth: r.max_depth,
            film_model: r.film_model,
            seed: (r.seed as u32).wrapping_add(frame as u32),
            split_bounces: r.split_bounces,
        };
        self.tracer.reset();
        // A few samples per submission keeps progress moving and lavapipe clear of
        // device timeouts.
        let chunk = 4u32;
        let mut done = 0;
        while done < r.spp {
            let n = chunk.min(r.spp - done);
            let s = self.tracer.accumulate_stats(&self.camera, &settings, n)?;
            self.totals.rays += s.rays;
            self.totals.render_seconds += s.seconds;
            done += n;
            on_samples(n);
        }
        self.totals.frames += 1;
        Ok(self.tracer.read_image()?)
    }
}
