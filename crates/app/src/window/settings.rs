//! Everything the panel edits, persisted between runs with eframe's storage.
//!
//! A scene given on the command line overrides the simulation, film, render and camera
//! values it specifies; with no argument the last session's scene and settings come back.

use bubble_render::tracer::FilmModel;
use bubble_scene::scene::Scene;
use bubble_sim::dynamics::{Dt, Integrator, SimParams, VolumeCorrection};
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum IntegratorChoice {
    SemiImplicit,
    Implicit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum VolumeChoice {
    Scale,
    Normal,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FilmChoice {
    Lut,
    Rgb3,
    Spectral,
}

impl FilmChoice {
    pub fn label(self) -> &'static str {
        match self {
            FilmChoice::Lut => "LUT",
            FilmChoice::Rgb3 => "RGB (3 wavelengths)",
            FilmChoice::Spectral => "spectral",
        }
    }
    pub fn tracer_model(self) -> FilmModel {
        match self {
            FilmChoice::Lut => FilmModel::Lut,
            FilmChoice::Rgb3 => FilmModel::Rgb3,
            FilmChoice::Spectral => FilmModel::Spectral,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    // Simulation
    pub dt_auto: bool,
    pub dt: f64,
    pub surface_tension: f64,
    pub damping: f64,
    pub gravity: [f64; 3],
    pub integrator: IntegratorChoice,
    pub volume_correction: VolumeChoice,
    /// Steps taken by the "step N" button.
    pub step_n: u32,
    // Remeshing
    pub remesh: bool,
    pub remesh_every: u32,
    pub remesh_iterations: u32,
    /// 0 = the mesh's initial mean edge length.
    pub target_edge: f64,
    // Film
    pub thickness_nm: f64,
    pub thickness_variation_nm: f64,
    pub ior: f64,
    pub colour_model: FilmChoice,
    // Render
    pub spp_target: u32,
    pub max_depth: u32,
    pub exposure: f32,
    pub environment: String,
    /// Path-traced image size relative to the viewport (lavapipe is slow at full size).
    pub trace_scale: f32,
    // View
    pub wireframe: bool,
    pub path_tracing: bool,
    pub scene: Option<String>,
    // Export
    pub sequence_frames: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            dt_auto: true,
            dt: 1e-3,
            surface_tension: 1.0,
            damping: 1.0,
            gravity: [0.0; 3],
            integrator: IntegratorChoice::SemiImplicit,
            volume_correction: VolumeChoice::Normal,
            step_n: 10,
            remesh: true,
            remesh_every: 10,
            remesh_iterations: 5,
            target_edge: 0.0,
            thickness_nm: 500.0,
            thickness_variation_nm: 0.0,
            ior: 1.33,
            colour_model: FilmChoice::Lut,
            spp_target: 64,
            max_depth: 12,
            exposure: 0.0,
            environment: "sky".into(),
            trace_scale: 0.5,
            wireframe: false,
            path_tracing: false,
            scene: None,
            sequence_frames: 24,
        }
    }
}

impl Settings {
    /// Takes over what the scene specifies; view toggles and render-quality choices stay.
    pub fn apply_scene(&mut self, scene: &Scene) {
        let s = &scene.file.simulation;
        match s.dt {
            Dt::Fixed(dt) => {
                self.dt_auto = false;
                self.dt = dt;
            }
            Dt::Auto => self.dt_auto = true,
        }
        self.surface_tension = s.surface_tension;
        self.damping = s.damping;
        self.gravity = s.gravity;
        self.integrator = match s.integrator {
            Integrator::Implicit => IntegratorChoice::Implicit,
            Integrator::SemiImplicit => IntegratorChoice::SemiImplicit,
        };
        self.volume_correction = match s.volume_correction {
            VolumeCorrection::Scale => VolumeChoice::Scale,
            VolumeCorrection::Normal => VolumeChoice::Normal,
        };
        self.remesh = s.remesh_every > 0;
        if s.remesh_every > 0 {
            self.remesh_every = s.remesh_every as u32;
        }
        self.remesh_iterations = s.remesh_iterations as u32;
        self.target_edge = s.target_edge.unwrap_or(0.0);
        if let Some(b) = scene.file.bubbles.first() {
            self.thickness_nm = b.thickness_nm;
            self.thickness_variation_nm = b.thickness_variation_nm;
            self.ior = b.ior;
        }
        let r = &scene.file.render;
        self.spp_target = r.spp;
        self.max_depth = r.max_depth;
        self.exposure = r.exposure;
        self.colour_model = match r.film_model {
            FilmModel::Lut => FilmChoice::Lut,
            FilmModel::Rgb3 => FilmChoice::Rgb3,
            FilmModel::Spectral => FilmChoice::Spectral,
        };
        self.environment = resolve_env(scene, &scene.file.environment.source);
    }

    pub fn sim_params(&self) -> SimParams {
        SimParams {
            dt: if self.dt_auto {
                Dt::Auto
            } else {
                Dt::Fixed(self.dt)
            },
            surface_tension: self.surface_tension,
            damping: self.damping,
            gravity: DVec3::from(self.gravity),
            integrator: match self.integrator {
                IntegratorChoice::SemiImplicit => Integrator::SemiImplicit,
                IntegratorChoice::Implicit => Integrator::Implicit,
            },
            volume_correction: match self.volume_correction {
                VolumeChoice::Scale => VolumeCorrection::Scale,
                VolumeChoice::Normal => VolumeCorrection::Normal,
            },
            ..SimParams::default()
        }
    }

    /// Per-vertex film thickness: the mean plus a vertical variation, thinner at the top
    /// (as `world::load_bubbles` lays it out), from the vertex heights.
    pub fn thickness_field(&self, heights: impl Iterator<Item = f32> + Clone) -> Vec<f32> {
        let (lo, hi) = heights
            .clone()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), y| {
                (lo.min(y), hi.max(y))
            });
        let span = (hi - lo).max(1e-12);
        heights
            .map(|y| {
                let h = (y - lo) / span;
                (self.thickness_nm + self.thickness_variation_nm * (0.5 - h as f64)).max(0.0) as f32
            })
            .collect()
    }
}

