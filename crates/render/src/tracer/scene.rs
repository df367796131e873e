//! What the tracer renders: bubble films, opaque props, a ground plane and a camera,
//! plus the per-triangle data both tracers (GPU and CPU reference) shade from.

use super::TracerError;
use glam::Vec3;

/// A soap film surface. Two-sided (no inside medium); `thickness_nm` is per vertex, or a
/// single value for a film of constant thickness. `ior` is the film's refractive index:
/// the tracer shades it with the film (table) of the nearest index it holds.
#[derive(Clone, Debug)]
pub struct BubbleMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub thickness_nm: Vec<f32>,
    pub ior: f32,
}

impl Default for BubbleMesh {
    fn default() -> Self {
        BubbleMesh {
            positions: Vec::new(),
            triangles: Vec::new(),
            thickness_nm: Vec::new(),
            ior: 1.33,
        }
    }
}

/// The index of the entry of `film_iors` nearest `ior` (0 when there is none).
pub(crate) fn nearest_film(film_iors: &[f32], ior: f32) -> u32 {
    let mut best = (0, f32::INFINITY);
    for (i, &n) in film_iors.iter().enumerate() {
        let d = (n - ior).abs();
        if d < best.1 {
            best = (i as u32, d);
        }
    }
    best.0
}

/// Colours (`albedo`, `tint`) are linear Rec.709 (sRGB primaries), as scenes and the
/// Python API give them; both tracers convert them to the working space (AP1) once, when
/// the materials are uploaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Lambertian.
    Diffuse { albedo: Vec3 },
    /// Lambertian base under a GGX (Trowbridge–Reitz) specular lobe with Schlick Fresnel;
    /// `metallic` blends the base colour into the specular tint.
    Ggx {
        albedo: Vec3,
        roughness: f32,
        metallic: f32,
    },
    /// A smooth dielectric: water, glass, the liquid of a foam's Plateau borders.
    /// Fresnel-weighted mirror reflection or Snell refraction at `ior` (relative to the
    /// air around it), transmission scaled by `tint` per crossing. The mesh must be
    /// closed and outward-facing: its normals tell a ray entering from one leaving.
    Dielectric { ior: f32, tint: Vec3 },
}

impl Default for Material {
    fn default() -> Self {
        Material::Diffuse {
            albedo: Vec3::splat(0.5),
        }
    }
}

/// An opaque mesh (from a model file).
#[derive(Clone, Debug, Default)]
pub struct PropMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub material: Material,
}

/// An infinite horizontal plane `y = height`, intersected analytically.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundPlane {
    pub height: f32,
    pub material: Material,
}

#[derive(Clone, Debug, Default)]
pub struct SceneGeometry {
    pub bubbles: Vec<BubbleMesh>,
    pub props: Vec<PropMesh>,
    pub ground: Option<GroundPlane>,
}

/// Pinhole or thin-lens camera. `aperture_radius = 0` is a pinhole; `focus_distance <= 0`
/// focuses on `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f32,
    pub aperture_radius: f32,
    pub focus_distance: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            position: Vec3::new(0.0, 0.0, 4.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
            aperture_radius: 0.0,
            focus_distance: 0.0,
        }
    }
}

/// Camera basis as both tracers use it: `right`/`up` are scaled by the image-plane half
/// extents at unit distance, so a pixel's direction is `forward + sx*right + sy*up`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CameraFrame {
    pub origin: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    pub lens_radius: f32,
    pub focus_distance: f32,
}

