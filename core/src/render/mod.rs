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
//!    through [`Topology::tet_neighbors`](crate::Topology), and at a boundary
//!    exit resumes at the next entry of its list beyond the current depth.
//!
//! ## Why the hot loop looks like this
//! - A walk step reads one 32-byte cell record (four vertex ids, four
//!   neighbour ids with the back-slot packed into their top bits), one new
//!   vertex, and evaluates three Plücker sides; the entry face's three sides
//!   and vertices are carried in registers from the previous step.
//! - The kernel is generic over the projection and the optical model, and
//!   over lazy or eager transformation, so each combination is compiled
//!   straight, with no per-step branching on scene options.
//! - Every buffer lives in [`Renderer`], sized at construction; a frame
//!   allocates nothing once warm. Capacity that a view could exceed (face
//!   bins) grows only between frames and is counted in [`FrameStats::grows`];
//!   a tile whose entry fragments overflow its fixed buffer falls back to a
//!   per-pixel scan, counted in [`FrameStats::list_fallbacks`].
//! - Output is tile-major, so tiles are disjoint `&mut` chunks for rayon and
//!   the image is bit-identical whatever the thread count.

pub mod adaptive;
pub mod camera;
pub mod metrics;
pub mod optics;
pub mod plucker;
pub mod tf;

use crate::ids::TetId;
use crate::mesh::{Mesh, LOCAL_FACES};
use camera::{Camera, CameraError, View};
use glam::DVec3;
use optics::Optics;
use plucker::{side, FVert, Ortho, Persp, Proj, Ray, Side};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use tf::TransferFunction;

/// Below this, a face's three sides are all untrusted (each carries only
/// `f64::MIN_POSITIVE`): the ray lies in the face's plane.
const DEGENERATE: f64 = 1e-290;
/// Depth of the eye-plane clip of boundary faces, as a fraction of the
/// bounding-box diagonal.
const ZMIN: f64 = 1e-9;
/// Tile edge in pixels.
pub const TILE: u32 = 16;
const TILE_PX: usize = (TILE * TILE) as usize;
/// Fragment capacity of one tile's entry buffer (entries per pixel on average).
const FRAGS_PER_PIXEL: usize = 48;
const BACK_SHIFT: u32 = 30;
const ID_MASK: u32 = (1 << BACK_SHIFT) - 1;
const NO_CELL: u32 = u32::MAX;

/// The optical model of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OpticsKind {
    /// The image model's emission and absorption.
    #[default]
    EmissionAbsorption,
    /// Absorption only (the background seen through the medium).
    Absorption,
    /// Emission only (no attenuation).
    Emission,
    /// Maximum intensity projection.
    MaxIntensity,
}

/// What a pixel holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Quantity {
    /// Premultiplied colour and opacity.
    #[default]
    Color,
    /// Length of the ray inside the mesh.
    Thickness,
    /// Number of cell segments of positive length.
    Crossings,
}

/// How the full image is rebuilt from a grid of samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Reconstruct {
    /// Each pixel takes its nearest sample (the paper's duplication).
    #[default]
    Nearest,
    /// Bilinear interpolation between the four surrounding samples.
    Bilinear,
}

/// What one call to [`Renderer::render_mode`] traces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Every pixel: the exact image.
    Exact,
    /// One ray per `p x p` block (`p` in 1..=9), the samples on the grid of
    /// pixels whose coordinates are multiples of `p`.
    Block {
        /// Block size.
        p: u32,
        /// Reconstruction.
        reconstruct: Reconstruct,
    },
    /// A block frame that may be cut at a deadline: the samples of the
    /// `4p` grid first (a sixteenth of the rays, always completed, like the
    /// floor of an anytime frame), then, tile by tile until the deadline,
    /// the rest of the `2p` grid, then the rest of the `p` grid. A tile the
    /// deadline left unfinished gets its missing samples by bilinear
    /// interpolation of the next coarser grid, so a cut frame is block `p`
    /// where it got that far and block `2p` or `4p` elsewhere; a frame that
    /// is not cut is exactly [`Mode::Block`]. The scheduler's cut frames.
    ///
    /// With `resume`, the frame is one of a *run* on a still view, whose
    /// image the caller shows when the run completes (a frame not cut). It
    /// continues the previous frame if that was a block anytime frame of
    /// the same `p` and camera view (the caller keeps the rest of the scene
    /// the same), or, when the previous run was of `2p` or `4p` on this view
    /// and finished, starts from that run's samples (its grid is this one's
    /// first levels); else it starts over. [`FrameStats::resumed`] says
    /// which, and [`FrameStats::left`] what the run has still to trace.
    /// A continuing frame reuses the previous frame's projection and traces
    /// only the (level, tile) items the run has not. In a run even the floor
    /// may be cut, but each worker traces one item before it looks at the
    /// deadline, so a run always ends. A cut frame of a run leaves the image
    /// as it was ([`FrameStats::step`] 0) and skips the fill, and the frame
    /// that completes the run is [`Mode::Block`] bit for bit. The
    /// scheduler's refinement steps on a still camera.
    BlockAnytime {
        /// Block size (1..=9).
        p: u32,
        /// When to stop.
        deadline: Instant,
        /// Reconstruction.
        reconstruct: Reconstruct,
        /// A frame of a run: continue the run of this `p` and view (or
        /// start from a finished one of `2p` or `4p`), see above.
        resume: bool,
    },
    /// Progressive refinement of a still view: each call traces the next
    /// level of the hierarchy (the `p = 8` grid, then what `p = 4` adds, then
    /// 2, then 1), reusing every sample already traced. `restart` begins a
    /// new view.
    Refine {
        /// Start over (a new view).
        restart: bool,
        /// Reconstruction of the levels not yet complete.
        reconstruct: Reconstruct,
    },
    /// Trace only the pixels marked in the sample mask ([`Renderer::mask_mut`]),
    /// and leave reconstruction to the caller ([`Renderer::samples_at`]):
    /// the building block of adaptive sampling.
    Masked,
    /// An anytime frame: trace the progressive hierarchy in order until the
    /// deadline, then reconstruct from the finest complete level. Continues a
    /// refinement unless `restart`. The coarsest level (`p = 8`) always
    /// completes, deadline or not, so the frame is always a full image; past
    /// it, workers check the deadline between (level, tile) items.
    Anytime {
        /// When to stop.
        deadline: Instant,
        /// Start over (a new view).
        restart: bool,
        /// Reconstruction.
        reconstruct: Reconstruct,
    },
}

/// The progressive hierarchy: `(step, skip)` per level; a level traces the
/// pixels on the `step` grid that are not on the `skip` grid.
pub const LEVELS: [(u32, u32); 4] = [(8, 0), (4, 8), (2, 4), (1, 2)];

/// `(p, 0)` for block size `p` (index 0 unused).
const BLOCK_STEPS: [(u32, u32); 10] = [
    (1, 0),
    (1, 0),
    (2, 0),
    (3, 0),
    (4, 0),
    (5, 0),
    (6, 0),
    (7, 0),
    (8, 0),
    (9, 0),
];

/// The three levels of a [`Mode::BlockAnytime`] frame of block `p` (index
/// 0 unused): the `4p` grid, then the `2p` grid without it, then the `p`
/// grid without the `2p` grid.
const BLOCK_ANYTIME_STEPS: [[(u32, u32); 3]; 10] = {
    let mut t = [[(1, 0), (1, 0), (1, 0)]; 10];
    let mut p = 1;
    while p < 10 {
        let q = p as u32;
        t[p] = [(4 * q, 0), (2 * q, 4 * q), (q, 2 * q)];
        p += 1;
    }
    t
};

/// The tile-major sample store, shared by the workers. Each (level, tile)
/// item writes only its own tile's pixels of its own level, and items are
/// handed out once each, so no two workers write the same element.
struct SharedOut {
    ptr: *mut [f32; 4],
    len: usize,
}

// SAFETY: see the type's doc: writes are to disjoint elements, and the
// buffer outlives the parallel section that uses it.
unsafe impl Sync for SharedOut {}
unsafe impl Send for SharedOut {}

impl SharedOut {
    #[inline(always)]
    fn write(&self, idx: usize, v: [f32; 4]) {
        if idx < self.len {
            // SAFETY: in bounds (checked), and disjoint across workers (type doc).
            unsafe { *self.ptr.add(idx) = v };
        }
    }
}

/// Everything a frame renders, besides the mesh.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The transfer function.
    pub tf: TransferFunction,
    /// Optical model.
    pub optics: OpticsKind,
    /// Colour or diagnostic quantity.
    pub quantity: Quantity,
    /// Early ray termination when the transmittance falls below this
    /// (opacity above `1 - eps`); `None` integrates every ray to its end.
    pub eps: Option<f64>,
}

/// Renderer options fixed at construction.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// Transform interior vertices only when a ray reaches them.
    pub lazy: bool,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Largest image width.
    pub max_width: u32,
    /// Largest image height.
    pub max_height: u32,
    /// Walk steps allowed per ray before it is counted as a failure.
    pub step_limit: u32,
}

impl Default for RenderOptions {
    /// Eager transformation by default: on every data set here, transforming
    /// all vertices up front (about a millisecond, in parallel) cost less
    /// than the per-step tag checks of the lazy mode (20 to 30% of the frame;
    /// `benches/figures/render.md`). Lazy mode stays for the paper's
    /// per-frame counts of vertices and cells reached.
    fn default() -> Self {
        RenderOptions {
            lazy: false,
            threads: 0,
            max_width: 1024,
            max_height: 1024,
            step_limit: 1 << 20,
        }
    }
}

/// Errors from the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The camera is unusable.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The mesh has no active scalar field.
    #[error("the mesh has no scalar field to render")]
    NoField,
    /// More cells than the packed neighbour table can name.
    #[error("mesh too large for the renderer: {0} tetrahedra (at most {ID_MASK})")]
    TooLarge(usize),
    /// The image is larger than the renderer was built for.
    #[error("image {w}x{h} exceeds the renderer's capacity {max_w}x{max_h}")]
    ImageTooLarge {
        /// Asked width.
        w: u32,
        /// Asked height.
        h: u32,
        /// Capacity width.
        max_w: u32,
        /// Capacity height.
        max_h: u32,
    },
    /// The thread pool could not start.
    #[error("thread pool: {0}")]
    Threads(String),
    /// A block size outside 1..=9.
    #[error("block size {0} is outside 1..=9")]
    Block(u32),
    /// An adaptive ray budget given as a block size outside 2..=9.
    #[error("adaptive sampling needs a block size in 2..=9 for its ray budget, not {0}")]
    AdaptiveBlock(u32),
}

