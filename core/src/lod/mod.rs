//! Levels of detail: the Farias et al. mesh simplification (section 3 of
//! "Time-Critical Rendering of Irregular Grids"), built offline into a
//! pyramid of meshes that the same exact renderer draws.
//!
//! ## One level
//! 1. **Interior simplification** ([`cluster`]): the interior vertices, in
//!    file order, are clustered into regions of radius `R` around fixed
//!    centres; each region becomes one vertex with the averaged position and
//!    the average of every field. `R` comes from a convergent form of the
//!    paper's radius search, to reach `S = (1 - X/100) x interior` regions
//!    within 1% (or the closest count the greedy scheme can give; reported).
//! 2. **Boundary** ([`surface`]): kept exactly ("interior only", the default)
//!    or simplified with quadric error metrics that carry the fields as
//!    attributes ("simplify both", the paper's Figure 8 option; the
//!    `simplify` module, built with the `simplify` feature; without it,
//!    asking for it is [`LodError::SimplifyOff`]).
//! 3. **Concave vertices and ghosts**: a boundary vertex that is not on the
//!    convex hull of the boundary points gets a ghost vertex outside, along
//!    its area-weighted outward normal, `ghost_offset x diagonal` away. The
//!    hull is the boundary of the [`delaunay`] tetrahedralization of the
//!    boundary points; a point is on the hull when it is a vertex of a hull
//!    triangle, which includes points inside coplanar hull facets and on hull
//!    edges (they are vertices of the hull triangulation). A ghost that would
//!    land inside the original mesh (a thin concave region) is moved in by
//!    halving its offset, up to six times, and dropped if it is still
//!    inside: a ghost inside the mesh would delete cells that belong there.
//! 4. **Re-tetrahedralization** of cluster vertices, boundary vertices and
//!    ghosts ([`delaunay`]); every cell touching a ghost is deleted.
//! 5. **Post-checks**: cells whose centroid is outside the original mesh
//!    ("holes", exact point-in-mesh by [`inside`]) are deleted, unused
//!    vertices dropped, and [`Mesh::new`] rebuilds and validates the
//!    topology. Removing cells never makes a face shared by more than two
//!    cells, so the level is face-manifold; it may have non-manifold edges
//!    or vertices, which the renderer tolerates.
//!
//! ## Why it looks like this
//! - Everything here runs offline and allocates freely; the result is a
//!   plain [`Mesh`], so rendering a level is the same no-allocation frame as
//!   rendering the original.
//! - Cluster positions are rounded to `f32` *before* the tetrahedralization,
//!   so the exact predicates see the coordinates the mesh stores and no cell
//!   can flip or flatten in the conversion.
//! - Progress is reported through a `&mut dyn FnMut(Progress)` so that the
//!   core stays free of terminal code.
//! - The pyramid is cached by [`cache`], keyed by [`content_key`].

pub mod cache;
pub mod cluster;
pub mod delaunay;
pub mod inside;
#[cfg(feature = "simplify")]
pub mod simplify;
pub mod surface;

use crate::mesh::{Field, Mesh, MeshError, MeshParts};
use crate::VertId;
use delaunay::{Delaunay, DelaunayError};
use inside::Inside;
use std::fmt;
use std::time::Instant;

/// Options of a pyramid build.
#[derive(Clone, Debug, PartialEq)]
pub struct LodOptions {
    /// Simplification percentages of the levels after level 0 (the
    /// original), each in `(0, 100)`: `X` means `X%` fewer interior vertices.
    pub levels: Vec<f64>,
    /// Also simplify the boundary surface (the paper's "interior and
    /// boundary"); otherwise the boundary is kept exactly.
    pub simplify_boundary: bool,
    /// Ghost offset as a fraction of the bounding-box diagonal.
    pub ghost_offset: f64,
}

impl Default for LodOptions {
    fn default() -> Self {
        LodOptions {
            levels: vec![25.0, 50.0, 75.0, 90.0],
            simplify_boundary: false,
            ghost_offset: 0.03,
        }
    }
}

