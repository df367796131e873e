//! CPU reference path tracer: obvhs's CPU traversal plus a line-by-line port of
//! `shaders/pathtrace.wgsl` (same random streams, same estimator). Slow; it exists so the
//! GPU image can be checked against an independent implementation of the same maths.

use super::image::HdrImage;
use super::rng::Rng;
use super::scene::{FlatScene, Material, BUBBLE_META};
use super::{Camera, FilmModel, RenderSettings, SceneGeometry, TracerError};
use crate::bvh::SceneBvh;
use crate::film::spectral::{spectral_weight, uplift};
use crate::film::{film_rgb_rgb3, FilmLut, FilmStack};
use glam::{Mat3, Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// Light from infinitely far away, as the tracer needs it.
pub trait EnvLight: Sync {
    fn radiance(&self, dir: Vec3) -> Vec3;
    /// (direction, radiance, solid-angle pdf) for `u` uniform in [0, 1)².
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32);
    fn pdf(&self, dir: Vec3) -> f32;
}

impl EnvLight for crate::env::Environment {
    fn radiance(&self, dir: Vec3) -> Vec3 {
        crate::env::Environment::radiance(self, dir)
    }
    fn sample(&self, u: Vec2) -> (Vec3, Vec3, f32) {
        let s = crate::env::Environment::sample(self, u);
        (s.dir, s.radiance, s.pdf)
    }
    fn pdf(&self, dir: Vec3) -> f32 {
        crate::env::Environment::pdf(self, dir)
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
            _ => {
                let f = self.lookup(c as f64, t as f64);
                (
                    Vec3::from(f.r.map(|v| v as f32)),
                    Vec3::from(f.t.map(|v| v as f32)),
                )
            }
        }
    }
    fn spectral(&self, c: f32, t: f32, l: f32) -> (f32, f32) {
        spectral(&self.stack(), c, t, l)
    }
}

const FAR: f32 = 1.0e30;
const RR_DEPTH: u32 = 3;

struct Ctx<'a> {
    bvh: SceneBvh,
    meta: Vec<u32>,
    shading: Vec<[[f32; 4]; 3]>,
    materials: Vec<Material>,
    ground: Option<(f32, u32)>,
    env: &'a dyn EnvLight,
    film: &'a dyn FilmColour,
    s: RenderSettings,
    /// BVH slot of each original triangle.
    slot_of: Vec<u32>,
}

struct Hit {
    t: f32,
    /// Original triangle index, or None for the ground.
    tri: Option<u32>,
    u: f32,
    v: f32,
}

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

