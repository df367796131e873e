//! The CPU path tracer: a line-by-line port of `shaders/pathtrace.wgsl` (same random
//! streams, same estimator, same BVH tree and triangle test) that runs on all cores with
//! rayon. It is both the independent implementation the GPU images are tested against
//! ([`render_reference`]) and a backend of its own ([`CpuRenderer`]): on a machine whose
//! only Vulkan device is a software rasteriser (lavapipe) it is several times faster than
//! the WGSL tracer running there.
//!
//! What keeps it fast: the environment and film are generic parameters (no virtual call
//! per ray), the hierarchy is four-wide ([`super::cpu_bvh`]), the film table is read in
//! f32 like the GPU reads its texture, per-slot shading data is precomputed once per
//! geometry, nothing is allocated per sample, and rayon works on whole image rows.

use super::cpu_bvh::CpuBvh;
use super::image::HdrImage;
use super::renderer::RenderStats;
use super::rng::Rng;
use super::scene::{CameraFrame, FlatScene, Material, BUBBLE_META};
use super::{Camera, FilmModel, RenderSettings, SceneGeometry, TracerError};
use crate::bvh::SceneBvh;
use crate::env::coords::rotate_y;
use crate::env::Environment;
use crate::film::cie::{observer, CIE_COUNT};
use crate::film::optics::airy;
use crate::film::spectral::{spectral_weight, uplift};
use crate::film::{film_rgb_rgb3, FilmLut, FilmStack, LUT_MAX_THICKNESS_NM, LUT_MIN_COS};
use glam::{Mat3, Vec2, Vec3, Vec4};
use rayon::prelude::*;
use std::f32::consts::PI;
use std::time::{Duration, Instant};

/// Light from infinitely far away, as the tracer needs it.
pub trait EnvLight: Sync {
    fn radiance(&self, dir: Vec3) -> Vec3;
    /// (direction, radiance, solid-angle pdf) for `u` uniform in [0, 1)².
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32);
    fn pdf(&self, dir: Vec3) -> f32;
}

/// The environment module's map, read as `Environment::radiance`, `sample` and `pdf` read
/// it (same rotation, same bilinear filter, same distribution) but with [`atan2_fast`]
/// and integer texel wrapping: libm's `atan2f` twice per escaping ray and two integer
/// divisions per lookup were an eighth of the frame.
impl EnvLight for Environment {
    fn radiance(&self, dir: Vec3) -> Vec3 {
        let (c, s) = self.rotation_cos_sin();
        env_bilinear(self, dir_to_uv_fast(rotate_y(dir, c, -s))) * self.intensity()
    }
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32) {
        let s = self.distribution().sample(u);
        let (c, sn) = self.rotation_cos_sin();
        let dir = rotate_y(s.dir, c, sn);
        (dir, EnvLight::radiance(self, dir), s.pdf)
    }
    fn pdf(&self, dir: Vec3) -> f32 {
        let (c, s) = self.rotation_cos_sin();
        self.distribution()
            .pdf_local(dir_to_uv_fast(rotate_y(dir, c, -s)))
    }
}

/// `atan2(y, x)` to about 1e-7 rad (Cephes' `atanf` polynomial after reduction to
/// |t| <= tan(π/8)); zero denominators go to libm.
fn atan2_fast(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if den.is_nan() || den <= 0.0 || den.is_infinite() {
        return y.atan2(x);
    }
    let t = num / den;
    let (base, z) = if t > 0.414_213_57 {
        (FRAC_PI_4, (t - 1.0) / (t + 1.0))
    } else {
        (0.0, t)
    };
    let z2 = z * z;
    let mut r = base
        + (((8.053_744_5e-2 * z2 - 1.387_768_6e-1) * z2 + 1.997_771_1e-1) * z2 - 3.333_295e-1)
            * z2
            * z
        + z;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x.is_sign_negative() {
        r = PI - r;
    }
    if y.is_sign_negative() {
        r = -r;
    }
    r
}

/// `env::coords::dir_to_uv` with [`atan2_fast`].
fn dir_to_uv_fast(d: Vec3) -> Vec2 {
    let u = 0.5 + atan2_fast(d.x, -d.z) / std::f32::consts::TAU;
    let theta = atan2_fast((d.x * d.x + d.z * d.z).sqrt(), d.y);
    Vec2::new(u, theta / PI)
}

