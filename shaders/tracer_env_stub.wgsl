// Uniform-colour environment with the function names of shaders/environment.wgsl, for
// tests that need an exactly known sky (white furnace) without the environment module.

struct EnvSample {
    dir: vec3f,
    radiance: vec3f,
    pdf: f32,
}

@group(1) @binding(0) var<uniform> env_stub_colour: vec4f;

const ENV_STUB_PI: f32 = 3.14159265358979;

fn env_radiance(dir: vec3f) -> vec3f {
    return env_stub_colour.rgb;
}

fn env_pdf(dir: vec3f) -> f32 {
    return 1.0 / (4.0 * ENV_STUB_PI);
}

fn env_sample(u: vec2f) -> EnvSample {
    let z = 1.0 - 2.0 * u.x;
    let r = sqrt(max(0.0, 1.0 - z * z));
    let phi = 2.0 * ENV_STUB_PI * u.y;
    return EnvSample(vec3f(r * cos(phi), r * sin(phi), z), env_stub_colour.rgb, 1.0 / (4.0 * ENV_STUB_PI));
}