impl Ctx<'_> {
    fn trace(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        let mut best = self.bvh.intersect(o, d, tmin, tmax).map(|h| Hit {
            t: h.t,
            tri: Some(h.triangle),
            u: h.u,
            v: h.v,
        });
        if let Some((gh, _)) = self.ground {
            if d.y != 0.0 {
                let t = (gh - o.y) / d.y;
                let limit = best.as_ref().map_or(tmax, |b| b.t);
                if t >= tmin && t < limit {
                    best = Some(Hit {
                        t,
                        tri: None,
                        u: 0.0,
                        v: 0.0,
                    });
                }
            }
        }
        best
    }

    fn occluded(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> bool {
        if let Some((gh, _)) = self.ground {
            if d.y != 0.0 {
                let t = (gh - o.y) / d.y;
                if t >= tmin && t < tmax {
                    return true;
                }
            }
        }
        self.bvh.occluded(o, d, tmin, tmax)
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

    fn radiance(&self, o0: Vec3, d0: Vec3, lambda: Vec3, rng: &mut Rng) -> Vec3 {
        let mut l = Vec3::ZERO;
        let mut stack: Vec<Branch> = Vec::new();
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
                let Some(h) = self.trace(b.o, b.d, b.tmin, FAR) else {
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
                let p = b.o + b.d * h.t;
                let eps = offset(p);
                let (mut ng, mut ns, meta, thickness) = match h.tri {
                    None => (Vec3::Y, Vec3::Y, self.ground.map_or(0, |g| g.1), 0.0),
                    Some(tri) => {
                        let ng = self.geometric_normal(tri);
                        let s = &self.shading[tri as usize];
                        let w0 = 1.0 - h.u - h.v;
                        let sv: [f32; 4] =
                            std::array::from_fn(|k| s[0][k] * w0 + s[1][k] * h.u + s[2][k] * h.v);
                        (
                            ng,
                            Vec3::new(sv[0], sv[1], sv[2]).normalize(),
                            self.meta[tri as usize],
                            sv[3],
                        )
                    }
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
                    if b.splits < self.s.split_bounces
                        && stack.len() < super::MAX_SPLIT_BOUNCES as usize
                    {
                        stack.push(Branch {
                            o: p,
                            tmin: eps,
                            d: b.d,
                            mis_pdf: 0.0,
                            beta: b.beta * t,
                            depth: b.depth,
                            splits: b.splits + 1,
                            rr_scale: b.rr_scale * (1.0 - pr),
                        });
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
                    let mut m = Mat::from(&self.materials[meta as usize]);
                    m.albedo = self.colour(m.albedo, lambda);
                    let wo = -b.d;
                    let n = if ns.dot(wo) > 0.0 { ns } else { ng };
                    let po = p + ng * eps;
                    let (edir, erad, epdf) = self.env.sample(rng.next2());
                    if epdf > 0.0 && ng.dot(edir) > 0.0 {
                        let f = bsdf_eval(&m, n, wo, edir);
                        if max3(f) > 0.0 && !self.occluded(po, edir, 0.0, FAR) {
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
            match stack.pop() {
                Some(next) => b = next,
                None => break,
            }
        }
        if !l.is_finite() || max3(l.abs()) >= 1.0e20 {
            return Vec3::ZERO;
        }
        self.to_rgb(l, lambda)
    }

    /// Geometric normal of an original triangle, computed like the GPU (cross(e1, e2)).
    fn geometric_normal(&self, tri: u32) -> Vec3 {
        let slot = self.slot_of[tri as usize];
        let t = &self.bvh.triangles[slot as usize];
        Vec3::from(t.e1).cross(Vec3::from(t.e2)).normalize()
    }
}

/// Renders `settings.spp` samples on the CPU (all cores) with the same estimator and
/// random streams as the GPU tracer.
pub fn render_reference(
    scene: &SceneGeometry,
    camera: &Camera,
    settings: &RenderSettings,
    env: &dyn EnvLight,
    film: &dyn FilmColour,
) -> Result<HdrImage, TracerError> {
    settings.validate()?;
    let f = camera.frame(settings.width, settings.height)?;
    let flat = FlatScene::new(scene)?;
    let bvh = SceneBvh::build(&flat.tris)?;
    let mut slot_of = vec![0u32; bvh.order.len()];
    for (slot, &o) in bvh.order.iter().enumerate() {
        slot_of[o as usize] = slot as u32;
    }
    let ctx = Ctx {
        bvh,
        meta: flat.meta,
        shading: flat.shading,
        materials: flat.materials,
        ground: flat.ground,
        env,
        film,
        s: *settings,
        slot_of,
    };
    let (w, h) = (settings.width, settings.height);
    let pixels: Vec<[f32; 4]> = (0..w * h)
        .into_par_iter()
        .map(|pixel| {
            let (x, y) = (pixel % w, pixel / w);
            let mut sum = Vec3::ZERO;
            for s in 0..settings.spp {
                let mut rng = Rng::for_sample(settings.seed, s, pixel);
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
                    let o = f.origin
                        + r * phi.cos() * f.right.normalize()
                        + r * phi.sin() * f.up.normalize();
                    (o, (focus - o).normalize())
                };
                let lambda = if ctx.spectral_mode() {
                    let u = rng.next();
                    Vec3::new(0.0, 1.0 / 3.0, 2.0 / 3.0).map(|o| 380.0 + 400.0 * (u + o).fract())
                } else {
                    Vec3::ZERO
                };
                sum += ctx.radiance(o, d, lambda, &mut rng);
            }
            let n = settings.spp.max(1) as f32;
            [sum.x / n, sum.y / n, sum.z / n, 1.0]
        })
        .collect();
    Ok(HdrImage {
        width: w as usize,
        height: h as usize,
        pixels,
    })
}