/// Environment specs name files relative to the scene; the built-in ones (`sky`,
/// `uniform:…`) are not paths, and `skybox:DIR` resolves its directory.
pub fn resolve_env(scene: &Scene, spec: &str) -> String {
    let t = spec.trim();
    if t == "sky" || t.starts_with("sky:") || t.starts_with("uniform") {
        t.to_string()
    } else if let Some(dir) = t.strip_prefix("skybox:") {
        format!("skybox:{}", scene.resolve(dir))
    } else {
        scene.resolve(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_round_trip_through_json_and_tolerate_missing_fields() {
        let s = Settings {
            wireframe: true,
            ior: 1.4,
            ..Settings::default()
        };
        let text = serde_json::to_string(&s).unwrap();
        let back: Settings = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
        // An older file without newer fields still loads, with defaults for the rest.
        let partial: Settings = serde_json::from_str(r#"{"exposure": 1.5}"#).unwrap();
        assert_eq!(partial.exposure, 1.5);
        assert_eq!(partial.ior, Settings::default().ior);
    }

    #[test]
    fn scene_values_are_taken_over() {
        let mut scene = Scene::builtin_default();
        scene.file.simulation.dt = Dt::Fixed(0.002);
        scene.file.simulation.integrator = Integrator::Implicit;
        scene.file.render.spp = 7;
        let mut s = Settings::default();
        s.apply_scene(&scene);
        assert!(!s.dt_auto);
        assert_eq!(s.sim_params().dt, Dt::Fixed(0.002));
        assert_eq!(s.sim_params().integrator, Integrator::Implicit);
        assert_eq!(s.spp_target, 7);
        assert!(s.sim_params().validate().is_ok());
    }

    #[test]
    fn built_in_environments_are_not_resolved_as_paths() {
        let scene = Scene::from_mesh("icosphere:2");
        assert_eq!(resolve_env(&scene, "sky"), "sky");
        assert_eq!(resolve_env(&scene, "uniform:1,1,1"), "uniform:1,1,1");
        assert_eq!(resolve_env(&scene, "sky:30,10"), "sky:30,10");
        assert!(resolve_env(&scene, "skybox:faces").starts_with("skybox:"));
        assert!(resolve_env(&scene, "studio.exr").ends_with("studio.exr"));
    }

    #[test]
    fn thickness_is_thinner_at_the_top() {
        let s = Settings {
            thickness_nm: 500.0,
            thickness_variation_nm: 200.0,
            ..Settings::default()
        };
        let t = s.thickness_field([-1.0f32, 0.0, 1.0].into_iter());
        assert_eq!(t, vec![600.0, 500.0, 400.0]);
    }
}
