//! The TOML scene format shared by `bubble simulate`, `bubble render` and the window.
//!
//! Every table and field is optional; what is missing takes the default documented in
//! README.md. Relative paths are resolved against the scene file's directory, so a scene
//! and its meshes can be moved together. Unknown fields are errors: a misspelt option
//! silently ignored would waste a render.

use anyhow::{bail, Context, Result};
use bubble_render::image_out::{OutputSpace, View};
use bubble_render::tracer::FilmModel;
use bubble_sim::dynamics::{Dt, Integrator, SimParams, VolumeCorrection};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The built-in default scene (a bubble relaxing in front of a studio HDR).
pub const DEFAULT_SCENE: &str = include_str!("../../../assets/scenes/default.toml");

/// Where shipped data lives: `BUBBLE_ASSETS` if set, else the checkout's `assets/`.
pub fn assets_dir() -> PathBuf {
    std::env::var_os("BUBBLE_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets")))
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub simulation: SimulationSection,
    #[serde(default, rename = "bubble")]
    pub bubbles: Vec<BubbleSection>,
    /// Open films spanning fixed wires (a mesh with boundary loops, or the built-in
    /// `rings:R,S[,N]` / `wand:R[,N]`): boundary vertices stay on their wire, no
    /// volume constraint. Same fields as `[[bubble]]`; numbered after the bubbles.
    #[serde(default, rename = "wire_film")]
    pub wire_films: Vec<BubbleSection>,
    /// Bubbles that share walls: a foam built-in (`double:R1,R2`, `triple:R`,
    /// `cluster:N[,SEED]`) or a labelled mesh (an OBJ with HGF's `NAME_flabel.txt`
    /// beside it), placed like `[[bubble]]`; each region keeps its own volume.
    #[serde(default, rename = "cluster")]
    pub clusters: Vec<BubbleSection>,
    #[serde(default, rename = "prop")]
    pub props: Vec<PropSection>,
    pub ground: Option<GroundSection>,
    #[serde(default)]
    pub camera: CameraSection,
    #[serde(default)]
    pub environment: EnvironmentSection,
    #[serde(default)]
    pub render: RenderSection,
    /// Film thickness flow (drainage, swirl, smoothing, evaporation); absent: the
    /// thickness stays as initialised.
    pub film: Option<bubble_sim::thickness::ThicknessParams>,
    /// How bubbles pop: the rupture threshold and the hole animation.
    pub bursting: Option<BurstingSection>,
    /// Scheduled pops.
    #[serde(default, rename = "burst")]
    pub bursts: Vec<BurstSection>,
    /// Films that touch: merging into walls.
    pub contact: Option<ContactSection>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSection {
    pub steps: Option<usize>,
    /// `"auto"` or seconds; a bad value is a parse error with its line.
    pub dt: Dt,
    pub integrator: Integrator,
    pub volume_correction: VolumeCorrection,
    pub surface_tension: f64,
    pub damping: f64,
    pub gravity: [f64; 3],
    pub remesh_every: usize,
    pub remesh_iterations: usize,
    pub target_edge: Option<f64>,
    /// Foams: the remesher's target edge at the Plateau borders as a fraction of
    /// `target_edge`, in (0, 1] (1: uniform); finer borders give truer Plateau angles.
    pub border_refinement: f64,
    /// Contact without interpenetration (`SimParams::collision_safe`): no step lets
    /// two films pass through each other. `false` only to compare.
    pub collision_safe: bool,
    /// Foams: T1 transitions after each remeshing when given: a Plateau border shorter
    /// than this many target edges swaps (0: none; invalid junctions are split anyway).
    pub t1_threshold: Option<f64>,
    /// Open films pinch off once their neck is shorter than this many target edges
    /// (0: never); default `bubble_sim::pinch::DEFAULT_PINCH_LOOP_EDGES`.
    pub pinch_loop_edges: Option<f64>,
}

