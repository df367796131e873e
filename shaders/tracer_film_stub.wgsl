// Grey `lut` film (R = 0.04, T = 0.96 at every angle) for tests that need an exactly known
// film. Concatenated after the film module's binding-free WGSL (film_math_wgsl), which
// supplies FilmRgb and the exact rgb3/spectral optics; needs no bindings.

const FILM_STUB_R: f32 = 0.04;

fn film_rt_lut(cos_theta: f32, thickness_nm: f32) -> FilmRgb {
    return FilmRgb(vec3f(FILM_STUB_R), vec3f(1.0 - FILM_STUB_R));
}

fn film_rt_lut_layer(ior: FilmIor, layer: u32, cos_theta: f32, thickness_nm: f32) -> FilmRgb {
    return film_rt_lut(cos_theta, thickness_nm);
}
