//! The build's orchestration: checking the options, level 0's figures, the
//! progress report, and the levels of a [`Context`] kept whole
//! ([`build_pyramid`]), encoded as each is finished ([`build_file`], so a
//! build's peak holds no finished level's mesh) or built alone
//! ([`build_level`]). The per-level work is the context's.

use super::context::{Context, Ghosts};
use super::{
    cache, content_key, surface, Level, LevelStats, LodError, LodOptions, Pyramid, Stage, Summary,
    STEPS_PER_LEVEL,
};
use crate::mesh::Mesh;
use crate::progress::Progress;

/// Check `opts`.
pub fn check_options(opts: &LodOptions) -> Result<(), LodError> {
    for &l in &opts.levels {
        if !(l > 0.0 && l < 100.0) {
            return Err(LodError::Options(format!("level {l}% is not in (0, 100)")));
        }
    }
    if !(opts.ghost_offset > 0.0 && opts.ghost_offset.is_finite()) {
        return Err(LodError::Options(format!(
            "ghost offset {} must be positive",
            opts.ghost_offset
        )));
    }
    Ok(())
}

/// Level 0's figures.
pub fn base_stats(mesh: &Mesh) -> LevelStats {
    let interior = mesh.vertex_count() - mesh.boundary_vertex_count();
    LevelStats {
        percent: 0.0,
        vertices: mesh.vertex_count(),
        tets: mesh.tet_count(),
        faces: mesh.face_count(),
        boundary_faces: mesh.boundary().len(),
        interior_source: interior,
        interior_target: interior,
        interior_reached: interior,
        within_tolerance: true,
        boundary_vertices: mesh.vertex_count() - interior,
        volume: mesh.volume(),
        coverage: 1.0,
        ..LevelStats::default()
    }
}

/// Progress steps of a build of `levels` levels: one for indexing and the
/// radius search (whose rounds are notes), then [`STEPS_PER_LEVEL`] per
/// level.
pub fn build_steps(levels: usize) -> u64 {
    1 + STEPS_PER_LEVEL * levels as u64
}

/// Build every level of `opts` over `mesh` (its active field stays active),
/// the levels in parallel (see the module notes), reporting to `progress`
/// [`build_steps`] steps.
pub fn build_pyramid(
    mesh: &Mesh,
    opts: &LodOptions,
    progress: &dyn Progress,
) -> Result<Pyramid, LodError> {
    let (field, levels) = build_with(mesh, opts, progress, &|_, level| Ok(level))?;
    Ok(Pyramid {
        key: content_key(mesh, opts),
        options: opts.clone(),
        field,
        base: base_stats(mesh),
        levels,
    })
}

/// Build the pyramid of `mesh` under `opts` straight into the bytes of its
/// cache file ([`cache`]): each level is encoded as soon as it is built and
/// its mesh dropped, so the build holds the source, its index, one level in
/// the making per thread and the encoded levels, never a finished level's
/// mesh and topology. The bytes are those [`cache::encode`] gives for the
/// [`build_pyramid`] of the same input (bar the build times).
pub fn build_file(
    mesh: &Mesh,
    opts: &LodOptions,
    progress: &dyn Progress,
) -> Result<(Summary, Vec<u8>), LodError> {
    let (field, levels) = build_with(mesh, opts, progress, &|_, level| {
        let bytes = cache::encode_level(&level.stats, &level.mesh);
        Ok((level.stats, bytes))
    })?;
    let (stats, bodies): (Vec<LevelStats>, Vec<Vec<u8>>) = levels.into_iter().unzip();
    let summary = Summary {
        key: content_key(mesh, opts),
        options: opts.clone(),
        field,
        base: base_stats(mesh),
        levels: stats,
    };
    let mut w = cache::encode_head(&summary);
    w.reserve_exact(bodies.iter().map(Vec::len).sum::<usize>() + 8);
    for b in bodies {
        w.extend_from_slice(&b);
    }
    cache::seal(&mut w);
    Ok((summary, w))
}

