//! The window's path-tracer thread: it accumulates to the requested samples, restarts
//! with new thin-film tables when the films' indices change (and only then), and
//! shades each bubble with the table of its own index. On a
//! software adapter this is the CPU tracer in its low-priority pool, which is
//! deterministic: the same scene and seed give the same image.

use super::trace::{TraceCmd, TraceFrame, TraceWorker};
use bubble_render::env::Environment;
use bubble_render::film::FilmLuts;
use bubble_render::tracer::{BubbleMesh, Camera, FilmModel, RenderSettings, SceneGeometry};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn tables(iors: &[f64]) -> Arc<FilmLuts> {
    Arc::new(FilmLuts::build(iors, 1.0).unwrap())
}

/// Frames until one reaches `spp` samples.
fn until_spp(t: &TraceWorker, spp: u32) -> TraceFrame {
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no frame reached {spp} spp"
        );
        if let Some(f) = t.latest() {
            assert!(f.error.is_none(), "{:?}", f.error);
            if f.spp >= spp {
                return f;
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn the_trace_thread_accumulates_and_follows_the_film_index() {
    if bubble_render::gpu::GpuContext::for_tests().is_none() {
        return;
    }
    let t = TraceWorker::spawn(|| {});
    // Bright above, dark below: what the film reflects and transmits differ.
    let (w, h) = (16, 8);
    let texels = (0..w * h)
        .map(|k| glam::Vec3::splat(if k / w < h / 2 { 1.0 } else { 0.05 }))
        .collect();
    let env = Environment::from_equirect(w, h, texels).expect("environment");
    t.send(TraceCmd::Environment(Arc::new(env)));
    let s = bubble_sim::shapes::icosphere(3);
    let positions: Vec<glam::Vec3> = s.positions.iter().map(|p| p.as_vec3()).collect();
    let sphere = |ior: f32| TraceCmd::Geometry {
        scene: Arc::new(SceneGeometry {
            bubbles: vec![BubbleMesh {
                thickness_nm: vec![400.0; positions.len()],
                positions: positions.clone(),
                triangles: s.triangles.clone(),
                ior,
            }],
            props: Vec::new(),
            ground: None,
        }),
        topology: true,
    };
    t.send(sphere(1.33));
    let settings = RenderSettings {
        width: 24,
        height: 24,
        spp: 8,
        max_depth: 6,
        film_model: FilmModel::default(),
        seed: 0,
        split_bounces: 2,
    };
    t.send(TraceCmd::View {
        camera: Camera {
            position: glam::Vec3::new(0.0, 0.0, 2.5),
            ..Camera::default()
        },
        settings,
    });
    let water = until_spp(&t, 8);
    assert_eq!((water.image.width, water.image.height), (24, 24));
    assert_eq!(water.spp, 8);
    // The same index again: nothing restarts.
    t.send(TraceCmd::Films(tables(&[1.33])));
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        t.latest().is_none(),
        "an unchanged index restarted the samples"
    );
    // A denser film reflects more: the samples restart and the picture changes.
    t.send(TraceCmd::Films(tables(&[1.8])));
    let dense = until_spp(&t, 8);
    let changed = water
        .image
        .pixels
        .iter()
        .zip(&dense.image.pixels)
        .filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3)
        .count();
    assert!(changed > 50, "only {changed} pixels changed with the index");
    // Both tables: the bubble takes its own index's, whichever comes first.
    let same = |a: &TraceFrame, b: &TraceFrame| {
        a.image
            .pixels
            .iter()
            .zip(&b.image.pixels)
            .all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() <= 1e-4 * (1.0 + q[k].abs())))
    };
    t.send(TraceCmd::Films(tables(&[1.33, 1.8])));
    t.send(sphere(1.8));
    assert!(
        same(&until_spp(&t, 8), &dense),
        "a 1.8 film in 1.33's table"
    );
    t.send(sphere(1.33));
    assert!(
        same(&until_spp(&t, 8), &water),
        "a 1.33 film in 1.8's table"
    );
}
