//! What the window knows of the scene and its simulation: the loaded scene file, the
//! environment and props it names, and the mirror of the simulation worker's latest
//! snapshot (the mesh, its film, which bubble each vertex belongs to, the wires) and the
//! film refractive indices the path tracer's colour tables are built for. The
//! simulation itself runs on the worker thread (`worker`); this copy is what the raster
//! preview, the path tracer, picking and exports read.

use super::pick;
use super::worker::Snapshot;
use bubble_render::env::{EnvSpec, Environment};
use bubble_render::film::FilmLuts;
use bubble_render::sim_geometry::{split_films, FilmParts};
use bubble_render::tracer::{GroundPlane, PropMesh, SceneGeometry};
use bubble_scene::scene::Scene;
use bubble_sim::foam::FaceLabels;
use glam::Vec3;
use std::sync::Arc;

pub(super) struct SceneMirror {
    pub(super) scene: Scene,
    pub(super) positions: Vec<Vec3>,
    pub(super) triangles: Arc<Vec<[u32; 3]>>,
    pub(super) thickness: Vec<f32>,
    /// Simulation component of each vertex (`pick::NO_BUBBLE` for hole films).
    pub(super) component: Arc<Vec<u32>>,
    /// Scene index of each live bubble, by component.
    pub(super) bubble_ids: Vec<usize>,
    /// Which film each vertex belongs to and each film's refractive index.
    pub(super) films: Arc<FilmParts>,
    /// A foam's region labels of the simulated faces (the first faces; opening holes'
    /// come after them and have none), for the mesh export.
    pub(super) labels: Option<Arc<FaceLabels>>,
    /// The film index of each loaded bubble (by component, as the scene gives them): the
    /// films the colour tables are built for, as `bubble render` builds them.
    bubble_ior: Vec<f64>,
    /// The panel's film index once it was moved: every film then takes it, until a
    /// scene is loaded again.
    ior_override: Option<f64>,
    /// The colour tables last built, for the film indices they were built for: one
    /// set, shared by the raster preview and the path tracer's thread.
    luts: Option<(Vec<f64>, Arc<FilmLuts>)>,
    /// The scene's opaque props (placed) and ground plane...
    props: Arc<Vec<PropMesh>>,
    /// ...and the tubes of the films' wires, where the simulation has them now.
    wire_props: Arc<Vec<PropMesh>>,
    pub(super) ground: Option<GroundPlane>,
    pub(super) env: Arc<Environment>,
}

/// What a snapshot changed, for the uploads that follow it.
pub(super) struct Absorbed {
    /// New triangles: the mesh is uploaded whole.
    pub(super) topology: bool,
    /// A new film thickness field came with it.
    pub(super) new_thickness: bool,
    /// The wires moved: the props are uploaded again.
    pub(super) wires: bool,
}

impl SceneMirror {
    /// Nothing simulated yet, a mid-grey environment until the scene's is loaded.
    pub(super) fn new(scene: Scene) -> Self {
        Self {
            scene,
            positions: Vec::new(),
            triangles: Arc::new(Vec::new()),
            thickness: Vec::new(),
            component: Arc::new(Vec::new()),
            bubble_ids: Vec::new(),
            films: Arc::new(FilmParts::default()),
            labels: None,
            bubble_ior: Vec::new(),
            ior_override: None,
            luts: None,
            props: Arc::new(Vec::new()),
            wire_props: Arc::new(Vec::new()),
            ground: None,
            env: Arc::new(Environment::uniform(Vec3::splat(0.5))),
        }
    }

    /// Takes the mesh, film and wires of a snapshot; parts it does not carry (triangles,
    /// components, thickness between topology changes) stay as they were. A thickness
    /// field that no longer fits the vertices becomes `film_nm` everywhere.
    pub(super) fn absorb(&mut self, snap: Snapshot, film_nm: f64) -> Absorbed {
        let wires = snap.wires.is_some();
        if let Some(w) = snap.wires {
            self.wire_props = w;
        }
        self.bubble_ids = snap.bubble_ids;
        self.positions = snap.positions;
        let topology = snap.triangles.is_some();
        if let Some(t) = snap.triangles {
            self.triangles = t;
        }
        if let Some(c) = snap.component {
            self.component = c;
        }
        if let Some(f) = snap.films {
            self.films = f;
        }
        if let Some(l) = snap.labels {
            self.labels = l;
        }
        let new_thickness = snap.thickness_nm.is_some();
        if let Some(t) = snap.thickness_nm {
            self.thickness = t;
        }
        if self.thickness.len() != self.positions.len() {
            self.thickness = vec![film_nm as f32; self.positions.len()];
        }
        Absorbed {
            topology,
            new_thickness,
            wires,
        }
    }

