//! naga validates every shader composition the tracer builds (no GPU needed).

use bubble_render::tracer::{film_lut_wgsl, grey_film_wgsl, pathtrace_source, raycast_source};

fn validate(name: &str, src: &str) {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
}

#[test]
fn raycast_kernel_validates_for_every_stack_size() {
    for s in [16, 32, 64, 128] {
        validate("raycast", &raycast_source(s));
    }
}

#[test]
fn pathtracer_validates_with_the_environment_and_film_modules() {
    validate(
        "pathtrace+environment",
        &pathtrace_source(bubble_render::env::ENVIRONMENT_WGSL, &film_lut_wgsl(), 32),
    );
}

#[test]
fn pathtracer_validates_with_the_stub_environment() {
    let env = include_str!("../../../shaders/tracer_env_stub.wgsl");
    validate(
        "pathtrace+stub",
        &pathtrace_source(env, &grey_film_wgsl(), 32),
    );
}