/// What one frame did and where its time went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Rays traced.
    pub rays: u64,
    /// Rays that met the mesh.
    pub rays_hit: u64,
    /// Cell segments walked (including zero-length ones).
    pub segments: u64,
    /// Entry fragments (ray, boundary face) found.
    pub entries: u64,
    /// Rays that re-entered the mesh after leaving it.
    pub reentries: u64,
    /// Vertices transformed this frame.
    pub vertices_transformed: u64,
    /// Distinct cells reached this frame (lazy mode; all cells when eager).
    pub cells_transformed: u64,
    /// Rays whose walk failed (no exit face, or the step limit).
    pub walk_failures: u64,
    /// Tiles whose entry lists overflowed and were scanned per pixel.
    pub list_fallbacks: u64,
    /// Capacity growths between frames (allocation; zero once warm).
    pub grows: u64,
    /// Cells holding a ray origin (eye inside the mesh).
    pub near_cells: u64,
    /// Rays traced this frame (all pixels in exact mode; fewer in block,
    /// progressive and anytime frames).
    pub samples: u64,
    /// Spacing of the finest sample grid complete after this frame: 1 is the
    /// exact image, `p` a block image.
    pub step: u32,
    /// Whether an anytime frame was cut off by its deadline.
    pub cut: bool,
    /// Whether a [`Mode::BlockAnytime`] frame with `resume` continued the
    /// previous frame's run, or built on its finished one (a run of `p`
    /// after a run of `2p` or `4p` on the same view, whose samples are this
    /// run's first levels); false: it started over.
    pub resumed: bool,
    /// After a [`Mode::BlockAnytime`] frame: samples of its run still to
    /// trace (0 when it was not cut).
    pub left: u64,
    /// Whether the perspective eye lay exactly on a mesh edge or vertex and
    /// was moved off it by 1e-9 of the diagonal.
    pub eye_nudged: bool,
    /// Seconds past the deadline at which the last worker stopped (anytime
    /// frames; 0 otherwise, and 0 when the work ended before the deadline).
    pub overrun: f64,
    /// Seconds in setup and projection (transform, cull, bin).
    pub t_project: f64,
    /// Seconds reconstructing the full image from the samples.
    pub t_reconstruct: f64,
    /// Seconds in tiles (entry lists, walk, compositing).
    pub t_walk: f64,
    /// Seconds in the whole frame.
    pub t_total: f64,
}

#[derive(Clone, Copy, Debug)]
struct CellRec {
    v: [u32; 4],
    /// Neighbour id in the low 30 bits and its slot facing back in the top 2,
    /// or `NO_CELL`.
    n: [u32; 4],
}

#[derive(Clone, Copy, Debug)]
struct BFace {
    v: [u32; 3],
    cell: u32,
    slot: u8,
}

#[derive(Clone, Copy, Debug, Default)]
struct Frag {
    t: f64,
    face: u32,
    pix: u16,
}

#[derive(Default, Clone, Copy)]
struct Counters {
    rays_hit: u64,
    segments: u64,
    entries: u64,
    reentries: u64,
    verts: u64,
    cells: u64,
    failures: u64,
    fallbacks: u64,
    rays: u64,
}

impl Counters {
    fn add(&mut self, o: &Counters) {
        self.rays_hit += o.rays_hit;
        self.segments += o.segments;
        self.entries += o.entries;
        self.reentries += o.reentries;
        self.verts += o.verts;
        self.cells += o.cells;
        self.failures += o.failures;
        self.fallbacks += o.fallbacks;
        self.rays += o.rays;
    }
}

/// Per-thread scratch, allocated once.
struct Scratch {
    frags: Vec<Frag>,
    sorted: Vec<Frag>,
    count: Vec<u32>,
    counters: Counters,
}

impl Scratch {
    fn new() -> Self {
        Scratch {
            frags: Vec::with_capacity(TILE_PX * FRAGS_PER_PIXEL),
            sorted: vec![Frag::default(); TILE_PX * FRAGS_PER_PIXEL],
            count: vec![0; TILE_PX + 1],
            counters: Counters::default(),
        }
    }
}

/// Cached frame coordinates of one vertex, published by an epoch tag.
struct VSlot {
    rec: [AtomicU64; 4],
    tag: AtomicU32,
}

/// The constants of one frame, shared by all workers.
#[derive(Clone, Copy)]
struct FrameK {
    view: View,
    tol: f64,
    epoch: u32,
    step_limit: u32,
    diag: f64,
}

/// An exact ray caster for one mesh, owning every buffer a frame needs.
pub struct Renderer {
    cells: Vec<CellRec>,
    pos: Vec<DVec3>,
    scalar: Vec<f64>,
    bfaces: Vec<BFace>,
    lo: DVec3,
    hi: DVec3,
    verts: Vec<VSlot>,
    cell_tag: Vec<AtomicU32>,
    epoch: u32,
    opts: RenderOptions,
    // Projection, reused per frame.
    face_box: Vec<[u16; 4]>,
    tile_count: Vec<u32>,
    tile_start: Vec<u32>,
    tile_faces: Vec<u32>,
    near: Vec<u32>,
    near_box: Vec<[u16; 4]>,
    grows_pending: u64,
    // Output: samples tile-major, the reconstructed image row-major.
    image: Vec<[f32; 4]>,
    display: Vec<[f32; 4]>,
    /// Pixels to trace in [`Mode::Masked`] frames, row-major.
    mask: Vec<u8>,
    /// Per tile, the progressive levels already traced (bit per level).
    tile_done: Vec<std::sync::atomic::AtomicU8>,
    /// Whether `tile_done` describes the samples in `image` (false after any
    /// frame that is not part of a refinement).
    refining: bool,
    /// Block size and view of the last frame if it was a block anytime
    /// frame: `tile_done` and `image` then hold its samples.
    block_run: Option<(u32, View)>,
    /// Samples the last block anytime run has still to trace.
    run_left: u64,
    /// The view the last frame projected (the eye possibly nudged off the
    /// mesh skeleton) and whether it was nudged.
    projected: Option<(View, bool)>,
    tiles_x: u32,
    width: u32,
    height: u32,
    scratch: Vec<Mutex<Scratch>>,
    pool: std::sync::Arc<rayon::ThreadPool>,
}

impl Renderer {
    /// Build a renderer for `mesh`'s active field.
    pub fn new(mesh: &Mesh, opts: RenderOptions) -> Result<Renderer, RenderError> {
        let scalars = mesh.scalars().ok_or(RenderError::NoField)?;
        if mesh.tet_count() >= ID_MASK as usize {
            return Err(RenderError::TooLarge(mesh.tet_count()));
        }
        let topo = mesh.topology();
        let cells: Vec<CellRec> = mesh
            .tets()
            .iter()
            .zip(&topo.tet_neighbors)
            .enumerate()
            .map(|(t, (v, n))| {
                let mut packed = [NO_CELL; 4];
                for j in 0..4 {
                    if let Some(nb) = n[j].get() {
                        let back = topo.tet_neighbors[nb.idx()]
                            .iter()
                            .position(|&x| x == TetId(t as u32))
                            .unwrap_or(0) as u32;
                        packed[j] = nb.0 | (back << BACK_SHIFT);
                    }
                }
                CellRec {
                    v: v.map(|x| x.0),
                    n: packed,
                }
            })
            .collect();
        let bfaces: Vec<BFace> = topo
            .boundary_faces
            .iter()
            .map(|&f| {
                let cell = topo.face_cells[f.idx()][0];
                let slot = topo.tet_faces[cell.idx()]
                    .iter()
                    .position(|&x| x == f)
                    .unwrap_or(0) as u8;
                BFace {
                    v: topo.faces[f.idx()].map(|x| x.0),
                    cell: cell.0,
                    slot,
                }
            })
            .collect();
        let pos: Vec<DVec3> = mesh.positions().iter().map(|p| p.as_dvec3()).collect();
        let (lo, hi) = mesh.bounds();
        let threads = if opts.threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            opts.threads
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map(std::sync::Arc::new)
            .map_err(|e| RenderError::Threads(e.to_string()))?;
        let tiles_x = opts.max_width.div_ceil(TILE);
        let tiles_y = opts.max_height.div_ceil(TILE);
        let ntiles = (tiles_x * tiles_y) as usize;
        let nb = bfaces.len();
        Ok(Renderer {
            verts: (0..pos.len())
                .map(|_| VSlot {
                    rec: [
                        AtomicU64::new(0),
                        AtomicU64::new(0),
                        AtomicU64::new(0),
                        AtomicU64::new(0),
                    ],
                    tag: AtomicU32::new(0),
                })
                .collect(),
            cell_tag: (0..cells.len()).map(|_| AtomicU32::new(0)).collect(),
            scalar: scalars.iter().map(|&s| s as f64).collect(),
            cells,
            pos,
            face_box: vec![[0; 4]; nb],
            tile_count: vec![0; ntiles + 1],
            tile_start: vec![0; ntiles + 1],
            tile_faces: Vec::with_capacity(nb * 4),
            near: Vec::with_capacity(64),
            near_box: Vec::with_capacity(64),
            grows_pending: 0,
            bfaces,
            lo: lo.as_dvec3(),
            hi: hi.as_dvec3(),
            epoch: 0,
            opts,
            image: vec![[0.0; 4]; ntiles * TILE_PX],
            display: vec![[0.0; 4]; (opts.max_width * opts.max_height) as usize],
            mask: vec![0; (opts.max_width * opts.max_height) as usize],
            refining: false,
            block_run: None,
            run_left: 0,
            projected: None,
            tile_done: (0..ntiles)
                .map(|_| std::sync::atomic::AtomicU8::new(0))
                .collect(),
            tiles_x,
            width: 0,
            height: 0,
            scratch: (0..threads).map(|_| Mutex::new(Scratch::new())).collect(),
            pool,
        })
    }

    /// Replace the rendered scalar (one value per vertex).
    pub fn set_scalars(&mut self, s: &[f32]) -> Result<(), RenderError> {
        if s.len() != self.scalar.len() {
            return Err(RenderError::NoField);
        }
        for (d, &v) in self.scalar.iter_mut().zip(s) {
            *d = v as f64;
        }
        // Cached records carry the scalar: invalidate them.
        self.epoch = self.epoch.wrapping_add(1);
        Ok(())
    }

    /// Run `f` on one of the renderer's own worker threads.
    ///
    /// A frame started from outside the pool hands rayon one job through its
    /// global queue, and that queue allocates a block every 63 jobs. Frames
    /// rendered inside a session start on a worker, whose own deque is reused,
    /// so a warm session allocates nothing at all. Frame loops (replay, the
    /// viewer) run their frames inside one session.
    pub fn session<R: Send>(&mut self, f: impl FnOnce(&mut Renderer) -> R + Send) -> R {
        let pool = std::sync::Arc::clone(&self.pool);
        pool.install(|| f(self))
    }

    /// Number of worker threads.
    pub fn threads(&self) -> usize {
        self.scratch.len()
    }

    /// Width and height of the last frame.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Raw value `(C, A)` (or the quantity in R) of pixel `(i, j)` of the last
    /// frame, after reconstruction.
    #[inline]
    /// Outside the frame it is transparent black.
    pub fn pixel(&self, i: u32, j: u32) -> [f32; 4] {
        if i >= self.width || j >= self.height {
            return [0.0; 4];
        }
        self.display[(j * self.width + i) as usize]
    }

    /// The last frame, row-major, `width * height` raw values.
    pub fn image(&self) -> &[[f32; 4]] {
        &self.display[..(self.width * self.height) as usize]
    }

    /// Copy the last frame into `out` in row-major order (`out.len()` must be
    /// at least `width * height`).
    pub fn copy_rows(&self, out: &mut [[f32; 4]]) {
        let img = self.image();
        let n = img.len().min(out.len());
        out[..n].copy_from_slice(&img[..n]);
    }

    /// The sample mask for [`Mode::Masked`] frames: `width * height` bytes,
    /// row-major for the size of the next frame; non-zero marks a pixel to
    /// trace.
    pub fn mask_mut(&mut self, width: u32, height: u32) -> &mut [u8] {
        let n = (width.min(self.opts.max_width) * height.min(self.opts.max_height)) as usize;
        &mut self.mask[..n]
    }

