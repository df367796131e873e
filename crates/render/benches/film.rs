//! Thin-film costs: one f64 evaluation, one colour integral, building the LUT, one lookup,
//! and the WGSL twin's cost per sample (when a GPU or lavapipe is present).

use std::hint::black_box;
use std::time::Duration;

use bubble_render::film::gpu::{gpu_film_optics, OpticsQuery};
use bubble_render::film::{film_rgb_integrated, FilmLut, FilmStack};
use bubble_render::gpu::GpuContext;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn cpu(c: &mut Criterion) {
    let stack = FilmStack::in_air(1.33);
    let mut g = c.benchmark_group("film_cpu");
    g.throughput(Throughput::Elements(1));
    let mut d = 0.0;
    g.bench_function("evaluate_f64", |b| {
        b.iter(|| {
            d = (d + 7.3) % 2000.0;
            black_box(stack.evaluate(black_box(d), 0.8, 550.0))
        })
    });
    g.bench_function("integrate_81_wavelengths", |b| {
        b.iter(|| black_box(film_rgb_integrated(&stack, black_box(412.0), 0.8)))
    });
    let lut = FilmLut::build(1.33, 1.0).unwrap();
    g.bench_function("lut_lookup", |b| {
        b.iter(|| {
            d = (d + 7.3) % 2000.0;
            black_box(lut.lookup(0.8, black_box(d)))
        })
    });
    g.finish();
    let mut g = c.benchmark_group("film_lut");
    g.sample_size(20);
    g.bench_function("build_48x1001", |b| {
        b.iter(|| black_box(FilmLut::build(1.33, 1.0).unwrap()))
    });
    g.finish();
}

fn gpu(c: &mut Criterion) {
    let Ok(ctx) = GpuContext::new() else {
        eprintln!("no GPU adapter: skipping the shader benchmark");
        return;
    };
    let n = 1 << 20;
    let queries: Vec<OpticsQuery> = (0..n)
        .map(|i| OpticsQuery {
            outer_ior: 1.0,
            film_ior: 1.33,
            inner_ior: 1.0,
            cos_theta: (i % 1000) as f32 / 1000.0,
            thickness_nm: (i % 2003) as f32,
            lambda_nm: 380.0 + (i % 400) as f32,
            _pad: [0.0; 2],
        })
        .collect();
    let mut g = c.benchmark_group(format!("film_wgsl ({})", ctx.adapter_name()));
    g.sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("film_optics_1M", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                total += gpu_film_optics(&ctx, &queries).unwrap().dispatch_time;
            }
            total
        })
    });
    g.finish();
}

criterion_group!(benches, cpu, gpu);
criterion_main!(benches);