/// Errors from building a level.
#[derive(Debug, thiserror::Error)]
pub enum LodError {
    /// An option is out of range.
    #[error("bad level-of-detail option: {0}")]
    Options(String),
    /// The mesh has no field to carry.
    #[error("the mesh has no field")]
    NoField,
    /// The tetrahedralization failed (too few or coplanar points).
    #[error("tetrahedralization")]
    Delaunay(#[from] DelaunayError),
    /// The level is not a valid mesh.
    #[error("the simplified mesh is invalid: {0}")]
    Mesh(#[from] MeshError),
    /// Every cell of the level was removed.
    #[error("level {percent}%: every cell was removed by the post-checks")]
    EmptyLevel {
        /// The level's percentage.
        percent: f64,
    },
    /// Boundary simplification failed.
    #[error("boundary simplification: {0}")]
    Surface(String),
    /// Boundary simplification was asked for, and this build has none.
    #[error("boundary simplification needs the `simplify` feature, which this build leaves out")]
    SimplifyOff,
}

/// A stage of the build, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Indexing the original mesh.
    Prepare,
    /// Clustering the interior vertices.
    Cluster,
    /// Simplifying the boundary.
    Boundary,
    /// Convex hull and ghost vertices.
    Ghosts,
    /// Tetrahedralizing.
    Delaunay,
    /// Removing ghost and hole cells, rebuilding the topology.
    Cleanup,
    /// The level is finished.
    Done,
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stage::Prepare => "indexing",
            Stage::Cluster => "clustering",
            Stage::Boundary => "boundary",
            Stage::Ghosts => "hull and ghosts",
            Stage::Delaunay => "delaunay",
            Stage::Cleanup => "post-checks",
            Stage::Done => "done",
        })
    }
}

/// A progress report: level `level` (1-based) of `levels` is at `stage`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The level being built (1-based; 0 while preparing).
    pub level: usize,
    /// Levels to build (not counting level 0).
    pub levels: usize,
    /// What it is doing.
    pub stage: Stage,
}

/// What building one level did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelStats {
    /// Simplification percentage (0 for the original).
    pub percent: f64,
    /// Vertices of the level.
    pub vertices: usize,
    /// Tetrahedra of the level.
    pub tets: usize,
    /// Unique faces of the level.
    pub faces: usize,
    /// Boundary faces of the level.
    pub boundary_faces: usize,
    /// Interior vertices of the original.
    pub interior_source: usize,
    /// Target region count `S`.
    pub interior_target: usize,
    /// Regions reached.
    pub interior_reached: usize,
    /// Whether the count is within 1% of `S`.
    pub within_tolerance: bool,
    /// Cluster radius.
    pub radius: f64,
    /// Radii the search tried.
    pub search_iterations: usize,
    /// Boundary vertices fed to the tetrahedralization.
    pub boundary_vertices: usize,
    /// Boundary vertices not on the convex hull.
    pub concave: usize,
    /// Ghost vertices inserted.
    pub ghosts: usize,
    /// Ghosts moved closer (halved offset) because they fell inside the mesh.
    pub ghosts_moved: usize,
    /// Concave vertices without a ghost (zero normal, or no outside point).
    pub ghosts_dropped: usize,
    /// Cells deleted for touching a ghost.
    pub removed_ghost_tets: usize,
    /// Cells deleted because their centroid is outside the original mesh.
    pub removed_hole_tets: usize,
    /// Vertices left in no cell and dropped (duplicates included).
    pub unused_vertices: usize,
    /// Volume of the level.
    pub volume: f64,
    /// Volume of the level over the original's.
    pub coverage: f64,
    /// Wall-clock build time in seconds.
    pub build_seconds: f64,
}

/// One built level.
#[derive(Clone, Debug)]
pub struct Level {
    /// What building it did.
    pub stats: LevelStats,
    /// The mesh, with every field of the original and the same active field.
    pub mesh: Mesh,
}