    /// The traced sample at pixel `(i, j)` of the last frame (meaningful
    /// only where that frame traced it).
    pub fn samples_at(&self, i: u32, j: u32) -> [f32; 4] {
        if i >= self.width || j >= self.height {
            return [0.0; 4];
        }
        self.sample(i, j)
    }

    /// Check that a `width x height` frame fits the renderer's capacity.
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        if width == 0 || height == 0 || width > self.opts.max_width || height > self.opts.max_height
        {
            return Err(RenderError::ImageTooLarge {
                w: width,
                h: height,
                max_w: self.opts.max_width,
                max_h: self.opts.max_height,
            });
        }
        Ok(())
    }

    /// Write a reconstructed pixel of the last frame's image.
    pub fn set_pixel(&mut self, i: u32, j: u32, v: [f32; 4]) {
        let idx = (j * self.width + i) as usize;
        if let Some(p) = self.display.get_mut(idx) {
            *p = v;
        }
    }

    /// The traced sample at pixel `(i, j)` (tile-major store).
    #[inline]
    fn sample(&self, i: u32, j: u32) -> [f32; 4] {
        self.image[self.sample_index(i, j)]
    }

    /// Where pixel `(i, j)`'s sample lives in the tile-major store.
    #[inline]
    fn sample_index(&self, i: u32, j: u32) -> usize {
        let (tx, ty) = (i / TILE, j / TILE);
        let tile = (ty * self.tiles_x + tx) as usize;
        tile * TILE_PX + ((j % TILE) * TILE + (i % TILE)) as usize
    }

    /// Bilinear blend of the samples at `(i0, j0)`, `(i1, j0)`, `(i0, j1)`
    /// and `(i1, j1)` at fractions `fx`, `fy`, on premultiplied values.
    #[inline]
    fn bilinear(&self, (i0, i1): (u32, u32), (j0, j1): (u32, u32), fx: f32, fy: f32) -> [f32; 4] {
        let (a, b) = (self.sample(i0, j0), self.sample(i1, j0));
        let (c, d) = (self.sample(i0, j1), self.sample(i1, j1));
        let mut o = [0.0f32; 4];
        for ch in 0..4 {
            let top = a[ch] + (b[ch] - a[ch]) * fx;
            let bot = c[ch] + (d[ch] - c[ch]) * fx;
            o[ch] = top + (bot - top) * fy;
        }
        o
    }

    /// Render one exact frame of `scene` at `width x height`.
    pub fn render(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<FrameStats, RenderError> {
        self.render_mode(scene, width, height, Mode::Exact)
    }

    /// Render one frame of `scene` at `width x height` in `mode`.
    pub fn render_mode(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        mode: Mode,
    ) -> Result<FrameStats, RenderError> {
        if width > self.opts.max_width || height > self.opts.max_height {
            return Err(RenderError::ImageTooLarge {
                w: width,
                h: height,
                max_w: self.opts.max_width,
                max_h: self.opts.max_height,
            });
        }
        let view = scene.camera.view(width, height)?;
        if let Mode::Block { p, .. } | Mode::BlockAnytime { p, .. } = mode {
            if !(1..=9).contains(&p) {
                return Err(RenderError::Block(p));
            }
        }
        let resized = (width, height) != (self.width, self.height);
        let last_block_run = self.block_run.take();
        let mut resumed = false;
        match mode {
            // These frames overwrite the samples a refinement relies on.
            Mode::Exact | Mode::Block { .. } | Mode::Masked => self.refining = false,
            Mode::BlockAnytime { p, resume, .. } => {
                // The tile bits record the levels of this frame's run.
                let grid = |q: u32| u64::from(width.div_ceil(q)) * u64::from(height.div_ceil(q));
                // A finished run of 2p or 4p on this view holds the samples
                // of this run's first two levels or its first.
                let nested = match last_block_run {
                    Some((q, v)) if resume && v == view && self.run_left == 0 => {
                        if q == 2 * p {
                            Some((q, 0b011))
                        } else if q == 4 * p {
                            Some((q, 0b001))
                        } else {
                            None
                        }
                    }
                    _ => None,
                };
                resumed = resume && last_block_run == Some((p, view));
                if !resumed {
                    let ntiles = (width.div_ceil(TILE) * height.div_ceil(TILE)) as usize;
                    let (bits, have) = nested.map_or((0, 0), |(q, b)| (b, grid(q)));
                    for t in &self.tile_done[..ntiles] {
                        t.store(bits, Ordering::Relaxed);
                    }
                    self.run_left = grid(p) - have;
                }
                resumed |= nested.is_some();
                self.block_run = Some((p, view));
                self.refining = false;
            }
            Mode::Refine { restart, .. } | Mode::Anytime { restart, .. } => {
                if restart || resized || !self.refining {
                    // Only the tiles of this frame are read.
                    let ntiles = (width.div_ceil(TILE) * height.div_ceil(TILE)) as usize;
                    for t in &self.tile_done[..ntiles] {
                        t.store(0, Ordering::Relaxed);
                    }
                    self.refining = true;
                }
            }
        }
        let eps = scene.eps.unwrap_or(0.0);
        let tf = &scene.tf;
        macro_rules! go {
            ($o:expr) => {
                match (view.perspective, self.opts.lazy) {
                    (true, true) => self.frame::<Persp, _, true>(view, tf, $o, mode, resumed),
                    (true, false) => self.frame::<Persp, _, false>(view, tf, $o, mode, resumed),
                    (false, true) => self.frame::<Ortho, _, true>(view, tf, $o, mode, resumed),
                    (false, false) => self.frame::<Ortho, _, false>(view, tf, $o, mode, resumed),
                }
            };
        }
        let mut stats = match (scene.quantity, scene.optics) {
            (Quantity::Thickness, _) => go!(optics::Thickness),
            (Quantity::Crossings, _) => go!(optics::Crossings),
            (Quantity::Color, OpticsKind::EmissionAbsorption) => {
                go!(optics::EmissionAbsorption { eps })
            }
            (Quantity::Color, OpticsKind::Absorption) => go!(optics::AbsorptionOnly { eps }),
            (Quantity::Color, OpticsKind::Emission) => go!(optics::EmissionOnly),
            (Quantity::Color, OpticsKind::MaxIntensity) => go!(optics::MaxIntensity),
        };
        stats.resumed = resumed;
        if let Mode::BlockAnytime { .. } = mode {
            self.run_left = if stats.cut {
                self.run_left.saturating_sub(stats.samples)
            } else {
                0
            };
            stats.left = self.run_left;
        }
        Ok(stats)
    }

    fn frame<P: Proj, O: Optics, const LAZY: bool>(
        &mut self,
        view: View,
        tf: &TransferFunction,
        optics: O,
        mode: Mode,
        resumed: bool,
    ) -> FrameStats {
        let t0 = Instant::now();
        let mut stats = FrameStats {
            width: view.width,
            height: view.height,
            ..FrameStats::default()
        };
        self.width = view.width;
        self.height = view.height;
        // A resumed frame sees the view the previous frame projected: its
        // transformed vertices (tagged with the same epoch), tile bins and
        // near cells all still hold, so it goes straight to the tiles.
        let reuse = resumed && self.projected.is_some();
        if !reuse {
            self.epoch = self.epoch.wrapping_add(1);
        }
        if self.epoch >= (u32::MAX >> 1) - 1 {
            for t in &self.verts {
                t.tag.store(0, Ordering::Relaxed);
            }
            for t in &self.cell_tag {
                t.store(0, Ordering::Relaxed);
            }
            self.epoch = 1;
        }
        // A perspective eye exactly on a mesh edge or vertex puts every edge
        // through it on a line through the eye, where the walk's symbolic
        // perturbation (of the ray direction, not the origin) cannot break
        // the tie. Move the eye off it by 1e-9 of the diagonal along a fixed
        // generic direction: far below the image model's tolerances, and
        // counted in the statistics.
        let mut view = view;
        if let (true, Some((v, nudged))) = (reuse, self.projected) {
            (view, stats.eye_nudged) = (v, nudged);
        } else if P::PERSPECTIVE {
            let diag = (self.hi - self.lo).length();
            let dir = DVec3::new(0.5377, 0.2833, 0.7941).normalize();
            for attempt in 1..=3 {
                if !self.eye_on_skeleton(view.eye) {
                    break;
                }
                view.eye += dir * (1e-9 * diag * attempt as f64);
                stats.eye_nudged = true;
            }
        }
        self.projected = Some((view, stats.eye_nudged));
        // Bound on camera coordinates: the farthest bounding-box corner.
        let mut m: f64 = 1.0;
        for c in 0..8 {
            let p = DVec3::new(
                if c & 1 == 0 { self.lo.x } else { self.hi.x },
                if c & 2 == 0 { self.lo.y } else { self.hi.y },
                if c & 4 == 0 { self.lo.z } else { self.hi.z },
            );
            m = m.max((p - view.eye).length() * 1.001);
        }
        let k = FrameK {
            view,
            tol: plucker::tolerance(m, view.a.max(view.b) * 1.001),
            epoch: self.epoch,
            step_limit: self.opts.step_limit,
            diag: (self.hi - self.lo).length(),
        };
        let mut proj_counters = Counters::default();
        if !LAZY && !reuse {
            let verts = &self.verts;
            let pos = &self.pos;
            let scalar = &self.scalar;
            self.pool.install(|| {
                use rayon::prelude::*;
                verts.par_iter().enumerate().for_each(|(v, slot)| {
                    let r = transform(&k.view, pos[v], scalar[v]);
                    store(slot, &r, k.epoch);
                });
            });
            proj_counters.verts = self.verts.len() as u64;
            proj_counters.cells = self.cells.len() as u64;
        }
        if !reuse {
            self.project::<P, LAZY>(&k, &mut proj_counters);
            self.find_near::<P, LAZY>(&k, &mut proj_counters);
        }
        stats.near_cells = self.near.len() as u64;
        let t1 = Instant::now();
        stats.t_project = (t1 - t0).as_secs_f64();

        // The levels this frame may trace, and when to stop.
        let (levels, deadline, recon): (&[(u32, u32)], Option<Instant>, Reconstruct) = match mode {
            Mode::Exact => (&[(1, 0)], None, Reconstruct::Nearest),
            Mode::Masked => (&[(0, 0)], None, Reconstruct::Nearest),
            Mode::Block { p, reconstruct } => (
                std::slice::from_ref(&BLOCK_STEPS[p as usize]),
                None,
                reconstruct,
            ),
            Mode::Refine { reconstruct, .. } => {
                // The next level not yet complete.
                let next = (0..LEVELS.len())
                    .find(|&l| !self.level_complete(l, view))
                    .unwrap_or(LEVELS.len());
                (
                    &LEVELS[next.min(LEVELS.len())..(next + 1).min(LEVELS.len())],
                    None,
                    reconstruct,
                )
            }
            Mode::Anytime {
                deadline,
                reconstruct,
                ..
            } => (&LEVELS[..], Some(deadline), reconstruct),
            Mode::BlockAnytime {
                p,
                deadline,
                reconstruct,
                ..
            } => (
                &BLOCK_ANYTIME_STEPS[p as usize][..],
                Some(deadline),
                reconstruct,
            ),
        };
        let progressive = matches!(mode, Mode::Refine { .. } | Mode::Anytime { .. });
        // Block anytime frames record which tiles finished which level.
        let track = progressive || matches!(mode, Mode::BlockAnytime { .. });
        // A frame of a run is shown when the run completes, so even its
        // floor may be cut.
        let in_run = matches!(mode, Mode::BlockAnytime { resume: true, .. });
        // Tiles: a shared counter hands out (level, tile) items in level-major
        // order, so every tile gets the coarse samples before any gets finer
        // ones, and a deadline is checked between items.
        let tiles_x = view.width.div_ceil(TILE);
        let tiles_y = view.height.div_ceil(TILE);
        let ntiles = (tiles_x * tiles_y) as usize;
        let mut image = std::mem::take(&mut self.image);
        let out = SharedOut {
            ptr: image.as_mut_ptr(),
            len: image.len(),
        };
        let ctx = TileCtx {
            r: self,
            k,
            tf,
            tiles_x,
        };
        let next = AtomicUsize::new(0);
        let cut = AtomicBool::new(false);
        let last_stop = AtomicU64::new(0);
        let total = levels.len() * ntiles;
        let threads = self.scratch.len();
        let first_level = if progressive {
            LEVELS
                .iter()
                .position(|l| Some(l) == levels.first())
                .unwrap_or(0)
        } else {
            0
        };
        self.pool.install(|| {
            use rayon::prelude::*;
            (0..threads).into_par_iter().for_each(|_| {
                let idx = rayon::current_thread_index().unwrap_or(0) % ctx.r.scratch.len();
                let mut guard = match ctx.r.scratch[idx].lock() {
                    Ok(g) => g,
                    Err(p) => p.into_inner(),
                };
                // In a run, a worker traces one item before it looks at the
                // deadline, so the run ends.
                let mut owed = in_run;
                loop {
                    let item = next.fetch_add(1, Ordering::Relaxed);
                    if item >= total {
                        break;
                    }
                    let (li, tile) = (item / ntiles, item % ntiles);
                    let bit = 1u8 << (first_level + li);
                    // Items traced by an earlier frame of the refinement or
                    // of the resumed run (the bits are clear otherwise).
                    if track && ctx.r.tile_done[tile].load(Ordering::Relaxed) & bit != 0 {
                        continue;
                    }
                    // The coarsest level is the floor of an anytime frame:
                    // it always completes, so every frame is a full image
                    // (but in a run).
                    if let Some(d) = deadline {
                        if (first_level + li > 0 || in_run) && !owed && Instant::now() >= d {
                            cut.store(true, Ordering::Relaxed);
                            break;
                        }
                    }
                    owed = false;
                    let (tx, ty) = (tile as u32 % tiles_x, tile as u32 / tiles_x);
                    let (step, skip) = levels[li];
                    ctx.tile::<P, O, LAZY>(tx, ty, step, skip, optics, &mut guard, &out);
                    if track {
                        ctx.r.tile_done[tile].fetch_or(bit, Ordering::Relaxed);
                    }
                }
                if let Some(d) = deadline {
                    let over = Instant::now().saturating_duration_since(d).as_nanos() as u64;
                    last_stop.fetch_max(over, Ordering::Relaxed);
                }
            });
        });
        self.image = image;
        stats.cut = cut.load(Ordering::Relaxed);
        stats.overrun = last_stop.load(Ordering::Relaxed) as f64 * 1e-9;
        // Reconstruction from the finest complete grid.
        let t_rec = Instant::now();
        let step = if progressive {
            (0..LEVELS.len())
                .rev()
                .find(|&l| self.level_complete(l, view))
                .map_or(0, |l| LEVELS[l].0)
        } else if let Mode::BlockAnytime { p, .. } = mode {
            if !stats.cut {
                p
            } else if in_run {
                // Not shown: the image stays as it was.
                0
            } else {
                // Level 1 (bit 2) from the 4p grid, then level 2 (bit 4)
                // from the 2p grid, complete by then.
                self.fill_unfinished_tiles(2 * p, 2, view);
                self.fill_unfinished_tiles(p, 4, view);
                p
            }
        } else {
            levels[0].0
        };
        stats.step = step;
        if matches!(mode, Mode::Masked) {
            // The caller reconstructs from the traced samples.
        } else if step > 0 {
            self.reconstruct(step, recon);
        } else if !in_run {
            // Not even the coarsest level finished: a blank frame, counted.
            self.display.iter_mut().for_each(|p| *p = [0.0; 4]);
        }
        stats.t_reconstruct = t_rec.elapsed().as_secs_f64();
        let mut c = proj_counters;
        for s in &self.scratch {
            let mut g = match s.lock() {
                Ok(g) => g,
                Err(p) => p.into_inner(),
            };
            c.add(&g.counters);
            g.counters = Counters::default();
        }
        let t2 = Instant::now();
        stats.rays = view.width as u64 * view.height as u64;
        stats.samples = c.rays;
        stats.rays_hit = c.rays_hit;
        stats.segments = c.segments;
        stats.entries = c.entries;
        stats.reentries = c.reentries;
        stats.vertices_transformed = c.verts;
        stats.cells_transformed = c.cells;
        stats.walk_failures = c.failures;
        stats.list_fallbacks = c.fallbacks;
        stats.grows = self.grows_pending;
        self.grows_pending = 0;
        stats.t_walk = (t2 - t1).as_secs_f64() - stats.t_reconstruct;
        stats.t_total = (t2 - t0).as_secs_f64();
        stats
    }
}