/// `Environment`'s bilinear read between texel centres (wrapping in u, clamping in v),
/// with the wrap done by comparison: `uv` lies in [0, 1]², so a texel index is at most
/// one width out of range.
fn env_bilinear(env: &Environment, uv: Vec2) -> Vec3 {
    let (w, h) = (env.width() as i64, env.height() as i64);
    let texels = env.texels();
    let x = uv.x * w as f32 - 0.5;
    let y = uv.y * h as f32 - 0.5;
    let (x0f, y0f) = (floor_fast(x), floor_fast(y));
    let (fx, fy) = (x - x0f, y - y0f);
    let wrap = |i: i64| {
        if i < 0 {
            i + w
        } else if i >= w {
            i - w
        } else {
            i
        }
        .clamp(0, w - 1)
    };
    let x0 = wrap(x0f as i64);
    let x1 = wrap(x0 + 1);
    let y0 = (y0f as i64).clamp(0, h - 1);
    let y1 = (y0f as i64 + 1).clamp(0, h - 1);
    let t = |x: i64, y: i64| texels[(y * w + x) as usize];
    let top = t(x0, y0) * (1.0 - fx) + t(x1, y0) * fx;
    let bottom = t(x0, y1) * (1.0 - fx) + t(x1, y1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// `f32::floor` for |x| < 2²³ without the libm call that baseline x86-64 (no SSE4.1)
/// makes for it.
fn floor_fast(x: f32) -> f32 {
    if x.is_nan() || x.abs() >= 8_388_608.0 {
        return x.floor();
    }
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// The same sky as `EnvBinding::uniform`.
pub struct UniformEnv(pub Vec3);

impl EnvLight for UniformEnv {
    fn radiance(&self, _dir: Vec3) -> Vec3 {
        self.0
    }
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32) {
        let z = 1.0 - 2.0 * u.x;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        (
            Vec3::new(r * phi.cos(), r * phi.sin(), z),
            self.0,
            1.0 / (4.0 * PI),
        )
    }
    fn pdf(&self, _dir: Vec3) -> f32 {
        1.0 / (4.0 * PI)
    }
}

/// Film reflectance and transmittance as the tracer needs it.
pub trait FilmColour: Sync {
    /// RGB (R, T) for the `Lut` or `Rgb3` model.
    fn rgb(&self, model: FilmModel, cos_theta: f32, thickness_nm: f32) -> (Vec3, Vec3);
    /// Scalar (R, T) at one wavelength, for the `Spectral` model.
    fn spectral(&self, cos_theta: f32, thickness_nm: f32, lambda_nm: f32) -> (f32, f32);
}

fn rgb3(stack: &FilmStack, cos_theta: f32, thickness_nm: f32) -> (Vec3, Vec3) {
    let c = film_rgb_rgb3(stack, thickness_nm as f64, cos_theta as f64);
    (
        Vec3::from(c.r.map(|v| v as f32)),
        Vec3::from(c.t.map(|v| v as f32)),
    )
}

fn spectral(stack: &FilmStack, cos_theta: f32, thickness_nm: f32, lambda_nm: f32) -> (f32, f32) {
    let r = stack.evaluate(thickness_nm as f64, cos_theta as f64, lambda_nm as f64);
    (r.r() as f32, r.t() as f32)
}

/// The same film as `FilmBinding::grey`: grey `lut`, exact optics of n = 1.33 in air.
pub struct GreyFilm;

impl FilmColour for GreyFilm {
    fn rgb(&self, m: FilmModel, c: f32, t: f32) -> (Vec3, Vec3) {
        match m {
            FilmModel::Rgb3 => rgb3(&FilmStack::in_air(1.33), c, t),
            _ => (Vec3::splat(0.04), Vec3::splat(0.96)),
        }
    }
    fn spectral(&self, c: f32, t: f32, l: f32) -> (f32, f32) {
        spectral(&FilmStack::in_air(1.33), c, t, l)
    }
}

/// The film module's table and optics: the same film as `FilmBinding::from_lut`.
impl FilmColour for FilmLut {
    fn rgb(&self, m: FilmModel, c: f32, t: f32) -> (Vec3, Vec3) {
        match m {
            FilmModel::Rgb3 => rgb3(&self.stack(), c, t),
            _ => lut_rgb(self, c, t),
        }
    }
    fn spectral(&self, c: f32, t: f32, l: f32) -> (f32, f32) {
        spectral(&self.stack(), c, t, l)
    }
}

/// `FilmLut::lookup` below `LUT_MIN_COS`: the 81-wavelength sum of `film_rgb_integrated`
/// with the Fresnel amplitudes (independent of the wavelength for these non-dispersive
/// films) computed once instead of once per wavelength, and, when they are real (no total
/// internal reflection: every film denser than its surroundings), the Airy sum in the real
/// form the table builder uses, which needs one cosine per wavelength instead of complex
/// exponentials and divisions.
fn rim_rgb(lut: &FilmLut, c: f32, thickness_nm: f32) -> (Vec3, Vec3) {
    let stack = lut.stack();
    let (c, d) = (c as f64, thickness_nm.max(0.0) as f64);
    if d <= 0.0 {
        let f = lut.lookup(c, d);
        return (
            Vec3::from(f.r.map(|v| v as f32)),
            Vec3::from(f.t.map(|v| v as f32)),
        );
    }
    let obs = observer();
    let i = stack.interfaces(c);
    let real = i.nf_cos_f.im == 0.0
        && i.r01
            .iter()
            .chain(&i.r13)
            .chain(&i.t01t13)
            .all(|z| z.im == 0.0);
    let (mut r, mut t) = ([0.0f64; 3], [0.0f64; 3]);
    let (a, b) = ([i.r01[0].re, i.r01[1].re], [i.r13[0].re, i.r13[1].re]);
    let tau2 = [i.t01t13[0].re.powi(2), i.t01t13[1].re.powi(2)];
    for k in 0..CIE_COUNT {
        let phase = 4.0 * std::f64::consts::PI * d / obs.wavelength_nm[k];
        let (rk, tk) = if real {
            // R = (a² + b² + 2ab cos 2δ) / (1 + a²b² + 2ab cos 2δ), T = flux τ² / (same)
            let cos2d = (i.nf_cos_f.re * phase).cos();
            let (mut rr, mut tt) = (0.0, 0.0);
            for pol in 0..2 {
                let ab2 = 2.0 * a[pol] * b[pol] * cos2d;
                let inv = 1.0 / (1.0 + a[pol] * a[pol] * b[pol] * b[pol] + ab2);
                rr += (a[pol] * a[pol] + b[pol] * b[pol] + ab2) * inv;
                tt += tau2[pol] * inv;
            }
            (0.5 * rr, 0.5 * i.flux * tt)
        } else {
            let res = airy(&i, (i.nf_cos_f * phase).exp_i());
            (res.r(), res.t())
        };
        for ch in 0..3 {
            r[ch] += rk * obs.rgb_weight[k][ch];
            t[ch] += tk * obs.rgb_weight[k][ch];
        }
    }
    (
        Vec3::from(r.map(|v| v as f32)),
        Vec3::from(t.map(|v| v as f32)),
    )
}

/// `film_rt_lut` of shaders/film_lut.wgsl in f32: linear between cos θ rows, Catmull-Rom
/// along path thickness, edge taps clamped. `FilmLut::lookup` is the same interpolation in
/// f64 with closures per tap, several times slower; below `LUT_MIN_COS` both integrate the
/// spectrum directly (a thin rim of each bubble), so that part is delegated to it.
fn lut_rgb(lut: &FilmLut, cos_theta: f32, thickness_nm: f32) -> (Vec3, Vec3) {
    let c = if cos_theta.is_nan() {
        1.0
    } else {
        cos_theta.clamp(0.0, 1.0)
    };
    if c < LUT_MIN_COS as f32 {
        return rim_rgb(lut, c, thickness_nm);
    }
    let (cols, rows) = lut.dims();
    let st = lut.stack();
    let k = (st.outer_ior / st.film_ior) as f32;
    let max_path = LUT_MAX_THICKNESS_NM as f32;
    let cf = (1.0 - k * k * (1.0 - c * c)).abs().sqrt();
    let p = (thickness_nm.max(0.0) * cf).min(max_path);
    let row = (1.0 - c.ln() / (LUT_MIN_COS as f32).ln()).clamp(0.0, 1.0);
    let (x, y) = (p / max_path * (cols - 1) as f32, row * (rows - 1) as f32);
    // x, y >= 0, so truncation is floor (and inlines, unlike f32::floor without SSE4.1)
    let i = (x as usize).min(cols - 2);
    let j = (y as usize).min(rows - 2);
    let (fx, fy) = (x - i as f32, y - j as f32);
    let (t, t2, t3) = (fx, fx * fx, fx * fx * fx);
    let w = [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ];
    let taps = [i.saturating_sub(1), i, i + 1, (i + 2).min(cols - 1)];
    let fetch = |tex: &[[f32; 4]]| -> Vec3 {
        let row = |r: usize| -> Vec4 {
            let base = &tex[r * cols..(r + 1) * cols];
            (0..4).fold(Vec4::ZERO, |acc, m| acc + Vec4::from(base[taps[m]]) * w[m])
        };
        let (lo, hi) = (row(j), row(j + 1));
        lo.lerp(hi, fy).truncate()
    };
    (fetch(lut.reflect_texels()), fetch(lut.transmit_texels()))
}

const FAR: f32 = 1.0e30;
const RR_DEPTH: u32 = 3;
const MAX_SPLIT: usize = super::MAX_SPLIT_BOUNCES as usize;

fn lum(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

fn max3(c: Vec3) -> f32 {
    c.max_element()
}

fn basis(n: Vec3) -> Mat3 {
    let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    Mat3::from_cols(
        Vec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x),
        Vec3::new(b, s + n.y * n.y * a, -n.y),
        n,
    )
}

fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

fn offset(p: Vec3) -> f32 {
    1.0e-4 * p.abs().max_element().max(1.0)
}

#[derive(Clone, Copy)]
struct Mat {
    albedo: Vec3,
    ggx: bool,
    roughness: f32,
    metallic: f32,
}

impl From<&Material> for Mat {
    fn from(m: &Material) -> Self {
        match *m {
            Material::Diffuse { albedo } => Mat {
                albedo,
                ggx: false,
                roughness: 1.0,
                metallic: 0.0,
            },
            Material::Ggx {
                albedo,
                roughness,
                metallic,
            } => Mat {
                albedo,
                ggx: true,
                roughness,
                metallic,
            },
        }
    }
}

impl Mat {
    fn alpha(&self) -> f32 {
        let r = self.roughness.clamp(0.02, 1.0);
        r * r
    }
    fn spec_prob(&self) -> f32 {
        if self.ggx {
            0.5 + 0.5 * self.metallic.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

fn ggx_d(a2: f32, nh: f32) -> f32 {
    let k = nh * nh * (a2 - 1.0) + 1.0;
    a2 / (PI * k * k)
}

fn ggx_g1(a2: f32, c: f32) -> f32 {
    2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt())
}

fn bsdf_eval(m: &Mat, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    let ni = n.dot(wi);
    let no = n.dot(wo);
    if ni <= 0.0 || no <= 0.0 {
        return Vec3::ZERO;
    }
    if !m.ggx {
        return m.albedo * (ni / PI);
    }
    let metal = m.metallic.clamp(0.0, 1.0);
    let diffuse = m.albedo * ((1.0 - metal) * ni / PI);
    let h = (wo + wi).normalize();
    let a = m.alpha();
    let a2 = a * a;
    let f0 = Vec3::splat(0.04).lerp(m.albedo, metal);
    let f = f0 + (Vec3::ONE - f0) * (1.0 - wo.dot(h).max(0.0)).powi(5);
    diffuse + f * (ggx_d(a2, n.dot(h)) * ggx_g1(a2, ni) * ggx_g1(a2, no) / (4.0 * no))
}

fn bsdf_pdf(m: &Mat, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
    let ni = n.dot(wi);
    if ni <= 0.0 || n.dot(wo) <= 0.0 {
        return 0.0;
    }
    let ps = m.spec_prob();
    let mut pdf = (1.0 - ps) * ni / PI;
    if ps > 0.0 {
        let h = (wo + wi).normalize();
        let a = m.alpha();
        pdf += ps * ggx_d(a * a, n.dot(h)) * n.dot(h) / (4.0 * wo.dot(h).max(1.0e-7));
    }
    pdf
}

/// (wi, f·cos/pdf, pdf)
fn bsdf_sample(m: &Mat, n: Vec3, wo: Vec3, rng: &mut Rng) -> (Vec3, Vec3, f32) {
    let ps = m.spec_prob();
    let u0 = rng.next();
    let u = rng.next2();
    let frame = basis(n);
    let wi = if u0 < ps {
        let a = m.alpha();
        let a2 = a * a;
        let cos_h = ((1.0 - u.x) / (1.0 + (a2 - 1.0) * u.x)).sqrt();
        let sin_h = (1.0 - cos_h * cos_h).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        let h = frame * Vec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h);
        reflect(-wo, h)
    } else {
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        frame * Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u.x).max(0.0).sqrt())
    };
    let pdf = bsdf_pdf(m, n, wo, wi);
    if pdf <= 0.0 {
        return (wi, Vec3::ZERO, 0.0);
    }
    (wi, bsdf_eval(m, n, wo, wi) / pdf, pdf)
}

#[derive(Clone, Copy)]
struct Branch {
    o: Vec3,
    tmin: f32,
    d: Vec3,
    mis_pdf: f32,
    beta: Vec3,
    depth: u32,
    splits: u32,
    rr_scale: f32,
}

impl Branch {
    const ZERO: Branch = Branch {
        o: Vec3::ZERO,
        tmin: 0.0,
        d: Vec3::ZERO,
        mis_pdf: 0.0,
        beta: Vec3::ZERO,
        depth: 0,
        splits: 0,
        rr_scale: 0.0,
    };
}

/// What shading needs at a hit, per BVH slot (the GPU's `pt_shading` and `meta_bits`, plus
/// the normalised geometric normal, which the GPU recomputes at every hit).
#[derive(Clone, Copy)]
struct SlotShading {
    /// Per corner: shading normal (xyz) and film thickness (w).
    corners: [Vec4; 3],
    ng: Vec3,
    meta: u32,
}

/// One topology's scene in the form the CPU tracer reads.
struct CpuScene {
    /// The GPU's hierarchy: kept for refitting and as the source of `accel`.
    bvh: SceneBvh,
    accel: CpuBvh,
    shading: Vec<SlotShading>,
    materials: Vec<Mat>,
    /// (height, material index)
    ground: Option<(f32, u32)>,
}

impl CpuScene {
    fn new(scene: &SceneGeometry) -> Result<Self, TracerError> {
        let flat = FlatScene::new(scene)?;
        let bvh = SceneBvh::build(&flat.tris)?;
        let mut s = CpuScene {
            accel: CpuBvh::default(),
            bvh,
            shading: Vec::new(),
            materials: flat.materials.iter().map(Mat::from).collect(),
            ground: flat.ground,
        };
        s.derive(&flat);
        Ok(s)
    }

    /// Refits the hierarchy to moved vertices (same meshes and triangle lists).
    fn refit(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        let flat = FlatScene::new(scene)?;
        if flat.tris.len() != self.bvh.triangle_count() {
            return Err(TracerError::TopologyChanged(format!(
                "{} triangles, expected {}",
                flat.tris.len(),
                self.bvh.triangle_count()
            )));
        }
        self.bvh.refit(&flat.tris)?;
        self.materials = flat.materials.iter().map(Mat::from).collect();
        self.ground = flat.ground;
        self.derive(&flat);
        Ok(())
    }

    /// Everything that follows from the hierarchy and the flat scene.
    fn derive(&mut self, flat: &FlatScene) {
        self.accel = CpuBvh::from_scene_bvh(&self.bvh);
        self.shading = self
            .bvh
            .order
            .iter()
            .zip(&self.bvh.triangles)
            .map(|(&o, t)| SlotShading {
                corners: flat.shading[o as usize].map(Vec4::from),
                // as the GPU computes it: normalize(cross(e1, e2))
                ng: Vec3::from(t.e1).cross(Vec3::from(t.e2)).normalize(),
                meta: flat.meta[o as usize],
            })
            .collect();
    }
}

/// Hit slot value for the ground plane.
const GROUND_SLOT: u32 = u32::MAX - 1;

/// One render pass's read-only state: scene, lights, film, settings.
struct Ctx<'a, E: ?Sized, F: ?Sized> {
    scene: &'a CpuScene,
    env: &'a E,
    film: &'a F,
    s: RenderSettings,
    frame: CameraFrame,
}

