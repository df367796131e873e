// Progressive path tracer. Concatenated after the environment (@group(1)), the film
// (@group(2)) and bvh.wgsl (@group(0) bindings 1-2). The CPU reference tracer
// (crates/render/src/tracer/cpu.rs) implements the same estimator step for step:
// change both together.
//
// Bubble BSDF (Sun, Hu & Lyu's CS184 bubble demo (2025)): perfect mirror reflection with weight R, straight-through
// transmission with weight T. It picks one with p_R = lum(R) / (lum(R) + lum(T)) and
// the throughput is divided by that probability, so the estimator's mean is R + T.
// With split_bounces > 0 the first bubble hits follow both branches (DFS with a small
// branch stack) instead, which removes the choice noise.

struct Params {
    cam_pos: vec3f,
    lens_radius: f32,
    cam_right: vec3f,
    focus_dist: f32,
    cam_up: vec3f,
    ground_height: f32,
    cam_fwd: vec3f,
    ground_material: u32,
    width: u32,
    height: u32,
    sample_base: u32,
    sample_count: u32,
    max_depth: u32,
    seed: u32,
    split_bounces: u32,
    film_model: u32,
}

struct Material {
    albedo: vec3f,
    kind: u32,
    roughness: f32,
    metallic: f32,
    // kind 2 (smooth dielectric): refractive index; albedo is the transmission tint
    ior: f32,
    pad0: f32,
}

@group(0) @binding(0) var<uniform> P: Params;
// Three entries per BVH slot: (shading normal, film thickness) at each corner.
@group(0) @binding(3) var<storage, read> pt_shading: array<vec4f>;
@group(0) @binding(4) var<storage, read> pt_materials: array<Material>;
// Per pixel: rgb = sum of sample radiance, a = number of samples.
@group(0) @binding(5) var<storage, read_write> pt_accum: array<vec4f>;
// Rays traced, as a 64-bit count (low word, high word), for the Mrays/s statistic.
@group(0) @binding(6) var<storage, read_write> pt_counter: array<atomic<u32>, 2>;
// Per film index (a bubble triangle's meta & ~PT_FILM_FLAG): outer, film and inner
// refractive index (xyz); the index is also the film's layer of the stacked film tables.
@group(0) @binding(7) var<storage, read> pt_films: array<vec4f>;

const PT_PI: f32 = 3.14159265358979;
const PT_NO_GROUND: u32 = 0xffffffffu;
const PT_GROUND_SLOT: u32 = 0xfffffffeu;
// Triangle meta bit of a bubble film (low bits: its film index); FILM_META_FLAG in
// tracer/scene.rs.
const PT_FILM_FLAG: u32 = 0x80000000u;
const PT_FAR: f32 = 1.0e30;
const PT_MAX_SPLIT: u32 = 4u;
const PT_RR_DEPTH: u32 = 3u;

// ---------------------------------------------------------------- random numbers
// PCG hash (Jarzynski & Olano 2020); one stream per (seed, sample, pixel).
var<private> pt_rng: u32;
var<private> pt_rays: u32;

fn pt_pcg(v: u32) -> u32 {
    let s = v * 747796405u + 2891336453u;
    let w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (w >> 22u) ^ w;
}

fn pt_rand() -> f32 {
    pt_rng = pt_rng * 747796405u + 2891336453u;
    let s = pt_rng;
    var w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    w = (w >> 22u) ^ w;
    return f32(w >> 8u) * (1.0 / 16777216.0);
}

fn pt_rand2() -> vec2f {
    let a = pt_rand();
    let b = pt_rand();
    return vec2f(a, b);
}

// ---------------------------------------------------------------- helpers
fn pt_lum(c: vec3f) -> f32 {
    return dot(c, vec3f(0.2722287, 0.6740818, 0.0536895)); // AP1 (working space) Y
}

fn pt_max3(c: vec3f) -> f32 {
    return max(c.x, max(c.y, c.z));
}

