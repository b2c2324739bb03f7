//! The exact ray caster: Bunyk et al.'s boundary projection and cell-to-cell
//! walk, as the Farias et al. paper optimises it.
//!
//! ## One frame
//! 1. **Setup.** The camera is resolved to a [`View`]; the frame's epoch is
//!    bumped, which invalidates every cached vertex transform at once (no array
//!    is cleared).
//! 2. **Projection.** Each boundary face is transformed (its three vertices to
//!    camera coordinates; in lazy mode only these), culled if it clearly faces
//!    away, clipped against the eye plane, and its pixel bounding box binned
//!    into screen tiles by counting, a prefix sum and a scatter.
//! 3. **Tiles, in parallel.** For each tile a worker takes its own scratch,
//!    tests every binned face against every pixel of the tile with the walk's
//!    own exact predicate ([`plucker`]), and builds the tile's per-pixel entry
//!    lists in one flat buffer (count, prefix sum, scatter), each list ordered
//!    by the true depth of the crossing along that pixel's ray.
//! 4. **Walk.** Each ray starts at its first entry (or, with the eye inside
//!    the mesh, in the cell that holds its origin), steps face to face
//!    through the mesh's [`Mesh::neighbors`](crate::Mesh::neighbors), and at a boundary
//!    exit resumes at the next entry of its list beyond the current depth.
//!
//! ## Why the hot loop looks like this
//! - A walk step reads one cell's four vertex ids and four neighbour ids
//!   with the back-slot packed into their top bits (two 16-byte records
//!   shared with the mesh, `cells.rs`), one new
//!   vertex, and evaluates three Plücker sides; the entry face's three sides
//!   and vertices are carried in registers from the previous step.
//! - The kernel is generic over the projection and the optical model, and
//!   over lazy or eager transformation, so each combination is compiled
//!   straight, with no per-step branching on scene options.
//! - Every buffer lives in [`Renderer`], sized at construction, and the
//!   threads with their scratch in the process's [`Workers`]; a frame
//!   allocates nothing once warm. Capacity that a view could exceed (face
//!   bins) grows only between frames and is counted in [`FrameStats::grows`];
//!   a tile whose entry fragments overflow its fixed buffer falls back to a
//!   per-pixel scan, counted in [`FrameStats::list_fallbacks`].
//! - Each (level, tile) item writes only its own tile's samples, through
//!   one shared writer (`store::SharedOut`), so the image is bit-identical
//!   whatever the thread count; the store is row-major, a tile's rows on
//!   whole cache lines.
//! - Per pixel a frame does one thing, the reconstruction, written
//!   straight into the images asked for ([`Output`]): a viewer shows
//!   [`Renderer::display_image`] (8-bit RGBA over a background) and never
//!   makes the `f32` image [`Renderer::image`], which EXR output and
//!   comparisons ask for. Tiles no ray can enter cost a store per sample
//!   and a fill.
//!
//! ## Where each part lives
//! One concept per file, each module below only using the ones above it:
//!
//! | module | holds |
//! |---|---|
//! | `cells` | the packed cell record and its packed neighbour |
//! | `types` | [`Scene`], [`RenderOptions`], [`Mode`], the scene enums, [`RenderError`] |
//! | `stats` | [`FrameStats`] and the per-worker counters |
//! | `store` | the tile grid, the row-major sample store, the tile bits and the sample state between frames |
//! | `mode` | the mode-to-plan function and the level tables ([`LEVELS`]) |
//! | `region` | the pixels one item traces in its tile, a bit a pixel |
//! | `vcache` | the epoch-tagged vertex cache and the frame's constants |
//! | `project` | boundary-face projection and tile binning |
//! | `near` | the cells holding ray origins when the eye is inside |
//! | `walk` | entry test, the cell-to-cell walk and the ray's integration |
//! | `tile` | one (level, tile) item: fragments, entry lists, per-thread scratch |
//! | `pool` | [`Workers`]: the process's thread pool and scratch, shared by renderers |
//! | `frame` | the item loop (deadline, floor, tile bits) |
//! | `reconstruct` | nearest and bilinear reconstruction into the raw and display images, blank tiles, the fill of cut tiles |
//! | `renderer` | [`Renderer`]: its buffers and a frame's steps in order |

#[cfg(feature = "adaptive")]
pub mod adaptive;
pub mod camera;
pub mod metrics;
pub mod optics;
pub mod plucker;
pub mod tf;

mod cells;
mod cpu;
mod frame;
mod items;
mod mode;
mod near;
mod pool;
mod project;
mod px;
mod reconstruct;
mod region;
mod renderer;
mod stats;
mod store;
mod tile;
mod types;
mod vcache;
mod walk;

pub use mode::{Level, LEVELS};
pub use pool::Workers;
pub use renderer::Renderer;
pub use stats::FrameStats;
pub use store::TILE;
pub use types::{
    size_in_range, Mode, OpticsKind, Output, Quantity, Reconstruct, RenderError, RenderOptions,
    Scene, MAX_SIDE,
};

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_display;
#[cfg(test)]
mod tests_walk;