impl<E: EnvLight + ?Sized, F: FilmColour + ?Sized> Ctx<'_, E, F> {
    /// Closest hit as (t, slot, u, v); slot `GROUND_SLOT` is the ground plane.
    #[inline]
    fn trace(
        &self,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        tmax: f32,
        rays: &mut u64,
    ) -> Option<(f32, u32, f32, f32)> {
        *rays += 1;
        let mut best = self
            .scene
            .accel
            .intersect(o, d, tmin, tmax)
            .map(|h| (h.t, h.slot, h.u, h.v));
        if let Some((gh, _)) = self.scene.ground {
            if d.y != 0.0 {
                let t = (gh - o.y) / d.y;
                let limit = best.map_or(tmax, |b| b.0);
                if t >= tmin && t < limit {
                    best = Some((t, GROUND_SLOT, 0.0, 0.0));
                }
            }
        }
        best
    }

    #[inline]
    fn occluded(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32, rays: &mut u64) -> bool {
        *rays += 1;
        if let Some((gh, _)) = self.scene.ground {
            if d.y != 0.0 {
                let t = (gh - o.y) / d.y;
                if t >= tmin && t < tmax {
                    return true;
                }
            }
        }
        self.scene.accel.occluded(o, d, tmin, tmax)
    }

    fn spectral_mode(&self) -> bool {
        self.s.film_model == FilmModel::Spectral
    }

    /// An RGB quantity as the path's channels see it (uplifted in the spectral model).
    fn colour(&self, c: Vec3, lambda: Vec3) -> Vec3 {
        if !self.spectral_mode() {
            return c;
        }
        let rgb = [c.x as f64, c.y as f64, c.z as f64];
        Vec3::new(
            uplift(rgb, lambda.x as f64) as f32,
            uplift(rgb, lambda.y as f64) as f32,
            uplift(rgb, lambda.z as f64) as f32,
        )
    }

    fn to_rgb(&self, l: Vec3, lambda: Vec3) -> Vec3 {
        if !self.spectral_mode() {
            return l;
        }
        let w = |x: f32| Vec3::from(spectral_weight(x as f64).map(|v| v as f32));
        (w(lambda.x) * l.x + w(lambda.y) * l.y + w(lambda.z) * l.z) / 3.0
    }

    fn film(&self, cos_t: f32, thickness: f32, lambda: Vec3) -> (Vec3, Vec3) {
        match self.s.film_model {
            FilmModel::Spectral => {
                let a = self.film.spectral(cos_t, thickness, lambda.x);
                let b = self.film.spectral(cos_t, thickness, lambda.y);
                let c = self.film.spectral(cos_t, thickness, lambda.z);
                (Vec3::new(a.0, b.0, c.0), Vec3::new(a.1, b.1, c.1))
            }
            m => self.film.rgb(m, cos_t, thickness),
        }
    }

    /// `pt_radiance`, step for step.
    fn radiance(&self, o0: Vec3, d0: Vec3, lambda: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        let mut l = Vec3::ZERO;
        let mut stack = [Branch::ZERO; MAX_SPLIT];
        let mut sp = 0usize;
        let mut b = Branch {
            o: o0,
            tmin: 0.0,
            d: d0,
            mis_pdf: 0.0,
            beta: Vec3::ONE,
            depth: 0,
            splits: 0,
            rr_scale: 1.0,
        };
        loop {
            loop {
                let Some((ht, slot, hu, hv)) = self.trace(b.o, b.d, b.tmin, FAR, rays) else {
                    let mut w = 1.0;
                    if b.mis_pdf > 0.0 {
                        let pe = self.env.pdf(b.d);
                        w = b.mis_pdf * b.mis_pdf / (b.mis_pdf * b.mis_pdf + pe * pe);
                    }
                    l += b.beta * self.colour(self.env.radiance(b.d), lambda) * w;
                    break;
                };
                if b.depth >= self.s.max_depth {
                    break;
                }
                let p = b.o + b.d * ht;
                let eps = offset(p);
                let (mut ng, mut ns, meta, thickness) = if slot == GROUND_SLOT {
                    (Vec3::Y, Vec3::Y, self.scene.ground.map_or(0, |g| g.1), 0.0)
                } else {
                    let sh = &self.scene.shading[slot as usize];
                    let w0 = 1.0 - hu - hv;
                    let sv = sh.corners[0] * w0 + sh.corners[1] * hu + sh.corners[2] * hv;
                    (sh.ng, sv.truncate().normalize(), sh.meta, sv.w)
                };
                if ng.dot(b.d) > 0.0 {
                    ng = -ng;
                }
                if ns.dot(ng) < 0.0 {
                    ns = -ns;
                }
                b.depth += 1;
                if meta == BUBBLE_META {
                    let cos_t = ns.dot(b.d).abs().clamp(0.0, 1.0);
                    let (r, t) = self.film(cos_t, thickness, lambda);
                    let refl = reflect(b.d, ns);
                    let lr = lum(r).max(0.0);
                    let lt = lum(t).max(0.0);
                    if lr + lt <= 0.0 {
                        break;
                    }
                    let pr = lr / (lr + lt);
                    if b.splits < self.s.split_bounces && sp < MAX_SPLIT {
                        stack[sp] = Branch {
                            o: p,
                            tmin: eps,
                            d: b.d,
                            mis_pdf: 0.0,
                            beta: b.beta * t,
                            depth: b.depth,
                            splits: b.splits + 1,
                            rr_scale: b.rr_scale * (1.0 - pr),
                        };
                        sp += 1;
                        b.splits += 1;
                        b.rr_scale *= pr;
                        b.o = p + ng * eps;
                        b.tmin = 0.0;
                        b.d = refl;
                        b.beta *= r;
                    } else if rng.next() < pr {
                        b.beta *= r / pr;
                        b.o = p + ng * eps;
                        b.tmin = 0.0;
                        b.d = refl;
                    } else {
                        b.beta *= t / (1.0 - pr);
                        b.o = p;
                        b.tmin = eps;
                    }
                    b.mis_pdf = 0.0;
                } else {
                    let mut m = self.scene.materials[meta as usize];
                    m.albedo = self.colour(m.albedo, lambda);
                    let wo = -b.d;
                    let n = if ns.dot(wo) > 0.0 { ns } else { ng };
                    let po = p + ng * eps;
                    let (edir, erad, epdf) = self.env.sample(rng.next2());
                    if epdf > 0.0 && ng.dot(edir) > 0.0 {
                        let f = bsdf_eval(&m, n, wo, edir);
                        if max3(f) > 0.0 && !self.occluded(po, edir, 0.0, FAR, rays) {
                            let pb = bsdf_pdf(&m, n, wo, edir);
                            let w = epdf * epdf / (epdf * epdf + pb * pb);
                            l += b.beta * f * self.colour(erad, lambda) * (w / epdf);
                        }
                    }
                    let (wi, weight, pdf) = bsdf_sample(&m, n, wo, rng);
                    if pdf <= 0.0 || ng.dot(wi) <= 0.0 {
                        break;
                    }
                    b.beta *= weight;
                    b.o = po;
                    b.tmin = 0.0;
                    b.d = wi;
                    b.mis_pdf = pdf;
                }
                if b.depth >= RR_DEPTH {
                    let q = (max3(b.beta) / b.rr_scale.max(1.0e-12)).min(0.95);
                    if rng.next() >= q {
                        break;
                    }
                    b.beta /= q;
                }
            }
            if sp == 0 {
                break;
            }
            sp -= 1;
            b = stack[sp];
        }
        if !l.is_finite() || max3(l.abs()) >= 1.0e20 {
            return Vec3::ZERO;
        }
        self.to_rgb(l, lambda)
    }

    /// One sample of pixel (x, y): `pathtrace_main`'s loop body and `pt_camera_ray`.
    #[inline]
    fn sample(&self, x: u32, y: u32, sample_index: u32, rays: &mut u64) -> Vec3 {
        let (w, h) = (self.s.width, self.s.height);
        let f = &self.frame;
        let mut rng = Rng::for_sample(self.s.seed, sample_index, y * w + x);
        let jitter = rng.next2();
        let px = Vec2::new(x as f32, y as f32) + jitter;
        let ndc = Vec2::new(2.0 * px.x / w as f32 - 1.0, 1.0 - 2.0 * px.y / h as f32);
        let dir = (f.forward + ndc.x * f.right + ndc.y * f.up).normalize();
        let lens = rng.next2();
        let (o, d) = if f.lens_radius <= 0.0 {
            (f.origin, dir)
        } else {
            let focus = f.origin + dir * (f.focus_distance / dir.dot(f.forward));
            let r = f.lens_radius * lens.x.sqrt();
            let phi = 2.0 * PI * lens.y;
            let o =
                f.origin + r * phi.cos() * f.right.normalize() + r * phi.sin() * f.up.normalize();
            (o, (focus - o).normalize())
        };
        let lambda = if self.spectral_mode() {
            let u = rng.next();
            Vec3::new(0.0, 1.0 / 3.0, 2.0 / 3.0).map(|o| 380.0 + 400.0 * (u + o).fract())
        } else {
            Vec3::ZERO
        };
        self.radiance(o, d, lambda, &mut rng, rays)
    }

    /// Adds samples `base..base + count` of every pixel to `accum` (rgb sum, sample count)
    /// and returns the rays traced. Each pixel is summed by one thread in sample order, so
    /// the bytes do not depend on the number of threads.
    fn accumulate(&self, accum: &mut [[f32; 4]], base: u32, count: u32) -> u64 {
        let w = self.s.width as usize;
        accum
            .par_chunks_mut(w)
            .enumerate()
            .map(|(y, row)| {
                let mut rays = 0u64;
                for (x, px) in row.iter_mut().enumerate() {
                    let mut sum = Vec3::ZERO;
                    for s in 0..count {
                        sum += self.sample(x as u32, y as u32, base + s, &mut rays);
                    }
                    px[0] += sum.x;
                    px[1] += sum.y;
                    px[2] += sum.z;
                    px[3] += count as f32;
                }
                rays
            })
            .sum()
    }
}

