// BVH2 traversal over two-child nodes (layout: crates/render/src/bvh/layout.rs).
// The triangle test and the traversal order copy obvhs's CPU code (Bvh2::ray_traverse_dynamic,
// Triangle::intersect) operation for operation, so GPU hits equal the CPU reference's.
// The includer declares nothing at @group(0) @binding(1..2); the stack size constant is
// rewritten by the Rust side to the tree's depth.

struct BvhNode {
    a_min: vec3f,
    a_ref: u32,
    a_max: vec3f,
    pad0: u32,
    b_min: vec3f,
    b_ref: u32,
    b_max: vec3f,
    pad1: u32,
}

struct BvhTri {
    v0: vec3f,
    meta_bits: u32,
    e1: vec3f,
    pad0: u32,
    e2: vec3f,
    pad1: u32,
}

struct BvhHit {
    t: f32,
    slot: u32,
    u: f32,
    v: f32,
}

@group(0) @binding(1) var<storage, read> bvh_nodes: array<BvhNode>;
@group(0) @binding(2) var<storage, read> bvh_tris: array<BvhTri>;

const BVH_STACK_SIZE: u32 = 32u;
const BVH_LEAF: u32 = 0x80000000u;
const BVH_COUNT_SHIFT: u32 = 27u;
const BVH_INDEX_MASK: u32 = 0x07ffffffu;
const BVH_MISS: u32 = 0xffffffffu;
const BVH_FAR: f32 = 3.0e38;
const BVH_EPS: f32 = 1.1920929e-7;

// obvhs's safe_inverse: tiny components become ±1/EPSILON (sign of -0.0 is negative).
fn bvh_safe_inv(x: f32) -> f32 {
    if abs(x) <= BVH_EPS {
        return select(1.0, -1.0, (bitcast<u32>(x) & 0x80000000u) != 0u) / BVH_EPS;
    }
    return 1.0 / x;
}

fn bvh_box(mn: vec3f, mx: vec3f, o: vec3f, inv: vec3f) -> f32 {
    let t1 = (mn - o) * inv;
    let t2 = (mx - o) * inv;
    let lo = min(t1, t2);
    let hi = max(t1, t2);
    let tn = max(max(lo.x, lo.y), lo.z);
    let tf = min(min(hi.x, hi.y), hi.z);
    if tf >= tn && tf >= 0.0 {
        return tn;
    }
    return BVH_FAR;
}

// Distance to the triangle or BVH_FAR (Möller–Trumbore, obvhs variant).
fn bvh_triangle_t(tri: BvhTri, o: vec3f, d: vec3f, tmin: f32, tmax: f32) -> f32 {
    let n = cross(tri.e1, tri.e2);
    let c = tri.v0 - o;
    let r = cross(d, c);
    let inv_det = 1.0 / dot(n, d);
    let u = dot(r, tri.e2) * inv_det;
    let v = dot(r, tri.e1) * inv_det;
    let w = 1.0 - u - v;
    let signs = bitcast<u32>(u) | bitcast<u32>(v) | bitcast<u32>(w);
    if inv_det != 0.0 && (signs & 0x80000000u) == 0u {
        let t = dot(n, c) * inv_det;
        if t >= tmin && t <= tmax {
            return t;
        }
    }
    return BVH_FAR;
}

fn bvh_barycentrics(tri: BvhTri, o: vec3f, d: vec3f) -> vec2f {
    let n = cross(tri.e1, tri.e2);
    let r = cross(d, tri.v0 - o);
    let inv = 1.0 / dot(n, d);
    return vec2f(dot(r, tri.e2) * inv, dot(r, tri.e1) * inv);
}

// Closest hit in [tmin, tmax); slot == BVH_MISS when nothing was hit.
// With `any_hit` the first hit ends the search (shadow rays).
fn bvh_trace(o: vec3f, d: vec3f, tmin: f32, tmax_in: f32, any_hit: bool) -> BvhHit {
    var hit = BvhHit(tmax_in, BVH_MISS, 0.0, 0.0);
    let inv = vec3f(bvh_safe_inv(d.x), bvh_safe_inv(d.y), bvh_safe_inv(d.z));
    var stack: array<u32, BVH_STACK_SIZE>;
    var sp = 0u;
    var node = 0u;
    var tmax = tmax_in;
    loop {
        let n = bvh_nodes[node];
        var ta = bvh_box(n.a_min, n.a_max, o, inv);
        var tb = bvh_box(n.b_min, n.b_max, o, inv);
        var ra = n.a_ref;
        var rb = n.b_ref;
        if ta > tb {
            let tt = ta; ta = tb; tb = tt;
            let rr = ra; ra = rb; rb = rr;
        }
        var go_a = false;
        if ta < tmax {
            if (ra & BVH_LEAF) != 0u {
                let first = ra & BVH_INDEX_MASK;
                let end = first + ((ra >> BVH_COUNT_SHIFT) & 0xfu);
                for (var s = first; s < end; s++) {
                    let t = bvh_triangle_t(bvh_tris[s], o, d, tmin, tmax);
                    if t < tmax {
                        tmax = t;
                        hit.slot = s;
                    }
                }
                if any_hit && hit.slot != BVH_MISS {
                    break;
                }
            } else {
                go_a = true;
            }
        }
        var go_b = false;
        if tb < tmax {
            if (rb & BVH_LEAF) != 0u {
                let first = rb & BVH_INDEX_MASK;
                let end = first + ((rb >> BVH_COUNT_SHIFT) & 0xfu);
                for (var s = first; s < end; s++) {
                    let t = bvh_triangle_t(bvh_tris[s], o, d, tmin, tmax);
                    if t < tmax {
                        tmax = t;
                        hit.slot = s;
                    }
                }
                if any_hit && hit.slot != BVH_MISS {
                    break;
                }
            } else {
                go_b = true;
            }
        }
        if go_a && go_b {
            stack[min(sp, BVH_STACK_SIZE - 1u)] = rb;
            sp = min(sp + 1u, BVH_STACK_SIZE);
            node = ra;
        } else if go_a {
            node = ra;
        } else if go_b {
            node = rb;
        } else {
            if sp == 0u {
                break;
            }
            sp -= 1u;
            node = stack[sp];
        }
    }
    hit.t = tmax;
    if hit.slot != BVH_MISS {
        let uv = bvh_barycentrics(bvh_tris[hit.slot], o, d);
        hit.u = uv.x;
        hit.v = uv.y;
    }
    return hit;
}
