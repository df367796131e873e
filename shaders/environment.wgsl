// Environment lighting for rays that leave the scene: bilinear radiance lookup and
// importance sampling of one equirect float image. Bindings are @group(1)
// (group 0 = tracer, group 2 = film). Mirrors crates/render/src/env/{coords,
// distribution,environment}.rs; change both together. Every name starts with env_/Env.
//
// Mapping (world: right-handed, +Y up, default camera looking along -Z):
//   u = 0.5 + atan2(x, -z) / 2pi   (image centre looks along -Z, u grows toward +X)
//   v = theta / pi, theta = angle from +Y (computed as atan2(|xz|, y) == acos(y))
// The environment's own frame is the world rotated about +Y by env_params' angle.

struct EnvParams {
    width: u32,
    height: u32,
    cos_rot: f32,
    sin_rot: f32,
    intensity: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

struct EnvSample {
    dir: vec3f,      // world-space unit direction
    radiance: vec3f, // radiance arriving from dir (intensity applied)
    pdf: f32,        // solid-angle density of having drawn dir
}

@group(1) @binding(0) var<uniform> env_params: EnvParams;
// width*height texels, row-major from the zenith: rgb = radiance (unscaled),
// a = solid-angle pdf of directions inside the texel.
@group(1) @binding(1) var<storage, read> env_texels: array<vec4f>;
// height+1 entries: (marginal CDF at the top edge of row j, cos(theta) of that edge).
@group(1) @binding(2) var<storage, read> env_marginal: array<vec2f>;
// height rows of width+1 conditional CDF entries (0 first, 1 last).
@group(1) @binding(3) var<storage, read> env_conditional: array<f32>;

const ENV_PI: f32 = 3.14159265358979;
const ENV_TAU: f32 = 6.28318530717959;

fn env_dir_to_uv(d: vec3f) -> vec2f {
    let u = 0.5 + atan2(d.x, -d.z) / ENV_TAU;
    let theta = atan2(sqrt(d.x * d.x + d.z * d.z), d.y);
    return vec2f(u, theta / ENV_PI);
}

// Rotation about +Y by the angle with cosine c and sine s.
fn env_rotate_y(d: vec3f, c: f32, s: f32) -> vec3f {
    return vec3f(d.x * c + d.z * s, d.y, -d.x * s + d.z * c);
}

fn env_texel(x: i32, y: i32) -> vec4f {
    return env_texels[u32(y) * env_params.width + u32(x)];
}

fn env_texel_index(t: f32, n: u32) -> u32 {
    return u32(clamp(floor(t * f32(n)), 0.0, f32(n - 1u)));
}

// Radiance arriving from world direction dir (unit), bilinear between texel centres,
// wrapping in u and clamping in v.
fn env_radiance(dir: vec3f) -> vec3f {
    let local = env_rotate_y(dir, env_params.cos_rot, -env_params.sin_rot);
    let uv = env_dir_to_uv(local);
    let w = i32(env_params.width);
    let h = i32(env_params.height);
    let x = uv.x * f32(w) - 0.5;
    let y = uv.y * f32(h) - 0.5;
    let x0f = floor(x);
    let y0f = floor(y);
    let fx = x - x0f;
    let fy = y - y0f;
    let x0 = ((i32(x0f) % w) + w) % w;
    let x1 = (x0 + 1) % w;
    let y0 = clamp(i32(y0f), 0, h - 1);
    let y1 = clamp(i32(y0f) + 1, 0, h - 1);
    let top = env_texel(x0, y0).rgb * (1.0 - fx) + env_texel(x1, y0).rgb * fx;
    let bottom = env_texel(x0, y1).rgb * (1.0 - fx) + env_texel(x1, y1).rgb * fx;
    return (top * (1.0 - fy) + bottom * fy) * env_params.intensity;
}

// Solid-angle density with which env_sample draws world direction dir.
fn env_pdf(dir: vec3f) -> f32 {
    let uv = env_dir_to_uv(env_rotate_y(dir, env_params.cos_rot, -env_params.sin_rot));
    let i = env_texel_index(uv.x, env_params.width);
    let j = env_texel_index(uv.y, env_params.height);
    return env_texels[j * env_params.width + i].a;
}

fn env_offset_in(u: f32, c0: f32, c1: f32) -> f32 {
    if (c1 > c0) {
        return clamp((u - c0) / (c1 - c0), 0.0, 1.0);
    }
    return 0.5;
}

// Draws a direction with density about proportional to luminance, for u uniform in [0,1)^2.
fn env_sample(u: vec2f) -> EnvSample {
    let w = env_params.width;
    let h = env_params.height;
    // Largest row j with marginal[j] <= u.y (same bisection as the CPU).
    var lo = 0u;
    var hi = h;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (env_marginal[mid].x <= u.y) { lo = mid; } else { hi = mid; }
    }
    let j = lo;
    let m0 = env_marginal[j];
    let m1 = env_marginal[j + 1u];
    let fy = env_offset_in(u.y, m0.x, m1.x);
    let row = j * (w + 1u);
    lo = 0u;
    hi = w;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (env_conditional[row + mid] <= u.x) { lo = mid; } else { hi = mid; }
    }
    let i = lo;
    let fx = env_offset_in(u.x, env_conditional[row + i], env_conditional[row + i + 1u]);

    let phi = ((f32(i) + fx) / f32(w) - 0.5) * ENV_TAU;
    let cos_t = clamp(m0.y + fy * (m1.y - m0.y), -1.0, 1.0);
    let sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
    let local = vec3f(sin_t * sin(phi), cos_t, -sin_t * cos(phi));
    let dir = env_rotate_y(local, env_params.cos_rot, env_params.sin_rot);
    var s: EnvSample;
    s.dir = dir;
    s.radiance = env_radiance(dir);
    s.pdf = env_texels[j * w + i].a;
    return s;
}
