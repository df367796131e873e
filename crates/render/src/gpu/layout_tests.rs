//! The structs the CPU writes into uniform and storage buffers against their WGSL twins:
//! naga's WGSL front end and [`naga::proc::Layouter`] give each WGSL struct's size and
//! member offsets (the WGSL spec's alignment rules, §"Memory layout"), which must equal
//! `size_of` and `offset_of!` of the `#[repr(C)]` Rust struct. Every WGSL member is listed,
//! so a member added to either side only fails: on the WGSL side the names differ, on the
//! Rust side the size does (the structs are `Pod`, so they have no implicit padding).

use crate::bvh::{GpuBvhNode, GpuTriangle};
use crate::env::gpu::EnvParams;
use crate::film::FilmLutParams;
use crate::preview::renderer::{Globals, PREVIEW_WGSL};
use crate::tracer::gpu::{GpuMaterial, Params};
use crate::tracer::{film_lut_wgsl, pathtrace_source};
use std::mem::{offset_of, size_of};

/// Size and (member, offset) list of the WGSL struct `name` in `src`.
fn wgsl_layout(src: &str, name: &str) -> (u32, Vec<(String, u32)>) {
    let module = naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{e}"));
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    let (handle, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name} in the WGSL"));
    let naga::TypeInner::Struct { members, .. } = &ty.inner else {
        panic!("{name} is not a struct");
    };
    let members = members
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
        .collect();
    (layouter[handle].size, members)
}

fn check(src: &str, wgsl: &str, rust_size: usize, rust: &[(&str, usize)]) {
    let (size, members) = wgsl_layout(src, wgsl);
    let want: Vec<(String, u32)> = rust
        .iter()
        .map(|&(n, o)| (n.to_string(), o as u32))
        .collect();
    assert_eq!(
        members, want,
        "{wgsl}: WGSL members (name, offset) vs the Rust struct"
    );
    assert_eq!(size as usize, rust_size, "{wgsl}: WGSL size vs size_of");
}

fn pathtrace() -> String {
    pathtrace_source(crate::env::ENVIRONMENT_WGSL, &film_lut_wgsl(), 32)
}

#[test]
fn tracer_params_match_pathtrace_wgsl() {
    type P = Params;
    check(
        &pathtrace(),
        "Params",
        size_of::<P>(),
        &[
            ("cam_pos", offset_of!(P, cam_pos)),
            ("lens_radius", offset_of!(P, lens_radius)),
            ("cam_right", offset_of!(P, cam_right)),
            ("focus_dist", offset_of!(P, focus_dist)),
            ("cam_up", offset_of!(P, cam_up)),
            ("ground_height", offset_of!(P, ground_height)),
            ("cam_fwd", offset_of!(P, cam_fwd)),
            ("ground_material", offset_of!(P, ground_material)),
            ("width", offset_of!(P, width)),
            ("height", offset_of!(P, height)),
            ("sample_base", offset_of!(P, sample_base)),
            ("sample_count", offset_of!(P, sample_count)),
            ("max_depth", offset_of!(P, max_depth)),
            ("seed", offset_of!(P, seed)),
            ("split_bounces", offset_of!(P, split_bounces)),
            ("film_model", offset_of!(P, film_model)),
        ],
    );
}

#[test]
fn tracer_material_matches_pathtrace_wgsl() {
    type M = GpuMaterial;
    check(
        &pathtrace(),
        "Material",
        size_of::<M>(),
        &[
            ("albedo", offset_of!(M, albedo)),
            ("kind", offset_of!(M, kind)),
            ("roughness", offset_of!(M, roughness)),
            ("metallic", offset_of!(M, metallic)),
            ("ior", offset_of!(M, ior)),
            ("pad0", offset_of!(M, _pad)),
        ],
    );
}

#[test]
fn bvh_node_and_triangle_match_bvh_wgsl() {
    type N = GpuBvhNode;
    check(
        &pathtrace(),
        "BvhNode",
        size_of::<N>(),
        &[
            ("a_min", offset_of!(N, a_min)),
            ("a_ref", offset_of!(N, a_ref)),
            ("a_max", offset_of!(N, a_max)),
            ("pad0", offset_of!(N, _pad0)),
            ("b_min", offset_of!(N, b_min)),
            ("b_ref", offset_of!(N, b_ref)),
            ("b_max", offset_of!(N, b_max)),
            ("pad1", offset_of!(N, _pad1)),
        ],
    );
    type T = GpuTriangle;
    check(
        &pathtrace(),
        "BvhTri",
        size_of::<T>(),
        &[
            ("v0", offset_of!(T, v0)),
            ("meta_bits", offset_of!(T, meta)),
            ("e1", offset_of!(T, e1)),
            ("pad0", offset_of!(T, _pad0)),
            ("e2", offset_of!(T, e2)),
            ("pad1", offset_of!(T, _pad1)),
        ],
    );
}

#[test]
fn environment_and_film_params_match_their_wgsl() {
    type E = EnvParams;
    check(
        &pathtrace(),
        "EnvParams",
        size_of::<E>(),
        &[
            ("width", offset_of!(E, width)),
            ("height", offset_of!(E, height)),
            ("cos_rot", offset_of!(E, cos_rot)),
            ("sin_rot", offset_of!(E, sin_rot)),
            ("intensity", offset_of!(E, intensity)),
            ("_pad0", offset_of!(E, _pad)),
            ("_pad1", offset_of!(E, _pad) + 4),
            ("_pad2", offset_of!(E, _pad) + 8),
        ],
    );
    type F = FilmLutParams;
    check(
        &pathtrace(),
        "FilmLutParams",
        size_of::<F>(),
        &[
            ("outer_ior", offset_of!(F, outer_ior)),
            ("film_ior", offset_of!(F, film_ior)),
            ("inner_ior", offset_of!(F, inner_ior)),
            ("max_path_nm", offset_of!(F, max_path_nm)),
            ("min_cos", offset_of!(F, min_cos)),
            ("ln_min_cos", offset_of!(F, ln_min_cos)),
            ("film_rows", offset_of!(F, film_rows)),
            ("pad1", offset_of!(F, _pad)),
        ],
    );
}

#[test]
fn preview_globals_match_preview_wgsl() {
    type G = Globals;
    check(
        PREVIEW_WGSL,
        "Globals",
        size_of::<G>(),
        &[
            ("view_proj", offset_of!(G, view_proj)),
            ("sky_inv_view_proj", offset_of!(G, sky_inv_view_proj)),
            ("cam_pos", offset_of!(G, cam_pos)),
            ("env", offset_of!(G, env)),
            ("wire", offset_of!(G, wire)),
            ("lut", offset_of!(G, lut)),
            ("env_up", offset_of!(G, env_up)),
            ("env_down", offset_of!(G, env_down)),
            ("ground", offset_of!(G, ground)),
            ("ground_albedo", offset_of!(G, ground_albedo)),
        ],
    );
}
