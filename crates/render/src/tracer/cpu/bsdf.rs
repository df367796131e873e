//! The opaque surfaces' BSDF, `shaders/pathtrace.wgsl`'s `pt_bsdf_*` line by line:
//! Lambert, or GGX (Walter et al. 2007, "Microfacet models for refraction through rough
//! surfaces") with Smith G1 and Schlick's Fresnel over a Lambert base, sampled by the
//! mixture of cosine and D(h)·cos(h) lobes that `spec_prob` weights.

use super::super::rng::Rng;
use super::super::Material;
use crate::colour::spaces::rec709_to_ap1_vec3;
use glam::{Mat3, Vec3};
use std::f32::consts::PI;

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

pub(super) fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// A ray `d` meeting a smooth dielectric whose normal `n` faces it, with
/// `eta` = n_incident / n_transmitted: the exact unpolarised Fresnel reflectance
/// (Born & Wolf) and the refracted direction, or reflectance 1 under total internal
/// reflection. `pt_dielectric` in `shaders/pathtrace.wgsl`, line by line.
pub(super) fn dielectric(d: Vec3, n: Vec3, eta: f32) -> (f32, Vec3) {
    let cos_i = (-d.dot(n)).clamp(0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return (1.0, Vec3::ZERO);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let f = 0.5 * (rs * rs + rp * rp);
    (f, d * eta + n * (eta * cos_i - cos_t))
}
#[derive(Clone, Copy)]
pub(super) struct Mat {
    pub(super) albedo: Vec3,
    ggx: bool,
    roughness: f32,
    metallic: f32,
    /// `Some(ior)` for a smooth dielectric (`albedo` is then its tint), which the
    /// integrator handles as a delta lobe like the films.
    pub(super) dielectric: Option<f32>,
}

/// Albedos and tints are linear Rec.709 in a `Material`; the tracer works in AP1.
impl From<&Material> for Mat {
    fn from(m: &Material) -> Self {
        match *m {
            Material::Diffuse { albedo } => Mat {
                albedo: rec709_to_ap1_vec3(albedo),
                ggx: false,
                roughness: 1.0,
                metallic: 0.0,
                dielectric: None,
            },
            Material::Ggx {
                albedo,
                roughness,
                metallic,
            } => Mat {
                albedo: rec709_to_ap1_vec3(albedo),
                ggx: true,
                roughness,
                metallic,
                dielectric: None,
            },
            Material::Dielectric { ior, tint } => Mat {
                albedo: rec709_to_ap1_vec3(tint),
                ggx: false,
                roughness: 0.0,
                metallic: 0.0,
                dielectric: Some(ior),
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

pub(super) fn bsdf_eval(m: &Mat, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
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

pub(super) fn bsdf_pdf(m: &Mat, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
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
pub(super) fn bsdf_sample(m: &Mat, n: Vec3, wo: Vec3, rng: &mut Rng) -> (Vec3, Vec3, f32) {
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