#[inline(always)]
fn transform(view: &View, p: DVec3, s: f64) -> FVert {
    let c = view.to_camera(p);
    FVert {
        x: c.x,
        y: c.y,
        z: c.z,
        s,
    }
}

#[inline(always)]
fn store(slot: &VSlot, r: &FVert, epoch: u32) {
    slot.rec[0].store(r.x.to_bits(), Ordering::Relaxed);
    slot.rec[1].store(r.y.to_bits(), Ordering::Relaxed);
    slot.rec[2].store(r.z.to_bits(), Ordering::Relaxed);
    slot.rec[3].store(r.s.to_bits(), Ordering::Relaxed);
    slot.tag.store(2 * epoch + 1, Ordering::Release);
}

#[inline(always)]
fn load(slot: &VSlot) -> FVert {
    FVert {
        x: f64::from_bits(slot.rec[0].load(Ordering::Relaxed)),
        y: f64::from_bits(slot.rec[1].load(Ordering::Relaxed)),
        z: f64::from_bits(slot.rec[2].load(Ordering::Relaxed)),
        s: f64::from_bits(slot.rec[3].load(Ordering::Relaxed)),
    }
}

impl Renderer {
    /// Whether progressive level `l` is traced on every tile of `view`.
    fn level_complete(&self, l: usize, view: View) -> bool {
        let ntiles = (view.width.div_ceil(TILE) * view.height.div_ceil(TILE)) as usize;
        let bit = 1u8 << l;
        self.tile_done[..ntiles]
            .iter()
            .all(|t| t.load(Ordering::Relaxed) & bit != 0)
    }

