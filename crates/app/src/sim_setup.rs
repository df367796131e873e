//! One driver for the dynamics that `simulate`, `render` and the window share: the scene's
//! [simulation] table becomes `SimParams`, bubbles become a `Simulation`, and remeshing runs
//! every K steps with velocity and film thickness carried across.

use crate::scene::{DtValue, Scene};
use crate::world;
use anyhow::{anyhow, bail, Result};
use bubble_sim::dynamics::{Dt, Integrator, SimParams, Simulation, StepReport, VolumeCorrection};
use bubble_sim::geometry::quality::MeshQuality;
use bubble_sim::thickness::{ThicknessParams, ThicknessSolver, ThicknessStats};
use bubble_sim::TriangleSoup;
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use std::time::Instant;

/// Parameters from a scene's [simulation] table.
pub fn sim_params(scene: &Scene) -> Result<SimParams> {
    let s = &scene.file.simulation;
    let integrator = match s.integrator.as_str() {
        "semi-implicit" => Integrator::SemiImplicit,
        "implicit" => Integrator::Implicit,
        other => bail!(
            "{}: unknown integrator '{other}' (semi-implicit or implicit)",
            scene.name
        ),
    };
    let volume_correction = match s.volume_correction.as_str() {
        "scale" => VolumeCorrection::Scale,
        "normal" => VolumeCorrection::Normal,
        other => bail!(
            "{}: unknown volume correction '{other}' (scale or normal)",
            scene.name
        ),
    };
    let params = SimParams {
        dt: match s.dt {
            DtValue::Fixed(v) => Dt::Fixed(v),
            DtValue::Named(_) => Dt::Auto,
        },
        surface_tension: s.surface_tension,
        damping: s.damping,
        gravity: DVec3::from(s.gravity),
        integrator,
        volume_correction,
        ..SimParams::default()
    };
    params
        .validate()
        .map_err(|e| anyhow!("{}: {e}", scene.name))?;
    Ok(params)
}

/// Everything one step of `bubble simulate` reports.
pub struct StepRecord {
    pub report: StepReport,
    pub vertices: usize,
    pub faces: usize,
    pub quality: MeshQuality,
    pub remesh_ms: f64,
    pub topology_changed: bool,
    pub thickness: ThicknessStats,
    pub thickness_ms: f64,
}

impl StepRecord {
    pub fn to_json(&self) -> serde_json::Value {
        let r = &self.report;
        serde_json::json!({
            "step": r.step,
            "time": r.time,
            "dt": r.dt,
            "vertices": self.vertices,
            "faces": self.faces,
            "volume": r.volume,
            "area": r.area,
            "volume_error": r.volume_error,
            "edge_length_mean": self.quality.edge_length_mean,
            "edge_length_cv": self.quality.edge_length_cv,
            "valence6_fraction": self.quality.valence6_fraction,
            "min_angle_deg": self.quality.min_angle_deg,
            "step_ms": r.step_ms,
            "remesh_ms": self.remesh_ms,
            "topology_changed": self.topology_changed,
            "liquid_volume": self.thickness.liquid_volume,
            "thickness_min_nm": self.thickness.min_nm,
            "thickness_mean_nm": self.thickness.mean_nm,
            "thickness_max_nm": self.thickness.max_nm,
            "black_area_fraction": self.thickness.black_area_fraction,
            "thickness_ms": self.thickness_ms,
        })
    }
}

/// A running simulation of a scene's bubbles.
pub struct SimRun {
    pub sim: Simulation,
    /// Per-vertex film thickness in nm, carried through remeshing.
    pub thickness_nm: Vec<f64>,
    remesh_every: usize,
    remesh: crate::remeshing::Remesher,
    /// Bumped whenever the triangle list changed, so renderers know to rebuild.
    pub topology_version: u64,
    /// The film flow, when the scene asks for one; the solver's edge lists follow
    /// the mesh through remeshing.
    flow: Option<(ThicknessParams, ThicknessSolver)>,
}

