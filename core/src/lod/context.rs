//! The build of one level, and what every level shares.
//!
//! [`Context`] indexes the source once (its points in `f64`, the interior
//! vertices, the point-in-mesh grid, the kept boundary's hull flags) and
//! finds every level's cluster radius in one joint search; its `build`
//! runs the five steps of one level (see the module notes of [`super`]) and
//! `build_levels` runs the levels in parallel. Everything here is offline
//! and allocates freely; the parallel steps (ghost placement, the
//! post-checks, the spatial sort) are maps over ordered lists collected in
//! order, so the level is the same bit for bit whatever the thread count.

use super::delaunay::{self, Delaunay};
use super::inside::Inside;
#[cfg(feature = "simplify")]
use super::simplify;
use super::{cluster, surface, Level, LevelStats, LodError, LodOptions, Stage};
use crate::mesh::{Field, Mesh, MeshParts};
use crate::progress::Progress;
use crate::VertId;
use rayon::prelude::*;
use std::time::Instant;

/// The ghost vertices of a boundary, with counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ghosts {
    /// The ghost positions (already rounded to `f32`).
    pub points: Vec<[f64; 3]>,
    /// Boundary vertices not on the convex hull.
    pub concave: usize,
    /// Ghosts whose offset had to be halved to leave the mesh.
    pub moved: usize,
    /// Concave vertices without a ghost.
    pub dropped: usize,
}

/// What every level shares: the source, its point-in-mesh index, and (when
/// the boundary is kept) the hull flags of the boundary points.
pub(super) struct Context<'a> {
    mesh: &'a Mesh,
    opts: &'a LodOptions,
    pts: Vec<[f64; 3]>,
    interior: Vec<u32>,
    interior_pts: Vec<[f64; 3]>,
    inside: Inside,
    pub(super) kept_hull: Option<Vec<bool>>,
    diagonal: f64,
    volume: f64,
}

impl<'a> Context<'a> {
    pub(super) fn new(mesh: &'a Mesh, opts: &'a LodOptions) -> Result<Self, LodError> {
        // Before any work: without the feature no level could be built.
        if opts.simplify_boundary && !cfg!(feature = "simplify") {
            return Err(LodError::SimplifyOff);
        }
        let pts: Vec<[f64; 3]> = mesh
            .positions()
            .iter()
            .map(|p| p.as_dvec3().to_array())
            .collect();
        let bv = &mesh.boundary_vertex();
        let interior: Vec<u32> = (0..mesh.vertex_count() as u32)
            .filter(|&v| !bv[v as usize])
            .collect();
        let interior_pts = interior.iter().map(|&v| pts[v as usize]).collect();
        // The point-in-mesh index and the kept boundary's hull are
        // independent: built side by side.
        let (inside, kept_hull) = rayon::join(
            || Inside::new(mesh),
            || {
                (!opts.simplify_boundary)
                    .then(|| hull_flags(&pts, &surface::Surface::of_mesh(mesh).vertices))
                    .transpose()
            },
        );
        Ok(Context {
            mesh,
            opts,
            pts,
            interior,
            interior_pts,
            inside,
            kept_hull: kept_hull?,
            diagonal: mesh.diagonal() as f64,
            volume: mesh.volume(),
        })
    }

    /// The target region count of a level at `percent`.
    fn target(&self, percent: f64) -> usize {
        ((1.0 - percent / 100.0) * self.interior.len() as f64).round() as usize
    }

    /// The cluster radius of every level, found by one joint search
    /// ([`cluster::find_radii`]), reporting each round to `progress`.
    pub(super) fn radii(&self, progress: &dyn Progress) -> Vec<(f64, cluster::Search)> {
        let targets: Vec<usize> = self.opts.levels.iter().map(|&p| self.target(p)).collect();
        if self.interior.is_empty() {
            return targets
                .iter()
                .map(|_| (0.0, cluster::Search::default()))
                .collect();
        }
        cluster::find_radii(&self.interior_pts, &targets, self.diagonal, &mut |n, k| {
            progress.advance(
                0,
                &format!("{}: round {n}, radii counted: {k}", Stage::Radii),
            );
        })
    }

