//! Exact-mode frame time: data sets x image sizes x threads x lazy/eager.
//!
//! `cargo bench -p tetcast-benches --bench render` runs the whole matrix;
//! criterion's filter narrows it, e.g. `-- 'render/bluntfin/512'`. The demo
//! runs without data; the real sets need `TETCAST_DATA`.

use criterion::{criterion_group, criterion_main, Criterion};
use tetcast_benches::load_dataset;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;

fn scene_for(m: &Mesh) -> Scene {
    let (lo, hi) = m.bounds();
    let (a, b) = m
        .active_field()
        .and_then(|f| f.range())
        .unwrap_or((0.0, 1.0));
    Scene {
        camera: Camera::auto(lo.as_dvec3().to_array(), hi.as_dvec3().to_array()),
        tf: TransferFunction::auto(a as f64, b as f64, m.diagonal() as f64),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    }
}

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
        g.sample_size(10);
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
