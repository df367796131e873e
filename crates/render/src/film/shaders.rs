//! The film's WGSL sources. The renderer concatenates sources, so each piece is a string and
//! [`film_wgsl`] gives them in dependency order.

use std::fmt::Write;

use super::cie::{observer, CIE_COUNT};
use super::spectral::uplift_matrix;
use crate::colour::AP1_LUMINANCE;

/// Binding-free optics: `FilmIor`, `FilmRgb`, `film_optics`, `film_rt_spectral`,
/// `film_rt_rgb3`.
pub const THIN_FILM_WGSL: &str = include_str!("../../../../shaders/thin_film.wgsl");
/// Generated tables (colour weights per wavelength, uplift matrix); see [`film_cie_wgsl`].
pub const FILM_CIE_WGSL: &str = include_str!("../../../../shaders/film_cie.wgsl");
/// Binding-free spectral helpers: hero wavelengths, per-wavelength sRGB weight, uplift.
/// Needs THIN_FILM_WGSL and FILM_CIE_WGSL.
pub const FILM_SPECTRAL_WGSL: &str = include_str!("../../../../shaders/film_spectral.wgsl");
/// `film_rt_lut` and its `@group(2)` bindings. Needs THIN_FILM_WGSL and FILM_CIE_WGSL.
pub const FILM_LUT_WGSL: &str = include_str!("../../../../shaders/film_lut.wgsl");

/// Binding-free film code: optics, tables and spectral helpers (no `@group(2)`).
pub fn film_math_wgsl() -> String {
    [THIN_FILM_WGSL, FILM_CIE_WGSL, FILM_SPECTRAL_WGSL].join("\n")
}

/// All film code, including the LUT bindings at `@group(2)`.
pub fn film_wgsl() -> String {
    [
        THIN_FILM_WGSL,
        FILM_CIE_WGSL,
        FILM_SPECTRAL_WGSL,
        FILM_LUT_WGSL,
    ]
    .join("\n")
}

/// What shaders/film_cie.wgsl must contain: the CIE-derived constants, generated from the
/// same tables as the CPU so the two cannot drift (a test compares them).
pub fn film_cie_wgsl() -> String {
    let obs = observer();
    let mut s = String::new();
    s.push_str(
        "// GENERATED from assets/cie/ by bubble_render::film::shaders::film_cie_wgsl();\n\
         // regenerate with BUBBLE_REGEN_SHADERS=1 cargo test -p bubble-render --test film_shaders\n\n\
         // Working-space (ACEScg / AP1) weight of each 5 nm sample 380..780 nm of a reflectance\n\
         // spectrum under D65 (CIE 1931 2°, perfect reflector at (1, 1, 1)):\n\
         // colour = Σ_k R(λ_k) weight[k].\n",
    );
    let _ = writeln!(s, "const FILM_CIE_COUNT: u32 = {CIE_COUNT}u;");
    let table = |s: &mut String, name: &str, rows: &[[f64; 3]; CIE_COUNT]| {
        let _ = writeln!(
            s,
            "var<private> {name}: array<vec3f, {CIE_COUNT}> = array<vec3f, {CIE_COUNT}>("
        );
        for (k, w) in rows.iter().enumerate() {
            let sep = if k + 1 == CIE_COUNT { "" } else { "," };
            let _ = writeln!(
                s,
                "    vec3f({:.9e}, {:.9e}, {:.9e}){sep}",
                w[0], w[1], w[2]
            );
        }
    };
    table(&mut s, "FILM_CIE_AP1_WEIGHT", &obs.ap1_weight);
    s.push_str(
        ");\n\n// The same samples' CIE XYZ (non-negative): what the spectral tracer accumulates.\n",
    );
    table(&mut s, "FILM_CIE_XYZ_WEIGHT", &obs.xyz_weight);
    let l = AP1_LUMINANCE;
    let _ = writeln!(
        s,
        ");\n\n// Luminance Y of the working space (AP1, ACES S-2014-004).\nconst FILM_WORKING_LUMA: vec3f = vec3f({:.9e}, {:.9e}, {:.9e});",
        l[0], l[1], l[2]
    );
    s.push_str("\n// Uplift band coefficients from working-space RGB (see film/spectral.rs); column-major.\n");
    let m = uplift_matrix();
    let _ = writeln!(
        s,
        "const FILM_UPLIFT_FROM_RGB: mat3x3f = mat3x3f(\n    vec3f({:.9e}, {:.9e}, {:.9e}),\n    vec3f({:.9e}, {:.9e}, {:.9e}),\n    vec3f({:.9e}, {:.9e}, {:.9e}));",
        m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1], m[0][2], m[1][2], m[2][2]
    );
    s
}
