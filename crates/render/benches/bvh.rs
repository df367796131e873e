//! Per-frame BVH update cost at 20k and 200k triangles: full rebuild vs refit, on the CPU
//! alone and through `Renderer::update_positions` (refit + upload).
//!
//! `cargo bench -p bubble-render --bench bvh`

use bubble_render::bvh::SceneBvh;
use bubble_render::gpu::GpuContext;
use bubble_render::tracer::{BubbleMesh, EnvBinding, FilmBinding, Renderer, SceneGeometry};
use glam::Vec3;
use std::time::Instant;

fn spheres(count: usize) -> SceneGeometry {
    let s = bubble_render::bubble_sim::shapes::icosphere(5);
    let bubbles = (0..count)
        .map(|k| {
            let c = Vec3::new((k % 5) as f32 * 2.5, (k / 5) as f32 * 2.5, 0.0);
            BubbleMesh {
                positions: s.positions.iter().map(|p| c + p.as_vec3()).collect(),
                triangles: s.triangles.clone(),
                thickness_nm: vec![500.0],
                ..Default::default()
            }
        })
        .collect();
    SceneGeometry {
        bubbles,
        ..Default::default()
    }
}

fn tris(scene: &SceneGeometry) -> Vec<[Vec3; 3]> {
    scene
        .bubbles
        .iter()
        .flat_map(|b| {
            b.triangles
                .iter()
                .map(|t| t.map(|i| b.positions[i as usize]))
        })
        .collect()
}

/// Median of `n` timings, in milliseconds.
fn median_ms(n: usize, mut f: impl FnMut()) -> f64 {
    let mut v: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[n / 2]
}

fn wobble(scene: &mut SceneGeometry, phase: f32) {
    for b in scene.bubbles.iter_mut() {
        for p in b.positions.iter_mut() {
            *p += Vec3::new(0.0, 0.002 * (p.x * 3.0 + phase).sin(), 0.0);
        }
    }
}

fn main() {
    let ctx = GpuContext::new().ok();
    for count in [1usize, 10] {
        let mut scene = spheres(count);
        let t = tris(&scene);
        let n = t.len();
        let build = median_ms(5, || {
            std::hint::black_box(SceneBvh::build(&t).unwrap());
        });
        let mut bvh = SceneBvh::build(&t).unwrap();
        let refit = median_ms(9, || bvh.refit(&t).unwrap());
        println!("bvh {n} triangles: build {build:.2} ms, refit {refit:.2} ms (CPU only)");
        if let Some(ctx) = &ctx {
            let mut r = Renderer::new(
                ctx,
                EnvBinding::uniform(ctx, Vec3::ONE),
                FilmBinding::grey(ctx),
            )
            .unwrap();
            let full = median_ms(3, || r.set_geometry(&scene).unwrap());
            let mut phase = 0.0;
            let update = median_ms(9, || {
                phase += 0.1;
                wobble(&mut scene, phase);
                r.update_positions(&scene).unwrap();
            });
            println!(
                "renderer {n} triangles: set_geometry {full:.2} ms, update_positions {update:.2} ms (refit + upload) on {}",
                r.adapter()
            );
        }
    }
}