    /// Every level of the options: first their cluster radii (one joint
    /// search), then the levels in parallel, at most as many at once as the
    /// pool has threads (each with its own tetrahedralization, the build's
    /// largest transient), results in the options' order. `done` gets each
    /// level as it is finished (in any order) and returns what is kept of
    /// it.
    pub(super) fn build_levels<T: Send>(
        &self,
        progress: &dyn Progress,
        done: &(dyn Fn(usize, Level) -> Result<T, LodError> + Sync),
    ) -> Result<Vec<T>, LodError> {
        let levels = self.opts.levels.len();
        let radii = self.radii(progress);
        progress.advance(1, &format!("{levels} levels"));
        self.opts
            .levels
            .par_iter()
            .zip(&radii)
            .enumerate()
            .with_max_len(1)
            .map(|(i, (&pct, radius))| {
                // A stage starting finishes the one before (clustering,
                // the first, finishes nothing).
                let level = self.build(pct, radius, &mut |stage| {
                    let step = u64::from(stage != Stage::Cluster);
                    progress.advance(step, &format!("level {}/{levels}: {stage}", i + 1));
                })?;
                done(i, level)
            })
            .collect()
    }

    /// The ghosts of the concave vertices of `surf` (in parallel; the
    /// ghosts keep the vertices' order).
    pub(super) fn ghosts(&self, surf: &surface::Surface, on_hull: &[bool]) -> Ghosts {
        let normals = surf.vertex_normals(&self.pts);
        let offset = self.opts.ghost_offset * self.diagonal;
        let placed: Vec<Ghost> = surf
            .vertices
            .par_iter()
            .zip(on_hull)
            .zip(&normals)
            .map(|((&v, &hull), n)| match hull {
                true => Ghost::OnHull,
                false => self.ghost(self.pts[v as usize], *n, offset),
            })
            .collect();
        let mut out = Ghosts::default();
        for g in placed {
            match g {
                Ghost::OnHull => continue,
                Ghost::Placed { at, moved } => {
                    out.points.push(at);
                    out.moved += moved as usize;
                }
                Ghost::Dropped => out.dropped += 1,
            }
            out.concave += 1;
        }
        out
    }

    /// The ghost of a concave vertex at `p` with normal `n`.
    fn ghost(&self, p: [f64; 3], n: [f64; 3], offset: f64) -> Ghost {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if !(len > 0.0 && len.is_finite()) {
            return Ghost::Dropped;
        }
        let mut d = offset / len;
        for attempt in 0..7 {
            // Rounded to f32 like every other point, so the ghost is the
            // point the tetrahedralization and the inside test see.
            let at = std::array::from_fn(|a| (p[a] + d * n[a]) as f32 as f64);
            if !self.inside.contains(at) {
                return Ghost::Placed {
                    at,
                    moved: attempt > 0,
                };
            }
            d *= 0.5;
        }
        Ghost::Dropped
    }

