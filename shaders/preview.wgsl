// Real-time raster preview of soap films: the environment behind (a full-screen pass with a
// translation-free view, as a skybox) with the scene's opaque props and ground plane
// (depth-tested, lit by the environment's hemisphere averages), then the film as Fresnel/thin-film weighted
// reflection of the environment plus transmission of what is already in the target, then an
// optional wireframe. Colours are linear and scaled by the exposure; the target's format does
// any sRGB encoding.
//
// The equirect mapping repeats crates/render/src/env/coords.rs; change both together.

struct Globals {
    view_proj: mat4x4f,
    // Inverse of projection × (view with its translation removed): NDC → world direction.
    sky_inv_view_proj: mat4x4f,
    // xyz: camera position; w: exposure scale 2^stops.
    cam_pos: vec4f,
    // cos and sin of the environment's rotation about +Y, its intensity; w = ln of the
    // film table's smallest row cosine (LUT_MIN_COS).
    env: vec4f,
    // Wireframe colour (rgb) and opacity (a).
    wire: vec4f,
    // Film LUT: x = path-thickness columns, y = cos θ rows (of each film's table), z = the
    // LUT's max thickness (nm), w = how many films' tables are stacked by rows.
    lut: vec4f,
    // Cosine-weighted mean radiance (rgb, intensity applied) about +Y and about −Y: the
    // irradiance / π of an upward and a downward facing surface.
    env_up: vec4f,
    env_down: vec4f,
    // Ground plane: x = height, y = 1 when there is one; z = roughness, w = metallic.
    ground: vec4f,
    // Ground albedo (rgb); w = 1 for the GGX material, 0 for Lambertian.
    ground_albedo: vec4f,
}

@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var env_tex: texture_2d<f32>;
@group(0) @binding(2) var env_sampler: sampler;
@group(0) @binding(3) var lut_r: texture_2d<f32>;
@group(0) @binding(4) var lut_t: texture_2d<f32>;
@group(0) @binding(5) var lut_sampler: sampler;

const PI: f32 = 3.14159265358979;
const TAU: f32 = 6.28318530717959;

fn env_lookup(world_dir: vec3f) -> vec3f {
    let c = g.env.x;
    let s = -g.env.y; // world → environment-local is the inverse rotation
    let d = normalize(world_dir);
    let l = vec3f(d.x * c + d.z * s, d.y, -d.x * s + d.z * c);
    let u = 0.5 + atan2(l.x, -l.z) / TAU;
    let theta = atan2(sqrt(l.x * l.x + l.z * l.z), l.y);
    return textureSampleLevel(env_tex, env_sampler, vec2f(u, theta / PI), 0.0).rgb * g.env.z;
}

// ---- background -------------------------------------------------------------------------

struct SkyOut {
    @builtin(position) pos: vec4f,
    @location(0) ndc: vec2f,
}

