//! GPU traversal (shaders/bvh.wgsl) against obvhs's CPU traversal of the same BVH.

use bubble_render::bvh::SceneBvh;
use bubble_render::gpu::GpuContext;
use bubble_render::tracer::raycast::{GpuRaycaster, QueryRay};
use glam::Vec3;

/// Small deterministic generator so the test needs no extra crates.
struct Lcg(u64);
impl Lcg {
    fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
    fn v(&mut self) -> Vec3 {
        Vec3::new(self.f(), self.f(), self.f()) * 2.0 - Vec3::ONE
    }
}

fn random_soup(n: usize, rng: &mut Lcg) -> Vec<[Vec3; 3]> {
    (0..n)
        .map(|_| {
            let c = rng.v() * 3.0;
            [c + rng.v() * 0.3, c + rng.v() * 0.3, c + rng.v() * 0.3]
        })
        .collect()
}

fn random_rays(n: usize, rng: &mut Lcg) -> Vec<QueryRay> {
    (0..n)
        .map(|i| {
            let origin = rng.v() * 5.0;
            // aim most rays at the scene, some anywhere, some axis-aligned (exercises
            // the safe reciprocal of zero direction components)
            let dir = match i % 4 {
                0 => rng.v().normalize_or(Vec3::X),
                1 => Vec3::new(0.0, 0.0, if rng.f() < 0.5 { 1.0 } else { -1.0 }),
                _ => ((rng.v() * 2.0) - origin).normalize_or(Vec3::Y),
            };
            QueryRay {
                origin,
                dir,
                tmin: 0.0,
                tmax: if i % 7 == 0 { 3.0 } else { f32::INFINITY },
            }
        })
        .collect()
}

#[test]
fn gpu_hits_equal_obvhs_cpu_hits_for_random_rays() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let mut rng = Lcg(7);
    let tris = random_soup(3000, &mut rng);
    let bvh = SceneBvh::build(&tris).unwrap();
    let rays = random_rays(20_000, &mut rng);
    let gpu = GpuRaycaster::new(&ctx, &bvh).unwrap();
    let (hits, _) = gpu.trace(&rays).unwrap();
    let mut n_hit = 0;
    let mut mismatched = Vec::new();
    for (i, (r, g)) in rays.iter().zip(&hits).enumerate() {
        let c = bvh.intersect(r.origin, r.dir, r.tmin, r.tmax);
        match (c, g) {
            (None, None) => {}
            (Some(c), Some(g)) => {
                n_hit += 1;
                // the same triangle at the same distance; a different triangle only at
                // an exact tie (shared edge), where the distance must still agree
                let same = c.triangle == g.triangle || (c.t - g.t).abs() <= 1e-6 * c.t.max(1.0);
                if !same || (c.t - g.t).abs() > 1e-5 * c.t.max(1.0) {
                    mismatched.push((i, Some(c), Some(*g)));
                }
            }
            (c, g) => mismatched.push((i, c, *g)),
        }
    }
    assert!(n_hit > 5000, "too few hits ({n_hit}) to test anything");
    // lavapipe's float maths may differ from the CPU's in the last bit on grazing rays
    assert!(
        mismatched.len() <= rays.len() / 2000,
        "{} of {} rays disagree, first: {:?}",
        mismatched.len(),
        rays.len(),
        &mismatched[..mismatched.len().min(5)]
    );
}

#[test]
fn gpu_traversal_after_refit_matches_cpu() {
    let Some(ctx) = GpuContext::for_tests() else {
        return;
    };
    let mut rng = Lcg(11);
    let mut tris = random_soup(500, &mut rng);
    let mut bvh = SceneBvh::build(&tris).unwrap();
    for t in tris.iter_mut() {
        for p in t.iter_mut() {
            *p += Vec3::new(0.5, -0.25, 0.1) + rng.v() * 0.05;
        }
    }
    bvh.refit(&tris).unwrap();
    let rays = random_rays(4000, &mut rng);
    let gpu = GpuRaycaster::new(&ctx, &bvh).unwrap();
    let (hits, _) = gpu.trace(&rays).unwrap();
    let mut bad = 0;
    for (r, g) in rays.iter().zip(&hits) {
        let c = bvh.intersect(r.origin, r.dir, r.tmin, r.tmax);
        // a brute-force scan over all triangles is the independent reference
        let brute = tris
            .iter()
            .map(|t| {
                bubble_render::bvh::GpuTriangle::new(t).intersect(r.origin, r.dir, r.tmin, r.tmax)
            })
            .fold(f32::INFINITY, f32::min);
        let ct = c.map_or(f32::INFINITY, |h| h.t);
        let gt = g.map_or(f32::INFINITY, |h| h.t);
        if ct != brute || (gt - brute).abs() > 1e-5 * brute.max(1.0) && gt != brute {
            bad += 1;
        }
    }
    assert!(bad <= 2, "{bad} rays disagree after refit");
}
