// Ray-query kernel: closest hits for a batch of rays. Checks the GPU traversal against
// obvhs's CPU traversal and measures Mrays/s without any shading cost.

struct RayIn {
    origin: vec3f,
    tmin: f32,
    dir: vec3f,
    tmax: f32,
}

@group(0) @binding(3) var<storage, read> rc_rays: array<RayIn>;
@group(0) @binding(4) var<storage, read_write> rc_hits: array<BvhHit>;

@compute @workgroup_size(64)
fn raycast_main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if i >= arrayLength(&rc_rays) {
        return;
    }
    let r = rc_rays[i];
    rc_hits[i] = bvh_trace(r.origin, r.dir, r.tmin, r.tmax, false);
}