/// Renders `settings.spp` samples on the CPU (all cores) with the same estimator and
/// random streams as the GPU tracer.
pub fn render_reference<E: EnvLight + ?Sized, F: FilmColour + ?Sized>(
    scene: &SceneGeometry,
    camera: &Camera,
    settings: &RenderSettings,
    env: &E,
    film: &F,
) -> Result<HdrImage, TracerError> {
    settings.validate()?;
    let frame = camera.frame(settings.width, settings.height)?;
    let scene = CpuScene::new(scene)?;
    let ctx = Ctx {
        scene: &scene,
        env,
        film,
        s: *settings,
        frame,
    };
    let mut accum = vec![[0.0f32; 4]; settings.width as usize * settings.height as usize];
    ctx.accumulate(&mut accum, 0, settings.spp);
    Ok(mean_image(settings.width, settings.height, &accum))
}

fn mean_image(width: u32, height: u32, accum: &[[f32; 4]]) -> HdrImage {
    HdrImage {
        width: width as usize,
        height: height as usize,
        pixels: accum
            .iter()
            .map(|s| {
                let n = s[3].max(1.0);
                [s[0] / n, s[1] / n, s[2] / n, 1.0]
            })
            .collect(),
    }
}

/// The CPU tracer with the GPU [`super::Renderer`]'s interface: geometry that is rebuilt
/// or refitted, progressive accumulation keyed on camera and settings, a ray count per
/// call. The environment and film are owned and generic, so the hot loop calls them
/// directly.
pub struct CpuRenderer<E = Environment, F = FilmLut> {
    env: E,
    film: F,
    scene: CpuScene,
    accum: Vec<[f32; 4]>,
    dims: (u32, u32),
    spp_so_far: u32,
    last_key: Option<(Camera, RenderSettings)>,
    adapter: String,
}

