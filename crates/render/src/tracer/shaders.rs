//! WGSL assembly: naga has no includes, so each pipeline's source is the concatenation of
//! the concern files, with the few compile-time constants rewritten here.

use super::TracerError;

pub const BVH_WGSL: &str = include_str!("../../../../shaders/bvh.wgsl");
pub const PATHTRACE_WGSL: &str = include_str!("../../../../shaders/pathtrace.wgsl");
pub const RAYCAST_WGSL: &str = include_str!("../../../../shaders/tracer_raycast.wgsl");
/// Grey `film_rt_lut` (R = 0.04, T = 0.96); see [`grey_film_wgsl`].
pub const FILM_STUB_WGSL: &str = include_str!("../../../../shaders/tracer_film_stub.wgsl");
/// Uniform-colour environment with the environment module's function names.
pub const ENV_STUB_WGSL: &str = include_str!("../../../../shaders/tracer_env_stub.wgsl");

/// Traversal stack entries for a tree of the given depth (bucketed so a refit or a small
/// topology change rarely needs a new pipeline).
pub(crate) fn stack_size_for_depth(depth: u32) -> u32 {
    let need = depth.max(1);
    [16u32, 32, 64, 128, 256]
        .into_iter()
        .find(|&s| s >= need)
        .unwrap_or(need)
}

fn bvh_with_stack(stack_size: u32) -> String {
    BVH_WGSL.replace(
        "const BVH_STACK_SIZE: u32 = 32u;",
        &format!("const BVH_STACK_SIZE: u32 = {stack_size}u;"),
    )
}

/// The film module's binding-free code (optics, CIE tables, spectral helpers). The CIE
/// tables come from the generator rather than the checked-in file, so they are always
/// the ones the CPU uses.
fn film_math_wgsl() -> String {
    use crate::film::shaders::{film_cie_wgsl, FILM_SPECTRAL_WGSL, THIN_FILM_WGSL};
    [THIN_FILM_WGSL, &film_cie_wgsl(), FILM_SPECTRAL_WGSL].join("\n")
}

/// All film code with the LUT's `@group(2)` bindings.
pub fn film_lut_wgsl() -> String {
    format!(
        "{}\n{}",
        film_math_wgsl(),
        crate::film::shaders::FILM_LUT_WGSL
    )
}

/// The film module's binding-free optics (exact `rgb3` and `spectral`) with a grey `lut`.
pub fn grey_film_wgsl() -> String {
    format!("{}\n{FILM_STUB_WGSL}", film_math_wgsl())
}

/// The path tracer's full source for the given environment and film WGSL.
pub fn pathtrace_source(env_wgsl: &str, film_wgsl: &str, stack_size: u32) -> String {
    format!(
        "{env_wgsl}\n{film_wgsl}\n{}\n{PATHTRACE_WGSL}",
        bvh_with_stack(stack_size)
    )
}

/// The ray-query kernel's full source.
pub fn raycast_source(stack_size: u32) -> String {
    format!("{}\n{RAYCAST_WGSL}", bvh_with_stack(stack_size))
}

/// Parses and validates with naga, so a broken shader is a one-line error rather than a
/// wgpu panic deep inside pipeline creation.
pub(crate) fn validate(name: &str, src: &str) -> Result<(), TracerError> {
    let err = |message: String| TracerError::Shader {
        name: name.to_string(),
        message,
    };
    // one line: naga's report is multi-line ASCII art
    let flat = |s: String| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let module = naga::front::wgsl::parse_str(src).map_err(|e| err(flat(e.emit_to_string(src))))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| err(flat(e.emit_to_string(src))))?;
    Ok(())
}

/// Whether pipelines skip naga's runtime guards (see [`create_module`]); on by default,
/// `BUBBLE_CHECKED_SHADERS=1` turns the guards back on (for debugging a shader change).
pub(crate) fn trusted() -> bool {
    std::env::var_os("BUBBLE_CHECKED_SHADERS").is_none()
}

/// Compiles a validated module. Without runtime checks naga emits no bounds clamps on
/// buffer indexing and no iteration counters in loops; on lavapipe both sit in the
/// traversal's innermost loop.
pub(crate) fn create_module(device: &wgpu::Device, label: &str, src: String) -> wgpu::ShaderModule {
    let desc = wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    };
    if trusted() {
        // SAFETY: every index the tracer's shaders compute comes from buffers this crate
        // builds (BVH child references and leaf ranges from `SceneBvh`, slots < triangle
        // count, material ids < material count, pixel < width·height guarded by an
        // explicit test), and every loop is bounded (traversal visits each node at most
        // once; the path loop ends at max_depth, the branch stack at PT_MAX_SPLIT).
        unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
    } else {
        device.create_shader_module(desc)
    }
}
