// The `spectral` colour model's helpers for a hero-wavelength path tracer. Binding-free;
// needs thin_film.wgsl and film_cie.wgsl. Twin of crates/render/src/film/spectral.rs.
//
// Per path: lambdas = film_hero_wavelengths(u). At a film hit, throughput_k *=
// film_rt_spectral(ior, cos θ, d, lambdas[k]).x (or .y when transmitted). An RGB radiance L
// from the environment becomes film_uplift(L, lambdas[k]). The pixel gets
// Σ_k film_spectral_xyz_weight(lambdas[k]) * throughput_k * radiance_k / 4, in CIE XYZ (never
// negative); the mean image is converted to the working space once, when it is read.

const FILM_SPECTRAL_START_NM: f32 = 380.0;
const FILM_SPECTRAL_SPAN_NM: f32 = 400.0;
const FILM_UPLIFT_EDGES_NM: vec2f = vec2f(490.0, 590.0);
const FILM_UPLIFT_RAMP_NM: f32 = 40.0;

// Hero wavelength 380 + 400u and three more a quarter of the range apart (wrapping).
fn film_hero_wavelengths(u: f32) -> vec4f {
    return FILM_SPECTRAL_START_NM + fract(vec4f(u) + vec4f(0.0, 0.25, 0.5, 0.75)) * FILM_SPECTRAL_SPAN_NM;
}

// CIE XYZ weight of one wavelength sampled uniformly on [380, 780].
fn film_spectral_xyz_weight(lambda_nm: f32) -> vec3f {
    let x = clamp((lambda_nm - FILM_SPECTRAL_START_NM) / 5.0, 0.0, f32(FILM_CIE_COUNT - 1u));
    let i = min(u32(floor(x)), FILM_CIE_COUNT - 2u);
    let f = x - f32(i);
    return mix(FILM_CIE_XYZ_WEIGHT[i], FILM_CIE_XYZ_WEIGHT[i + 1u], f) * (FILM_SPECTRAL_SPAN_NM / 5.0);
}

// The uplift bands (red, green, blue) at λ; they sum to 1.
fn film_uplift_basis(lambda_nm: f32) -> vec3f {
    let h = 0.5 * FILM_UPLIFT_RAMP_NM;
    let t1 = smoothstep(FILM_UPLIFT_EDGES_NM.x - h, FILM_UPLIFT_EDGES_NM.x + h, lambda_nm);
    let t2 = smoothstep(FILM_UPLIFT_EDGES_NM.y - h, FILM_UPLIFT_EDGES_NM.y + h, lambda_nm);
    return vec3f(t2, t1 - t2, 1.0 - t1);
}

// Spectral value at λ of a working-space (AP1) colour (exact round trip; white → flat 1).
fn film_uplift(rgb: vec3f, lambda_nm: f32) -> f32 {
    return dot(film_uplift_basis(lambda_nm), FILM_UPLIFT_FROM_RGB * rgb);
}