impl<E: EnvLight, F: FilmColour> CpuRenderer<E, F> {
    /// A renderer with an empty scene, on rayon's global pool.
    pub fn new(env: E, film: F) -> Self {
        CpuRenderer {
            env,
            film,
            scene: CpuScene::new(&SceneGeometry::default()).expect("the empty scene is valid"),
            accum: Vec::new(),
            dims: (0, 0),
            spp_so_far: 0,
            last_key: None,
            adapter: format!("cpu (rayon, {} threads)", rayon::current_num_threads()),
        }
    }

    /// Full rebuild: new BVH. Needed when meshes or triangles changed.
    pub fn set_geometry(&mut self, scene: &SceneGeometry) -> Result<(), TracerError> {
        self.scene = CpuScene::new(scene)?;
        self.reset();
        Ok(())
    }

    /// Vertices moved, topology unchanged: refits the BVH (O(n), no rebuild). Returns the
    /// time spent.
    pub fn update_positions(&mut self, scene: &SceneGeometry) -> Result<Duration, TracerError> {
        let start = Instant::now();
        self.scene.refit(scene)?;
        self.reset();
        Ok(start.elapsed())
    }

    /// Forgets the accumulated samples.
    pub fn reset(&mut self) {
        self.spp_so_far = 0;
        self.last_key = None;
    }