@vertex
fn vs_sky(@builtin(vertex_index) i: u32) -> SkyOut {
    // One triangle covering the screen.
    let xy = vec2f(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    var out: SkyOut;
    out.pos = vec4f(xy, 0.0, 1.0);
    out.ndc = xy;
    return out;
}

@fragment
fn fs_sky(in: SkyOut) -> @location(0) vec4f {
    let far = g.sky_inv_view_proj * vec4f(in.ndc, 1.0, 1.0);
    let near = g.sky_inv_view_proj * vec4f(in.ndc, 0.0, 1.0);
    let dir = far.xyz / far.w - near.xyz / near.w;
    return vec4f(env_lookup(dir) * g.cam_pos.w, 1.0);
}

// ---- opaque props and the ground ------------------------------------------------------------

// Lambertian irradiance / π for normal n, between the two hemisphere means: exact for a
// uniform environment (radiance = albedo × L, as the path tracer converges to) and a smooth
// sky-above, ground-below look otherwise. No shadows: this is a preview.
fn ambient(n: vec3f) -> vec3f {
    return mix(g.env_down.rgb, g.env_up.rgb, clamp(0.5 + 0.5 * n.y, 0.0, 1.0));
}

// Linear radiance (exposure applied) of an opaque surface point. `ggx` 0: Lambertian;
// 1: Lambertian base under a Schlick-Fresnel specular that reflects the environment,
// blurred toward the hemisphere mean as the roughness grows.
fn shade_opaque(p: vec3f, n_in: vec3f, albedo: vec3f, roughness: f32, metallic: f32, ggx: f32) -> vec3f {
    let v = normalize(g.cam_pos.xyz - p);
    var n = normalize(n_in);
    if dot(n, v) < 0.0 {
        n = -n; // props are shaded from whichever side the camera sees
    }
    let base = albedo * ambient(n);
    if ggx < 0.5 {
        return base * g.cam_pos.w;
    }
    let f0 = mix(vec3f(0.04), albedo, metallic);
    let nv = clamp(dot(n, v), 0.0, 1.0);
    let f = f0 + (max(vec3f(1.0 - roughness), f0) - f0) * pow(1.0 - nv, 5.0);
    let r = reflect(-v, n);
    let rough = clamp(roughness, 0.0, 1.0);
    let spec = mix(env_lookup(r), ambient(r), rough * rough);
    return (base * (1.0 - metallic) * (1.0 - f) + f * spec) * g.cam_pos.w;
}

struct SkyDepthOut {
    @location(0) colour: vec4f,
    @builtin(frag_depth) depth: f32,
}

// The background pass when the scene has props or a ground: the environment, or the ground
// where the view ray meets the plane y = height, with its depth so props in front hide it.
@fragment
fn fs_sky_ground(in: SkyOut) -> SkyDepthOut {
    let far = g.sky_inv_view_proj * vec4f(in.ndc, 1.0, 1.0);
    let near = g.sky_inv_view_proj * vec4f(in.ndc, 0.0, 1.0);
    let dir = far.xyz / far.w - near.xyz / near.w;
    var out: SkyDepthOut;
    out.colour = vec4f(env_lookup(dir) * g.cam_pos.w, 1.0);
    out.depth = 1.0;
    let o = g.cam_pos.xyz;
    if g.ground.y > 0.5 && abs(dir.y) > 1e-12 {
        let t = (g.ground.x - o.y) / dir.y;
        if t > 0.0 {
            let p = o + t * dir;
            let clip = g.view_proj * vec4f(p, 1.0);
            let c = shade_opaque(p, vec3f(0.0, 1.0, 0.0), g.ground_albedo.rgb, g.ground.z, g.ground.w, g.ground_albedo.w);
            out.colour = vec4f(c, 1.0);
            // Beyond the far plane the plane still covers the sky, up to the horizon.
            out.depth = clamp(clip.z / clip.w, 0.0, 1.0);
        }
    }
    return out;
}

struct PropIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
    // rgb albedo, w = 1 for GGX.
    @location(3) albedo: vec4f,
    // x = roughness, y = metallic.
    @location(4) params: vec2f,
}

struct PropOut {
    @builtin(position) pos: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
    @location(2) albedo: vec4f,
    @location(3) params: vec2f,
}

@vertex
fn vs_prop(v: PropIn) -> PropOut {
    var out: PropOut;
    out.pos = g.view_proj * vec4f(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.albedo = v.albedo;
    out.params = v.params;
    return out;
}

@fragment
fn fs_prop(in: PropOut) -> @location(0) vec4f {
    let c = shade_opaque(in.world, in.normal, in.albedo.rgb, in.params.x, in.params.y, in.albedo.w);
    return vec4f(c, 1.0);
}

// The background as last drawn into the cache (linear, exposure applied), copied texel for
// texel: while the camera holds still (the simulation running under a fixed view) this
// replaces the per-pixel equirect lookup, which on a software rasteriser costs as much as
// the whole rest of the frame.
@group(1) @binding(0) var sky_cache: texture_2d<f32>;

@fragment
fn fs_sky_cached(in: SkyOut) -> @location(0) vec4f {
    return textureLoad(sky_cache, vec2i(in.pos.xy), 0);
}

// ---- film -----------------------------------------------------------------------------------

// `film`: x = the vertex's film's table in the stack, y = that film's outer/film IOR.
struct FilmIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
    @location(2) thickness_nm: f32,
    @location(3) film: vec2f,
}