    /// After a cut [`Mode::BlockAnytime`] frame: in every tile whose level
    /// of tile bit `bit` was not traced, set the `p`-grid samples off the
    /// `2p` grid by bilinear interpolation of the `2p` grid, which must be
    /// complete. Past the last `2p` row or column the nearest one holds.
    fn fill_unfinished_tiles(&mut self, p: u32, bit: u8, view: View) {
        let (w, h) = (view.width, view.height);
        let q = 2 * p;
        let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
        let tiles_x = self.tiles_x;
        let ntiles = (tiles_x * h.div_ceil(TILE)) as usize;
        for tile in 0..ntiles {
            if self.tile_done[tile].load(Ordering::Relaxed) & bit != 0 {
                continue;
            }
            let (tx, ty) = (tile as u32 % tiles_x, tile as u32 / tiles_x);
            let (x0, y0) = (tx * TILE, ty * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            for j in (y0.div_ceil(p) * p..y1).step_by(p as usize) {
                let j0 = (j / q * q).min(last_j);
                let j1 = (j0 + q).min(last_j);
                let fy = if j1 > j0 && j > j0 { 0.5 } else { 0.0 };
                for i in (x0.div_ceil(p) * p..x1).step_by(p as usize) {
                    if i % q == 0 && j % q == 0 {
                        continue;
                    }
                    let i0 = (i / q * q).min(last_i);
                    let i1 = (i0 + q).min(last_i);
                    let fx = if i1 > i0 && i > i0 { 0.5 } else { 0.0 };
                    let o = self.bilinear((i0, i1), (j0, j1), fx, fy);
                    let slot = self.sample_index(i, j);
                    if let Some(s) = self.image.get_mut(slot) {
                        *s = o;
                    }
                }
            }
        }
    }

    /// Rebuild the full image from the samples on the `step` grid.
    ///
    /// Nearest gives each pixel the closest sample (the paper's duplication,
    /// centred on the samples); bilinear blends the four samples around the
    /// pixel on premultiplied values. Beyond the last sample row or column
    /// the nearest edge sample holds. With `step = 1` both are the identity.
    fn reconstruct(&mut self, step: u32, recon: Reconstruct) {
        let (w, h) = (self.width, self.height);
        let mut display = std::mem::take(&mut self.display);
        let this = &*self;
        let q = step;
        let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
        this.pool.install(|| {
            use rayon::prelude::*;
            display[..(w * h) as usize]
                .par_chunks_mut(w as usize)
                .enumerate()
                .for_each(|(j, row)| {
                    let j = j as u32;
                    if q == 1 {
                        for (i, px) in row.iter_mut().enumerate() {
                            *px = this.sample(i as u32, j);
                        }
                        return;
                    }
                    match recon {
                        Reconstruct::Nearest => {
                            let sj = ((j + q / 2) / q * q).min(last_j);
                            for (i, px) in row.iter_mut().enumerate() {
                                let si = ((i as u32 + q / 2) / q * q).min(last_i);
                                *px = this.sample(si, sj);
                            }
                        }
                        Reconstruct::Bilinear => {
                            let j0 = (j / q * q).min(last_j);
                            let j1 = (j0 + q).min(last_j);
                            let fy = if j1 > j0 {
                                (j - j0) as f32 / q as f32
                            } else {
                                0.0
                            };
                            for (i, px) in row.iter_mut().enumerate() {
                                let i = i as u32;
                                let i0 = (i / q * q).min(last_i);
                                let i1 = (i0 + q).min(last_i);
                                let fx = if i1 > i0 {
                                    (i - i0) as f32 / q as f32
                                } else {
                                    0.0
                                };
                                *px = this.bilinear((i0, i1), (j0, j1), fx, fy);
                            }
                        }
                    }
                });
        });
        self.display = display;
    }

    /// The frame coordinates of vertex `v`, transforming it on first use in
    /// lazy mode. Each vertex is stored (and counted) once per frame: the
    /// first thread to claim its tag writes it, and a thread that finds it
    /// claimed but not yet published computes the same value locally.
    #[inline(always)]
    fn fetch<const LAZY: bool>(&self, v: u32, k: &FrameK, counted: &mut u64) -> FVert {
        let slot = &self.verts[v as usize];
        if !LAZY || slot.tag.load(Ordering::Acquire) == 2 * k.epoch + 1 {
            return load(slot);
        }
        self.fetch_slow(v, k, counted)
    }

    #[cold]
    #[inline(never)]
    fn fetch_slow(&self, v: u32, k: &FrameK, counted: &mut u64) -> FVert {
        let slot = &self.verts[v as usize];
        let (claimed, done) = (2 * k.epoch, 2 * k.epoch + 1);
        let cur = slot.tag.load(Ordering::Acquire);
        if cur == done {
            return load(slot);
        }
        let r = transform(&k.view, self.pos[v as usize], self.scalar[v as usize]);
        if cur != claimed
            && slot
                .tag
                .compare_exchange(cur, claimed, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
        {
            store(slot, &r, k.epoch);
            *counted += 1;
        }
        r
    }

    /// Transform, cull, clip and bin the boundary faces.
    fn project<P: Proj, const LAZY: bool>(&mut self, k: &FrameK, c: &mut Counters) {
        let view = k.view;
        let (w, h) = (view.width, view.height);
        let zmin = ZMIN * (self.hi - self.lo).length().max(1e-30);
        let mut boxes = std::mem::take(&mut self.face_box);
        let this = &*self;
        let transformed: u64 = this.pool.install(|| {
            use rayon::prelude::*;
            boxes
                .par_chunks_mut(1024)
                .enumerate()
                .map(|(chunk, out)| {
                    let mut n = 0u64;
                    for (o, bx) in out.iter_mut().enumerate() {
                        let f = &this.bfaces[chunk * 1024 + o];
                        let p = f.v.map(|v| this.fetch::<LAZY>(v, k, &mut n));
                        *bx = face_box::<P>(&view, &p, zmin, w, h);
                    }
                    n
                })
                .sum()
        });
        self.face_box = boxes;
        c.verts += transformed;
        // Bin into tiles: count, prefix sum, scatter.
        let tiles_x = w.div_ceil(TILE);
        let ntiles = (tiles_x * h.div_ceil(TILE)) as usize;
        let counts = &mut self.tile_count[..ntiles + 1];
        counts.iter_mut().for_each(|x| *x = 0);
        for b in &self.face_box {
            if b[0] > b[2] {
                continue;
            }
            for ty in b[1] as u32 / TILE..=b[3] as u32 / TILE {
                for tx in b[0] as u32 / TILE..=b[2] as u32 / TILE {
                    counts[(ty * tiles_x + tx) as usize + 1] += 1;
                }
            }
        }
        for i in 0..ntiles {
            counts[i + 1] += counts[i];
        }
        let total = counts[ntiles] as usize;
        self.tile_start[..ntiles + 1].copy_from_slice(counts);
        if total > self.tile_faces.capacity() {
            self.grows_pending += 1;
            self.tile_faces.reserve(total - self.tile_faces.len());
        }
        self.tile_faces.clear();
        self.tile_faces.resize(total, 0);
        let cursor = &mut self.tile_count[..ntiles + 1];
        for (fi, b) in self.face_box.iter().enumerate() {
            if b[0] > b[2] {
                continue;
            }
            for ty in b[1] as u32 / TILE..=b[3] as u32 / TILE {
                for tx in b[0] as u32 / TILE..=b[2] as u32 / TILE {
                    let t = (ty * tiles_x + tx) as usize;
                    self.tile_faces[cursor[t] as usize] = fi as u32;
                    cursor[t] += 1;
                }
            }
        }
    }

    /// Find the cells that hold a ray origin: the eye's cell (perspective) or
    /// the cells cut by the eye plane (orthographic).
    fn find_near<P: Proj, const LAZY: bool>(&mut self, k: &FrameK, c: &mut Counters) {
        self.near.clear();
        self.near_box.clear();
        let view = k.view;
        let slack = 1e-7 * (self.hi - self.lo).length();
        let lo = self.lo - DVec3::splat(slack);
        let hi = self.hi + DVec3::splat(slack);
        let z_of = |p: DVec3| (p - view.eye).dot(view.f);
        if P::PERSPECTIVE {
            let e = view.eye;
            if e.cmplt(lo).any() || e.cmpgt(hi).any() {
                return;
            }
        } else {
            let mut zlo = f64::INFINITY;
            let mut zhi = f64::NEG_INFINITY;
            for cix in 0..8 {
                let p = DVec3::new(
                    if cix & 1 == 0 { lo.x } else { hi.x },
                    if cix & 2 == 0 { lo.y } else { hi.y },
                    if cix & 4 == 0 { lo.z } else { hi.z },
                );
                zlo = zlo.min(z_of(p));
                zhi = zhi.max(z_of(p));
            }
            if !(zlo <= 0.0 && zhi >= 0.0) {
                return;
            }
        }
        let full = [0, 0, view.width as u16 - 1, view.height as u16 - 1];
        for (ci, cell) in self.cells.iter().enumerate() {
            let p = cell.v.map(|v| self.pos[v as usize]);
            let hit = if P::PERSPECTIVE {
                contains_closed(&p, view.eye, slack)
            } else {
                let z = p.map(z_of);
                let (a, b) = z
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                        (a.min(x), b.max(x))
                    });
                a <= slack && b >= -slack
            };
            if !hit {
                continue;
            }
            if self.near.len() == self.near.capacity() {
                self.grows_pending += 1;
            }
            self.near.push(ci as u32);
            let bx = if P::PERSPECTIVE {
                full
            } else {
                let fv = cell.v.map(|v| self.fetch::<LAZY>(v, k, &mut c.verts));
                let mut b = [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ];
                for q in &fv {
                    let (pi, pj) = view.xy_to_pixel(q.x, q.y);
                    b = [b[0].min(pi), b[1].min(pj), b[2].max(pi), b[3].max(pj)];
                }
                pixel_range(b, view.width, view.height)
            };
            if self.near_box.len() == self.near_box.capacity() {
                self.grows_pending += 1;
            }
            self.near_box.push(bx);
        }
    }
}

impl Renderer {
    /// Whether `eye` lies exactly on an edge or a vertex of some cell (two or
    /// more of the cell's face planes through it, by the exact predicate,
    /// with the eye inside or on the cell).
    fn eye_on_skeleton(&self, eye: DVec3) -> bool {
        if eye.cmplt(self.lo).any() || eye.cmpgt(self.hi).any() {
            return false;
        }
        let c = |v: DVec3| robust::Coord3D {
            x: v.x,
            y: v.y,
            z: v.z,
        };
        self.cells.iter().any(|cell| {
            let p = cell.v.map(|v| self.pos[v as usize]);
            let lo = p.iter().fold(DVec3::INFINITY, |a, &b| a.min(b));
            let hi = p.iter().fold(DVec3::NEG_INFINITY, |a, &b| a.max(b));
            if eye.cmplt(lo).any() || eye.cmpgt(hi).any() {
                return false;
            }
            let mut zeros = 0;
            for (i, f) in LOCAL_FACES.iter().enumerate() {
                let o = robust::orient3d(c(p[f[0]]), c(p[f[1]]), c(p[f[2]]), c(eye));
                let opp = robust::orient3d(c(p[f[0]]), c(p[f[1]]), c(p[f[2]]), c(p[i]));
                if o == 0.0 {
                    zeros += 1;
                } else if (o > 0.0) != (opp > 0.0) {
                    return false;
                }
            }
            zeros >= 2
        })
    }
}

/// Whether `e` lies in the closed tetrahedron `p` (with slack), in f64.
fn contains_closed(p: &[DVec3; 4], e: DVec3, slack: f64) -> bool {
    for (i, f) in LOCAL_FACES.iter().enumerate() {
        let (a, b, c) = (p[f[0]], p[f[1]], p[f[2]]);
        let n = (b - a).cross(c - a);
        let len = n.length();
        if len == 0.0 {
            continue;
        }
        // Outward normal: the opposite vertex is behind it for positive cells.
        let d = n.dot(e - a) / len;
        let opp = n.dot(p[i] - a) / len;
        if opp < 0.0 && d > slack {
            return false;
        }
        if opp > 0.0 && d < -slack {
            return false;
        }
    }
    true
}

/// Inclusive pixel ranges `[i0, j0, i1, j1]` whose centres may lie in the
/// continuous pixel box `b` (one pixel of margin), or an empty box.
fn pixel_range(b: [f64; 4], w: u32, h: u32) -> [u16; 4] {
    if !(b[0] <= b[2] && b[1] <= b[3]) {
        return [1, 1, 0, 0];
    }
    let lo_i = (b[0] - 0.5).floor() - 1.0;
    let lo_j = (b[1] - 0.5).floor() - 1.0;
    let hi_i = (b[2] - 0.5).ceil() + 1.0;
    let hi_j = (b[3] - 0.5).ceil() + 1.0;
    if hi_i < 0.0 || hi_j < 0.0 || lo_i > (w - 1) as f64 || lo_j > (h - 1) as f64 {
        return [1, 1, 0, 0];
    }
    let cl = |v: f64, m: u32| v.clamp(0.0, (m - 1) as f64) as u16;
    [cl(lo_i, w), cl(lo_j, h), cl(hi_i, w), cl(hi_j, h)]
}

/// The pixel box of a boundary face, or an empty box when it faces away or
/// lies behind the eye. Faces crossing the eye plane are clipped to it.
fn face_box<P: Proj>(view: &View, p: &[FVert; 3], zmin: f64, w: u32, h: u32) -> [u16; 4] {
    let a = DVec3::new(p[0].x, p[0].y, p[0].z);
    let b = DVec3::new(p[1].x, p[1].y, p[1].z);
    let c = DVec3::new(p[2].x, p[2].y, p[2].z);
    let n = (b - a).cross(c - a);
    // Entering an outward face means its camera-space normal points along
    // the ray (the camera basis is left-handed). Cull only clear back faces;
    // the per-pixel exact test decides the rest.
    let facing = if P::PERSPECTIVE { n.dot(a) } else { n.z };
    let scale = n.length() * if P::PERSPECTIVE { a.length() } else { 1.0 };
    if facing < -1e-12 * scale {
        return [1, 1, 0, 0];
    }
    let mut bb = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |x: f64, y: f64| {
        let (pi, pj) = view.xy_to_pixel(x, y);
        bb = [bb[0].min(pi), bb[1].min(pj), bb[2].max(pi), bb[3].max(pj)];
    };
    if P::PERSPECTIVE {
        let pts = [a, b, c];
        if pts.iter().all(|q| q.z <= 0.0) {
            return [1, 1, 0, 0];
        }
        if pts.iter().all(|q| q.z <= zmin) {
            // In front of the eye but within `zmin` of its plane: its
            // projection is unbounded, so every pixel is a candidate; the
            // exact per-pixel test decides.
            return [0, 0, (w - 1) as u16, (h - 1) as u16];
        }
        // Clip the polygon to z >= zmin (Sutherland-Hodgman, one plane).
        for i in 0..3 {
            let (u, v) = (pts[i], pts[(i + 1) % 3]);
            if u.z > zmin {
                add(u.x / u.z, u.y / u.z);
            }
            if (u.z > zmin) != (v.z > zmin) {
                let t = (zmin - u.z) / (v.z - u.z);
                let q = u + (v - u) * t;
                add(q.x / zmin, q.y / zmin);
            }
        }
    } else {
        if a.z < 0.0 && b.z < 0.0 && c.z < 0.0 {
            return [1, 1, 0, 0];
        }
        add(a.x, a.y);
        add(b.x, b.y);
        add(c.x, c.y);
    }
    pixel_range(bb, w, h)
}