/// A pyramid of levels over one source mesh. Level 0 is the source itself
/// and is not stored; levels `1..` are [`Pyramid::levels`].
#[derive(Clone, Debug)]
pub struct Pyramid {
    /// The content key of the source and options ([`content_key`]).
    pub key: u64,
    /// The options it was built with.
    pub options: LodOptions,
    /// The active field's name.
    pub field: String,
    /// Level 0's figures.
    pub base: LevelStats,
    /// Levels 1.. .
    pub levels: Vec<Level>,
}

impl Pyramid {
    /// Number of levels including level 0.
    pub fn len(&self) -> usize {
        self.levels.len() + 1
    }

    /// Always false: level 0 exists.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The stats of level `n` (0 = original).
    pub fn stats(&self, n: usize) -> Option<&LevelStats> {
        if n == 0 {
            Some(&self.base)
        } else {
            self.levels.get(n - 1).map(|l| &l.stats)
        }
    }
}

/// A 64-bit FNV-1a hash, fed in words.
#[derive(Clone, Copy, Debug)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Feed bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Feed a `u32` (little-endian bytes).
    pub fn u32(&mut self, x: u32) {
        self.bytes(&x.to_le_bytes());
    }

    /// Feed a `u64`.
    pub fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// The cache key of `mesh` (positions, cells, every field, the active