struct FilmOut {
    @builtin(position) pos: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
    @location(2) thickness_nm: f32,
    @location(3) film: vec2f,
}

@vertex
fn vs_film(v: FilmIn) -> FilmOut {
    var out: FilmOut;
    out.pos = g.view_proj * vec4f(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.thickness_nm = v.thickness_nm;
    out.film = v.film;
    return out;
}

// Bilinear lookup at texel centres (FilmLut::lookup's rows and columns; it interpolates
// the thickness axis with Catmull-Rom), in the rows of `film`'s own table (the layer is
// rounded: a triangle's three vertices share it, and interpolation must not carry it into
// the neighbouring table). The rows are geometric in cos θ (`row_cos`), as the path
// tracer reads them (film_lut.wgsl).
fn lut_coords(cos_theta: f32, thickness_nm: f32, film: vec2f) -> vec2f {
    let c = clamp(cos_theta, 0.0, 1.0);
    let k = film.y;
    let cf = sqrt(abs(1.0 - k * k * (1.0 - c * c)));
    let p = min(max(thickness_nm, 0.0) * cf, g.lut.z);
    let cols = g.lut.x;
    let rows = g.lut.y;
    let t = clamp(1.0 - log(max(c, 1e-6)) / g.env.w, 0.0, 1.0);
    let row = round(film.x) * rows + t * (rows - 1.0) + 0.5;
    return vec2f((p / g.lut.z * (cols - 1.0) + 0.5) / cols, row / (rows * g.lut.w));
}

// Blended as src·1 + dst·src_alpha: the reflection is added and what lies behind is
// transmitted with the film's luminous transmittance Y(T).
@fragment
fn fs_film(in: FilmOut) -> @location(0) vec4f {
    let v = normalize(g.cam_pos.xyz - in.world);
    var n = normalize(in.normal);
    if dot(n, v) < 0.0 {
        n = -n; // a film has two equal sides
    }
    let c = clamp(dot(n, v), 0.0, 1.0);
    let uv = lut_coords(c, in.thickness_nm, in.film);
    let r = textureSampleLevel(lut_r, lut_sampler, uv, 0.0);
    let t = textureSampleLevel(lut_t, lut_sampler, uv, 0.0);
    let reflected = r.rgb * env_lookup(reflect(-v, n));
    return vec4f(reflected * g.cam_pos.w, t.a);
}

// Per-vertex (Gouraud) variant of fs_film for dense meshes: the same Fresnel/LUT reflection
// evaluated at the vertices and interpolated. With a few pixels per triangle it looks the
// same and does three texture lookups per vertex instead of per fragment.
struct LitOut {
    @builtin(position) pos: vec4f,
    @location(0) colour: vec4f,
}

@vertex
fn vs_film_lit(v: FilmIn) -> LitOut {
    var out: LitOut;
    out.pos = g.view_proj * vec4f(v.position, 1.0);
    let view = normalize(g.cam_pos.xyz - v.position);
    var n = normalize(v.normal);
    if dot(n, view) < 0.0 {
        n = -n;
    }
    let c = clamp(dot(n, view), 0.0, 1.0);
    let uv = lut_coords(c, v.thickness_nm, v.film);
    let r = textureSampleLevel(lut_r, lut_sampler, uv, 0.0);
    let t = textureSampleLevel(lut_t, lut_sampler, uv, 0.0);
    out.colour = vec4f(r.rgb * env_lookup(reflect(-view, n)) * g.cam_pos.w, t.a);
    return out;
}

@fragment
fn fs_film_lit(in: LitOut) -> @location(0) vec4f {
    return in.colour;
}

// ---- wireframe -----------------------------------------------------------------------------

@vertex
fn vs_wire(@location(0) position: vec3f) -> @builtin(position) vec4f {
    let p = g.view_proj * vec4f(position, 1.0);
    // Pulled slightly toward the camera so edges are not lost in the film.
    return vec4f(p.xy, p.z * 0.999, p.w);
}

@fragment
fn fs_wire() -> @location(0) vec4f {
    return g.wire;
}