impl Default for SimulationSection {
    fn default() -> Self {
        Self {
            steps: None,
            dt: Dt::Auto,
            integrator: Integrator::SemiImplicit,
            volume_correction: VolumeCorrection::Normal,
            surface_tension: 1.0,
            damping: 1.0,
            gravity: [0.0; 3],
            remesh_every: 10,
            remesh_iterations: 5,
            target_edge: None,
            border_refinement: bubble_sim::foam::remesh::DEFAULT_BORDER_REFINEMENT,
            collision_safe: true,
            t1_threshold: None,
            pinch_loop_edges: None,
        }
    }
}

impl SimulationSection {
    /// The dynamics' parameters; [`SimParams::validate`] is the one rule for them,
    /// applied when the scene is parsed and again after command-line overrides.
    pub fn params(&self) -> SimParams {
        SimParams {
            dt: self.dt,
            surface_tension: self.surface_tension,
            damping: self.damping,
            gravity: glam::DVec3::from(self.gravity),
            integrator: self.integrator,
            volume_correction: self.volume_correction,
            collision_safe: self.collision_safe,
            ..SimParams::default()
        }
    }

    /// [`Self::params`], validated; the error names the scene and the table.
    pub fn validated_params(&self, name: &str) -> Result<SimParams> {
        let params = self.params();
        params
            .validate()
            .map_err(|e| anyhow::anyhow!("{name}: [simulation]: {e}"))?;
        Ok(params)
    }
}

/// A scale given as one number or per axis.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f64),
    Axes([f64; 3]),
}

impl Scale {
    pub fn axes(self) -> [f64; 3] {
        match self {
            Scale::Uniform(s) => [s; 3],
            Scale::Axes(a) => a,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BubbleSection {
    /// A mesh file (.glb/.gltf/.dae/.obj) or a built-in shape (`icosphere:N`, `cube:N`).
    pub mesh: String,
    #[serde(default = "one_scale")]
    pub scale: Scale,
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default = "default_thickness")]
    pub thickness_nm: f64,
    #[serde(default)]
    pub thickness_variation_nm: f64,
    /// Amplitude (nm) of smooth gradient noise added to the initial thickness, so a
    /// film starts with blotches of colour rather than bands; 0 = none.
    #[serde(default)]
    pub thickness_noise_nm: f64,
    /// Feature size of that noise (scene units).
    #[serde(default = "default_noise_scale")]
    pub thickness_noise_scale: f64,
    /// Seed of that noise.
    #[serde(default)]
    pub thickness_noise_seed: u64,
    /// Film refractive index.
    #[serde(default = "default_ior")]
    pub ior: f64,
    /// Initial thickness per vertex from a file instead of `thickness_nm`, variation
    /// and noise: a .glb/.gltf with a `_THICKNESS` vertex attribute (what `bubble
    /// simulate --export glb` writes, so a run can resume a film) or a CSV of
    /// `x,y,z,thickness_nm` rows, in the same coordinates as `mesh` (the entry's
    /// scale and translate apply to both). Each vertex takes the nearest sample.
    #[serde(default)]
    pub thickness_file: Option<String>,
    /// Wire films only: radius of the wire drawn in renders (scene units); default
    /// 1.5% of the wire's own radius, 0 hides it.
    #[serde(default)]
    pub wire_radius: Option<f64>,
    /// Wire films only: the wire's material; default polished steel.
    #[serde(default)]
    pub wire_material: Option<MaterialSection>,
    /// Wire films only: scripted motion, the velocity (scene units/s) of each wire,
    /// in order (one entry moves them all alike).
    #[serde(default)]
    pub wire_velocity: Vec<[f64; 3]>,
    /// Initial velocity of every vertex of the entry (scene units/s), e.g. to throw
    /// bubbles at each other; `[[bubble]]` and `[[cluster]]` only.
    #[serde(default)]
    pub velocity: Option<[f64; 3]>,
    /// Wire films on one ring only: blow into the film until a bubble pinches off
    /// (`bubble_sim::run::BlowConfig`; the model is in README.md's "Blowing").
    #[serde(default)]
    pub blow: Option<BlowSection>,
}

/// `blow = { volume_rate = …, push = …, film_nm = … }` on a `[[wire_film]]`; a missing field takes
/// `bubble_sim::run::BlowConfig::default()`'s value.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BlowSection {
    /// Volume blown in per second (scene units³/s).
    pub volume_rate: f64,
    /// The jet's pressure gradient along the ring's axis (1/s², see `BlowConfig`).
    pub push: f64,
    /// Thickness (nm) of the film the wand's meniscus gives as the film grows;
    /// absent: Frankel's law at the speed the film leaves the ring.
    pub film_nm: Option<f64>,
}

