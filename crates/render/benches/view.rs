//! Cost of the 8-bit view transforms on a 480×360 frame (what every PNG frame and the
//! window's AgX path pay per pixel): `standard` and `agx`, on an image of saturated,
//! bright and out-of-gamut working-space colours so that no branch is favoured; and the
//! one-off cost of building AgX's formation LUT.
//!
//! `cargo bench -p bubble-render --bench view`

use std::hint::black_box;

use bubble_render::colour::agx::build_lut;
use bubble_render::image_out::{view_to_srgb8, HdrImage, Tonemap, View};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const W: usize = 480;
const H: usize = 360;

fn frame() -> HdrImage {
    HdrImage::from_fn(W, H, |x, y| {
        // Hue around the circle along x, exposure from -8 to +8 stops along y, and a
        // saturation that overshoots AP1 (negative channels) in the top rows.
        let h = x as f32 / W as f32 * std::f32::consts::TAU;
        let ev = (y as f32 / H as f32) * 16.0 - 8.0;
        let sat = 0.6 + 0.6 * ((y * 7 % H) as f32 / H as f32);
        let c = [0.0f32, 2.094, 4.189].map(|o| 1.0 + sat * (h + o).cos());
        let g = 0.18 * ev.exp2();
        [c[0] * g, c[1] * g, c[2] * g, 1.0]
    })
}

fn bench(c: &mut Criterion) {
    let img = frame();
    let mut g = c.benchmark_group("view_480x360");
    g.throughput(Throughput::Elements((W * H) as u64));
    g.sample_size(20);
    for view in View::ALL {
        g.bench_function(view.name(), |b| {
            b.iter(|| black_box(view_to_srgb8(black_box(&img), 0.0, view, Tonemap::Clamp)))
        });
    }
    g.finish();
    // What the first AgX frame pays once (a OnceLock keeps the LUT).
    let mut g = c.benchmark_group("agx_lut");
    g.sample_size(10);
    g.bench_function("build_57x57x57", |b| b.iter(|| black_box(build_lut())));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