// Duff et al. 2017 orthonormal basis around n.
fn pt_basis(n: vec3f) -> mat3x3f {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3f(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3f(b, s + n.y * n.y * a, -n.y);
    return mat3x3f(t, bt, n);
}

fn pt_offset(p: vec3f) -> f32 {
    return 1.0e-4 * max(1.0, pt_max3(abs(p)));
}

// ---------------------------------------------------------------- scene queries
fn pt_trace(o: vec3f, d: vec3f, tmin: f32, tmax: f32) -> BvhHit {
    pt_rays += 1u;
    var h = bvh_trace(o, d, tmin, tmax, false);
    if P.ground_material != PT_NO_GROUND && d.y != 0.0 {
        let t = (P.ground_height - o.y) / d.y;
        if t >= tmin && t < h.t {
            h.t = t;
            h.slot = PT_GROUND_SLOT;
        }
    }
    return h;
}


// ---------------------------------------------------------------- thin film
// In the spectral model the three colour channels of every throughput and radiance carry
// three wavelengths (pt_lambda) instead of red, green and blue: RGB inputs (environment,
// albedos) are uplifted to spectra (film_uplift), the film is evaluated exactly at each
// wavelength, and the path's result is summed as CIE XYZ by film_spectral_xyz_weight.
var<private> pt_lambda: vec3f;

fn pt_spectral() -> bool {
    return P.film_model == 2u;
}

// An RGB quantity (radiance, albedo) as the path's channels see it.
fn pt_colour(c: vec3f) -> vec3f {
    if pt_spectral() {
        return vec3f(film_uplift(c, pt_lambda.x), film_uplift(c, pt_lambda.y),
            film_uplift(c, pt_lambda.z));
    }
    return c;
}

// The path's channels as the image accumulates them: working-space AP1, or in the
// spectral model CIE XYZ (converted to AP1 once, when the mean image is read).
fn pt_to_rgb(l: vec3f) -> vec3f {
    if pt_spectral() {
        return (film_spectral_xyz_weight(pt_lambda.x) * l.x + film_spectral_xyz_weight(pt_lambda.y) * l.y
            + film_spectral_xyz_weight(pt_lambda.z) * l.z) / 3.0;
    }
    return l;
}

fn pt_film(film: u32, cos_theta: f32, thickness: f32) -> FilmRgb {
    let fi = pt_films[film];
    let ior = FilmIor(fi.x, fi.y, fi.z);
    if P.film_model == 1u {
        return film_rt_rgb3(ior, cos_theta, thickness);
    }
    if pt_spectral() {
        let a = film_rt_spectral(ior, cos_theta, thickness, pt_lambda.x);
        let b = film_rt_spectral(ior, cos_theta, thickness, pt_lambda.y);
        let c = film_rt_spectral(ior, cos_theta, thickness, pt_lambda.z);
        return FilmRgb(vec3f(a.x, b.x, c.x), vec3f(a.y, b.y, c.y));
    }
    return film_rt_lut_layer(ior, film, cos_theta, thickness);
}

// What reaches o from the environment along d (`transmittance` in tracer/cpu/integrator.rs):
// films pass light weighted by their transmittance T at each crossing, anything else blocks;
// at most `crossings` films, the film hits a BSDF-sampled path from the same vertex could
// still take before max_depth (so the MIS weights of both strategies sum to one).
fn pt_transmittance(o_in: vec3f, d: vec3f, crossings_in: u32) -> vec3f {
    var tr = vec3f(1.0);
    var o = o_in;
    var tmin = 0.0;
    var crossings = crossings_in;
    loop {
        let h = pt_trace(o, d, tmin, PT_FAR);
        if h.slot == BVH_MISS {
            return tr;
        }
        if h.slot == PT_GROUND_SLOT || crossings == 0u {
            return vec3f(0.0);
        }
        let tri = bvh_tris[h.slot];
        if (tri.meta_bits & PT_FILM_FLAG) == 0u {
            return vec3f(0.0);
        }
        let s0 = pt_shading[h.slot * 3u];
        let s1 = pt_shading[h.slot * 3u + 1u];
        let s2 = pt_shading[h.slot * 3u + 2u];
        let w0 = 1.0 - h.u - h.v;
        let sv = s0 * w0 + s1 * h.u + s2 * h.v;
        let ns = normalize(sv.xyz);
        let cos_t = clamp(abs(dot(ns, d)), 0.0, 1.0);
        let rt = pt_film(tri.meta_bits & ~PT_FILM_FLAG, cos_t, sv.w);
        // where the BSDF-sampled path never transmits, neither does this estimate
        if pt_lum(rt.t) <= 0.0 {
            return vec3f(0.0);
        }
        tr *= rt.t;
        crossings -= 1u;
        let p = o + d * h.t;
        o = p;
        tmin = pt_offset(p);
    }
    return tr;
}

// ---------------------------------------------------------------- opaque materials
struct BsdfSample {
    wi: vec3f,
    weight: vec3f, // f * cos / pdf
    pdf: f32,
}

fn pt_alpha(m: Material) -> f32 {
    let r = clamp(m.roughness, 0.02, 1.0);
    return r * r;
}

fn pt_spec_prob(m: Material) -> f32 {
    if m.kind == 0u {
        return 0.0;
    }
    return 0.5 + 0.5 * clamp(m.metallic, 0.0, 1.0);
}

fn pt_ggx_d(a2: f32, nh: f32) -> f32 {
    let k = nh * nh * (a2 - 1.0) + 1.0;
    return a2 / (PT_PI * k * k);
}

fn pt_ggx_g1(a2: f32, c: f32) -> f32 {
    return 2.0 * c / (c + sqrt(a2 + (1.0 - a2) * c * c));
}

// f * cos(wi) for wo, wi on the side of n.
fn pt_bsdf_eval(m: Material, n: vec3f, wo: vec3f, wi: vec3f) -> vec3f {
    let ni = dot(n, wi);
    let no = dot(n, wo);
    if ni <= 0.0 || no <= 0.0 {
        return vec3f(0.0);
    }
    if m.kind == 0u {
        return m.albedo * (ni / PT_PI);
    }
    let metal = clamp(m.metallic, 0.0, 1.0);
    let diffuse = m.albedo * ((1.0 - metal) * ni / PT_PI);
    let h = normalize(wo + wi);
    let a = pt_alpha(m);
    let a2 = a * a;
    let f0 = mix(vec3f(0.04), m.albedo, metal);
    let f = f0 + (vec3f(1.0) - f0) * pow(1.0 - max(dot(wo, h), 0.0), 5.0);
    let spec = f * (pt_ggx_d(a2, dot(n, h)) * pt_ggx_g1(a2, ni) * pt_ggx_g1(a2, no) / (4.0 * no));
    return diffuse + spec;
}

fn pt_bsdf_pdf(m: Material, n: vec3f, wo: vec3f, wi: vec3f) -> f32 {
    let ni = dot(n, wi);
    if ni <= 0.0 || dot(n, wo) <= 0.0 {
        return 0.0;
    }
    let ps = pt_spec_prob(m);
    var pdf = (1.0 - ps) * ni / PT_PI;
    if ps > 0.0 {
        let h = normalize(wo + wi);
        let a = pt_alpha(m);
        pdf += ps * pt_ggx_d(a * a, dot(n, h)) * dot(n, h) / (4.0 * max(dot(wo, h), 1.0e-7));
    }
    return pdf;
}

fn pt_bsdf_sample(m: Material, n: vec3f, wo: vec3f) -> BsdfSample {
    let ps = pt_spec_prob(m);
    let u0 = pt_rand();
    let u = pt_rand2();
    let frame = pt_basis(n);
    var wi: vec3f;
    if u0 < ps {
        let a = pt_alpha(m);
        let a2 = a * a;
        let cos_h = sqrt((1.0 - u.x) / (1.0 + (a2 - 1.0) * u.x));
        let sin_h = sqrt(max(0.0, 1.0 - cos_h * cos_h));
        let phi = 2.0 * PT_PI * u.y;
        let h = frame * vec3f(sin_h * cos(phi), sin_h * sin(phi), cos_h);
        wi = reflect(-wo, h);
    } else {
        let r = sqrt(u.x);
        let phi = 2.0 * PT_PI * u.y;
        wi = frame * vec3f(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u.x)));
    }
    let pdf = pt_bsdf_pdf(m, n, wo, wi);
    if pdf <= 0.0 {
        return BsdfSample(wi, vec3f(0.0), 0.0);
    }
    return BsdfSample(wi, pt_bsdf_eval(m, n, wo, wi) / pdf, pdf);
}

