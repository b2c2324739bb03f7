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
//!
//! ## Files
//! One concept per file; each uses only the types here and the files listed
//! before it, so there is no `use` cycle:
//! - this file: the options, errors, stages and figures of a build
//!   ([`LodOptions`], [`LodError`], [`Stage`], [`LevelStats`], [`Level`]),
//!   the submodules and the re-exports that keep every `lod::...` path;
//! - [`fnv`]: the FNV-1a hash ([`Fnv`]) of the cache key and checksum;
//! - [`pyramid`]: what a build gives ([`Pyramid`], and [`Summary`], the
//!   pyramid without its meshes);
//! - [`cluster`], [`delaunay`], [`inside`], [`surface`], `simplify`: the
//!   geometry of one level;
//! - [`cache`]: the file format; [`key`]: the content key ([`content_key`]);
//! - [`context`]: the build `Context` every level shares (the
//!   source's index, the radii) and the steps of one level;
//! - [`build`]: the orchestration (checking the options, the levels in
//!   parallel, [`build_pyramid`], [`build_file`], [`build_level`]);
//! - [`load`]: a pyramid from its cache file or built and written
//!   ([`load_or_build`], [`load_or_build_summary`]).

pub mod build;
pub mod cache;
pub mod cluster;
pub mod context;
pub mod delaunay;
pub mod fnv;
pub mod inside;
pub mod key;
pub mod load;
pub mod pyramid;
#[cfg(feature = "simplify")]
pub mod simplify;
pub mod surface;

pub use build::{
    base_stats, build_file, build_level, build_pyramid, build_steps, check_options, ghost_vertices,
};
pub use context::Ghosts;
pub use fnv::Fnv;
pub use key::content_key;
pub use load::{load_or_build, load_or_build_summary, CacheFileError, Origin};
pub use pyramid::{Levels, Pyramid, Summary};

use crate::mesh::{Mesh, MeshError};
use delaunay::DelaunayError;
use std::fmt;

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
