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
        Interfaces {
            r01: [r01s, r01p],
            r13: [r13s, r13p],
            t01t13: [t01s * t13s, t01p * t13p],
            nf_cos_f: nf * cf,
            flux,
        }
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