    /// Samples accumulated since the last reset.
    pub fn spp_so_far(&self) -> u32 {
        self.spp_so_far
    }

    /// Adds `samples` samples per pixel and returns the total so far; a different camera or
    /// settings (other than `spp`) than the previous call restarts the accumulation.
    pub fn accumulate(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<u32, TracerError> {
        Ok(self.accumulate_stats(camera, settings, samples)?.spp)
    }

    pub fn accumulate_stats(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        samples: u32,
    ) -> Result<RenderStats, TracerError> {
        settings.validate()?;
        let frame = camera.frame(settings.width, settings.height)?;
        let key = (
            *camera,
            RenderSettings {
                spp: 0,
                ..*settings
            },
        );
        let dims = (settings.width, settings.height);
        if self.last_key.as_ref() != Some(&key) || self.dims != dims {
            self.spp_so_far = 0;
            self.last_key = Some(key);
        }
        if self.spp_so_far == 0 {
            self.dims = dims;
            self.accum.clear();
            self.accum
                .resize(dims.0 as usize * dims.1 as usize, [0.0; 4]);
        }
        let start = Instant::now();
        let ctx = Ctx {
            scene: &self.scene,
            env: &self.env,
            film: &self.film,
            s: *settings,
            frame,
        };
        let rays = ctx.accumulate(&mut self.accum, self.spp_so_far, samples);
        self.spp_so_far += samples;
        let seconds = start.elapsed().as_secs_f64();
        Ok(RenderStats {
            rays,
            seconds,
            mrays_per_s: rays as f64 / seconds.max(1e-9) / 1e6,
            spp: self.spp_so_far,
            adapter: self.adapter.clone(),
        })
    }

    /// The mean of the samples accumulated so far (black before any).
    pub fn read_image(&self) -> Result<HdrImage, TracerError> {
        if self.accum.is_empty() {
            return Ok(HdrImage {
                width: 0,
                height: 0,
                pixels: Vec::new(),
            });
        }
        Ok(mean_image(self.dims.0, self.dims.1, &self.accum))
    }

    /// A complete frame of `settings.spp` samples, from scratch.
    pub fn render(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<(HdrImage, RenderStats), TracerError> {
        self.reset();
        let stats = self.accumulate_stats(camera, settings, settings.spp)?;
        Ok((self.read_image()?, stats))
    }

    /// "cpu (rayon, N threads)": what `--stats` reports as the adapter.
    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// The current hierarchy (the same tree the GPU renderer builds).
    pub fn bvh(&self) -> &SceneBvh {
        &self.scene.bvh
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracer::{BubbleMesh, GroundPlane, PropMesh};

    fn sphere(subdiv: u32, centre: Vec3, radius: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let s = crate::bubble_sim::shapes::icosphere(subdiv);
        (
            s.positions
                .iter()
                .map(|p| centre + p.as_vec3() * radius)
                .collect(),
            s.triangles,
        )
    }

    /// A bubble, a diffuse ball and a glossy ground: every shading path.
    fn mixed() -> SceneGeometry {
        let (positions, triangles) = sphere(2, Vec3::ZERO, 1.0);
        let (bp, bt) = sphere(1, Vec3::new(1.4, -0.4, -0.8), 0.6);
        SceneGeometry {
            bubbles: vec![BubbleMesh {
                thickness_nm: positions.iter().map(|p| 500.0 - 300.0 * p.y).collect(),
                positions,
                triangles,
            }],
            props: vec![PropMesh {
                positions: bp,
                triangles: bt,
                material: Material::Diffuse {
                    albedo: Vec3::new(0.7, 0.3, 0.2),
                },
            }],
            ground: Some(GroundPlane {
                height: -1.0,
                material: Material::Ggx {
                    albedo: Vec3::splat(0.5),
                    roughness: 0.4,
                    metallic: 0.0,
                },
            }),
        }
    }

    fn camera() -> Camera {
        Camera {
            position: Vec3::new(0.0, 0.3, 3.2),
            target: Vec3::new(0.0, -0.1, 0.0),
            fov_y_deg: 50.0,
            ..Default::default()
        }
    }

    fn settings(spp: u32) -> RenderSettings {
        RenderSettings {
            width: 24,
            height: 16,
            spp,
            max_depth: 8,
            seed: 3,
            ..Default::default()
        }
    }

    fn bits(img: &HdrImage) -> Vec<u32> {
        img.pixels
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .collect()
    }

    fn renderer() -> CpuRenderer<UniformEnv, GreyFilm> {
        let mut r = CpuRenderer::new(UniformEnv(Vec3::new(0.8, 0.9, 1.0)), GreyFilm);
        r.set_geometry(&mixed()).unwrap();
        r
    }

    #[test]
    fn same_seed_same_bytes_on_any_number_of_threads() {
        let s = settings(4);
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| renderer().render(&camera(), &s).unwrap().0)
        };
        let one = on(1);
        assert_eq!(bits(&one), bits(&on(3)));
        assert_eq!(
            bits(&one),
            bits(&renderer().render(&camera(), &s).unwrap().0)
        );
        let other = renderer()
            .render(&camera(), &RenderSettings { seed: 4, ..s })
            .unwrap()
            .0;
        assert_ne!(bits(&one), bits(&other));
        // the reference entry point is the same tracer
        let reference = render_reference(
            &mixed(),
            &camera(),
            &s,
            &UniformEnv(Vec3::new(0.8, 0.9, 1.0)),
            &GreyFilm,
        )
        .unwrap();
        assert_eq!(bits(&one), bits(&reference));
    }

    #[test]
    fn progressive_accumulation_draws_the_same_samples_and_counts_rays() {
        let s = settings(4);
        let mut r = renderer();
        let (whole, st) = r.render(&camera(), &s).unwrap();
        assert_eq!(st.spp, 4);
        // at least the camera ray of every sample, and a shadow ray or bounce for many
        assert!(st.rays > 24 * 16 * 4, "{st:?}");
        assert!(st.adapter.starts_with("cpu (rayon, "), "{}", st.adapter);
        r.reset();
        r.accumulate(&camera(), &s, 1).unwrap();
        assert_eq!(r.accumulate(&camera(), &s, 3).unwrap(), 4);
        let steps = r.read_image().unwrap();
        let worst = whole
            .pixels
            .iter()
            .zip(&steps.pixels)
            .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "progressive differs by {worst}");
        // another camera restarts the accumulation
        let moved = Camera {
            position: Vec3::new(0.1, 0.3, 3.2),
            ..camera()
        };
        assert_eq!(r.accumulate(&moved, &s, 2).unwrap(), 2);
    }