/// The levels of `opts` over `mesh`, each as `done` keeps it, with the
/// active field's name; the progress report is started and finished here.
fn build_with<T: Send>(
    mesh: &Mesh,
    opts: &LodOptions,
    progress: &dyn Progress,
    done: &(dyn Fn(usize, Level) -> Result<T, LodError> + Sync),
) -> Result<(String, Vec<T>), LodError> {
    check_options(opts)?;
    let field = mesh.active_field().ok_or(LodError::NoField)?.name.clone();
    progress.start("levels of detail", build_steps(opts.levels.len()));
    progress.advance(0, &Stage::Prepare.to_string());
    let built = Context::new(mesh, opts).and_then(|ctx| {
        progress.advance(0, &Stage::Radii.to_string());
        ctx.build_levels(progress, done)
    });
    progress.finish();
    Ok((field, built?))
}

/// Build one level at `percent` simplification.
pub fn build_level(mesh: &Mesh, percent: f64, opts: &LodOptions) -> Result<Level, LodError> {
    let one = LodOptions {
        levels: vec![percent],
        ..opts.clone()
    };
    check_options(&one)?;
    mesh.active_field().ok_or(LodError::NoField)?;
    let ctx = Context::new(mesh, &one)?;
    let radius = ctx
        .radii(&crate::progress::Silent)
        .pop()
        .unwrap_or_default();
    ctx.build(percent, &radius, &mut |_| {})
}

