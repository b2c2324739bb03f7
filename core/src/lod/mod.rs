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
//! - Progress is reported through [`crate::progress::Progress`] so that the
//!   core stays free of terminal code: one step for indexing and the
//!   radius search (a note per round), then one per stage of each level.
//! - **The radius search is one search for all levels**
//!   ([`cluster::find_radii`]): it was the build's largest cost (a full
//!   greedy pass over the interior per radius tried, about twenty radii per
//!   level), and every level's search starts at the same radius. The
//!   searches run side by side in rounds; each round counts the distinct
//!   radii not yet counted, in parallel, so a radius shared by levels is
//!   counted once, and a count stops looking at the first centre in range.
//!   Each level still gets exactly the radius its own search would find.
//! - **Parallel, deterministic.** The levels are independent given the
//!   shared index of the source ([`Context`]: the point-in-mesh grid and
//!   the kept boundary's hull, built side by side, and the radii), so they
//!   are built in parallel (rayon; at most one level per thread at a time),
//!   and within a level the ghost placement, the post-checks (one exact
//!   point-in-mesh test per cell) and the cells' spatial sort run in
//!   parallel. Each parallel step is a map over an ordered list collected
//!   in order, and every decision in it is exact, so the result is the same
//!   bit for bit whatever the thread count (tested with pools of one, two
//!   and three threads) and the same as the sequential build's. The
//!   clustering pass and the Bowyer–Watson insertion stay sequential within
//!   a level: the paper's greedy clustering is defined by the file order,
//!   and the insertion by its fixed order.
//! - **Bounded memory.** [`build_file`] (what `lod build` runs) encodes each
//!   level as soon as it is finished and drops its mesh and topology, so
//!   its peak is the source, its index, per thread one level in the making
//!   (its tetrahedralization, then its mesh), and the encoded levels (the
//!   file's bytes, about 16 bytes per cell and 32 per vertex). The
//!   tetrahedralization keeps only its cells once built: its adjacency,
//!   marks and free list are dropped before the post-checks.
//!   [`build_pyramid`] keeps every level's mesh, for callers that render
//!   them all.
//! - The pyramid is cached by [`cache`], keyed by [`content_key`].

pub mod cache;
pub mod cluster;
pub mod delaunay;
pub mod inside;
#[cfg(feature = "simplify")]
pub mod simplify;
pub mod surface;

use crate::mesh::{Field, Mesh, MeshError, MeshParts};
use crate::progress::Progress;
use crate::VertId;
use delaunay::{Delaunay, DelaunayError};
use inside::Inside;
use rayon::prelude::*;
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

/// A stage of the build, named in progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Indexing the original mesh.
    Prepare,
    /// Searching the cluster radius of every level.
    Radii,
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
            Stage::Radii => "cluster radii",
            Stage::Cluster => "clustering",
            Stage::Boundary => "boundary",
            Stage::Ghosts => "hull and ghosts",
            Stage::Delaunay => "delaunay",
            Stage::Cleanup => "post-checks",
            Stage::Done => "done",
        })
    }
}

/// Progress steps per level: one per finished [`Stage`] from clustering to
/// the post-checks.
pub const STEPS_PER_LEVEL: u64 = 5;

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

/// What a pyramid is without its meshes: what `lod build` reports, and
/// what a pyramid built straight into its file leaves in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The content key of the source and options ([`content_key`]).
    pub key: u64,
    /// The options it was built with.
    pub options: LodOptions,
    /// The active field's name.
    pub field: String,
    /// Level 0's figures.
    pub base: LevelStats,
    /// The figures of levels 1.. .
    pub levels: Vec<LevelStats>,
}

impl Summary {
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
            self.levels.get(n - 1)
        }
    }
}

impl Pyramid {
    /// The pyramid without its meshes.
    pub fn summary(&self) -> Summary {
        Summary {
            key: self.key,
            options: self.options.clone(),
            field: self.field.clone(),
            base: self.base.clone(),
            levels: self.levels.iter().map(|l| l.stats.clone()).collect(),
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
    progress: &dyn Progress,
) -> Result<(Pyramid, Origin), CacheFileError> {
    check_options(opts)?;
    let origin = match cached(mesh, opts, path) {
        Ok(p) => return Ok((p, Origin::Cached)),
        Err(o) => o,
    };
    let p = build_pyramid(mesh, opts, progress)?;
    write_cache(path, &cache::encode(&p))?;
    Ok((p, origin))
}

/// [`load_or_build`] for a caller that needs only the figures (`lod
/// build`): the pyramid is built straight into its file ([`build_file`]),
/// and a valid cached file is decoded only to check it.
pub fn load_or_build_summary(
    mesh: &Mesh,
    opts: &LodOptions,
    path: &std::path::Path,
    progress: &dyn Progress,
) -> Result<(Summary, Origin), CacheFileError> {
    check_options(opts)?;
    let origin = match cached(mesh, opts, path) {
        Ok(p) => return Ok((p.summary(), Origin::Cached)),
        Err(o) => o,
    };
    let (summary, bytes) = build_file(mesh, opts, progress)?;
    write_cache(path, &bytes)?;
    Ok((summary, origin))
}

/// The pyramid in the cache file `path` when it is valid and was built from
/// `mesh` under `opts`; otherwise why it must be built.
fn cached(mesh: &Mesh, opts: &LodOptions, path: &std::path::Path) -> Result<Pyramid, Origin> {
    let key = content_key(mesh, opts);
    Err(match std::fs::read(path) {
        Err(_) => Origin::BuiltMissing,
        Ok(bytes) => match cache::peek_key(&bytes) {
            Ok(k) if k != key => Origin::BuiltStale,
            _ => match cache::decode(&bytes) {
                Ok(p) if p.key == key => return Ok(p),
                Ok(_) => Origin::BuiltStale,
                Err(e) => Origin::BuiltRejected(e.to_string()),
            },
        },
    })
}

/// Write a pyramid's file atomically.
fn write_cache(path: &std::path::Path, bytes: &[u8]) -> Result<(), CacheFileError> {
    crate::io::write_atomic(path, bytes).map_err(|error| CacheFileError::Write {
        path: path.to_path_buf(),
        error,
    })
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
    fn radii(&self, progress: &dyn Progress) -> Vec<(f64, cluster::Search)> {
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
    fn build_levels<T: Send>(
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
    fn ghosts(&self, surf: &surface::Surface, on_hull: &[bool]) -> Ghosts {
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

    fn build(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{demo_mesh_sized, DemoSize};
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