impl Default for BlowSection {
    fn default() -> Self {
        let d = bubble_sim::run::BlowConfig::default();
        Self {
            volume_rate: d.volume_rate,
            push: d.push,
            film_nm: d.film_nm,
        }
    }
}

impl BlowSection {
    pub fn config(&self) -> bubble_sim::run::BlowConfig {
        bubble_sim::run::BlowConfig {
            volume_rate: self.volume_rate,
            push: self.push,
            film_nm: self.film_nm,
        }
    }
}

impl BubbleSection {
    /// Steel: the usual bubble wand and frame.
    pub fn default_wire_material() -> MaterialSection {
        MaterialSection {
            kind: MaterialKind::Ggx,
            albedo: [0.78, 0.78, 0.8],
            roughness: 0.25,
            metallic: 1.0,
            ior: 1.5,
        }
    }
}

fn one_scale() -> Scale {
    Scale::Uniform(1.0)
}
fn default_noise_scale() -> f64 {
    0.3
}
fn default_thickness() -> f64 {
    500.0
}
fn default_ior() -> f64 {
    1.33
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropSection {
    pub mesh: String,
    #[serde(default = "one_scale")]
    pub scale: Scale,
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default)]
    pub material: MaterialSection,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialSection {
    pub kind: MaterialKind,
    pub albedo: [f32; 3],
    pub roughness: f32,
    pub metallic: f32,
    /// Refractive index of a `dielectric` (whose `albedo` is the tint a ray takes at
    /// each crossing of its surface).
    pub ior: f32,
}

/// Which BSDF an opaque object uses; a misspelt kind is a parse error with its line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaterialKind {
    /// Lambertian.
    Diffuse,
    /// GGX microfacet with `roughness` and `metallic`.
    Ggx,
    /// Smooth glass or water with `ior`; the mesh must be closed.
    Dielectric,
}

