// Thin-film optics in f32: the WGSL twin of crates/render/src/film/optics.rs.
// Binding-free: include this file alone when only the math is needed. Complex numbers are
// vec2f (x = real, y = imaginary). All indices are real (lossless media).
//
// The tests evaluate film_optics on a grid of (n_f, d, θ, λ) on the GPU and compare it with
// the f64 CPU reference: max |ΔR|, |ΔT| < 1e-4.

// Outer medium (light comes from here) | film | inner medium.
struct FilmIor {
    outer_ior: f32,
    film_ior: f32,
    inner_ior: f32,
}

// Linear-sRGB reflectance r and transmittance t of a film.
struct FilmRgb {
    r: vec3f,
    t: vec3f,
}

// The rgb3 model's three wavelengths (red, green, blue) for film_rt_rgb3, nm.
const FILM_RGB3_WAVELENGTHS_NM: vec3f = vec3f(650.0, 550.0, 450.0);
const FILM_PI: f32 = 3.14159265358979;

fn film_c_mul(a: vec2f, b: vec2f) -> vec2f {
    return vec2f(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

fn film_c_div(a: vec2f, b: vec2f) -> vec2f {
    return vec2f(a.x * b.x + a.y * b.y, a.y * b.x - a.x * b.y) / dot(b, b);
}

// cos θ in a medium of index n by Snell's law, imaginary (decaying branch) past the
// critical angle.
fn film_cos_in(n_outer: f32, n: f32, sin0_sq: f32) -> vec2f {
    let k = n_outer / n;
    let x = 1.0 - k * k * sin0_sq;
    if x >= 0.0 {
        return vec2f(sqrt(x), 0.0);
    }
    return vec2f(0.0, sqrt(-x));
}

// Airy sums for one polarisation given the interface amplitudes and z = e^{2iδ};
// returns (R, |t|² / flux-free).
fn film_airy(r01: vec2f, r13: vec2f, t01t13: vec2f, z: vec2f) -> vec2f {
    let rz = film_c_mul(r13, z);
    let den = vec2f(1.0, 0.0) + film_c_mul(r01, rz);
    let r = film_c_div(r01 + rz, den);
    let tt = dot(t01t13, t01t13) * length(z) / dot(den, den);
    return vec2f(dot(r, r), tt);
}

// R and T per polarisation, vec4f(Rs, Rp, Ts, Tp), for a film thickness_nm thick, light at
// cos_theta (in the outer medium) with vacuum wavelength lambda_nm. thickness ≤ 0: no film.
fn film_optics(ior: FilmIor, cos_theta: f32, thickness_nm: f32, lambda_nm: f32) -> vec4f {
    let c0 = clamp(cos_theta, 0.0, 1.0);
    let sin0_sq = max(1.0 - c0 * c0, 0.0);
    let n0 = ior.outer_ior;
    var nf = ior.film_ior;
    let n3 = ior.inner_ior;
    let d = max(thickness_nm, 0.0);
    if d == 0.0 {
        // The film vanishes: the bare outer|inner interface, or nothing at all.
        if n0 == n3 {
            return vec4f(0.0, 0.0, 1.0, 1.0);
        }
        nf = n3;
    }
    let cf = film_cos_in(n0, nf, sin0_sq);
    let c3 = film_cos_in(n0, n3, sin0_sq);
    let a0 = vec2f(n0 * c0, 0.0);
    let af = nf * cf;
    let a3 = n3 * c3;

    // s: r = (a − b)/(a + b), t = 2a/(a + b) with a = n cos θ on each side.
    let r01s = film_c_div(a0 - af, a0 + af);
    let t01s = film_c_div(2.0 * a0, a0 + af);
    let r13s = film_c_div(af - a3, af + a3);
    let t13s = film_c_div(2.0 * af, af + a3);
    // p: r = (n_b cos_a − n_a cos_b)/(n_b cos_a + n_a cos_b), t = 2 n_a cos_a/(same).
    let p0f = nf * vec2f(c0, 0.0);
    let pf0 = n0 * cf;
    let r01p = film_c_div(p0f - pf0, p0f + pf0);
    let t01p = film_c_div(2.0 * a0, p0f + pf0);
    let pf3 = n3 * cf;
    let p3f = nf * c3;
    let r13p = film_c_div(pf3 - p3f, pf3 + p3f);
    let t13p = film_c_div(2.0 * af, pf3 + p3f);

    let incident = n0 * c0;
    var flux = 0.0;
    if incident > 0.0 {
        flux = max(a3.x, 0.0) / incident;
    }

    if d == 0.0 {
        // Single interface: t13 = 1 between identical media.
        return vec4f(dot(r01s, r01s), dot(r01p, r01p), flux * dot(t01s, t01s), flux * dot(t01p, t01p));
    }

    // 2δ = 4π n_f d cos θ_f / λ. The rotation is reduced to whole cycles before the sin/cos
    // so f32 keeps the phase of a 2 µm film to ~1e-6 rad.
    let cycles = 2.0 * af * d / lambda_nm;
    let turn = fract(cycles.x);
    let angle = 2.0 * FILM_PI * turn;
    let z = vec2f(cos(angle), sin(angle)) * exp(-2.0 * FILM_PI * cycles.y);

    let s = film_airy(r01s, r13s, film_c_mul(t01s, t13s), z);
    let p = film_airy(r01p, r13p, film_c_mul(t01p, t13p), z);
    return vec4f(s.x, p.x, flux * s.y, flux * p.y);
}

// Unpolarised (R, T) at one wavelength: the per-wavelength call of a spectral tracer.
fn film_rt_spectral(ior: FilmIor, cos_theta: f32, thickness_nm: f32, lambda_nm: f32) -> vec2f {
    let o = film_optics(ior, cos_theta, thickness_nm, lambda_nm);
    return vec2f(0.5 * (o.x + o.y), 0.5 * (o.z + o.w));
}

// The rgb3 model: (R, T) at FILM_RGB3_WAVELENGTHS_NM used as RGB.
fn film_rt_rgb3(ior: FilmIor, cos_theta: f32, thickness_nm: f32) -> FilmRgb {
    let red = film_rt_spectral(ior, cos_theta, thickness_nm, FILM_RGB3_WAVELENGTHS_NM.x);
    let green = film_rt_spectral(ior, cos_theta, thickness_nm, FILM_RGB3_WAVELENGTHS_NM.y);
    let blue = film_rt_spectral(ior, cos_theta, thickness_nm, FILM_RGB3_WAVELENGTHS_NM.z);
    return FilmRgb(vec3f(red.x, green.x, blue.x), vec3f(red.y, green.y, blue.y));
}
