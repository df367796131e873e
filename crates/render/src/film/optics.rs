//! The thin-film model of Airy's multiple-beam formulae (Born & Wolf, *Principles of
//! Optics*), evaluated exactly in f64: Snell's law, complex
//! Fresnel amplitudes at both interfaces, and the Airy sums over the internal bounces.
//! Everything else in `film` (colour, the LUT, the WGSL twin's test) is judged against this.

use super::complex::C64;
use super::FilmError;

/// Outer medium | film | inner medium. Light arrives from the outer side; a soap bubble is
/// air on both sides, but a film on water (n3 = 1.33) or seen from inside glass
/// (n0 > n3, total internal reflection) uses the same formulas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmStack {
    /// n0: the medium the light comes from.
    pub outer_ior: f64,
    /// n_f: the film.
    pub film_ior: f64,
    /// n3: the medium on the far side of the film.
    pub inner_ior: f64,
}

/// Power reflectance and transmittance per polarisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmResponse {
    pub rs: f64,
    pub rp: f64,
    pub ts: f64,
    pub tp: f64,
}

impl FilmResponse {
    /// Unpolarised reflectance: sunlight and skylight are (to a renderer) unpolarised.
    pub fn r(&self) -> f64 {
        0.5 * (self.rs + self.rp)
    }

    /// Unpolarised transmittance.
    pub fn t(&self) -> f64 {
        0.5 * (self.ts + self.tp)
    }
}

/// The Fresnel amplitudes of both interfaces at one angle of incidence. They do not depend on
/// wavelength or thickness (no dispersion), which is what makes the LUT cheap to build: only
/// the phase factor changes across a table row.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Interfaces {
    /// [s, p] reflection amplitude, outer → film.
    pub r01: [C64; 2],
    /// [s, p] reflection amplitude, film → inner.
    pub r13: [C64; 2],
    /// [s, p] product of the two transmission amplitudes.
    pub t01t13: [C64; 2],
    /// n_f cos θ_f: the phase per unit optical thickness (complex when evanescent).
    pub nf_cos_f: C64,
    /// Re(n3 cos θ3) / Re(n0 cos θ0): converts |t|² to power; 0 at grazing incidence and
    /// when the wave cannot propagate into the inner medium.
    pub flux: f64,
    /// Every amplitude and n_f cos θ_f real (no total internal reflection: always so for a
    /// film denser than its surroundings), so [`Interfaces::rt`] takes the real form.
    pub real: bool,
}

impl Interfaces {
    /// Unpolarised (R, T) of a film `thickness_nm` thick at vacuum wavelength
    /// `wavelength_nm`, for this angle's amplitudes. With real amplitudes a = r01,
    /// b = r13, τ = t01 t13 and |z| = 1, Re z = cos 2δ, the Airy sums are
    /// R = (a² + b² + 2ab cos 2δ)/(1 + a²b² + 2ab cos 2δ), T = flux τ²/(same): one cosine
    /// instead of a complex exponential and two complex divisions per wavelength, which is
    /// what lets a tracer compute the amplitudes once per hit and reuse them for each
    /// wavelength it carries. Past a critical angle it is [`airy`] itself.
    #[inline]
    pub(crate) fn rt(&self, thickness_nm: f64, wavelength_nm: f64) -> (f64, f64) {
        let phase = 4.0 * std::f64::consts::PI * thickness_nm / wavelength_nm;
        if !self.real {
            let res = airy(self, (self.nf_cos_f * phase).exp_i());
            return (res.r(), res.t());
        }
        let cos2d = (self.nf_cos_f.re * phase).cos();
        let (mut rr, mut tt) = (0.0, 0.0);
        for pol in 0..2 {
            let (a, b) = (self.r01[pol].re, self.r13[pol].re);
            let ab2 = 2.0 * a * b * cos2d;
            let inv = 1.0 / (1.0 + a * a * b * b + ab2);
            rr += (a * a + b * b + ab2) * inv;
            tt += self.t01t13[pol].re * self.t01t13[pol].re * inv;
        }
        (0.5 * rr, 0.5 * self.flux * tt)
    }
}