impl Camera {
    pub(crate) fn frame(&self, width: u32, height: u32) -> Result<CameraFrame, TracerError> {
        let fwd = self.target - self.position;
        let bad = |why: &str| TracerError::BadCamera(why.to_string());
        if !fwd.is_finite() || fwd.length() < 1e-12 {
            return Err(bad("position and target coincide or are not finite"));
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(bad("fov_y_deg must lie in (0, 180)"));
        }
        let forward = fwd.normalize();
        let right = forward.cross(self.up);
        if !right.is_finite() || right.length() < 1e-6 {
            return Err(bad("up is parallel to the view direction"));
        }
        let right = right.normalize();
        let up = right.cross(forward);
        let th = (self.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = width as f32 / height.max(1) as f32;
        let focus = if self.focus_distance > 0.0 {
            self.focus_distance
        } else {
            fwd.length()
        };
        Ok(CameraFrame {
            origin: self.position,
            right: right * th * aspect,
            up: up * th,
            forward,
            lens_radius: self.aperture_radius.max(0.0),
            focus_distance: focus,
        })
    }
}

/// How the film colour is computed at each bubble hit (see the film module); spelled
/// `lut`, `rgb3`, `spectral` in scene files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FilmModel {
    /// Precomputed (cosθ, thickness) → RGB R/T table: fast, smooth.
    #[default]
    Lut,
    /// Exact optics at three wavelengths, one per RGB channel.
    Rgb3,
    /// Exact optics at one random wavelength per hit, weighted into RGB: converges to the
    /// spectrally integrated colour.
    Spectral,
}

impl FilmModel {
    pub const ALL: [FilmModel; 3] = [FilmModel::Lut, FilmModel::Rgb3, FilmModel::Spectral];

    pub(crate) fn code(self) -> u32 {
        match self {
            FilmModel::Lut => 0,
            FilmModel::Rgb3 => 1,
            FilmModel::Spectral => 2,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Largest number of surface interactions along a path.
    pub max_depth: u32,
    pub film_model: FilmModel,
    pub seed: u32,
    /// For the first `split_bounces` bubble hits of a path, follow both reflection and
    /// transmission (weighted by R and T) instead of choosing one. 0 = choose one with p_R = lum(R)/(lum(R)+lum(T)).
    pub split_bounces: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 480,
            height: 360,
            spp: 32,
            max_depth: 12,
            film_model: FilmModel::Lut,
            seed: 0,
            split_bounces: 0,
        }
    }
}

/// The most bubble splits a path may take (size of the GPU branch stack).
pub const MAX_SPLIT_BOUNCES: u32 = 4;

impl RenderSettings {
    pub(crate) fn validate(&self) -> Result<(), TracerError> {
        if self.width == 0 || self.height == 0 {
            return Err(TracerError::BadSettings(
                "width and height must be positive".into(),
            ));
        }
        if self.width > 16384 || self.height > 16384 {
            return Err(TracerError::BadSettings(format!(
                "{}x{} exceeds 16384 pixels on a side",
                self.width, self.height
            )));
        }
        if self.split_bounces > MAX_SPLIT_BOUNCES {
            return Err(TracerError::BadSettings(format!(
                "split_bounces {} exceeds {}",
                self.split_bounces, MAX_SPLIT_BOUNCES
            )));
        }
        Ok(())
    }
}

/// Triangle `meta` bit marking a bubble film (the low bits are then its film index);
/// without it `meta` indexes the material table. `PT_FILM_FLAG` in shaders/pathtrace.wgsl.
pub(crate) const FILM_META_FLAG: u32 = 0x8000_0000;

/// Whether a triangle's `meta` marks a bubble film.
#[inline]
pub(crate) fn is_film(meta: u32) -> bool {
    meta & FILM_META_FLAG != 0
}

/// All triangles of a scene in one list, with what shading needs per triangle.
pub(crate) struct FlatScene {
    pub tris: Vec<[Vec3; 3]>,
    /// `FILM_META_FLAG | film index` or a material index.
    pub meta: Vec<u32>,
    /// Per triangle, per corner: shading normal and film thickness.
    pub shading: Vec<[[f32; 4]; 3]>,
    pub materials: Vec<Material>,
    /// Ground material index into `materials`, if any.
    pub ground: Option<(f32, u32)>,
}

