//! The exact frame: the four data sets and the demo at 512² and 1024², and
//! what one walk step costs.
//!
//! `cargo bench -p tetcast-benches --bench render` runs them all;
//! criterion's filter narrows it, e.g. `-- 'render/bluntfin/512'`. The demo
//! runs without data; the real sets need `TETCAST_DATA`. Besides criterion's
//! frame time, each configuration prints its segments per frame and the
//! nanoseconds per step per thread (frame time x threads / segments), the
//! figure issue 12 is about.
//!
//! The ids (`SIZE/tTHREADS/eager`) are those of the bench before the walk
//! rework, so `benches/render_compare.sh` can run both in one go.

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::{Duration, Instant};
use tetcast_benches::{load_dataset, scene_for};
use tetcast_core::render::{RenderOptions, Renderer};

fn bench(c: &mut Criterion) {
    let mut meshes = Vec::new();
    if let Ok(m) = tetcast_core::demo::demo_mesh() {
        meshes.push(("demo", m));
    }
    for name in ["spx", "bluntfin", "combustion", "post"] {
        if let Some(m) = load_dataset(name) {
            meshes.push((name, m));
        }
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (name, m) in &meshes {
        let scene = scene_for(m);
        let mut g = c.benchmark_group(format!("render/{name}"));
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3));
        for size in [512u32, 1024] {
            let opts = RenderOptions {
                threads,
                max_width: size,
                max_height: size,
                ..RenderOptions::default()
            };
            let Ok(mut r) = Renderer::new(m, opts) else {
                continue;
            };
            let (mut segments, mut spent) = (0u64, Duration::ZERO);
            g.bench_function(format!("{size}/t{threads}/eager"), |b| {
                b.iter_custom(|iters| {
                    let start = Instant::now();
                    for _ in 0..iters {
                        if let Ok(st) = r.render(&scene, size, size) {
                            segments += st.segments;
                        }
                    }
                    let d = start.elapsed();
                    spent += d;
                    d
                })
            });
            if segments > 0 {
                let per_frame = segments as f64 / (spent.as_secs_f64() * 1e9).max(1.0);
                println!(
                    "render/{name}/{size}: {:.2} ns per step per thread",
                    threads as f64 / per_frame
                );
                if let Ok(st) = r.render(&scene, size, size) {
                    println!(
                        "render/{name}/{size}: {} segments per frame, {} walk failures",
                        st.segments, st.walk_failures
                    );
                }
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