impl FilmStack {
    /// A free-standing film in air, as in a soap bubble.
    pub fn in_air(film_ior: f64) -> Self {
        Self {
            outer_ior: 1.0,
            film_ior,
            inner_ior: 1.0,
        }
    }

    /// Checks the indices: the formulas assume real, positive, finite indices (lossless media).
    pub fn new(outer_ior: f64, film_ior: f64, inner_ior: f64) -> Result<Self, FilmError> {
        for (name, v) in [
            ("outer", outer_ior),
            ("film", film_ior),
            ("inner", inner_ior),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FilmError::BadIor {
                    which: name,
                    value: v,
                });
            }
        }
        Ok(Self {
            outer_ior,
            film_ior,
            inner_ior,
        })
    }

    /// Complex cos θ in a medium of index `n` by Snell's law; imaginary past the critical
    /// angle, on the branch that decays away from the interface.
    fn cos_in(&self, n: f64, sin0_sq: f64) -> C64 {
        let k = self.outer_ior / n;
        C64::real(1.0 - k * k * sin0_sq).sqrt_forward()
    }

    pub(crate) fn interfaces(&self, cos_theta0: f64) -> Interfaces {
        let c0 = cos_theta0.clamp(0.0, 1.0);
        let sin0_sq = (1.0 - c0 * c0).max(0.0);
        if let Some(i) = self.real_interfaces(c0, sin0_sq) {
            return i;
        }
        let n0 = C64::real(self.outer_ior);
        let nf = C64::real(self.film_ior);
        let n3 = C64::real(self.inner_ior);
        let c0c = C64::real(c0);
        let cf = self.cos_in(self.film_ior, sin0_sq);
        let c3 = self.cos_in(self.inner_ior, sin0_sq);

        let (r01s, t01s) = fresnel_s(n0, c0c, nf, cf);
        let (r01p, t01p) = fresnel_p(n0, c0c, nf, cf);
        let (r13s, t13s) = fresnel_s(nf, cf, n3, c3);
        let (r13p, t13p) = fresnel_p(nf, cf, n3, c3);

        let incident = self.outer_ior * c0;
        let flux = if incident > 0.0 {
            (n3 * c3).re.max(0.0) / incident
        } else {
            0.0
        };
        let (r01, r13, t01t13) = ([r01s, r01p], [r13s, r13p], [t01s * t13s, t01p * t13p]);
        let nf_cos_f = nf * cf;
        let real = nf_cos_f.im == 0.0 && r01.iter().chain(&r13).chain(&t01t13).all(|z| z.im == 0.0);
        Interfaces {
            r01,
            r13,
            t01t13,
            nf_cos_f,
            flux,
            real,
        }
    }

    /// [`FilmStack::interfaces`] when the wave propagates in the film and beyond it (cos²
    /// of both refracted angles ≥ 0): the same formulas in real arithmetic, so a tracer's
    /// per-hit cost is a few divisions rather than complex square roots and quotients.
    /// `None` past a critical angle.
    #[inline]
    fn real_interfaces(&self, c0: f64, sin0_sq: f64) -> Option<Interfaces> {
        let (n0, nf, n3) = (self.outer_ior, self.film_ior, self.inner_ior);
        let (kf, k3) = (n0 / nf, n0 / n3);
        let (cf2, c32) = (1.0 - kf * kf * sin0_sq, 1.0 - k3 * k3 * sin0_sq);
        if !(cf2 >= 0.0 && c32 >= 0.0) {
            return None;
        }
        let (cf, c3) = (cf2.sqrt(), c32.sqrt());
        // s: (a − b)/(a + b), 2a/(a + b) with a = n_a cos_a, b = n_b cos_b;
        // p: (n_b cos_a − n_a cos_b)/(n_b cos_a + n_a cos_b), 2 n_a cos_a/(same)
        let s = |na: f64, ca: f64, nb: f64, cb: f64| {
            let (a, b) = (na * ca, nb * cb);
            ((a - b) / (a + b), (a * 2.0) / (a + b))
        };
        let p = |na: f64, ca: f64, nb: f64, cb: f64| {
            let den = nb * ca + na * cb;
            ((nb * ca - na * cb) / den, (na * ca * 2.0) / den)
        };
        let (r01s, t01s) = s(n0, c0, nf, cf);
        let (r01p, t01p) = p(n0, c0, nf, cf);
        let (r13s, t13s) = s(nf, cf, n3, c3);
        let (r13p, t13p) = p(nf, cf, n3, c3);
        let incident = n0 * c0;
        let flux = if incident > 0.0 {
            (n3 * c3).max(0.0) / incident
        } else {
            0.0
        };
        Some(Interfaces {
            r01: [C64::real(r01s), C64::real(r01p)],
            r13: [C64::real(r13s), C64::real(r13p)],
            t01t13: [C64::real(t01s * t13s), C64::real(t01p * t13p)],
            nf_cos_f: C64::real(nf * cf),
            flux,
            real: true,
        })
    }

    /// R and T per polarisation for a film `thickness_nm` thick, light arriving at
    /// `cos_theta0` (measured in the outer medium; clamped to [0, 1]) with vacuum wavelength
    /// `wavelength_nm`. A thickness ≤ 0 is no film: the bare outer|inner interface.
    pub fn evaluate(&self, thickness_nm: f64, cos_theta0: f64, wavelength_nm: f64) -> FilmResponse {
        if thickness_nm <= 0.0 {
            return self.bare_interface(cos_theta0);
        }
        let i = self.interfaces(cos_theta0);
        // 2δ = 4π n_f d cos θ_f / λ.
        let two_delta = i.nf_cos_f * (4.0 * std::f64::consts::PI * thickness_nm / wavelength_nm);
        let z = two_delta.exp_i();
        airy(&i, z)
    }

    /// As [`FilmStack::evaluate`], with the angle of incidence in degrees from the normal.
    pub fn evaluate_deg(
        &self,
        thickness_nm: f64,
        angle_deg: f64,
        wavelength_nm: f64,
    ) -> FilmResponse {
        self.evaluate(thickness_nm, angle_deg.to_radians().cos(), wavelength_nm)
    }

    /// The d → 0 limit, computed directly: the Airy sum there is 0/0 at grazing incidence.
    fn bare_interface(&self, cos_theta0: f64) -> FilmResponse {
        if self.outer_ior == self.inner_ior {
            // No interface at all (and the Fresnel formulas are 0/0 at grazing incidence).
            return FilmResponse {
                rs: 0.0,
                rp: 0.0,
                ts: 1.0,
                tp: 1.0,
            };
        }
        let bare = FilmStack {
            outer_ior: self.outer_ior,
            film_ior: self.inner_ior,
            inner_ior: self.inner_ior,
        };
        let i = bare.interfaces(cos_theta0);
        let rs = i.r01[0].norm_sqr();
        let rp = i.r01[1].norm_sqr();
        // Single interface: t01t13 carries t13 = 1 (identical media).
        let ts = i.flux * i.t01t13[0].norm_sqr();
        let tp = i.flux * i.t01t13[1].norm_sqr();
        FilmResponse { rs, rp, ts, tp }
    }
}