/// field) with `opts` and the cache format version.
pub fn content_key(mesh: &Mesh, opts: &LodOptions) -> u64 {
    let mut h = Fnv::default();
    h.u32(cache::VERSION);
    h.u64(mesh.vertex_count() as u64);
    for p in mesh.positions() {
        for c in p.to_array() {
            h.u32(c.to_bits());
        }
    }
    h.u64(mesh.tet_count() as u64);
    for t in mesh.tets() {
        for v in t {
            h.u32(v.0);
        }
    }
    for f in mesh.fields() {
        h.u64(f.name.len() as u64);
        h.bytes(f.name.as_bytes());
        for v in &f.values {
            h.u32(v.to_bits());
        }
    }
    let active = mesh.active_field().map_or("", |f| f.name.as_str());
    h.u64(active.len() as u64);
    h.bytes(active.as_bytes());
    h.u64(opts.levels.len() as u64);
    for l in &opts.levels {
        h.u64(l.to_bits());
    }
    h.u32(opts.simplify_boundary as u32);
    h.u64(opts.ghost_offset.to_bits());
    h.finish()
}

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
    let topo = mesh.topology();
    let interior = topo.boundary_vertex.iter().filter(|&&b| !b).count();
    LevelStats {
        percent: 0.0,
        vertices: mesh.vertex_count(),
        tets: mesh.tet_count(),
        faces: topo.face_count(),
        boundary_faces: topo.boundary_faces.len(),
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

/// Build every level of `opts` over `mesh` (its active field stays active).
pub fn build_pyramid(
    mesh: &Mesh,
    opts: &LodOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<Pyramid, LodError> {
    check_options(opts)?;
    let field = mesh.active_field().ok_or(LodError::NoField)?.name.clone();
    let levels = opts.levels.len();
    progress(Progress {
        level: 0,
        levels,
        stage: Stage::Prepare,
    });
    let ctx = Context::new(mesh, opts)?;
    let mut out = Vec::with_capacity(levels);
    for (i, &pct) in opts.levels.iter().enumerate() {
        let level = ctx.build(pct, &mut |stage| {
            progress(Progress {
                level: i + 1,
                levels,
                stage,
            })
        })?;
        out.push(level);
    }
    Ok(Pyramid {
        key: content_key(mesh, opts),
        options: opts.clone(),
        field,
        base: base_stats(mesh),
        levels: out,
    })
}

/// Where a pyramid came from in [`load_or_build`].
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Read from a valid cache file with the right key.
    Cached,
    /// Built: there was no file.
    BuiltMissing,
    /// Built: the file was for another source or options.
    BuiltStale,
    /// Built: the file was corrupt, truncated or of another version (the
    /// reason is given); it was not trusted.
    BuiltRejected(String),
}

/// Errors from [`load_or_build`].
#[derive(Debug, thiserror::Error)]
pub enum CacheFileError {
    /// Building failed.
    #[error(transparent)]
    Build(#[from] LodError),
    /// Writing the cache failed.
    #[error("writing {}: {error}", path.display())]
    Write {
        /// The cache file.
        path: std::path::PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
}

/// Load the pyramid of `mesh` under `opts` from the cache file `path`, or
/// build it and write the file atomically when the file is missing, stale
/// (another key), or rejected (bad magic, version, checksum, contents).
pub fn load_or_build(
    mesh: &Mesh,
    opts: &LodOptions,
    path: &std::path::Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Pyramid, Origin), CacheFileError> {
    check_options(opts)?;
    let key = content_key(mesh, opts);
    let origin = match std::fs::read(path) {
        Err(_) => Origin::BuiltMissing,
        Ok(bytes) => match cache::peek_key(&bytes) {
            Ok(k) if k != key => Origin::BuiltStale,
            _ => match cache::decode(&bytes) {
                Ok(p) if p.key == key => return Ok((p, Origin::Cached)),
                Ok(_) => Origin::BuiltStale,
                Err(e) => Origin::BuiltRejected(e.to_string()),
            },
        },
    };
    let p = build_pyramid(mesh, opts, progress)?;
    crate::io::write_atomic(path, &cache::encode(&p)).map_err(|error| CacheFileError::Write {
        path: path.to_path_buf(),
        error,
    })?;
    Ok((p, origin))
}

/// Build one level at `percent` simplification.
pub fn build_level(mesh: &Mesh, percent: f64, opts: &LodOptions) -> Result<Level, LodError> {
    let one = LodOptions {
        levels: vec![percent],
        ..opts.clone()
    };
    check_options(&one)?;
    mesh.active_field().ok_or(LodError::NoField)?;
    Context::new(mesh, &one)?.build(percent, &mut |_| {})
}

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

/// What every level shares: the source, its point-in-mesh index, and (when
/// the boundary is kept) the hull flags of the boundary points.
struct Context<'a> {
    mesh: &'a Mesh,
    opts: &'a LodOptions,
    pts: Vec<[f64; 3]>,
    interior: Vec<u32>,
    interior_pts: Vec<[f64; 3]>,
    inside: Inside,
    kept_hull: Option<Vec<bool>>,
    diagonal: f64,
    volume: f64,
}

impl<'a> Context<'a> {
    fn new(mesh: &'a Mesh, opts: &'a LodOptions) -> Result<Self, LodError> {
        // Before any work: without the feature no level could be built.
        if opts.simplify_boundary && !cfg!(feature = "simplify") {
            return Err(LodError::SimplifyOff);
        }
        let pts: Vec<[f64; 3]> = mesh
            .positions()
            .iter()
            .map(|p| p.as_dvec3().to_array())
            .collect();
        let bv = &mesh.topology().boundary_vertex;
        let interior: Vec<u32> = (0..mesh.vertex_count() as u32)
            .filter(|&v| !bv[v as usize])
            .collect();
        let interior_pts = interior.iter().map(|&v| pts[v as usize]).collect();
        let mut ctx = Context {
            mesh,
            opts,
            pts,
            interior,
            interior_pts,
            inside: Inside::new(mesh),
            kept_hull: None,
            diagonal: mesh.diagonal() as f64,
            volume: mesh.volume(),
        };
        if !opts.simplify_boundary {
            let surf = surface::Surface::of_mesh(mesh);
            ctx.kept_hull = Some(ctx.hull_flags(&surf.vertices)?);
        }
        Ok(ctx)
    }

    fn hull_flags(&self, verts: &[u32]) -> Result<Vec<bool>, LodError> {
        let bp: Vec<[f64; 3]> = verts.iter().map(|&v| self.pts[v as usize]).collect();
        Ok(Delaunay::new(&bp)?.on_hull())
    }

    fn ghosts(&self, surf: &surface::Surface, on_hull: &[bool]) -> Ghosts {
        let normals = surf.vertex_normals(&self.pts);
        let offset = self.opts.ghost_offset * self.diagonal;
        let mut out = Ghosts::default();
        for (i, &v) in surf.vertices.iter().enumerate() {
            if on_hull[i] {
                continue;
            }
            out.concave += 1;
            let n = normals[i];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if !(len > 0.0 && len.is_finite()) {
                out.dropped += 1;
                continue;
            }
            let p = self.pts[v as usize];
            let mut d = offset / len;
            let mut placed = None;
            for attempt in 0..7 {
                // Rounded to f32 like every other point, so the ghost is the
                // point the tetrahedralization and the inside test see.
                let g = std::array::from_fn(|a| (p[a] + d * n[a]) as f32 as f64);
                if !self.inside.contains(g) {
                    placed = Some((g, attempt > 0));
                    break;
                }
                d *= 0.5;
            }
            match placed {
                Some((g, moved)) => {
                    out.points.push(g);
                    out.moved += moved as usize;
                }
                None => out.dropped += 1,
            }
        }
        out
    }

    fn build(&self, percent: f64, stage: &mut dyn FnMut(Stage)) -> Result<Level, LodError> {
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
        let target = ((1.0 - percent / 100.0) * n_int as f64).round() as usize;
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
            let (r, search) = cluster::find_radius(&self.interior_pts, target, self.diagonal);
            st.radius = r;
            st.search_iterations = search.iterations;
            st.within_tolerance = search.within_tolerance;
            cluster::cluster(&self.interior_pts, &field_refs, r)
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
            None => self.hull_flags(&surf.vertices)?,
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
        let del = Delaunay::new(&all)?;
        // 5. Post-checks, then the level's own mesh.
        stage(Stage::Cleanup);
        let kept = self.kept_cells(&del, &all, real, &mut st, percent)?;
        let mut level = level_mesh(mesh, &all, &kept, &clusters, &surf.vertices, &mut st)?;
        if let Some(f) = mesh.active_field() {
            level.select_field(&f.name);
        }
        debug_assert_eq!(level.report().reoriented, 0);
        debug_assert_eq!(level.report().zero_volume, 0);
        let topo = level.topology();
        st.vertices = level.vertex_count();
        st.tets = level.tet_count();
        st.faces = topo.face_count();
        st.boundary_faces = topo.boundary_faces.len();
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

    /// The Delaunay cells `del` of the `real` (non-ghost) points of `all`
    /// whose centroid lies inside the source mesh, counting what goes in
    /// `st`, sorted along a Morton curve of their centroids.
    fn kept_cells(
        &self,
        del: &Delaunay,
        all: &[[f64; 3]],
        real: usize,
        st: &mut LevelStats,
        percent: f64,
    ) -> Result<Vec<[u32; 4]>, LodError> {
        let mut kept: Vec<[u32; 4]> = Vec::new();
        for t in del.tets() {
            if t.iter().any(|&v| v as usize >= real) {
                st.removed_ghost_tets += 1;
                continue;
            }
            let q = t.map(|v| all[v as usize]);
            let c = std::array::from_fn(|a| (q[0][a] + q[1][a] + q[2][a] + q[3][a]) * 0.25);
            if !self.inside.contains(c) {
                st.removed_hole_tets += 1;
                continue;
            }
            kept.push(t);
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{demo_mesh_sized, DemoSize};

    #[cfg(not(feature = "simplify"))]
    #[test]
    fn boundary_simplification_without_the_feature_is_a_typed_error() {
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        let opts = LodOptions {
            levels: vec![50.0],
            simplify_boundary: true,
            ..LodOptions::default()
        };
        let e = build_pyramid(&m, &opts, &mut |_| {}).unwrap_err();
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

    #[test]
    fn small_demo_pyramid() {
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        let opts = LodOptions {
            levels: vec![50.0, 90.0],
            ..LodOptions::default()
        };
        let mut stages = 0;
        let p = build_pyramid(&m, &opts, &mut |_| stages += 1).unwrap();
        assert!(stages > 10);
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