    /// The thickness of the simulated vertices, for the worker: hole films (after the
    /// simulated vertices) are not simulated.
    pub(super) fn simulated_thickness(&self) -> Vec<f64> {
        let live = self
            .component
            .iter()
            .take_while(|&&c| c != pick::NO_BUBBLE)
            .count();
        self.thickness[..live.min(self.thickness.len())]
            .iter()
            .map(|&t| t as f64)
            .collect()
    }

    /// Loads the environment `spec` names, turned and scaled as the scene says. On an
    /// error the last environment stays.
    pub(super) fn load_environment(&mut self, spec: &str) -> Result<(), String> {
        let rot = self.scene.file.environment.rotation_deg;
        let intensity = self.scene.file.environment.intensity;
        let env = EnvSpec::parse(spec)
            .and_then(|sp| {
                Environment::from_spec(&sp.with_rotation_deg(rot).with_intensity(intensity))
            })
            .map_err(|e| e.to_string())?;
        self.env = Arc::new(env);
        Ok(())
    }

    /// The scene's props and ground. A prop that fails to load is reported and the scene
    /// shows without props.
    pub(super) fn load_props(&mut self) -> Result<(), String> {
        let (props, ground, res) = match bubble_scene::world::load_props(&self.scene) {
            Ok((p, g)) => (p, g, Ok(())),
            Err(e) => (Vec::new(), None, Err(format!("{e:#}"))),
        };
        self.props = Arc::new(props);
        self.ground = ground;
        res
    }

    /// Scene props, then wire tubes.
    pub(super) fn all_props(&self) -> Vec<PropMesh> {
        let mut all = self.props.to_vec();
        all.extend(self.wire_props.iter().cloned());
        all
    }

    /// A scene's bubbles were loaded with these film indices (by component): each
    /// bubble is shaded with its own again, whatever the panel set before.
    pub(super) fn set_bubble_ior(&mut self, ior: &[f64]) {
        self.bubble_ior = ior.to_vec();
        self.ior_override = None;
    }

    /// The panel's film index, for every film from now on.
    pub(super) fn override_ior(&mut self, ior: f64) {
        self.ior_override = Some(ior);
    }

    /// The film indices the path tracer's colour tables are built for
    /// ([`bubble_render::film::FilmLuts::build`]): the loaded bubbles' (a popped
    /// bubble's opening hole keeps its own), or the panel's alone once it was moved.
    pub(super) fn film_iors(&self) -> Vec<f64> {
        match self.ior_override {
            Some(n) => vec![n],
            None => self.bubble_ior.clone(),
        }
    }

    /// The colour tables for [`Self::film_iors`], built only when those changed since
    /// the last call: the raster preview and the path tracer are both handed this one
    /// set (building it is the slow part of a scene load or an IOR change).
    pub(super) fn film_luts(&mut self) -> Result<Arc<FilmLuts>, String> {
        let iors = self.film_iors();
        if let Some((built, luts)) = &self.luts {
            if *built == iors {
                return Ok(luts.clone());
            }
        }
        let luts = Arc::new(FilmLuts::build(&iors, 1.0).map_err(|e| format!("film tables: {e}"))?);
        self.luts = Some((iors, luts.clone()));
        Ok(luts)
    }

    /// The film index the window shades each film with (by film, as
    /// [`FilmParts::of_vertex`] numbers them): its own, or the panel's once moved.
    pub(super) fn shaded_ior_by_film(&self) -> Vec<f64> {
        self.films
            .ior
            .iter()
            .map(|&n| self.ior_override.unwrap_or(n as f64))
            .collect()
    }

    /// The film index of each vertex, for the raster preview's choice of table.
    pub(super) fn vertex_film_ior(&self) -> Vec<f32> {
        match self.ior_override {
            Some(n) => vec![n as f32; self.films.of_vertex.len()],
            None => self.films.vertex_ior(),
        }
    }

    /// Everything the path tracer draws: one mesh per film, each with its own film
    /// index (the panel's for all once it was moved), as `bubble render` splits the
    /// same run ([`bubble_render::sim_geometry::bubble_meshes`]).
    pub(super) fn geometry(&self) -> SceneGeometry {
        let mut bubbles = split_films(
            &self.positions,
            &self.triangles,
            &self.thickness,
            &self.films,
        );
        if let Some(n) = self.ior_override {
            for b in &mut bubbles {
                b.ior = n as f32;
            }
        }
        SceneGeometry {
            bubbles,
            props: self.all_props(),
            ground: self.ground,
        }
    }
}

/// Whether a dropped or typed path names an environment rather than a scene or a mesh.
pub(super) fn is_environment(path: &str) -> bool {
    let lower = path.to_ascii_lowercase();
    [".exr", ".hdr"].iter().any(|e| lower.ends_with(e))
        || lower.starts_with("skybox:")
        || lower.starts_with("uniform")
        || lower.starts_with("sky")
}