/// The ghost vertices of `mesh`'s unsimplified boundary under `opts`
/// (for inspection and tests; [`build_pyramid`] computes them per level).
pub fn ghost_vertices(mesh: &Mesh, opts: &LodOptions) -> Result<Ghosts, LodError> {
    let kept = LodOptions {
        simplify_boundary: false,
        ..opts.clone()
    };
    check_options(&kept)?;
    let ctx = Context::new(mesh, &kept)?;
    let surf = surface::Surface::of_mesh(mesh);
    let hull = ctx.kept_hull.clone().unwrap_or_default();
    Ok(ctx.ghosts(&surf, &hull))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{demo_mesh_sized, DemoSize};
    use crate::mesh::Field;
    use crate::progress::Silent;
    use std::sync::Mutex;

    /// Counts what a build reports.
    #[derive(Default)]
    struct Count(Mutex<Counts>);

    #[derive(Default)]
    struct Counts {
        total: u64,
        done: u64,
        started: u32,
        finished: u32,
    }

    impl Progress for Count {
        fn start(&self, _: &str, total: u64) {
            let mut c = self.0.lock().unwrap();
            c.total = total;
            c.started += 1;
        }
        fn advance(&self, steps: u64, _: &str) {
            self.0.lock().unwrap().done += steps;
        }
        fn finish(&self) {
            self.0.lock().unwrap().finished += 1;
        }
    }

    #[cfg(not(feature = "simplify"))]
    #[test]
    fn boundary_simplification_without_the_feature_is_a_typed_error() {
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        let opts = LodOptions {
            levels: vec![50.0],
            simplify_boundary: true,
            ..LodOptions::default()
        };
        let e = build_pyramid(&m, &opts, &Silent).unwrap_err();
        assert!(matches!(e, LodError::SimplifyOff), "{e}");
        assert!(e.to_string().contains("`simplify` feature"), "{e}");
        let e = build_level(&m, 50.0, &opts).unwrap_err();
        assert!(matches!(e, LodError::SimplifyOff), "{e}");
        // Keeping the boundary needs no simplifier.
        let kept = LodOptions {
            simplify_boundary: false,
            ..opts
        };
        assert!(build_level(&m, 50.0, &kept).is_ok());
    }

    /// The pyramid of `m` built in a pool of `threads` threads.
    fn pyramid_in(threads: usize, m: &Mesh, opts: &LodOptions) -> Pyramid {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| build_pyramid(m, opts, &Silent))
            .unwrap()
    }

    #[test]
    fn the_pyramid_is_the_same_whatever_the_thread_count() {
        let m = crate::synthetic::WarpedGrid::new([12, 10, 9])
            .unwrap()
            .mesh()
            .unwrap();
        let opts = LodOptions {
            levels: vec![30.0, 60.0, 85.0],
            ..LodOptions::default()
        };
        let one = pyramid_in(1, &m, &opts);
        for threads in [2, 3] {
            let p = pyramid_in(threads, &m, &opts);
            assert_eq!(p.len(), one.len());
            for (a, b) in one.levels.iter().zip(&p.levels) {
                assert_eq!(a.mesh.positions(), b.mesh.positions(), "{threads} threads");
                assert_eq!(a.mesh.tets(), b.mesh.tets(), "{threads} threads");
                for (fa, fb) in a.mesh.fields().iter().zip(b.mesh.fields()) {
                    let bits = |f: &Field| f.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(fa), bits(fb), "{threads} threads, {}", fa.name);
                }
                let timeless = |s: &LevelStats| LevelStats {
                    build_seconds: 0.0,
                    ..s.clone()
                };
                assert_eq!(timeless(&a.stats), timeless(&b.stats));
            }
        }
        // Built straight into its file, in any pool, it is the same pyramid.
        for threads in [1, 2] {
            let (summary, bytes) = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| build_file(&m, &opts, &Silent))
                .unwrap();
            let p = cache::decode(&bytes).unwrap();
            assert_eq!(p.summary(), summary);
            assert_eq!(p.key, one.key);
            assert_eq!(p.len(), one.len());
            for (a, b) in one.levels.iter().zip(&p.levels) {
                assert_eq!(a.mesh.positions(), b.mesh.positions(), "{threads} threads");
                assert_eq!(a.mesh.tets(), b.mesh.tets(), "{threads} threads");
                assert_eq!(a.mesh.fields(), b.mesh.fields(), "{threads} threads");
                assert_eq!(a.stats.tets, b.stats.tets);
                assert_eq!(a.stats.faces, b.stats.faces);
                assert_eq!(a.stats.radius.to_bits(), b.stats.radius.to_bits());
            }
        }
        // Each level is the one built alone.
        let alone = build_level(&m, 60.0, &opts).unwrap();
        assert_eq!(alone.mesh.tets(), one.levels[1].mesh.tets());
        for l in &one.levels {
            assert!(l.stats.tets > 0 && l.stats.coverage > 0.9, "{:?}", l.stats);
        }
    }

    #[test]
    fn small_demo_pyramid() {
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        let opts = LodOptions {
            levels: vec![50.0, 90.0],
            ..LodOptions::default()
        };
        let count = Count::default();
        let p = build_pyramid(&m, &opts, &count).unwrap();
        // Every step of the report is done by the end, and it was started
        // and finished once.
        let c = count.0.lock().unwrap();
        assert_eq!(c.total, build_steps(2));
        assert_eq!(c.done, c.total);
        assert_eq!((c.started, c.finished), (1, 1));
        assert_eq!(p.len(), 3);
        for l in &p.levels {
            let s = &l.stats;
            eprintln!("{s:?}");
            assert!(s.within_tolerance, "{s:?}");
            assert!(s.coverage > 0.9 && s.coverage <= 1.0 + 1e-9, "{s:?}");
            assert_eq!(l.mesh.report().zero_volume, 0);
            assert_eq!(l.mesh.field_names(), m.field_names());
            assert_eq!(
                l.mesh.active_field().map(|f| &f.name),
                m.active_field().map(|f| &f.name)
            );
        }
        // The cache round-trips bit for bit.
        let bytes = cache::encode(&p);
        let q = cache::decode(&bytes).unwrap();
        assert_eq!(cache::encode(&q), bytes);
        assert_eq!(cache::peek_key(&bytes), Ok(content_key(&m, &opts)));
    }
}
