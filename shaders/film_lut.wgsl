// The default `lut` colour model: spectral film colour from the table that
// crates/render/src/film/lut.rs builds (FilmLut) and film/gpu.rs uploads (FilmLutGpu).
// Needs thin_film.wgsl and film_cie.wgsl before it. Group 2 is reserved for the film.
//
// Texels are read with textureLoad and interpolated here rather than by a sampler:
// rgba32float is not filterable without FLOAT32_FILTERABLE, hardware filtering uses ~8-bit
// weights (too coarse for the table's 1e-3 accuracy), and the thickness axis is cubic.

struct FilmLutParams {
    outer_ior: f32,
    film_ior: f32,
    inner_ior: f32,
    // Path thickness d·|cos θ_f| of the last column, nm (2000).
    max_path_nm: f32,
    // cos θ of the first row (0.1); below it the colour is integrated directly.
    min_cos: f32,
    // ln(min_cos): rows are geometric, cos θ_i = min_cos^(1 − i/(rows − 1)).
    ln_min_cos: f32,
    // Rows of one film's table: the textures stack one table per film (FilmLuts), film
    // `layer` in rows layer·film_rows .. (layer + 1)·film_rows.
    film_rows: u32,
    pad1: f32,
}

// Columns (texture x): path thickness p = j · max_path / (width − 1).
// Rows (texture y): cos θ as above. rgb = working space (ACEScg / AP1, gamut-mapped),
// a = luminance Y.
@group(2) @binding(0) var film_lut_reflect: texture_2d<f32>;
@group(2) @binding(1) var film_lut_transmit: texture_2d<f32>;
@group(2) @binding(2) var<uniform> film_lut_params: FilmLutParams;

struct FilmLutTap {
    // Column of the second of four thickness taps, and the row below.
    ij: vec2i,
    // Fraction between rows.
    fy: f32,
    // Catmull-Rom weights of the four thickness taps.
    w: vec4f,
}

fn film_lut_tap(ior: FilmIor, layer: u32, c: f32, thickness_nm: f32) -> FilmLutTap {
    let dims = vec2i(i32(textureDimensions(film_lut_reflect).x), i32(film_lut_params.film_rows));
    let k = ior.outer_ior / ior.film_ior;
    let cf = sqrt(abs(1.0 - k * k * (1.0 - c * c)));
    let p = min(max(thickness_nm, 0.0) * cf, film_lut_params.max_path_nm);
    let row = clamp(1.0 - log(c) / film_lut_params.ln_min_cos, 0.0, 1.0);
    let uv = vec2f(p / film_lut_params.max_path_nm * f32(dims.x - 1), row * f32(dims.y - 1));
    var ij = clamp(vec2i(floor(uv)), vec2i(0), dims - vec2i(2));
    let f = uv - vec2f(ij);
    ij.y += i32(layer) * dims.y;
    let t = f.x;
    let t2 = t * t;
    let t3 = t2 * t;
    let w = 0.5 * vec4f(-t3 + 2.0 * t2 - t, 3.0 * t3 - 5.0 * t2 + 2.0, -3.0 * t3 + 4.0 * t2 + t, t3 - t2);
    return FilmLutTap(ij, f.y, w);
}

fn film_lut_row(tex: texture_2d<f32>, j: i32, y: i32, w: vec4f, last: i32) -> vec4f {
    let a = textureLoad(tex, vec2i(clamp(j - 1, 0, last), y), 0);
    let b = textureLoad(tex, vec2i(j, y), 0);
    let c = textureLoad(tex, vec2i(j + 1, y), 0);
    let d = textureLoad(tex, vec2i(min(j + 2, last), y), 0);
    return w.x * a + w.y * b + w.z * c + w.w * d;
}

fn film_lut_fetch(tex: texture_2d<f32>, tap: FilmLutTap) -> vec4f {
    let last = i32(textureDimensions(tex).x) - 1;
    let lo = film_lut_row(tex, tap.ij.x, tap.ij.y, tap.w, last);
    let hi = film_lut_row(tex, tap.ij.x, tap.ij.y + 1, tap.w, last);
    return mix(lo, hi, tap.fy);
}

// Near grazing incidence the film is a high-finesse etalon whose fringes are narrower than
// the table's spacing: sum the 81 wavelengths exactly (a thin rim of each bubble).
fn film_lut_direct(ior: FilmIor, c: f32, thickness_nm: f32) -> FilmRgb {
    var out = FilmRgb(vec3f(0.0), vec3f(0.0));
    for (var k = 0u; k < FILM_CIE_COUNT; k++) {
        let rt = film_rt_spectral(ior, c, thickness_nm, 380.0 + 5.0 * f32(k));
        out.r += rt.x * FILM_CIE_AP1_WEIGHT[k];
        out.t += rt.y * FILM_CIE_AP1_WEIGHT[k];
    }
    return film_to_gamut(out);
}

// The largest s in [0, 1] for which y + s (c - y) has no negative channel.
fn film_headroom(c: vec3f, y: f32) -> f32 {
    var s = 1.0;
    for (var i = 0; i < 3; i++) {
        if c[i] < 0.0 {
            s = select(0.0, min(s, y / (y - c[i])), y > 0.0);
        }
    }
    return s;
}

// crate::colour::film_pair_to_gamut: R and T desaturated toward their greys by one common
// factor until no channel is negative, which keeps R + T = 1.
fn film_to_gamut(f: FilmRgb) -> FilmRgb {
    let yr = dot(f.r, FILM_WORKING_LUMA);
    let yt = dot(f.t, FILM_WORKING_LUMA);
    let s = min(film_headroom(f.r, yr), film_headroom(f.t, yt));
    if s >= 1.0 {
        return f;
    }
    let r = max(vec3f(max(yr, 0.0)) + s * (f.r - vec3f(yr)), vec3f(0.0));
    let t = max(vec3f(max(yt, 0.0)) + s * (f.t - vec3f(yt)), vec3f(0.0));
    return FilmRgb(r, t);
}

// Reflected and transmitted working-space colour of the film (D65-integrated spectral colour).
fn film_rt_lut(cos_theta: f32, thickness_nm: f32) -> FilmRgb {
    let ior = FilmIor(film_lut_params.outer_ior, film_lut_params.film_ior, film_lut_params.inner_ior);
    return film_rt_lut_layer(ior, 0u, cos_theta, thickness_nm);
}

// The same for film `layer` of the stacked tables, whose refractive indices are `ior`.
fn film_rt_lut_layer(ior: FilmIor, layer: u32, cos_theta: f32, thickness_nm: f32) -> FilmRgb {
    let c = clamp(cos_theta, 0.0, 1.0);
    if c < film_lut_params.min_cos {
        return film_lut_direct(ior, c, thickness_nm);
    }
    let tap = film_lut_tap(ior, layer, c, thickness_nm);
    let r = film_lut_fetch(film_lut_reflect, tap);
    let t = film_lut_fetch(film_lut_transmit, tap);
    return FilmRgb(r.rgb, t.rgb);
}