// ---------------------------------------------------------------- integrator
struct Branch {
    o: vec3f,
    tmin: f32,
    d: vec3f,
    // solid-angle pdf of the last opaque bounce that generated d, 0 after a direction-
    // changing specular event (a straight film transmission keeps it)
    mis_pdf: f32,
    beta: vec3f,
    depth: u32,
    splits: u32,
    // product of the choice probabilities the splits replaced: Russian roulette looks at
    // beta / rr_scale, so a split branch is culled as the chosen branch would have been
    rr_scale: f32,
}

// A ray d meeting a smooth dielectric whose normal n faces it, eta = n_incident /
// n_transmitted: xyz the refracted direction, w the exact unpolarised Fresnel
// reflectance (1 under total internal reflection). `dielectric` in tracer/cpu/bsdf.rs.
fn pt_dielectric(d: vec3f, n: vec3f, eta: f32) -> vec4f {
    let cos_i = clamp(-dot(d, n), 0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return vec4f(0.0, 0.0, 0.0, 1.0);
    }
    let cos_t = sqrt(1.0 - sin2_t);
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return vec4f(d * eta + n * (eta * cos_i - cos_t), 0.5 * (rs * rs + rp * rp));
}

fn pt_radiance(o0: vec3f, d0: vec3f) -> vec3f {
    var l = vec3f(0.0);
    var stack: array<Branch, PT_MAX_SPLIT>;
    var sp = 0u;
    var b = Branch(o0, 0.0, d0, 0.0, vec3f(1.0), 0u, 0u, 1.0);
    loop {
        loop {
            let h = pt_trace(b.o, b.d, b.tmin, PT_FAR);
            if h.slot == BVH_MISS {
                var w = 1.0;
                if b.mis_pdf > 0.0 {
                    let pe = env_pdf(b.d);
                    w = b.mis_pdf * b.mis_pdf / (b.mis_pdf * b.mis_pdf + pe * pe);
                }
                l += b.beta * pt_colour(env_radiance(b.d)) * w;
                break;
            }
            if b.depth >= P.max_depth {
                break;
            }
            let p = b.o + b.d * h.t;
            let eps = pt_offset(p);
            var ng: vec3f;
            var ns: vec3f;
            var meta_id: u32;
            var thickness = 0.0;
            if h.slot == PT_GROUND_SLOT {
                ng = vec3f(0.0, 1.0, 0.0);
                ns = ng;
                meta_id = P.ground_material;
            } else {
                let tri = bvh_tris[h.slot];
                ng = normalize(cross(tri.e1, tri.e2));
                let s0 = pt_shading[h.slot * 3u];
                let s1 = pt_shading[h.slot * 3u + 1u];
                let s2 = pt_shading[h.slot * 3u + 2u];
                let w0 = 1.0 - h.u - h.v;
                let sv = s0 * w0 + s1 * h.u + s2 * h.v;
                ns = normalize(sv.xyz);
                thickness = sv.w;
                meta_id = tri.meta_bits;
            }
            // Entering a closed dielectric: the ray meets the outward side.
            let front = dot(ng, b.d) < 0.0;
            // Face both normals toward the incoming ray.
            if dot(ng, b.d) > 0.0 {
                ng = -ng;
            }
            if dot(ns, ng) < 0.0 {
                ns = -ns;
            }
            b.depth += 1u;
            if (meta_id & PT_FILM_FLAG) != 0u {
                let cos_t = clamp(abs(dot(ns, b.d)), 0.0, 1.0);
                let rt = pt_film(meta_id & ~PT_FILM_FLAG, cos_t, thickness);
                let refl = reflect(b.d, ns);
                let lr = max(pt_lum(rt.r), 0.0);
                let lt = max(pt_lum(rt.t), 0.0);
                if lr + lt <= 0.0 {
                    break;
                }
                let pr = lr / (lr + lt);
                if b.splits < P.split_bounces && sp < PT_MAX_SPLIT {
                    // transmission branch waits on the stack; reflection continues
                    stack[sp] = Branch(p, eps, b.d, b.mis_pdf, b.beta * rt.t, b.depth,
                        b.splits + 1u, b.rr_scale * (1.0 - pr));
                    sp += 1u;
                    b.splits += 1u;
                    b.rr_scale *= pr;
                    b.o = p + ng * eps;
                    b.tmin = 0.0;
                    b.d = refl;
                    b.beta *= rt.r;
                    b.mis_pdf = 0.0;
                } else if pt_rand() < pr {
                    b.beta *= rt.r / pr;
                    b.o = p + ng * eps;
                    b.tmin = 0.0;
                    b.d = refl;
                    b.mis_pdf = 0.0;
                } else {
                    // straight through: the direction, and so its MIS pdf, is unchanged
                    // (see the MIS note in tracer/cpu/integrator.rs's `radiance`)
                    b.beta *= rt.t / (1.0 - pr);
                    b.o = p;
                    b.tmin = eps;
                }
            } else if pt_materials[meta_id].kind == 2u {
                // A delta lobe: no light sample; reflect or refract by Fresnel.
                let ior = pt_materials[meta_id].ior;
                let eta = select(ior, 1.0 / ior, front);
                let fr = pt_dielectric(b.d, ns, eta);
                if pt_rand() < fr.w {
                    b.o = p + ng * eps;
                    b.d = reflect(b.d, ns);
                } else {
                    b.beta *= pt_colour(pt_materials[meta_id].albedo);
                    b.o = p - ng * eps;
                    b.d = fr.xyz;
                }
                b.tmin = 0.0;
                b.mis_pdf = 0.0;
            } else {
                var m = pt_materials[meta_id];
                m.albedo = pt_colour(m.albedo);
                let wo = -b.d;
                let n = select(ng, ns, dot(ns, wo) > 0.0);
                let po = p + ng * eps;
                // environment light sample (MIS with the BSDF sample below)
                let es = env_sample(pt_rand2());
                if es.pdf > 0.0 && dot(ng, es.dir) > 0.0 {
                    let f = pt_bsdf_eval(m, n, wo, es.dir);
                    if pt_max3(f) > 0.0 {
                        let budget = select(0u, P.max_depth - b.depth, P.max_depth > b.depth);
                        let tr = pt_transmittance(po, es.dir, budget);
                        if any(tr != vec3f(0.0)) {
                            let pb = pt_bsdf_pdf(m, n, wo, es.dir);
                            let w = es.pdf * es.pdf / (es.pdf * es.pdf + pb * pb);
                            l += b.beta * f * tr * pt_colour(es.radiance) * (w / es.pdf);
                        }
                    }
                }
                let bs = pt_bsdf_sample(m, n, wo);
                if bs.pdf <= 0.0 || dot(ng, bs.wi) <= 0.0 {
                    break;
                }
                b.beta *= bs.weight;
                b.o = po;
                b.tmin = 0.0;
                b.d = bs.wi;
                b.mis_pdf = bs.pdf;
            }
            if b.depth >= PT_RR_DEPTH {
                let q = min(pt_max3(b.beta) / max(b.rr_scale, 1.0e-12), 0.95);
                if pt_rand() >= q {
                    break;
                }
                b.beta /= q;
            }
        }
        if sp == 0u {
            break;
        }
        sp -= 1u;
        b = stack[sp];
    }
    // A NaN or infinity in one sample would poison the pixel forever.
    if !(pt_max3(abs(l)) < 1.0e20) {
        return vec3f(0.0);
    }
    return pt_to_rgb(l);
}