    pub(super) fn build(
        &self,
        percent: f64,
        radius: &(f64, cluster::Search),
        stage: &mut dyn FnMut(Stage),
    ) -> Result<Level, LodError> {
        let start = Instant::now();
        let mesh = self.mesh;
        let mut st = LevelStats {
            percent,
            interior_source: self.interior.len(),
            ..LevelStats::default()
        };
        // 1. Interior clustering.
        stage(Stage::Cluster);
        let n_int = self.interior.len();
        let target = self.target(percent);
        let int_fields: Vec<Vec<f32>> = mesh
            .fields()
            .iter()
            .map(|f| {
                self.interior
                    .iter()
                    .map(|&v| f.values[v as usize])
                    .collect()
            })
            .collect();
        let field_refs: Vec<&[f32]> = int_fields.iter().map(|f| f.as_slice()).collect();
        let clusters = if n_int == 0 {
            cluster::cluster(&[], &field_refs, 0.0)
        } else {
            let (r, search) = radius;
            st.radius = *r;
            st.search_iterations = search.iterations;
            st.within_tolerance = search.within_tolerance;
            cluster::cluster(&self.interior_pts, &field_refs, *r)
        };
        st.interior_target = target.min(n_int);
        st.interior_reached = clusters.len();
        if n_int == 0 {
            st.within_tolerance = true;
        }
        // 2. Boundary.
        stage(Stage::Boundary);
        let surf = if self.opts.simplify_boundary {
            simplified_boundary(mesh, percent)?
        } else {
            surface::Surface::of_mesh(mesh)
        };
        st.boundary_vertices = surf.vertices.len();
        // 3. Hull, concave vertices, ghosts.
        stage(Stage::Ghosts);
        let on_hull = match &self.kept_hull {
            Some(h) => h.clone(),
            None => hull_flags(&self.pts, &surf.vertices)?,
        };
        let g = self.ghosts(&surf, &on_hull);
        st.concave = g.concave;
        st.ghosts_moved = g.moved;
        st.ghosts_dropped = g.dropped;
        let ghosts = g.points;
        st.ghosts = ghosts.len();
        // 4. Tetrahedralize: clusters, boundary vertices, ghosts.
        stage(Stage::Delaunay);
        let nc = clusters.len();
        let nb = surf.vertices.len();
        let mut all: Vec<[f64; 3]> = Vec::with_capacity(nc + nb + ghosts.len());
        all.extend(
            clusters
                .positions
                .iter()
                .map(|p| p.map(|x| x as f32 as f64)),
        );
        all.extend(surf.vertices.iter().map(|&v| self.pts[v as usize]));
        all.extend_from_slice(&ghosts);
        let real = nc + nb;
        // Only the cells are kept: the builder's adjacency, marks and free
        // list (most of its memory) go before the post-checks.
        let cells: Vec<[u32; 4]> = Delaunay::new(&all)?.tets().collect();
        // 5. Post-checks, then the level's own mesh.
        stage(Stage::Cleanup);
        let kept = self.kept_cells(cells, &all, real, &mut st, percent)?;
        let mut level = level_mesh(mesh, &all, &kept, &clusters, &surf.vertices, &mut st)?;
        if let Some(f) = mesh.active_field() {
            level.select_field(&f.name);
        }
        debug_assert_eq!(level.report().reoriented, 0);
        debug_assert_eq!(level.report().zero_volume, 0);
        st.vertices = level.vertex_count();
        st.tets = level.tet_count();
        st.faces = level.face_count();
        st.boundary_faces = level.boundary().len();
        st.volume = level.volume();
        st.coverage = if self.volume > 0.0 {
            st.volume / self.volume
        } else {
            0.0
        };
        st.build_seconds = start.elapsed().as_secs_f64();
        stage(Stage::Done);
        Ok(Level {
            stats: st,
            mesh: level,
        })
    }

    /// The cells `cells` (of a Delaunay tetrahedralization of `all`) of the
    /// `real` (non-ghost) points whose centroid lies inside the source mesh,
    /// counting what goes in `st`, sorted along a Morton curve of their
    /// centroids. The tests run in parallel; the cells keep their order.
    fn kept_cells(
        &self,
        cells: Vec<[u32; 4]>,
        all: &[[f64; 3]],
        real: usize,
        st: &mut LevelStats,
        percent: f64,
    ) -> Result<Vec<[u32; 4]>, LodError> {
        let verdicts: Vec<Verdict> = cells
            .par_iter()
            .map(|t| {
                if t.iter().any(|&v| v as usize >= real) {
                    return Verdict::Ghost;
                }
                let q = t.map(|v| all[v as usize]);
                let c = std::array::from_fn(|a| (q[0][a] + q[1][a] + q[2][a] + q[3][a]) * 0.25);
                if self.inside.contains(c) {
                    Verdict::Keep
                } else {
                    Verdict::Hole
                }
            })
            .collect();
        st.removed_ghost_tets = verdicts.iter().filter(|&&v| v == Verdict::Ghost).count();
        st.removed_hole_tets = verdicts.iter().filter(|&&v| v == Verdict::Hole).count();
        let mut kept: Vec<[u32; 4]> = cells
            .into_iter()
            .zip(&verdicts)
            .filter(|(_, &v)| v == Verdict::Keep)
            .map(|(t, _)| t)
            .collect();
        drop(verdicts);
        if kept.is_empty() {
            return Err(LodError::EmptyLevel { percent });
        }
        // Cells in the builder's slot order are scattered in memory; sort
        // them along a Morton curve of their centroids so that the walk's
        // neighbours are close (deterministic: ties by vertex ids).
        delaunay::sort_spatially(all, &mut kept);
        Ok(kept)
    }
}