impl Default for MaterialSection {
    fn default() -> Self {
        Self {
            kind: MaterialKind::Diffuse,
            albedo: [0.7, 0.7, 0.7],
            roughness: 0.5,
            metallic: 0.0,
            ior: 1.5,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundSection {
    #[serde(default = "default_ground_height")]
    pub height: f64,
    #[serde(default)]
    pub material: MaterialSection,
}

fn default_ground_height() -> f64 {
    -1.2
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSection {
    pub position: [f64; 3],
    pub target: [f64; 3],
    pub up: [f64; 3],
    pub fov_deg: f64,
    /// Thin-lens aperture radius in scene units; 0 is a pinhole.
    pub aperture: f64,
    /// Distance to the plane in focus; defaults to the distance to `target`.
    pub focus_distance: Option<f64>,
}

impl Default for CameraSection {
    fn default() -> Self {
        Self {
            position: [0.0, 0.0, 4.0],
            target: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov_deg: 40.0,
            aperture: 0.0,
            focus_distance: None,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentSection {
    /// An .exr/.hdr equirect path, `skybox:DIR`, `uniform:R,G,B` or `sky`.
    pub source: String,
    pub rotation_deg: f32,
    pub intensity: f32,
}

impl Default for EnvironmentSection {
    fn default() -> Self {
        Self {
            source: "sky".into(),
            rotation_deg: 0.0,
            intensity: 1.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSection {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub film_model: FilmModel,
    pub frames: usize,
    pub steps_per_frame: usize,
    pub exposure: f32,
    /// Primaries of EXR (and HDR) output: `srgb` (linear Rec.709, the default) or `acescg`.
    pub colorspace: OutputSpace,
    /// View transform of PNG output: `standard` or `agx`.
    pub view: View,
    pub seed: u64,
    /// Bounces that follow both reflection and transmission instead of choosing one.
    pub split_bounces: u32,
    /// Draw the Plateau borders of foams as tubes of water.
    pub plateau_borders: bool,
    /// Their initial radius (scene units); default a fifth of the remeshing target
    /// edge. The borders start with that much liquid (cross-section `(√3 − π/2) r²`)
    /// and are then drawn with the radius their liquid gives (`[film]` drains it).
    pub plateau_border_radius: Option<f64>,
}

impl Default for RenderSection {
    fn default() -> Self {
        Self {
            width: 480,
            height: 360,
            spp: 32,
            max_depth: 12,
            film_model: FilmModel::Lut,
            frames: 24,
            steps_per_frame: 4,
            exposure: 0.0,
            colorspace: OutputSpace::Rec709,
            view: View::Standard,
            seed: 0,
            split_bounces: 2,
            plateau_borders: true,
            plateau_border_radius: None,
        }
    }
}

/// `[bursting]`: a film thinner than `threshold_nm` anywhere ruptures, as real films do
/// once drainage and evaporation have thinned them to a few tens of nanometres.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BurstingSection {
    /// Pop a bubble once its thinnest point is below this (needs `[film]`: without the
    /// flow the thickness never changes); absent: only scheduled and user pops.
    pub threshold_nm: Option<f64>,
    /// Simulated seconds over which the rupture hole opens in renders; 0: the bubble
    /// vanishes at once.
    #[serde(default)]
    pub hole_duration: f64,
}

/// `[[burst]]`: pop bubble `bubble` (closed surfaces counted from 0 in scene order; in
/// a scene with a foam, bubble `k` is region `k + 1` and its outer wall bursts) or burst
/// a foam's wall `wall = [a, b]` (two region ids; 0 the air: that bubble's outer wall;
/// otherwise the cells coalesce into `a`) after the first step that reaches `time`
/// seconds, or after step `step`. Exactly one of `bubble` and `wall`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BurstSection {
    pub bubble: Option<usize>,
    pub wall: Option<[u32; 2]>,
    pub time: Option<f64>,
    pub step: Option<u64>,
}

/// `[contact]`: films of different bubbles that come within `merge_distance` (a
/// fraction of the remeshing target edge) merge into one wall, so bubbles that
/// touch become a double bubble. Absent: bubbles never merge.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    pub merge: bool,
    pub merge_distance: f64,
}

impl Default for ContactSection {
    fn default() -> Self {
        Self {
            merge: true,
            merge_distance: bubble_sim::foam::merge::DEFAULT_MERGE_DISTANCE,
        }
    }
}

impl ContactSection {
    /// The run's merge parameters, `None` when merging is off.
    pub fn merge_params(&self) -> Option<bubble_sim::foam::merge::MergeParams> {
        self.merge.then_some(bubble_sim::foam::merge::MergeParams {
            distance: self.merge_distance,
        })
    }
}

/// A parsed scene and the directory its relative paths refer to.
#[derive(Debug, Clone)]
pub struct Scene {
    pub file: SceneFile,
    pub base_dir: PathBuf,
    /// What to call the scene in messages (its path, or "built-in default scene").
    pub name: String,
}

impl Scene {
    pub fn builtin_default() -> Self {
        let file = parse_scene_text(DEFAULT_SCENE, "built-in default scene")
            .expect("the built-in scene parses");
        Self {
            file,
            base_dir: assets_dir().join("scenes"),
            name: "built-in default scene".into(),
        }
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read scene file", path.display()))?;
        let name = path.display().to_string();
        let file = parse_scene_text(&text, &name)?;
        let base_dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(Self {
            file,
            base_dir,
            name,
        })
    }

    /// A scene made of one bubble from a mesh file or built-in shape (one film on its
    /// wires for `rings…`/`wand…`), everything else default.
    pub fn from_mesh(mesh: &str) -> Self {
        let section = BubbleSection {
            mesh: mesh.to_string(),
            scale: one_scale(),
            translate: [0.0; 3],
            thickness_nm: default_thickness(),
            thickness_variation_nm: 0.0,
            thickness_noise_nm: 0.0,
            thickness_noise_scale: default_noise_scale(),
            thickness_noise_seed: 0,
            ior: default_ior(),
            thickness_file: None,
            wire_radius: None,
            wire_material: None,
            wire_velocity: Vec::new(),
            velocity: None,
            blow: None,
        };
        let file = if is_wire_shape(mesh) {
            SceneFile {
                wire_films: vec![section],
                ..Default::default()
            }
        } else {
            SceneFile {
                bubbles: vec![section],
                ..Default::default()
            }
        };
        Self {
            file,
            base_dir: PathBuf::from("."),
            name: mesh.to_string(),
        }
    }

    /// Resolves a SCENE argument: `None` → built-in default, `.toml` → scene file,
    /// anything else → a single bubble from a mesh file or built-in shape.
    pub fn from_arg(arg: Option<&str>) -> Result<Self> {
        match arg {
            None => Ok(Self::builtin_default()),
            Some(a) if a.to_ascii_lowercase().ends_with(".toml") => Self::load(Path::new(a)),
            Some(a) => Ok(Self::from_mesh(a)),
        }
    }

    /// Resolves a path or built-in name from the scene against its directory.
    pub fn resolve(&self, s: &str) -> String {
        // Built-in shapes and environments are names, not paths.
        // A file beside the scene called e.g. `rings_wire.glb` is still a file.
        let named = !Path::new(s).exists()
            && (s == "sky"
                || s == "uniform"
                || s.starts_with("sky:")
                || s.starts_with("uniform:")
                || bubble_sim::shapes::parse_builtin(s).is_some()
                || bubble_sim::foam::shapes::is_foam_builtin(s));
        if named {
            return s.to_string();
        }
        if let Some(dir) = s.strip_prefix("skybox:") {
            return format!("skybox:{}", self.resolve(dir));
        }
        let p = Path::new(s);
        if p.is_absolute() {
            s.to_string()
        } else {
            // Shown in the window's panel and in error messages, where a plain absolute
            // path reads better than `crates/app/../../assets/scenes/../hdri/x.exr`.
            let joined = self.base_dir.join(p);
            std::fs::canonicalize(&joined)
                .unwrap_or(joined)
                .display()
                .to_string()
        }
    }
}

/// Parses scene text; errors become one line naming the scene and the TOML position.
pub fn parse_scene_text(text: &str, name: &str) -> Result<SceneFile> {
    let file: SceneFile = toml::from_str(text).map_err(|e| {
        let msg = e.message().replace('\n', " ");
        match e.span() {
            Some(span) => {
                let line = text[..span.start.min(text.len())].lines().count().max(1);
                anyhow::anyhow!("{name}: malformed scene at line {line}: {msg}")
            }
            None => anyhow::anyhow!("{name}: malformed scene: {msg}"),
        }
    })?;
    validate(&file, name)?;
    Ok(file)
}

fn validate(f: &SceneFile, name: &str) -> Result<()> {
    f.simulation.validated_params(name)?;
    if let Some(k) = f.simulation.pinch_loop_edges {
        if !(k.is_finite() && k >= 0.0) {
            bail!("{name}: simulation.pinch_loop_edges must be >= 0, got {k}");
        }
    }
    let sections = f.bubbles.iter().enumerate().map(|(i, b)| ("bubble", i, b));
    let films = f
        .wire_films
        .iter()
        .enumerate()
        .map(|(i, b)| ("wire_film", i, b));
    let clusters = f
        .clusters
        .iter()
        .enumerate()
        .map(|(i, b)| ("cluster", i, b));
    for (kind, i, b) in sections.chain(films).chain(clusters) {
        if b.scale.axes().iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            bail!("{name}: {kind} {i}: scale must be positive");
        }
        if !(b.thickness_nm.is_finite() && b.thickness_nm >= 0.0) {
            bail!("{name}: {kind} {i}: thickness_nm must be >= 0");
        }
        if !(b.thickness_noise_nm.is_finite() && b.thickness_noise_nm >= 0.0) {
            bail!("{name}: {kind} {i}: thickness_noise_nm must be >= 0");
        }
        if !(b.thickness_noise_scale.is_finite() && b.thickness_noise_scale > 0.0) {
            bail!("{name}: {kind} {i}: thickness_noise_scale must be positive");
        }
        let wire_fields =
            b.wire_radius.is_some() || b.wire_material.is_some() || !b.wire_velocity.is_empty();
        if kind != "wire_film" && wire_fields {
            bail!("{name}: {kind} {i}: wire_radius, wire_material and wire_velocity belong to [[wire_film]] entries");
        }
        if let Some(r) = b.wire_radius {
            if !(r.is_finite() && r >= 0.0) {
                bail!("{name}: {kind} {i}: wire_radius must be >= 0");
            }
        }
        if b.wire_velocity.iter().flatten().any(|v| !v.is_finite()) {
            bail!("{name}: {kind} {i}: wire_velocity must be finite");
        }
        if let Some(v) = b.velocity {
            if kind == "wire_film" {
                bail!("{name}: {kind} {i}: velocity belongs to [[bubble]] and [[cluster]] entries (wires move with wire_velocity)");
            }
            if v.iter().any(|x| !x.is_finite()) {
                bail!("{name}: {kind} {i}: velocity must be finite");
            }
        }
        if let Some(blow) = &b.blow {
            if kind != "wire_film" {
                bail!("{name}: {kind} {i}: blow belongs to [[wire_film]] entries");
            }
            blow.config()
                .validate()
                .map_err(|e| anyhow::anyhow!("{name}: {kind} {i}: {e}"))?;
            if f.simulation.volume_correction != VolumeCorrection::Normal {
                bail!("{name}: {kind} {i}: blow needs [simulation] volume_correction = \"normal\"");
            }
        }
    }
    if let Some(c) = &f.contact {
        bubble_sim::foam::merge::MergeParams {
            distance: c.merge_distance,
        }
        .validate()
        .map_err(|e| anyhow::anyhow!("{name}: [contact]: {e}"))?;
    }
    if let Some(film) = &f.film {
        film.validate()
            .map_err(|e| anyhow::anyhow!("{name}: [film]: {e}"))?;
    }
    validate_bursting(f, name)?;
    let r = &f.render;
    if r.width == 0 || r.height == 0 || r.spp == 0 {
        bail!("{name}: render.width, render.height and render.spp must be positive");
    }
    if let Some(radius) = r.plateau_border_radius {
        if !(radius.is_finite() && radius > 0.0) {
            bail!("{name}: render.plateau_border_radius must be positive, got {radius}");
        }
    }
    if !(f.camera.fov_deg > 0.0 && f.camera.fov_deg < 180.0) {
        bail!("{name}: camera.fov_deg must be between 0 and 180");
    }
    Ok(())
}

/// The shape of `[bursting]` and `[[burst]]`; whether a bubble index exists is checked
/// when the meshes are loaded (a mesh file may hold several bubbles).
fn validate_bursting(f: &SceneFile, name: &str) -> Result<()> {
    if let Some(b) = &f.bursting {
        if let Some(t) = b.threshold_nm {
            if !(t.is_finite() && t >= 0.0) {
                bail!("{name}: bursting.threshold_nm must be a number >= 0, got {t}");
            }
            if f.film.is_none() {
                bail!("{name}: bursting.threshold_nm needs a [film] table (without the film flow the thickness never changes)");
            }
        }
        if !(b.hole_duration.is_finite() && b.hole_duration >= 0.0) {
            bail!(
                "{name}: bursting.hole_duration must be >= 0 seconds, got {}",
                b.hole_duration
            );
        }
    }
    for (i, b) in f.bursts.iter().enumerate() {
        match (b.bubble, b.wall) {
            (Some(_), Some(_)) | (None, None) => {
                bail!("{name}: [[burst]] {i}: give exactly one of bubble or wall")
            }
            (None, Some([a, c])) if a == c => {
                bail!("{name}: [[burst]] {i}: wall = [{a}, {c}] must name two different regions")
            }
            _ => {}
        }
        match (b.time, b.step) {
            (Some(_), Some(_)) | (None, None) => {
                bail!("{name}: [[burst]] {i}: give exactly one of time or step")
            }
            (Some(t), None) if !(t.is_finite() && t >= 0.0) => {
                bail!("{name}: [[burst]] {i}: time must be >= 0 seconds, got {t}")
            }
            (None, Some(0)) => {
                bail!("{name}: [[burst]] {i}: step must be >= 1 (a burst happens after a step)")
            }
            _ => {}
        }
    }
    Ok(())
}

/// Built-in open films (their wires come with the shape): a bare name or `name:args`,
/// unless a file of that name exists.
pub fn is_wire_shape(mesh: &str) -> bool {
    let kind = mesh.split_once(':').map_or(mesh, |(k, _)| k);
    matches!(kind, "rings" | "wand") && !Path::new(mesh).exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_parses() {
        let s = Scene::builtin_default();
        assert_eq!(s.file.bubbles.len(), 1);
        assert_eq!(s.file.render.width, 480);
        let env = s.resolve(&s.file.environment.source);
        assert!(Path::new(&env).exists());
        assert!(!env.contains(".."), "{env}");
    }

    #[test]
    fn errors_are_one_line_with_position() {
        let e = parse_scene_text("[render]\nwidth = \"wide\"\n", "x.toml").unwrap_err();
        let msg = format!("{e:#}");
        assert!(
            msg.starts_with("x.toml: malformed scene at line 2"),
            "{msg}"
        );
        assert!(!msg.contains('\n'));
        let e = parse_scene_text("[rendr]\n", "y.toml").unwrap_err();
        assert!(format!("{e}").contains("y.toml"));
        assert!(parse_scene_text("[simulation]\ndt = -1.0\n", "z.toml").is_err());
        assert!(parse_scene_text("[simulation]\ndt = \"auto\"\n", "z.toml").is_ok());
        assert!(parse_scene_text("[simulation]\ndt = 1\n", "z.toml").is_ok());
    }

    /// Integrator, volume correction and dt are typed: a bad value is a parse error
    /// naming the file, the line and the choices; the dynamics' one rule for σ and dt
    /// (`SimParams::validate`) applies to scenes too.
    #[test]
    fn simulation_choices_are_checked_when_parsed() {
        let s = parse_scene_text(
            "[simulation]\nintegrator = \"implicit\"\nvolume_correction = \"scale\"\ndt = 0.002\n",
            "s.toml",
        )
        .unwrap()
        .simulation;
        assert_eq!(s.integrator, Integrator::Implicit);
        assert_eq!(s.volume_correction, VolumeCorrection::Scale);
        assert_eq!(s.dt, Dt::Fixed(0.002));
        for (text, needles) in [
            (
                "[simulation]\nsteps = 3\nintegrator = \"magic\"\n",
                &[
                    "s.toml: malformed scene at line 3",
                    "magic",
                    "semi-implicit",
                ][..],
            ),
            (
                "[simulation]\nvolume_correction = \"none\"\n",
                &["line 2", "none", "scale", "normal"],
            ),
            ("[simulation]\ndt = \"fast\"\n", &["line 2", "fast", "auto"]),
            (
                "[simulation]\nsurface_tension = -1\n",
                &["s.toml: [simulation]: surface_tension must be finite and >= 0"],
            ),
            (
                "[simulation]\nsurface_tension = 0\n",
                &["s.toml: [simulation]: Dt::Auto needs surface_tension > 0"],
            ),
        ] {
            let msg = format!("{:#}", parse_scene_text(text, "s.toml").unwrap_err());
            for n in needles {
                assert!(msg.contains(n), "{msg} lacks {n}");
            }
            assert!(!msg.contains('\n'), "{msg}");
        }
        // σ = 0 with a fixed step is a valid (force-free) simulation, as for the library.
        assert!(
            parse_scene_text("[simulation]\nsurface_tension = 0\ndt = 0.01\n", "s.toml").is_ok()
        );
    }

    #[test]
    fn burst_entries_are_validated() {
        let ok = parse_scene_text(
            "[film]\n[bursting]\nthreshold_nm = 8\nhole_duration = 0.1\n[[burst]]\nbubble = 1\ntime = 0.25\n[[burst]]\nbubble = 0\nstep = 3\n",
            "b.toml",
        )
        .unwrap();
        assert_eq!(ok.bursts.len(), 2);
        assert_eq!(ok.bursts[1].step, Some(3));
        let walls = parse_scene_text("[[burst]]\nwall = [1, 0]\ntime = 0.5\n", "w.toml").unwrap();
        assert_eq!(walls.bursts[0].wall, Some([1, 0]));
        assert_eq!(ok.bursting.unwrap().threshold_nm, Some(8.0));
        for (text, needle) in [
            ("[[burst]]\nbubble = 1\n", "exactly one of time or step"),
            (
                "[[burst]]\nbubble = 1\ntime = 1.0\nstep = 2\n",
                "exactly one",
            ),
            ("[[burst]]\nbubble = 1\nstep = 0\n", "step must be >= 1"),
            ("[[burst]]\nbubble = 1\ntime = -1.0\n", "time must be >= 0"),
            ("[[burst]]\nbubble = 1\nwhen = 2\n", "unknown field `when`"),
            ("[[burst]]\nstep = 2\n", "exactly one of bubble or wall"),
            (
                "[[burst]]\nbubble = 1\nwall = [1, 2]\nstep = 2\n",
                "exactly one of bubble or wall",
            ),
            (
                "[[burst]]\nwall = [2, 2]\nstep = 2\n",
                "two different regions",
            ),
            ("[[burst]]\nwall = [1, -2]\nstep = 2\n", "malformed scene"),
            ("[[burst]]\nwall = [1]\nstep = 2\n", "malformed scene"),
            ("[bursting]\nthreshold_nm = 5\n", "needs a [film] table"),
            (
                "[film]\n[bursting]\nthreshold_nm = -5\n",
                "threshold_nm must be",
            ),
        ] {
            let msg = format!("{:#}", parse_scene_text(text, "b.toml").unwrap_err());
            assert!(msg.starts_with("b.toml: ") && msg.contains(needle), "{msg}");
            assert!(!msg.contains('\n'), "{msg}");
        }
    }

    #[test]
    fn blow_and_pinch_are_validated() {
        let ok = parse_scene_text(
            "[simulation]\npinch_loop_edges = 4\n[[wire_film]]\nmesh = \"wand:1\"\nblow = { volume_rate = 2.0 }\n",
            "w.toml",
        )
        .unwrap();
        assert_eq!(ok.simulation.pinch_loop_edges, Some(4.0));
        let blow = ok.wire_films[0].blow.unwrap();
        assert_eq!(blow.volume_rate, 2.0);
        assert_eq!(blow.push, bubble_sim::run::BlowConfig::default().push);
        for (text, needle) in [
            (
                "[[bubble]]\nmesh = \"icosphere:1\"\nblow = {}\n",
                "bubble 0: blow belongs to [[wire_film]] entries",
            ),
            (
                "[[wire_film]]\nmesh = \"wand:1\"\nblow = { push = -1 }\n",
                "wire_film 0: blow.push must be >= 0, got -1",
            ),
            (
                "[[wire_film]]\nmesh = \"wand:1\"\nblow = { rate = 1 }\n",
                "unknown field `rate`",
            ),
            (
                "[simulation]\nvolume_correction = \"scale\"\n[[wire_film]]\nmesh = \"wand:1\"\nblow = {}\n",
                "blow needs [simulation] volume_correction",
            ),
            (
                "[simulation]\npinch_loop_edges = -2\n",
                "simulation.pinch_loop_edges must be >= 0, got -2",
            ),
        ] {
            let msg = format!("{:#}", parse_scene_text(text, "w.toml").unwrap_err());
            assert!(msg.starts_with("w.toml: ") && msg.contains(needle), "{msg}");
            assert!(!msg.contains('\n'), "{msg}");
        }
    }

    #[test]
    fn material_kind_is_typed() {
        let ok = parse_scene_text(
            "[[prop]]\nmesh = \"cube:1\"\nmaterial = { kind = \"ggx\", roughness = 0.1 }\n",
            "m.toml",
        )
        .unwrap();
        assert_eq!(ok.props[0].material.kind, MaterialKind::Ggx);
        let msg = format!(
            "{:#}",
            parse_scene_text("[ground]\nmaterial = { kind = \"glass\" }\n", "m.toml").unwrap_err()
        );
        assert!(
            msg.starts_with("m.toml: malformed scene at line 2"),
            "{msg}"
        );
        assert!(msg.contains("diffuse") && msg.contains("ggx"), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }
}
