//! Exact-mode frame time: data sets x image sizes x threads x lazy/eager.
//!
//! `cargo bench -p tetcast-benches --bench render` runs the whole matrix;
//! criterion's filter narrows it, e.g. `-- 'render/bluntfin/512'`. The demo
//! runs without data; the real sets need `TETCAST_DATA`.

use criterion::{criterion_group, criterion_main, Criterion};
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
    for (name, m) in &meshes {
        let scene = scene_for(m);
        let mut g = c.benchmark_group(format!("render/{name}"));
        // 64 configurations: keep each short; the noise is the machine's.
        g.sample_size(10)
            .warm_up_time(std::time::Duration::from_millis(500))
            .measurement_time(std::time::Duration::from_secs(2));
        for size in [128u32, 256, 512, 1024] {
            for threads in [1usize, 2] {
                for lazy in [true, false] {
                    let opts = RenderOptions {
                        lazy,
                        threads,
                        max_width: size,
                        max_height: size,
                        ..RenderOptions::default()
                    };
                    let Ok(mut r) = Renderer::new(m, opts) else {
                        continue;
                    };
                    let id = format!("{size}/t{threads}/{}", if lazy { "lazy" } else { "eager" });
                    g.bench_function(id, |b| {
                        b.iter(|| r.render(&scene, size, size).map(|s| s.segments))
                    });
                }
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