fn check_mesh(
    kind: &str,
    index: usize,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> Result<(), TracerError> {
    if let Some(p) = positions.iter().position(|p| !p.is_finite()) {
        return Err(TracerError::BadMesh(format!(
            "{kind} {index}: vertex {p} is not finite"
        )));
    }
    for (t, tri) in triangles.iter().enumerate() {
        if tri.iter().any(|&i| i as usize >= positions.len()) {
            return Err(TracerError::BadMesh(format!(
                "{kind} {index}: triangle {t} references a vertex beyond {}",
                positions.len()
            )));
        }
    }
    Ok(())
}

/// Area-weighted vertex normals oriented by the triangles' winding.
fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let fn_ = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += fn_;
        }
    }
    n.into_iter().map(|v| v.normalize_or(Vec3::Y)).collect()
}

fn check_material(m: &Material, what: &str) -> Result<(), TracerError> {
    let ok = match *m {
        Material::Diffuse { albedo } => albedo.is_finite(),
        Material::Ggx {
            albedo,
            roughness,
            metallic,
        } => albedo.is_finite() && roughness.is_finite() && metallic.is_finite(),
        Material::Dielectric { ior, tint } => ior.is_finite() && ior > 0.0 && tint.is_finite(),
    };
    if ok {
        Ok(())
    } else {
        Err(TracerError::BadMesh(format!(
            "{what}: material is not finite (or a dielectric's ior is not positive)"
        )))
    }
}

impl FlatScene {
    /// The scene's triangles; each bubble's take the film of `film_iors` nearest its
    /// `ior` (the films the tracer holds, by index).
    pub fn new(scene: &SceneGeometry, film_iors: &[f32]) -> Result<Self, TracerError> {
        let mut s = FlatScene {
            tris: Vec::new(),
            meta: Vec::new(),
            shading: Vec::new(),
            materials: Vec::new(),
            ground: None,
        };
        for (bi, b) in scene.bubbles.iter().enumerate() {
            check_mesh("bubble", bi, &b.positions, &b.triangles)?;
            let th = &b.thickness_nm;
            if !(th.len() == 1 || th.len() == b.positions.len()) {
                return Err(TracerError::BadMesh(format!(
                    "bubble {bi}: {} thickness values for {} vertices (need 1 or one per vertex)",
                    th.len(),
                    b.positions.len()
                )));
            }
            if let Some(i) = th.iter().position(|t| !(t.is_finite() && *t >= 0.0)) {
                return Err(TracerError::BadMesh(format!(
                    "bubble {bi}: thickness {i} must be finite and non-negative"
                )));
            }
            if !(b.ior.is_finite() && b.ior > 0.0) {
                return Err(TracerError::BadMesh(format!(
                    "bubble {bi}: film ior {} must be a positive finite number",
                    b.ior
                )));
            }
            let film = FILM_META_FLAG | nearest_film(film_iors, b.ior);
            let normals = vertex_normals(&b.positions, &b.triangles);
            for t in &b.triangles {
                s.tris.push(t.map(|i| b.positions[i as usize]));
                s.meta.push(film);
                s.shading.push(t.map(|i| {
                    let n = normals[i as usize];
                    let d = if th.len() == 1 { th[0] } else { th[i as usize] };
                    [n.x, n.y, n.z, d]
                }));
            }
        }
        for (pi, p) in scene.props.iter().enumerate() {
            check_mesh("prop", pi, &p.positions, &p.triangles)?;
            check_material(&p.material, &format!("prop {pi}"))?;
            let mat = s.materials.len() as u32;
            s.materials.push(p.material);
            let normals = vertex_normals(&p.positions, &p.triangles);
            for t in &p.triangles {
                s.tris.push(t.map(|i| p.positions[i as usize]));
                s.meta.push(mat);
                s.shading.push(t.map(|i| {
                    let n = normals[i as usize];
                    [n.x, n.y, n.z, 0.0]
                }));
            }
        }
        if let Some(g) = scene.ground {
            check_material(&g.material, "ground")?;
            if !g.height.is_finite() {
                return Err(TracerError::BadMesh("ground: height is not finite".into()));
            }
            s.ground = Some((g.height, s.materials.len() as u32));
            s.materials.push(g.material);
        }
        Ok(s)
    }
}