impl SimRun {
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        let params = sim_params(scene)?;
        let bubbles = world::load_bubbles(scene)?;
        let mut remesh = crate::remeshing::Remesher::new(scene, &bubbles.soup)?;
        let mut thickness_nm = bubbles.thickness_nm;
        let sim = Simulation::with_params(bubbles.soup, bubbles.component, params)
            .map_err(|e| anyhow!("{}: {e}", scene.name))?;
        let mut sim = sim;
        // Input meshes are rarely isotropic (a scanned bunny has 3° slivers and valence-6
        // fraction 0.3); the flow folds such triangles within a few steps, so the film
        // starts from a remeshed surface whenever remeshing is on.
        if scene.file.simulation.remesh_every > 0 {
            remesh.run(&mut sim, &mut thickness_nm)?;
        }
        let flow = match &scene.file.film {
            Some(p) => Some((
                p.clone(),
                ThicknessSolver::new(sim.positions(), sim.triangles(), sim.topology())
                    .map_err(|e| anyhow!("{}: {e}", scene.name))?,
            )),
            None => None,
        };
        Ok(Self {
            flow,
            sim,
            thickness_nm,
            remesh_every: scene.file.simulation.remesh_every,
            remesh,
            topology_version: 0,
        })
    }

    pub fn steps_done(&self) -> u64 {
        self.sim.step_count()
    }

    /// One dynamics step, then remeshing when it is due.
    pub fn step(&mut self) -> Result<StepRecord> {
        let report = self.sim.step()?;
        let t = Instant::now();
        if let Some((params, solver)) = &mut self.flow {
            let sim = &self.sim;
            solver
                .step(
                    &mut self.thickness_nm,
                    sim.positions(),
                    sim.triangles(),
                    sim.topology(),
                    sim.params().gravity,
                    report.dt,
                    sim.time(),
                    params,
                )
                .map_err(|e| anyhow!("film thickness flow at step {}: {e}", report.step))?;
        }
        let thickness_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut remesh_ms = 0.0;
        let mut topology_changed = false;
        if self.remesh_every > 0 && report.step % self.remesh_every as u64 == 0 {
            let t = Instant::now();
            topology_changed = self.remesh.run(&mut self.sim, &mut self.thickness_nm)?;
            remesh_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        // Remeshing may move vertices even when the connectivity stays.
        if remesh_ms > 0.0 {
            if topology_changed {
                self.topology_version += 1;
            }
            if let Some((_, solver)) = &mut self.flow {
                let sim = &self.sim;
                solver
                    .on_topology_change(sim.positions(), sim.triangles(), sim.topology())
                    .map_err(|e| anyhow!("after remeshing: {e}"))?;
            }
        }
        let thickness = self.thickness_stats()?;
        Ok(StepRecord {
            report,
            vertices: self.sim.positions().len(),
            faces: self.sim.triangles().len(),
            quality: MeshQuality::measure(self.sim.positions(), self.sim.triangles()),
            remesh_ms,
            topology_changed,
            thickness,
            thickness_ms,
        })
    }

    /// Liquid volume ∫h dA (nm × scene area) and min/mean/max thickness, on the current
    /// barycentric areas (the ones the flow and the remesher conserve against).
    pub fn thickness_stats(&self) -> Result<ThicknessStats> {
        let sim = &self.sim;
        let areas =
            bubble_sim::geometry::lumped_mass(sim.positions(), sim.triangles(), sim.topology());
        bubble_sim::thickness::thickness_stats(
            &self.thickness_nm,
            &areas,
            sim.component_of_vertex(),
        )
        .map_err(|e| anyhow!("thickness stats: {e}"))
    }

    pub fn soup(&self) -> TriangleSoup {
        self.sim.to_soup()
    }

    /// Writes the current state as `DIR/frame_NNNNN.{obj,glb}` (N = steps done), with
    /// vertex normals, and in .glb the film thickness as a `_THICKNESS` attribute.
    pub fn export(&self, dir: &Path, format: &str) -> Result<()> {
        let path = dir.join(format!("frame_{:05}.{format}", self.steps_done()));
        let normals = bubble_sim::geometry::vertex_normals(
            self.sim.positions(),
            self.sim.triangles(),
            self.sim.topology(),
        );
        let soup = self.soup();
        if format == "glb" {
            let h: Vec<f32> = self.thickness_nm.iter().map(|&h| h as f32).collect();
            bubble_sim::io::save_glb(&path, &soup, Some(&normals), &[("thickness", &h)])?;
        } else {
            bubble_sim::io::save_mesh(&path, &soup, Some(&normals))?;
        }
        Ok(())
    }
}

/// A progress bar on stderr (hidden when stats go to stdout, or stderr is not a terminal).
pub fn progress_bar(len: u64, what: &str, hidden: bool) -> ProgressBar {
    let pb = if hidden {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}