/// Per vertex of `verts` (ids into `pts`), whether it is on the convex hull
/// of their points.
fn hull_flags(pts: &[[f64; 3]], verts: &[u32]) -> Result<Vec<bool>, LodError> {
    let bp: Vec<[f64; 3]> = verts.iter().map(|&v| pts[v as usize]).collect();
    Ok(Delaunay::new(&bp)?.on_hull())
}

/// What a boundary vertex gets.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Ghost {
    /// It is on the hull: no ghost.
    OnHull,
    /// A ghost at `at`, its offset halved (`moved`) to leave the mesh.
    Placed {
        /// Where the ghost is (rounded to `f32`).
        at: [f64; 3],
        /// Whether the offset was halved.
        moved: bool,
    },
    /// Concave, but no ghost: no normal, or no point outside the mesh.
    Dropped,
}

/// What the post-checks do with a Delaunay cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    /// Inside the source mesh: the level keeps it.
    Keep,
    /// It touches a ghost vertex.
    Ghost,
    /// Its centroid is outside the source mesh.
    Hole,
}

/// The mesh of a level: the points of `all` that the cells `kept` use,
/// compacted in point order (clusters first, then the boundary vertices
/// `boundary` of `mesh`), with the fields of the clusters and of `mesh`.
fn level_mesh(
    mesh: &Mesh,
    all: &[[f64; 3]],
    kept: &[[u32; 4]],
    clusters: &cluster::Clusters,
    boundary: &[u32],
    st: &mut LevelStats,
) -> Result<Mesh, LodError> {
    let (nc, real) = (clusters.len(), clusters.len() + boundary.len());
    // Compact the used vertices, in point order.
    let mut new_id = vec![u32::MAX; real];
    for t in kept {
        for &v in t {
            new_id[v as usize] = 0;
        }
    }
    let mut next = 0u32;
    let mut old_of = Vec::new();
    for (v, id) in new_id.iter_mut().enumerate() {
        if *id == 0 {
            *id = next;
            next += 1;
            old_of.push(v);
        }
    }
    st.unused_vertices = real - old_of.len();
    let positions = old_of
        .iter()
        .map(|&v| {
            let p = all[v];
            glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
        })
        .collect();
    let fields = mesh
        .fields()
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let values = old_of
                .iter()
                .map(|&v| {
                    if v < nc {
                        clusters.fields[fi][v]
                    } else {
                        f.values[boundary[v - nc] as usize]
                    }
                })
                .collect();
            Field::new(f.name.clone(), values)
        })
        .collect();
    let tets = kept
        .iter()
        .map(|t| t.map(|v| VertId(new_id[v as usize])))
        .collect();
    Ok(Mesh::new(MeshParts {
        positions,
        tets,
        fields,
        warnings: Vec::new(),
    })?)
}

/// `mesh`'s boundary simplified by `percent`.
#[cfg(feature = "simplify")]
fn simplified_boundary(mesh: &Mesh, percent: f64) -> Result<surface::Surface, LodError> {
    simplify::boundary(mesh, percent).map_err(LodError::Surface)
}

/// Without the `simplify` feature there is no simplifier ([`Context::new`]
/// refuses such options first).
#[cfg(not(feature = "simplify"))]
fn simplified_boundary(_: &Mesh, _: f64) -> Result<surface::Surface, LodError> {
    Err(LodError::SimplifyOff)
}