fn pt_camera_ray(px: vec2f) -> array<vec3f, 2> {
    let ndc = vec2f(2.0 * px.x / f32(P.width) - 1.0, 1.0 - 2.0 * px.y / f32(P.height));
    let dir = normalize(P.cam_fwd + ndc.x * P.cam_right + ndc.y * P.cam_up);
    let lens = pt_rand2();
    if P.lens_radius <= 0.0 {
        return array<vec3f, 2>(P.cam_pos, dir);
    }
    // thin lens: the focal plane is perpendicular to the view direction
    let focus = P.cam_pos + dir * (P.focus_dist / dot(dir, P.cam_fwd));
    let r = P.lens_radius * sqrt(lens.x);
    let phi = 2.0 * PT_PI * lens.y;
    let o = P.cam_pos + r * cos(phi) * normalize(P.cam_right) + r * sin(phi) * normalize(P.cam_up);
    return array<vec3f, 2>(o, normalize(focus - o));
}

@compute @workgroup_size(8, 8)
fn pathtrace_main(@builtin(global_invocation_id) gid: vec3u) {
    if gid.x >= P.width || gid.y >= P.height {
        return;
    }
    let pixel = gid.y * P.width + gid.x;
    pt_rays = 0u;
    var sum = vec3f(0.0);
    for (var s = 0u; s < P.sample_count; s++) {
        let sample_index = P.sample_base + s;
        pt_rng = pt_pcg(pt_pcg(pt_pcg(P.seed) + sample_index) + pixel);
        let jitter = pt_rand2();
        let ray = pt_camera_ray(vec2f(f32(gid.x), f32(gid.y)) + jitter);
        if pt_spectral() {
            // three wavelengths a third of the range apart, each uniform on [380, 780)
            pt_lambda = 380.0 + 400.0 * fract(vec3f(pt_rand()) + vec3f(0.0, 1.0 / 3.0, 2.0 / 3.0));
        }
        sum += pt_radiance(ray[0], ray[1]);
    }
    pt_accum[pixel] += vec4f(sum, f32(P.sample_count));
    let old = atomicAdd(&pt_counter[0], pt_rays);
    if old + pt_rays < old {
        atomicAdd(&pt_counter[1], 1u);
    }
}
