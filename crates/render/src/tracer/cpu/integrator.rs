//! The estimator: `pt_radiance`, `pt_camera_ray` and `pathtrace_main` of
//! `shaders/pathtrace.wgsl` step for step (same random streams, same operation order), so
//! CPU and GPU images agree to float rounding (tests/tracer_gpu.rs).

use super::super::image::HdrImage;
use super::super::rng::Rng;
use super::super::scene::{is_film, CameraFrame, FILM_META_FLAG};
use super::super::{Camera, FilmModel, RenderSettings, SceneGeometry, TracerError};
use super::bsdf::{bsdf_eval, bsdf_pdf, bsdf_sample, dielectric, reflect};
use super::env::EnvLight;
use super::film::FilmColour;
use super::scene::CpuScene;
use crate::film::spectral::{spectral_xyz_weight, uplift_weights};
use crate::tracer::progressive::mean_image;
use glam::{Mat3, Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

const FAR: f32 = 1.0e30;
const RR_DEPTH: u32 = 3;
const MAX_SPLIT: usize = super::super::MAX_SPLIT_BOUNCES as usize;

/// Luminance in the working space (AP1, ACES S-2014-004), as `pt_lum`.
fn lum(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2722287, 0.6740818, 0.0536895))
}

fn max3(c: Vec3) -> f32 {
    c.max_element()
}