    /// White furnace: a film with R + T = 1 and nothing else in a uniform sky shows the sky
    /// everywhere (Russian roulette only adds noise).
    #[test]
    fn white_furnace_bubble_shows_the_sky() {
        let (positions, triangles) = sphere(3, Vec3::ZERO, 1.0);
        let scene = SceneGeometry {
            bubbles: vec![BubbleMesh {
                positions,
                triangles,
                thickness_nm: vec![400.0],
            }],
            ..Default::default()
        };
        let sky = Vec3::new(0.8, 0.9, 1.0);
        let mut r = CpuRenderer::new(UniformEnv(sky), GreyFilm);
        r.set_geometry(&scene).unwrap();
        for split in [0, 2] {
            let s = RenderSettings {
                split_bounces: split,
                ..settings(8)
            };
            let img = r.render(&camera(), &s).unwrap().0;
            for c in 0..3 {
                let mean = img.pixels.iter().map(|p| p[c] as f64).sum::<f64>()
                    / img.pixels.len() as f64
                    / sky[c] as f64;
                assert!(
                    (mean - 1.0).abs() < 0.01,
                    "split {split} channel {c}: {mean}"
                );
            }
        }
    }

    #[test]
    fn refit_renders_what_a_rebuild_renders() {
        let s = settings(2);
        let mut moved = mixed();
        for p in moved.bubbles[0].positions.iter_mut() {
            *p += Vec3::new(0.3, 0.05, 0.0);
        }
        let mut a = renderer();
        a.update_positions(&moved).unwrap();
        let mut b = renderer();
        b.set_geometry(&moved).unwrap();
        let (ia, ib) = (
            a.render(&camera(), &s).unwrap().0,
            b.render(&camera(), &s).unwrap().0,
        );
        // the refitted tree has other boxes but the same triangles: the same hits (up to
        // which of two triangles sharing an edge a ray through it takes)
        let worst = ia
            .pixels
            .iter()
            .zip(&ib.pixels)
            .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "refit and rebuild differ by {worst}");
        let still = renderer().render(&camera(), &s).unwrap().0;
        assert_ne!(
            bits(&ia),
            bits(&still),
            "update_positions did not move anything"
        );
        let mut fewer = moved.clone();
        fewer.bubbles[0].triangles.pop();
        assert!(matches!(
            a.update_positions(&fewer),
            Err(TracerError::TopologyChanged(_))
        ));
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut r = renderer();
        let mut bad = mixed();
        bad.bubbles[0].triangles.push([0, 1, 999_999]);
        let e = r.set_geometry(&bad).unwrap_err().to_string();
        assert!(e.contains("bubble 0") && !e.contains('\n'), "{e}");
        let cam = Camera {
            target: camera().position,
            ..camera()
        };
        assert!(r.render(&cam, &settings(1)).is_err());
        let zero = RenderSettings {
            width: 0,
            ..settings(1)
        };
        assert!(r.render(&camera(), &zero).is_err());
    }

    /// The f32 table read against the film module's own f64 `lookup` (an independent
    /// implementation of the same interpolation), and the rim sum against it exactly.
    #[test]
    fn film_table_reads_like_the_film_module() {
        let lut = FilmLut::build(1.33, 1.0).unwrap();
        let mut worst = 0.0f32;
        for i in 0..=60 {
            let c = 0.1 + 0.9 * i as f32 / 60.0;
            for j in 0..=97 {
                let d = 25.0 * j as f32;
                let (r, t) = lut_rgb(&lut, c, d);
                let f = lut.lookup(c as f64, d as f64);
                for ch in 0..3 {
                    worst = worst
                        .max((r[ch] - f.r[ch] as f32).abs())
                        .max((t[ch] - f.t[ch] as f32).abs());
                }
            }
        }
        assert!(worst < 2e-4, "f32 table read differs by {worst}");
        // the rim: the real-amplitude Airy sum against the film module's complex one
        for c in [0.0, 0.003, 0.05, 0.0999] {
            for d in [0.0, 7.0, 350.0, 1900.0] {
                let (r, t) = lut_rgb(&lut, c, d);
                let f = lut.lookup(c as f64, d as f64);
                for ch in 0..3 {
                    assert!(
                        (r[ch] - f.r[ch] as f32).abs() < 1e-6,
                        "R at cos {c}, {d} nm"
                    );
                    assert!(
                        (t[ch] - f.t[ch] as f32).abs() < 1e-6,
                        "T at cos {c}, {d} nm"
                    );
                }
            }
        }
        // a film thinner than air (n < 1: total internal reflection) takes the complex path
        let thin = FilmLut::build(0.8, 1.0).unwrap();
        let (r, _) = lut_rgb(&thin, 0.05, 300.0);
        let f = thin.lookup(0.05, 300.0);
        assert!((r[1] - f.r[1] as f32).abs() < 1e-6);
    }

    #[test]
    fn fast_environment_reads_match_the_environment_module() {
        let (w, h) = (64, 32);
        let texels = (0..w * h)
            .map(|i| Vec3::new((i % 7) as f32, (i % 13) as f32 * 0.5, 1.0 + (i / w) as f32))
            .collect();
        let env = Environment::from_equirect(w, h, texels)
            .unwrap()
            .with_rotation_deg(30.0)
            .with_intensity(1.5);
        let mut rng = Rng::for_sample(1, 2, 3);
        let (mut same_pdf, n) = (0, 20_000);
        for i in 0..n {
            let d = if i < 8 {
                // axes and the seam behind the camera
                [
                    Vec3::X,
                    -Vec3::X,
                    Vec3::Y,
                    -Vec3::Y,
                    Vec3::Z,
                    -Vec3::Z,
                    Vec3::new(0.0, 0.5, 1.0),
                    Vec3::new(-0.0, -0.5, 1.0),
                ][i]
                    .normalize()
            } else {
                let z = 1.0 - 2.0 * rng.next();
                let phi = 2.0 * PI * rng.next();
                let r = (1.0 - z * z).max(0.0).sqrt();
                Vec3::new(r * phi.cos(), z, r * phi.sin())
            };
            let want = env.radiance(d);
            let got = EnvLight::radiance(&env, d);
            assert!(
                (got - want).abs().max_element() <= 1e-4 * want.abs().max_element().max(1.0),
                "{d}: {got} vs {want}"
            );
            same_pdf += (EnvLight::pdf(&env, d) == env.pdf(d)) as usize;
            let (a, b) = (atan2_fast(d.x, -d.z), d.x.atan2(-d.z));
            assert!(
                (a - b).abs() < 1e-6 || ((a - b).abs() - std::f32::consts::TAU).abs() < 1e-5,
                "atan2 {a} vs {b}"
            );
        }
        // a texel's pdf differs only where the direction lies on a texel border
        assert!(same_pdf as f64 > 0.999 * n as f64, "{same_pdf} of {n}");
        let u = Vec2::new(0.3, 0.7);
        let (dir, rad, pdf) = EnvLight::sample(&env, u);
        let s = env.sample(u);
        assert_eq!((dir, pdf), (s.dir, s.pdf));
        assert!((rad - s.radiance).abs().max_element() < 1e-4 * s.radiance.max_element());
        assert_eq!(atan2_fast(0.0, -0.0), 0.0f32.atan2(-0.0));
        assert_eq!(floor_fast(-0.5), -1.0);
        assert_eq!(floor_fast(2.0), 2.0);
    }
}
