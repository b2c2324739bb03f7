//! The emission-absorption segment integral alone, without the walk: one
//! long ray of thin segments through the automatic transfer function, each
//! starting where the previous one ended (the walk's hand-over), and the
//! same ray with an empty-space stretch. `benches/callgrind_compare.sh`
//! counts the walk with it; this isolates the optics.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tetcast_core::render::optics::{EmissionAbsorption, Optics};
use tetcast_core::render::tf::TransferFunction;

/// Exit scalars and lengths of a ray of `n` segments: a scalar that wanders
/// slowly over `[0, 1]`, as neighbouring cells' values do.
fn ray(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let x = i as f64 / n as f64;
            (
                0.5 + 0.45 * (12.0 * x).sin(),
                0.01 + 0.005 * (7.0 * x).cos(),
            )
        })
        .collect()
}

fn integrate(tf: &TransferFunction, segs: &[(f64, f64)]) -> [f32; 4] {
    let ea = EmissionAbsorption { eps: 0.0 };
    let mut acc = ea.start();
    let mut s = segs.first().map_or(0.0, |p| p.0);
    for &(s1, len) in segs {
        ea.segment(&mut acc, tf, s, s1, len);
        s = s1;
    }
    ea.finish(&acc)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("optics");
    let segs = ray(4096);
    let auto = TransferFunction::auto(0.0, 1.0, 1.0);
    g.bench_function("ea_4096_segments_auto", |b| {
        b.iter(|| integrate(black_box(&auto), black_box(&segs)))
    });
    // No extinction on [0.3, 0.7]: the middle of the ray is empty space.
    let clear = TransferFunction::from_points(&[
        [0.0, 0.2, 0.4, 1.0, 4.0],
        [0.3, 0.2, 0.9, 0.5, 0.0],
        [0.5, 0.6, 0.9, 0.2, 0.0],
        [0.7, 1.0, 0.6, 0.1, 0.0],
        [1.0, 1.0, 0.2, 0.1, 6.0],
    ])
    .expect("a valid transfer function");
    g.bench_function("ea_4096_segments_empty_space", |b| {
        b.iter(|| integrate(black_box(&clear), black_box(&segs)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