/// The walk state: the current cell, the slot of the vertex opposite the
/// entry face, and the entry face as a ray-oriented triple.
#[derive(Clone, Copy)]
struct Walk {
    cell: u32,
    slot: usize,
    id: [u32; 3],
    v: [FVert; 3],
    /// Sides `s(a,b)`, `s(b,c)`, `s(c,a)`, all positive.
    s: [Side; 3],
    t_in: f64,
    s_in: f64,
}

enum Outcome {
    Exit(f64),
    Done,
    Fail,
}

struct TileCtx<'a> {
    r: &'a Renderer,
    k: FrameK,
    tf: &'a TransferFunction,
    tiles_x: u32,
}

impl TileCtx<'_> {
    #[inline(always)]
    fn ray<P: Proj>(&self, i: u32, j: u32) -> Ray {
        let (x, y) = self.k.view.pixel_xy(i, j);
        Ray {
            x,
            y,
            t_scale: if P::PERSPECTIVE {
                (x * x + y * y + 1.0).sqrt()
            } else {
                1.0
            },
        }
    }

    /// Does `ray` enter through boundary face `fi`? Returns the entry depth.
    #[inline(always)]
    fn covers<P: Proj>(&self, ray: &Ray, f: &BFace, p: &[FVert; 3]) -> Option<f64> {
        let tol = self.k.tol;
        let s01 = side::<P>(ray, f.v[0], &p[0], f.v[1], &p[1], tol);
        if s01 <= 0.0 {
            return None;
        }
        let s12 = side::<P>(ray, f.v[1], &p[1], f.v[2], &p[2], tol);
        if s12 <= 0.0 {
            return None;
        }
        let s20 = side::<P>(ray, f.v[2], &p[2], f.v[0], &p[0], tol);
        if s20 <= 0.0 {
            return None;
        }
        // The same depth, bit for bit, as `near_start` computes for this face
        // from inside its cell, so a ray origin on the face is taken by
        // exactly one of the two.
        let (z, _) = hit_canonical(f.v, *p, [s01, s12, s20]);
        let t = z * ray.t_scale;
        (t > 0.0).then_some(t)
    }

    #[allow(clippy::too_many_arguments)]
    fn tile<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        tx: u32,
        ty: u32,
        step: u32,
        skip: u32,
        optics: O,
        sc: &mut Scratch,
        out: &SharedOut,
    ) {
        let r = self.r;
        let (w, h) = (self.k.view.width, self.k.view.height);
        let (x0, y0) = (tx * TILE, ty * TILE);
        let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
        let tile = (ty * self.tiles_x + tx) as usize;
        let out_base = (ty * r.tiles_x + tx) as usize * TILE_PX;
        let bin = &r.tile_faces[r.tile_start[tile] as usize..r.tile_start[tile + 1] as usize];
        let mut counted = 0u64;
        // The traced pixels: on the `step` grid and, for a refinement level,
        // not on the coarser `skip` grid already traced.
        // Step 0 means: the pixels marked in the sample mask.
        let masked = step == 0;
        let step = step.max(1);
        let first = |lo: u32| lo.div_ceil(step) * step;
        let traced = |i: u32, j: u32| {
            if masked {
                r.mask[(j * w + i) as usize] != 0
            } else {
                skip == 0 || i % skip != 0 || j % skip != 0
            }
        };
        // 1. Entry fragments of every (face, pixel) pair in the tile.
        sc.frags.clear();
        let cap = sc.frags.capacity();
        let mut overflow = false;
        'faces: for &fi in bin {
            let f = &r.bfaces[fi as usize];
            let b = r.face_box[fi as usize];
            let p = f.v.map(|v| r.fetch::<LAZY>(v, &self.k, &mut counted));
            let (jb, je) = (first((b[1] as u32).max(y0)), (b[3] as u32).min(y1 - 1));
            let (ib, ie) = (first((b[0] as u32).max(x0)), (b[2] as u32).min(x1 - 1));
            for j in (jb..=je).step_by(step as usize) {
                for i in (ib..=ie).step_by(step as usize) {
                    if !traced(i, j) {
                        continue;
                    }
                    let ray = self.ray::<P>(i, j);
                    if let Some(t) = self.covers::<P>(&ray, f, &p) {
                        if sc.frags.len() == cap {
                            overflow = true;
                            break 'faces;
                        }
                        let pix = ((j - y0) * TILE + (i - x0)) as u16;
                        sc.frags.push(Frag { t, face: fi, pix });
                    }
                }
            }
        }
        // 2. Per-pixel lists in one flat buffer: count, prefix sum, scatter,
        //    then order each short list by depth.
        let counts = &mut sc.count;
        counts.iter_mut().for_each(|c| *c = 0);
        if !overflow {
            for f in &sc.frags {
                counts[f.pix as usize + 1] += 1;
            }
            for i in 0..TILE_PX {
                counts[i + 1] += counts[i];
            }
            for f in &sc.frags {
                let slot = &mut counts[f.pix as usize];
                sc.sorted[*slot as usize] = *f;
                *slot += 1;
            }
            // counts[p] is now the end of pixel p's list; its start is the
            // previous pixel's end.
            let mut start = 0usize;
            for &end in counts.iter().take(TILE_PX) {
                insertion_sort(&mut sc.sorted[start..end as usize]);
                start = end as usize;
            }
        } else {
            sc.counters.fallbacks += 1;
        }
        // 3. Walk every traced pixel.
        let mut c = Counters::default();
        for j in (first(y0)..y1).step_by(step as usize) {
            for i in (first(x0)..x1).step_by(step as usize) {
                if !traced(i, j) {
                    continue;
                }
                c.rays += 1;
                let lp = ((j - y0) * TILE + (i - x0)) as usize;
                let ray = self.ray::<P>(i, j);
                let (start, end) = if overflow {
                    // Measured fallback: this pixel's entries alone.
                    let mut n = 0usize;
                    for &fi in bin {
                        let f = &r.bfaces[fi as usize];
                        let b = r.face_box[fi as usize];
                        if i < b[0] as u32 || i > b[2] as u32 || j < b[1] as u32 || j > b[3] as u32
                        {
                            continue;
                        }
                        let p = f.v.map(|v| r.fetch::<LAZY>(v, &self.k, &mut counted));
                        if let Some(t) = self.covers::<P>(&ray, f, &p) {
                            if n == sc.sorted.len() {
                                c.failures += 1;
                                break;
                            }
                            sc.sorted[n] = Frag {
                                t,
                                face: fi,
                                pix: lp as u16,
                            };
                            n += 1;
                        }
                    }
                    insertion_sort(&mut sc.sorted[..n]);
                    (0, n)
                } else {
                    let s = if lp == 0 { 0 } else { counts[lp - 1] as usize };
                    (s, counts[lp] as usize)
                };
                c.entries += (end - start) as u64;
                let v = self.trace::<P, O, LAZY>(
                    &ray,
                    i,
                    j,
                    &sc.sorted[start..end],
                    optics,
                    &mut c,
                    &mut counted,
                );
                out.write(out_base + lp, v);
            }
        }
        c.verts += counted;
        sc.counters.add(&c);
    }

    /// Integrate one ray through all its entries.
    #[allow(clippy::too_many_arguments)]
    fn trace<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        ray: &Ray,
        i: u32,
        j: u32,
        entries: &[Frag],
        optics: O,
        c: &mut Counters,
        counted: &mut u64,
    ) -> [f32; 4] {
        let r = self.r;
        let mut acc = optics.start();
        let mut cur = if r.near.is_empty() {
            None
        } else {
            self.near_start::<P, LAZY>(ray, i, j, counted)
        };
        let mut idx = 0usize;
        let mut t_last = f64::NEG_INFINITY;
        let mut entered = false;
        let delta = 1e-9 * self.k.diag;
        loop {
            let w = match cur.take() {
                Some(w) => w,
                None => {
                    while idx < entries.len() && entries[idx].t < t_last - delta {
                        idx += 1;
                    }
                    let Some(e) = entries.get(idx) else { break };
                    idx += 1;
                    let f = &r.bfaces[e.face as usize];
                    let p = f.v.map(|v| r.fetch::<LAZY>(v, &self.k, counted));
                    let tol = self.k.tol;
                    let s = [
                        side::<P>(ray, f.v[0], &p[0], f.v[1], &p[1], tol),
                        side::<P>(ray, f.v[1], &p[1], f.v[2], &p[2], tol),
                        side::<P>(ray, f.v[2], &p[2], f.v[0], &p[0], tol),
                    ];
                    let (_, s_in) = plucker::hit(&p[0], &p[1], &p[2], s[0], s[1], s[2]);
                    Walk {
                        cell: f.cell,
                        slot: f.slot as usize,
                        id: f.v,
                        v: p,
                        s,
                        t_in: e.t,
                        s_in,
                    }
                }
            };
            if entered {
                c.reentries += 1;
            }
            entered = true;
            match self.walk::<P, O, LAZY>(ray, w, &mut acc, optics, c, counted) {
                Outcome::Exit(t) => t_last = t,
                Outcome::Done => break,
                Outcome::Fail => {
                    c.failures += 1;
                    break;
                }
            }
        }
        if entered {
            c.rays_hit += 1;
        }
        optics.finish(&acc)
    }

    /// Walk from `w` until the ray leaves the mesh.
    #[inline(never)]
    fn walk<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        ray: &Ray,
        mut w: Walk,
        acc: &mut O::Acc,
        optics: O,
        c: &mut Counters,
        counted: &mut u64,
    ) -> Outcome {
        let r = self.r;
        let tol = self.k.tol;
        // Segments are counted here and added once on return.
        let mut steps = 0u32;
        let out = loop {
            steps += 1;
            if steps > self.k.step_limit {
                steps -= 1;
                break Outcome::Fail;
            }
            let cell = r.cells[w.cell as usize];
            if LAZY {
                let tag = &r.cell_tag[w.cell as usize];
                if tag.load(Ordering::Relaxed) != self.k.epoch
                    && tag.swap(self.k.epoch, Ordering::Relaxed) != self.k.epoch
                {
                    c.cells += 1;
                }
            }
            let vid = cell.v[w.slot];
            let v = r.fetch::<LAZY>(vid, &self.k, counted);
            // Sides of the edges from the new vertex to the entry triple.
            let sv = [
                side::<P>(ray, vid, &v, w.id[0], &w.v[0], tol),
                side::<P>(ray, vid, &v, w.id[1], &w.v[1], tol),
                side::<P>(ray, vid, &v, w.id[2], &w.v[2], tol),
            ];
            // The exit face is the other face the line passes through: the
            // one opposite triple vertex k, made of v and the other two.
            // Vertex k is replaced by v in place: the triple stays a
            // positive cycle, and only the two sides at slot k change.
            let opp;
            if sv[1] > 0.0 && sv[2] < 0.0 {
                opp = w.id[0];
                w.s[2] = -sv[2];
                w.s[0] = sv[1];
                w.id[0] = vid;
                w.v[0] = v;
            } else if sv[2] > 0.0 && sv[0] < 0.0 {
                opp = w.id[1];
                w.s[0] = -sv[0];
                w.s[1] = sv[2];
                w.id[1] = vid;
                w.v[1] = v;
            } else if sv[0] > 0.0 && sv[1] < 0.0 {
                opp = w.id[2];
                w.s[1] = -sv[1];
                w.s[2] = sv[0];
                w.id[2] = vid;
                w.v[2] = v;
            } else {
                steps -= 1;
                break Outcome::Fail;
            }
            let sum = w.s[0] + w.s[1] + w.s[2];
            let (t_out, s_out) = if sum < DEGENERATE {
                // All three sides too close to call: the ray lies in the
                // exit face's plane, where any depth along the overlap is the
                // crossing. Taking the entry depth keeps the ray's total length
                // (the next cell gets it) and never runs past the true exit.
                (w.t_in, w.s_in)
            } else {
                let (z, s_out) =
                    plucker::hit_sum(&w.v[0], &w.v[1], &w.v[2], w.s[0], w.s[1], w.s[2], sum);
                (z * ray.t_scale, s_out)
            };
            // Clip to the part in front of the ray origin.
            if t_out > 0.0 {
                let (t0, s0) = if w.t_in < 0.0 {
                    let u = -w.t_in / (t_out - w.t_in);
                    (0.0, w.s_in + (s_out - w.s_in) * u)
                } else {
                    (w.t_in, w.s_in)
                };
                optics.segment(acc, self.tf, s0, s_out, (t_out - t0).max(0.0));
            }
            if optics.done(acc) {
                break Outcome::Done;
            }
            // The cell slot of the vertex opposite the exit face.
            let jslot = (cell.v[1] == opp) as usize
                + 2 * (cell.v[2] == opp) as usize
                + 3 * (cell.v[3] == opp) as usize;
            let nb = cell.n[jslot];
            let t_next = t_out.max(w.t_in);
            if nb == NO_CELL {
                break Outcome::Exit(t_next);
            }
            w.cell = nb & ID_MASK;
            w.slot = (nb >> BACK_SHIFT) as usize;
            w.t_in = t_next;
            w.s_in = s_out;
        };
        c.segments += steps as u64;
        out
    }

    /// The walk state of a ray whose origin lies inside the mesh, or `None`.
    ///
    /// A cell holds the origin when the ray's line enters it at `t <= 0`
    /// (or within the eye-plane clip depth after it) and leaves it at `t > 0`. Face depths are computed canonically (vertices
    /// in id order), so neighbouring cells agree on a shared face and exactly
    /// one cell takes a ray whose origin lies on it.
    fn near_start<P: Proj, const LAZY: bool>(
        &self,
        ray: &Ray,
        i: u32,
        j: u32,
        counted: &mut u64,
    ) -> Option<Walk> {
        let r = self.r;
        let tol = self.k.tol;
        for (n, &ci) in r.near.iter().enumerate() {
            let b = r.near_box[n];
            if i < b[0] as u32 || i > b[2] as u32 || j < b[1] as u32 || j > b[3] as u32 {
                continue;
            }
            let cell = r.cells[ci as usize];
            let p = cell.v.map(|v| r.fetch::<LAZY>(v, &self.k, counted));
            let mut enter: Option<(usize, [Side; 3], f64, f64)> = None;
            let mut exit_t: Option<f64> = None;
            for (k, lf) in LOCAL_FACES.iter().enumerate() {
                let id = lf.map(|x| cell.v[x]);
                let q = lf.map(|x| p[x]);
                let s = [
                    side::<P>(ray, id[0], &q[0], id[1], &q[1], tol),
                    side::<P>(ray, id[1], &q[1], id[2], &q[2], tol),
                    side::<P>(ray, id[2], &q[2], id[0], &q[0], tol),
                ];
                if s.iter().all(|x| *x > 0.0) {
                    let (z, sv) = hit_canonical(id, q, [s[0], s[1], s[2]]);
                    enter = Some((k, s, z * ray.t_scale, sv));
                } else if s.iter().all(|x| *x < 0.0) {
                    // Reverse to a positive triple for the canonical depth.
                    let rid = [id[0], id[2], id[1]];
                    let rq = [q[0], q[2], q[1]];
                    let (z, _) = hit_canonical(rid, rq, [-s[2], -s[1], -s[0]]);
                    exit_t = Some(z * ray.t_scale);
                }
            }
            if let (Some((k, s, t_in, s_in)), Some(t_out)) = (enter, exit_t) {
                // A cell also takes a ray whose entry lies in front of the
                // origin by less than twice the eye-plane clip depth (in
                // camera z): an eye on (or just off) a boundary face sees
                // that face edge-on, and the projection bins only the part
                // beyond the clip depth, so the entry lists cannot be relied
                // on to hold it. If the entry
                // list has the same face too, the walk skips it (it lies
                // behind the exit depth).
                if t_in <= 2.0 * ZMIN * self.k.diag * ray.t_scale && t_out > 0.0 {
                    let lf = LOCAL_FACES[k];
                    return Some(Walk {
                        cell: ci,
                        slot: k,
                        id: lf.map(|x| cell.v[x]),
                        v: lf.map(|x| p[x]),
                        s,
                        t_in,
                        s_in,
                    });
                }
            }
        }
        None
    }
}