fn offset(p: Vec3) -> f32 {
    1.0e-4 * p.abs().max_element().max(1.0)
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
/// Hit slot value for the ground plane.
const GROUND_SLOT: u32 = u32::MAX - 1;

/// One render pass's read-only state: scene, lights, film, settings.
pub(super) struct Ctx<'a, E: ?Sized, F: ?Sized> {
    pub(super) scene: &'a CpuScene,
    pub(super) env: &'a E,
    pub(super) film: &'a F,
    pub(super) s: RenderSettings,
    pub(super) frame: CameraFrame,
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

    /// Geometric normal, interpolated shading normal, meta and film thickness at a hit.
    #[inline]
    fn hit_shading(&self, slot: u32, hu: f32, hv: f32) -> (Vec3, Vec3, u32, f32) {
        if slot == GROUND_SLOT {
            return (Vec3::Y, Vec3::Y, self.scene.ground.map_or(0, |g| g.1), 0.0);
        }
        let sh = &self.scene.shading[slot as usize];
        let w0 = 1.0 - hu - hv;
        let sv = sh.corners[0] * w0 + sh.corners[1] * hu + sh.corners[2] * hv;
        (sh.ng, sv.truncate().normalize(), sh.meta, sv.w)
    }

    /// `pt_transmittance`: what reaches `o` from the environment along `d`. A bubble film
    /// passes light weighted by its transmittance T at that crossing (cos θ and thickness
    /// of the hit, per channel as the film model gives it), exactly the weight the
    /// BSDF-sampled path carries on average when it continues straight through the film;
    /// anything else (a prop, a dielectric, the ground) blocks. At most `crossings` films
    /// are crossed: the film hits a BSDF-sampled path from the same vertex could still take
    /// before `max_depth` ends it, so both strategies cover the same set of paths and the
    /// MIS weights (see `radiance`) still sum to one on each of them.
    fn transmittance(
        &self,
        o: Vec3,
        d: Vec3,
        mut crossings: u32,
        lambda: Vec3,
        rays: &mut u64,
    ) -> Vec3 {
        let mut tr = Vec3::ONE;
        let (mut o, mut tmin) = (o, 0.0);
        loop {
            let Some((ht, slot, hu, hv)) = self.trace(o, d, tmin, FAR, rays) else {
                return tr;
            };
            let (_, ns, meta, thickness) = self.hit_shading(slot, hu, hv);
            if slot == GROUND_SLOT || !is_film(meta) || crossings == 0 {
                return Vec3::ZERO;
            }
            let cos_t = ns.dot(d).abs().clamp(0.0, 1.0);
            let (_, t) = self.film(meta, cos_t, thickness, lambda);
            // where the BSDF-sampled path never transmits, neither does this estimate
            if lum(t) <= 0.0 {
                return Vec3::ZERO;
            }
            tr *= t;
            crossings -= 1;
            let p = o + d * ht;
            o = p;
            tmin = offset(p);
        }
    }

    fn spectral_mode(&self) -> bool {
        self.s.film_model == FilmModel::Spectral
    }

    /// How [`Self::colour`] uplifts for a path of wavelengths `lambda`: row i holds the
    /// working-space weights of wavelength i ([`uplift_weights`], once per path rather than
    /// once per colour and wavelength).
    fn uplift_rows(&self, lambda: Vec3) -> Mat3 {
        if !self.spectral_mode() {
            return Mat3::IDENTITY;
        }
        let row = |l: f32| {
            let w = uplift_weights(l as f64);
            Vec3::new(w[0] as f32, w[1] as f32, w[2] as f32)
        };
        Mat3::from_cols(row(lambda.x), row(lambda.y), row(lambda.z)).transpose()
    }

    /// An RGB quantity as the path's channels see it (uplifted in the spectral model);
    /// `up` is [`Self::uplift_rows`] of the path.
    fn colour(&self, c: Vec3, up: &Mat3) -> Vec3 {
        if !self.spectral_mode() {
            return c;
        }
        *up * c
    }

    fn to_rgb(&self, l: Vec3, lambda: Vec3) -> Vec3 {
        if !self.spectral_mode() {
            return l;
        }
        // CIE XYZ (never negative); `mean_image` converts the mean to the working space.
        let w = |x: f32| {
            let w = spectral_xyz_weight(x as f64);
            Vec3::new(w[0] as f32, w[1] as f32, w[2] as f32)
        };
        (w(lambda.x) * l.x + w(lambda.y) * l.y + w(lambda.z) * l.z) / 3.0
    }

    /// (R, T) of film `meta` (a film triangle's meta) at a hit.
    fn film(&self, meta: u32, cos_t: f32, thickness: f32, lambda: Vec3) -> (Vec3, Vec3) {
        let film = meta & !FILM_META_FLAG;
        match self.s.film_model {
            FilmModel::Spectral => self.film.spectral3(film, cos_t, thickness, lambda),
            m => self.film.rgb(film, m, cos_t, thickness),
        }
    }

    /// `pt_radiance`, step for step.
    ///
    /// Light from the environment reaches an opaque vertex by two strategies, combined by
    /// the power heuristic (Veach 1997, §9.2): the light sample (next-event estimation,
    /// through films by [`Self::transmittance`]) and the BSDF sample. Since shadow rays
    /// pass through films, the light sample also covers "opaque vertex → straight through
    /// k films → environment"; the BSDF-sampled path reaches the same light when it
    /// chooses transmission at each film (probability 1 − p_R, weight T / (1 − p_R), so
    /// T on average). Were the BSDF path's MIS pdf reset at a film as at any other delta
    /// event, it would add that light at weight 1 on top of the light sample: double
    /// counting. A transmission keeps the direction, so it keeps `mis_pdf`, and the escape
    /// is weighted pb² / (pb² + pe²) against the light sample's pe² / (pe² + pb²): the
    /// two sum to one on every such path. A film reflection changes the direction, which
    /// the light sample never covers: it resets `mis_pdf` to 0 (weight 1), as before.
    fn radiance(&self, o0: Vec3, d0: Vec3, lambda: Vec3, rng: &mut Rng, rays: &mut u64) -> Vec3 {
        let mut l = Vec3::ZERO;
        let up = self.uplift_rows(lambda);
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
                    l += b.beta * self.colour(self.env.radiance(b.d), &up) * w;
                    break;
                };
                if b.depth >= self.s.max_depth {
                    break;
                }
                let p = b.o + b.d * ht;
                let eps = offset(p);
                let (mut ng, mut ns, meta, thickness) = self.hit_shading(slot, hu, hv);
                // Entering a closed dielectric: the ray meets the outward side.
                let front = ng.dot(b.d) < 0.0;
                if ng.dot(b.d) > 0.0 {
                    ng = -ng;
                }
                if ns.dot(ng) < 0.0 {
                    ns = -ns;
                }
                b.depth += 1;
                if is_film(meta) {
                    let cos_t = ns.dot(b.d).abs().clamp(0.0, 1.0);
                    let (r, t) = self.film(meta, cos_t, thickness, lambda);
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
                            mis_pdf: b.mis_pdf,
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
                        b.mis_pdf = 0.0;
                    } else if rng.next() < pr {
                        b.beta *= r / pr;
                        b.o = p + ng * eps;
                        b.tmin = 0.0;
                        b.d = refl;
                        b.mis_pdf = 0.0;
                    } else {
                        // straight through: the direction, and so its MIS pdf, is unchanged
                        b.beta *= t / (1.0 - pr);
                        b.o = p;
                        b.tmin = eps;
                    }
                } else if let Some(ior) = self.scene.materials[meta as usize].dielectric {
                    // A delta lobe: no light sample; reflect or refract by Fresnel.
                    let eta = if front { 1.0 / ior } else { ior };
                    let (f, refr) = dielectric(b.d, ns, eta);
                    if rng.next() < f {
                        b.o = p + ng * eps;
                        b.d = reflect(b.d, ns);
                    } else {
                        let tint = self.scene.materials[meta as usize].albedo;
                        b.beta *= self.colour(tint, &up);
                        b.o = p - ng * eps;
                        b.d = refr;
                    }
                    b.tmin = 0.0;
                    b.mis_pdf = 0.0;
                } else {
                    let mut m = self.scene.materials[meta as usize];
                    m.albedo = self.colour(m.albedo, &up);
                    let wo = -b.d;
                    let n = if ns.dot(wo) > 0.0 { ns } else { ng };
                    let po = p + ng * eps;
                    let (edir, erad, epdf) = self.env.sample(rng.next2());
                    if epdf > 0.0 && ng.dot(edir) > 0.0 {
                        let f = bsdf_eval(&m, n, wo, edir);
                        if max3(f) > 0.0 {
                            let budget = self.s.max_depth.saturating_sub(b.depth);
                            let tr = self.transmittance(po, edir, budget, lambda, rays);
                            if tr != Vec3::ZERO {
                                let pb = bsdf_pdf(&m, n, wo, edir);
                                let w = epdf * epdf / (epdf * epdf + pb * pb);
                                l += b.beta * f * tr * self.colour(erad, &up) * (w / epdf);
                            }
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
    pub(super) fn accumulate(&self, accum: &mut [[f32; 4]], base: u32, count: u32) -> u64 {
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
    let scene = CpuScene::new(scene, &film.film_iors())?;
    let ctx = Ctx {
        scene: &scene,
        env,
        film,
        s: *settings,
        frame,
    };
    let mut accum = vec![[0.0f32; 4]; settings.width as usize * settings.height as usize];
    ctx.accumulate(&mut accum, 0, settings.spp);
    Ok(mean_image(
        settings.width,
        settings.height,
        &accum,
        settings.film_model,
    ))
}