/// The Airy sums given z = e^{2iδ}: r = (r01 + r13 z)/(1 + r01 r13 z),
/// t = t01 t13 e^{iδ}/(1 + r01 r13 z), and |e^{iδ}|² = |z|.
#[inline]
pub(crate) fn airy(i: &Interfaces, z: C64) -> FilmResponse {
    let zn = z.norm_sqr().sqrt();
    let mut out = [0.0; 4];
    for pol in 0..2 {
        let rz = i.r13[pol] * z;
        let den = C64::ONE + i.r01[pol] * rz;
        let r = (i.r01[pol] + rz) / den;
        out[pol] = r.norm_sqr();
        out[2 + pol] = i.flux * i.t01t13[pol].norm_sqr() * zn / den.norm_sqr();
    }
    FilmResponse {
        rs: out[0],
        rp: out[1],
        ts: out[2],
        tp: out[3],
    }
}

/// s (TE) amplitudes from medium a into medium b.
fn fresnel_s(na: C64, ca: C64, nb: C64, cb: C64) -> (C64, C64) {
    let a = na * ca;
    let b = nb * cb;
    let den = a + b;
    ((a - b) / den, (a * 2.0) / den)
}

/// p (TM) amplitudes from medium a into medium b, in the convention of Born & Wolf
/// and of tmm (Byrnes, arXiv:1603.02720): r = (n_b cos_a − n_a cos_b)/(n_b cos_a + n_a cos_b).
fn fresnel_p(na: C64, ca: C64, nb: C64, cb: C64) -> (C64, C64) {
    let den = nb * ca + na * cb;
    ((nb * ca - na * cb) / den, (na * ca * 2.0) / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The complex formulas of `interfaces`, kept independent of its real shortcut.
    fn complex_interfaces(s: &FilmStack, c0: f64) -> Interfaces {
        let sin0_sq = (1.0 - c0 * c0).max(0.0);
        let (n0, nf, n3) = (
            C64::real(s.outer_ior),
            C64::real(s.film_ior),
            C64::real(s.inner_ior),
        );
        let (cf, c3) = (
            s.cos_in(s.film_ior, sin0_sq),
            s.cos_in(s.inner_ior, sin0_sq),
        );
        let (r01s, t01s) = fresnel_s(n0, C64::real(c0), nf, cf);
        let (r01p, t01p) = fresnel_p(n0, C64::real(c0), nf, cf);
        let (r13s, t13s) = fresnel_s(nf, cf, n3, c3);
        let (r13p, t13p) = fresnel_p(nf, cf, n3, c3);
        let flux = if c0 > 0.0 {
            (n3 * c3).re.max(0.0) / (s.outer_ior * c0)
        } else {
            0.0
        };
        Interfaces {
            r01: [r01s, r01p],
            r13: [r13s, r13p],
            t01t13: [t01s * t13s, t01p * t13p],
            nf_cos_f: nf * cf,
            flux,
            real: false,
        }
    }

    /// A soap film, a film on water, a film seen from inside glass (total internal
    /// reflection past 41.8°) and a film less dense than its surroundings (evanescent):
    /// the real amplitudes, where they are taken, equal the complex formulas, and the real
    /// Airy form of `rt` gives the complex Airy sum's R and T.
    #[test]
    fn real_shortcut_matches_the_complex_airy_sums() {
        let stacks = [
            FilmStack::in_air(1.33),
            FilmStack::new(1.0, 1.45, 1.33).unwrap(),
            FilmStack::new(1.5, 1.33, 1.0).unwrap(),
            FilmStack::new(1.5, 1.2, 1.5).unwrap(),
        ];
        let (mut real, mut complex) = (0, 0);
        for s in &stacks {
            for k in 0..=50 {
                let c0 = k as f64 / 50.0;
                let fast = s.interfaces(c0);
                let slow = complex_interfaces(s, c0);
                if fast.real {
                    real += 1;
                    let pairs = fast.r01.iter().zip(&slow.r01);
                    let pairs = pairs
                        .chain(fast.r13.iter().zip(&slow.r13))
                        .chain(fast.t01t13.iter().zip(&slow.t01t13));
                    for (a, b) in pairs {
                        assert!((a.re - b.re).abs() < 1e-14 && b.im == 0.0, "{s:?} cos {c0}");
                    }
                    assert!((fast.flux - slow.flux).abs() < 1e-14);
                } else {
                    complex += 1;
                }
                for (d, lambda) in [(0.5, 380.0), (120.0, 455.5), (900.0, 780.0)] {
                    let (r, t) = fast.rt(d, lambda);
                    let z = (slow.nf_cos_f * (4.0 * std::f64::consts::PI * d / lambda)).exp_i();
                    let want = airy(&slow, z);
                    // exactly at a critical angle (cos θ_f = 0) both are 0/0
                    let same = |a: f64, b: f64| (a - b).abs() < 1e-12 || (a.is_nan() && b.is_nan());
                    assert!(
                        same(r, want.r()) && same(t, want.t()),
                        "{s:?} cos {c0} d {d} λ {lambda}: ({r}, {t}) vs ({}, {})",
                        want.r(),
                        want.t()
                    );
                }
            }
        }
        assert!(real > 100 && complex > 20, "{real} real, {complex} complex");
    }
}