/// [`plucker::hit`] with the sum taken in vertex-id order, so that both cells
/// of a face get bit-identical depths.
fn hit_canonical(id: [u32; 3], v: [FVert; 3], s: [f64; 3]) -> (f64, f64) {
    // Weight of vertex k is the side of the edge opposite it.
    let mut wv = [
        (id[0], s[1], v[0]),
        (id[1], s[2], v[1]),
        (id[2], s[0], v[2]),
    ];
    wv.sort_unstable_by_key(|x| x.0);
    let sum = wv[0].1 + wv[1].1 + wv[2].1;
    if sum > 0.0 {
        (
            (wv[0].1 * wv[0].2.z + wv[1].1 * wv[1].2.z + wv[2].1 * wv[2].2.z) / sum,
            (wv[0].1 * wv[0].2.s + wv[1].1 * wv[1].2.s + wv[2].1 * wv[2].2.s) / sum,
        )
    } else {
        (
            (wv[0].2.z + wv[1].2.z + wv[2].2.z) / 3.0,
            (wv[0].2.s + wv[1].2.s + wv[2].2.s) / 3.0,
        )
    }
}

#[inline]
fn insertion_sort(v: &mut [Frag]) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && (v[j - 1].t > x.t || (v[j - 1].t == x.t && v[j - 1].face > x.face)) {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

#[cfg(test)]
mod tests {
    use super::camera::Projection;
    use super::*;
    use crate::{Field, MeshParts};
    use glam::Vec3;

    fn grid(n: usize) -> Mesh {
        let dims = [n + 1; 3];
        let mut positions = Vec::new();
        for k in 0..=n {
            for j in 0..=n {
                for i in 0..=n {
                    positions.push(Vec3::new(i as f32, j as f32, k as f32) / n as f32);
                }
            }
        }
        let s = positions.iter().map(|p| p.x + 2.0 * p.y).collect();
        Mesh::new(MeshParts {
            positions,
            tets: crate::structured::split(dims),
            fields: vec![Field::new("s", s)],
            warnings: vec![],
        })
        .unwrap()
    }

    fn scene(camera: Camera, q: Quantity) -> Scene {
        Scene {
            camera,
            tf: TransferFunction::from_points(&[[0.0, 1.0, 1.0, 1.0, 1.0]]).unwrap(),
            optics: OpticsKind::EmissionAbsorption,
            quantity: q,
            eps: None,
        }
    }

    #[test]
    fn axis_aligned_thickness_is_exact() {
        let m = grid(4);
        let mut r = Renderer::new(
            &m,
            RenderOptions {
                max_width: 64,
                max_height: 64,
                ..Default::default()
            },
        )
        .unwrap();
        // Looking down -z at the unit cube, pixel centres on grid lines.
        let cam = Camera {
            eye: [0.5, 0.5, 3.0],
            target: [0.5, 0.5, 0.0],
            up: [0.0, 1.0, 0.0],
            projection: Projection::Orthographic { height: 2.0 },
        };
        let st = r.render(&scene(cam, Quantity::Thickness), 32, 32).unwrap();
        assert_eq!(st.walk_failures, 0);
        let mut inside = 0;
        for j in 0..32 {
            for i in 0..32 {
                let v = r.view_ray_xy(&cam, 32, 32, i, j);
                let t = r.pixel(i, j)[0] as f64;
                let expect = if (0.0..=1.0).contains(&v.0) && (0.0..=1.0).contains(&v.1) {
                    1.0
                } else {
                    0.0
                };
                // Edge pixels of the cube are silhouettes: either value.
                let on_edge = v.0 == 0.0 || v.0 == 1.0 || v.1 == 0.0 || v.1 == 1.0;
                if !on_edge {
                    assert!(
                        (t - expect).abs() < 1e-6,
                        "pixel {i},{j} at {v:?}: {t} vs {expect}"
                    );
                    inside += (expect > 0.0) as usize;
                }
            }
        }
        assert!(inside > 100);
        let st = r.render(&scene(cam, Quantity::Crossings), 32, 32).unwrap();
        assert_eq!(st.walk_failures, 0);
    }

    fn ea_scene(camera: Camera) -> Scene {
        Scene {
            camera,
            tf: TransferFunction::from_points(&[
                [0.0, 0.2, 0.4, 1.0, 0.5],
                [3.0, 1.0, 0.5, 0.1, 4.0],
            ])
            .unwrap(),
            optics: OpticsKind::EmissionAbsorption,
            quantity: Quantity::Color,
            eps: None,
        }
    }

    fn persp() -> Camera {
        Camera {
            eye: [2.2, 1.7, 1.4],
            target: [0.5, 0.5, 0.5],
            up: [0.0, 0.0, 1.0],
            projection: Projection::Perspective { fov_y_deg: 35.0 },
        }
    }

    fn bits(r: &Renderer) -> Vec<[u32; 4]> {
        r.image().iter().map(|p| p.map(f32::to_bits)).collect()
    }

    /// A renderer for a 5^3 grid at `w x h`, its scene, and the exact frame's bits.
    fn with_exact(w: u32, h: u32) -> (Renderer, Scene, Vec<[u32; 4]>) {
        let opts = RenderOptions {
            max_width: w,
            max_height: h,
            ..Default::default()
        };
        let mut r = Renderer::new(&grid(5), opts).unwrap();
        let sc = ea_scene(persp());
        r.render(&sc, w, h).unwrap();
        let exact = bits(&r);
        (r, sc, exact)
    }

    #[test]
    fn block_anytime_is_block_when_not_cut_and_twice_the_block_when_cut_at_once() {
        let (w, h) = (61, 47);
        let (mut r, sc, _) = with_exact(w, h);
        for p in [1u32, 2, 3, 4] {
            for recon in [Reconstruct::Nearest, Reconstruct::Bilinear] {
                r.render_mode(
                    &sc,
                    w,
                    h,
                    Mode::Block {
                        p,
                        reconstruct: recon,
                    },
                )
                .unwrap();
                let block = bits(&r);
                let far = Instant::now() + std::time::Duration::from_secs(3600);
                let st = r
                    .render_mode(
                        &sc,
                        w,
                        h,
                        Mode::BlockAnytime {
                            p,
                            deadline: far,
                            reconstruct: recon,
                            resume: false,
                        },
                    )
                    .unwrap();
                assert!(!st.cut);
                assert_eq!(
                    bits(&r),
                    block,
                    "p {p} {recon:?}: not cut = the block frame"
                );
                assert_eq!(
                    st.samples,
                    u64::from(w.div_ceil(p)) * u64::from(h.div_ceil(p))
                );
            }
            // A deadline already past: only the 4p grid (the floor) is
            // traced, and the missing samples are bilinear in it, so with
            // bilinear reconstruction the frame is block 4p's (a bilinear
            // function is bilinear on every sub-cell). Block 4p itself is
            // the bilinear reconstruction of the 4p grid.
            r.render_mode(
                &sc,
                w,
                h,
                Mode::Block {
                    p: 1,
                    reconstruct: Reconstruct::Bilinear,
                },
            )
            .unwrap();
            r.reconstruct(4 * p, Reconstruct::Bilinear);
            let coarse = r.image().to_vec();
            let st = r
                .render_mode(
                    &sc,
                    w,
                    h,
                    Mode::BlockAnytime {
                        p,
                        deadline: Instant::now(),
                        reconstruct: Reconstruct::Bilinear,
                        resume: false,
                    },
                )
                .unwrap();
            assert!(st.cut, "p {p}");
            assert_eq!(
                st.samples,
                u64::from(w.div_ceil(4 * p)) * u64::from(h.div_ceil(4 * p))
            );
            let worst = r
                .image()
                .iter()
                .zip(&coarse)
                .flat_map(|(a, b)| (0..4).map(move |c| (a[c] - b[c]).abs()))
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-5, "p {p}: {worst}");
        }
    }

    #[test]
    fn resumed_block_anytime_frames_trace_each_sample_once_and_end_as_the_block_frame() {
        let (w, h) = (61, 47);
        // Two workers: each frame of a run past its deadline traces at most
        // two of the 36 (level, tile) items, so the run takes many frames.
        let opts = RenderOptions {
            max_width: w,
            max_height: h,
            threads: 2,
            ..Default::default()
        };
        let mut r = Renderer::new(&grid(5), opts).unwrap();
        let sc = ea_scene(persp());
        let ntiles = (w.div_ceil(TILE) * h.div_ceil(TILE)) as usize;
        let frame = |r: &mut Renderer, p: u32, resume: bool, sc: &Scene| {
            r.render_mode(
                sc,
                w,
                h,
                Mode::BlockAnytime {
                    p,
                    deadline: Instant::now(),
                    reconstruct: Reconstruct::Bilinear,
                    resume,
                },
            )
            .unwrap()
        };
        for p in [1u32, 2, 3] {
            r.render_mode(
                &sc,
                w,
                h,
                Mode::Block {
                    p,
                    reconstruct: Reconstruct::Bilinear,
                },
            )
            .unwrap();
            let block = bits(&r);
            // The image on screen when the run starts: a coarser block.
            r.render_mode(
                &sc,
                w,
                h,
                Mode::Block {
                    p: p + 2,
                    reconstruct: Reconstruct::Bilinear,
                },
            )
            .unwrap();
            let before = bits(&r);
            assert_ne!(before, block);
            // Nothing to resume after a block frame: it starts over, and
            // in a run even the floor (12 items) is cut; a cut frame of a
            // run leaves the image on screen alone.
            let first = frame(&mut r, p, true, &sc);
            assert!(first.cut && !first.resumed && first.step == 0, "p {p}");
            assert_eq!(bits(&r), before, "p {p}: the image stays");
            let mut traced = first.samples;
            let mut transformed = first.vertices_transformed;
            let mut frames = 0;
            let last = loop {
                // Deadlines already past: each frame traces what it owes.
                let st = frame(&mut r, p, true, &sc);
                assert!(st.resumed, "p {p}");
                if st.cut {
                    assert_eq!(bits(&r), before, "p {p}: the image stays");
                }
                traced += st.samples;
                transformed += st.vertices_transformed;
                frames += 1;
                assert!(frames <= 3 * ntiles, "p {p}: the run does not end");
                if !st.cut {
                    break st;
                }
            };
            assert!(frames >= ntiles, "p {p}: {frames} resumed frames");
            // Resumed frames reuse the projection and the transformed
            // vertices: each is transformed at most once in the whole run.
            assert!(
                transformed <= r.verts.len() as u64,
                "p {p}: {transformed} transforms of {} vertices",
                r.verts.len()
            );
            assert!(!last.cut);
            assert_eq!(
                traced,
                u64::from(w.div_ceil(p)) * u64::from(h.div_ceil(p)),
                "p {p}: every sample of the p grid once"
            );
            assert_eq!(bits(&r), block, "p {p}: the finished run is block p");
            // A finished run resumed traces nothing and stays block p.
            let st = frame(&mut r, p, true, &sc);
            assert!(st.resumed && !st.cut && st.samples == 0, "p {p}");
            assert_eq!(bits(&r), block);
        }
        // A run of p after a finished run of 2p or 4p on the same view
        // starts from that run's samples: it traces only the rest of the p
        // grid, and ends as block p.
        let grid = |q: u32| u64::from(w.div_ceil(q)) * u64::from(h.div_ceil(q));
        for (q, p) in [(2u32, 1u32), (4, 1), (6, 3), (3, 1)] {
            r.render_mode(
                &sc,
                w,
                h,
                Mode::Block {
                    p,
                    reconstruct: Reconstruct::Bilinear,
                },
            )
            .unwrap();
            let block = bits(&r);
            // Frames of a run until it ends: whether the first continued
            // something, and what the run traced; after each frame, what is
            // left is what the run has not traced of `total`.
            let mut run = |p: u32, total: u64| {
                let mut traced = 0;
                let mut first = None;
                loop {
                    let st = frame(&mut r, p, true, &sc);
                    first.get_or_insert(st.resumed);
                    traced += st.samples;
                    assert_eq!(st.left, total - traced, "run of {p}");
                    if !st.cut {
                        break (first == Some(true), traced);
                    }
                }
            };
            let (resumed, traced) = run(q, grid(q));
            assert!(!resumed && traced == grid(q), "run of {q}");
            if q % (2 * p) == 0 && q <= 4 * p {
                let (resumed, traced) = run(p, grid(p) - grid(q));
                assert!(resumed, "{q} then {p}");
                assert_eq!(traced, grid(p) - grid(q), "{q} then {p}");
            } else {
                // Block 3 then 1: the grids of the runs do not nest.
                let (resumed, traced) = run(p, grid(p));
                assert!(!resumed && traced == grid(p), "{q} then {p}");
            }
            assert_eq!(bits(&r), block, "{q} then {p}: block {p}");
        }
        // Another block size or another view starts over.
        frame(&mut r, 2, false, &sc);
        assert!(!frame(&mut r, 3, true, &sc).resumed);
        let mut moved = sc.clone();
        moved.camera.eye[0] += 0.05;
        assert!(!frame(&mut r, 3, true, &moved).resumed);
        // So does any other kind of frame in between.
        r.render(&moved, w, h).unwrap();
        assert!(!frame(&mut r, 3, true, &moved).resumed);
    }

    #[test]
    fn block_one_is_exact_bit_for_bit() {
        let (mut r, sc, exact) = with_exact(61, 47);
        for recon in [Reconstruct::Nearest, Reconstruct::Bilinear] {
            let st = r
                .render_mode(
                    &sc,
                    61,
                    47,
                    Mode::Block {
                        p: 1,
                        reconstruct: recon,
                    },
                )
                .unwrap();
            assert_eq!(bits(&r), exact);
            assert_eq!(st.samples, 61 * 47);
        }
        // Coarser blocks trace one ray per block.
        let st = r
            .render_mode(
                &sc,
                61,
                47,
                Mode::Block {
                    p: 3,
                    reconstruct: Reconstruct::Nearest,
                },
            )
            .unwrap();
        assert_eq!(st.samples, 61u64.div_ceil(3) * 47u64.div_ceil(3));
        assert!(r
            .render_mode(
                &sc,
                61,
                47,
                Mode::Block {
                    p: 10,
                    reconstruct: Reconstruct::Nearest
                }
            )
            .is_err());
    }

    #[test]
    fn progressive_refinement_ends_exact_tracing_each_pixel_once() {
        let (mut r, sc, exact) = with_exact(70, 45);
        let mut total = 0;
        let mut steps = Vec::new();
        for n in 0..6 {
            let st = r
                .render_mode(
                    &sc,
                    70,
                    45,
                    Mode::Refine {
                        restart: n == 0,
                        reconstruct: Reconstruct::Bilinear,
                    },
                )
                .unwrap();
            total += st.samples;
            steps.push(st.step);
        }
        assert_eq!(steps, [8, 4, 2, 1, 1, 1]);
        assert_eq!(total, 70 * 45);
        assert_eq!(bits(&r), exact);
    }

    #[test]
    fn anytime_frames_are_full_images() {
        let (mut r, sc, exact) = with_exact(64, 64);
        // A deadline already past: the floor level only, reconstructed.
        let st = r
            .render_mode(
                &sc,
                64,
                64,
                Mode::Anytime {
                    deadline: Instant::now(),
                    restart: true,
                    reconstruct: Reconstruct::Bilinear,
                },
            )
            .unwrap();
        assert!(st.cut);
        assert_eq!(st.step, 8);
        assert_eq!(st.samples, 8 * 8);
        // Every pixel is set from the samples: opaque where the cube is.
        assert!(r.image().iter().filter(|p| p[3] > 0.0).count() > 64 * 64 / 4);
        // An ample deadline reaches the exact image.
        let far = Instant::now() + std::time::Duration::from_secs(60);
        let st = r
            .render_mode(
                &sc,
                64,
                64,
                Mode::Anytime {
                    deadline: far,
                    restart: true,
                    reconstruct: Reconstruct::Nearest,
                },
            )
            .unwrap();
        assert!(!st.cut);
        assert_eq!(st.step, 1);
        assert_eq!(bits(&r), exact);
    }

    #[test]
    fn reconstruction_is_exact_for_constants_and_ramps() {
        let m = grid(2);
        let opts = RenderOptions {
            max_width: 50,
            max_height: 40,
            ..Default::default()
        };
        let mut r = Renderer::new(&m, opts).unwrap();
        r.width = 50;
        r.height = 40;
        let ramp = |i: u32, j: u32| {
            [
                0.25,
                i as f32 * 0.01,
                j as f32 * 0.02,
                0.5 + 0.003 * (i + j) as f32,
            ]
        };
        for j in 0..40 {
            for i in 0..50 {
                let (tx, ty) = (i / TILE, j / TILE);
                let t = (ty * r.tiles_x + tx) as usize;
                r.image[t * TILE_PX + ((j % TILE) * TILE + i % TILE) as usize] = ramp(i, j);
            }
        }
        for q in [2u32, 3, 4, 7, 8] {
            r.reconstruct(q, Reconstruct::Bilinear);
            let (li, lj) = ((50 - 1) / q * q, (40 - 1) / q * q);
            for j in 0..=lj {
                for i in 0..=li {
                    let (got, want) = (r.pixel(i, j), ramp(i, j));
                    for ch in 0..4 {
                        assert!(
                            (got[ch] - want[ch]).abs() < 1e-5,
                            "q {q} at {i},{j}: {got:?} vs {want:?}"
                        );
                    }
                }
            }
            r.reconstruct(q, Reconstruct::Nearest);
            // Nearest reproduces the channel that is constant everywhere.
            assert!(r.image().iter().all(|p| p[0] == 0.25));
        }
    }

    impl Renderer {
        fn view_ray_xy(&self, cam: &Camera, w: u32, h: u32, i: u32, j: u32) -> (f64, f64) {
            let (o, _) = cam.view(w, h).unwrap().ray(i, j);
            (o.x, o.y)
        }
    }
}
