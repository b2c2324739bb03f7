//! Topology build time: the Liquid Oxygen Post (513,375 tetrahedra) must
//! build well under a second on one core. Also the demo mesh, which needs no
//! data. The adjacency build and `Mesh::new`'s passes run on rayon's
//! global pool (all cores).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use tetcast_benches::load_dataset;
use tetcast_core::topology::build_adjacency;
use tetcast_core::{Mesh, MeshParts};

fn parts_of(m: &Mesh) -> MeshParts {
    MeshParts {
        positions: m.positions().to_vec(),
        tets: m.tets().to_vec(),
        fields: m.fields().to_vec(),
        warnings: vec![],
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("topology");
    g.sample_size(10);
    let mut meshes = Vec::new();
    if let Ok(m) = tetcast_core::demo::demo_mesh() {
        meshes.push(("demo", m));
    }
    for name in ["bluntfin", "post"] {
        if let Some(m) = load_dataset(name) {
            meshes.push((name, m));
        }
    }
    for (name, m) in &meshes {
        let nv = m.vertex_count();
        g.bench_function(format!("faces/{name}"), |b| {
            b.iter(|| build_adjacency(nv, m.tets()).map(|a| a.boundary.len()))
        });
        g.bench_function(format!("mesh_new/{name}"), |b| {
            b.iter_batched(|| parts_of(m), Mesh::new, BatchSize::LargeInput)
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
