//! What a frame did: the public [`FrameStats`] and the per-worker
//! [`Counters`] they are summed from (plain integers a worker bumps in its
//! own scratch, added up once after the tiles, so the hot loop shares no
//! counter between threads).

/// What one frame did and where its time went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Pixels in the frame (`width * height`).
    pub pixels: u64,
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
    pub rays_traced: u64,
    /// Spacing of the finest sample grid complete after this frame: 1 is the
    /// exact image, `p` a block image.
    pub step: u32,
    /// Whether an anytime frame was cut off by its deadline.
    pub cut: bool,
    /// Whether a [`Mode::BlockAnytime`](super::Mode::BlockAnytime) frame with `resume` continued the
    /// previous frame's run, or built on its finished one (a run of `p`
    /// after a run of `2p` or `4p` on the same view, whose samples are this
    /// run's first levels); false: it started over.
    pub resumed: bool,
    /// After a [`Mode::BlockAnytime`](super::Mode::BlockAnytime) frame: rays its run has still to
    /// trace (0 when it was not cut).
    pub rays_left: u64,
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

/// Event counts of one worker (or of the projection), summed into [`FrameStats`].
#[derive(Default, Clone, Copy)]
pub(crate) struct Counters {
    pub(crate) rays_hit: u64,
    pub(crate) segments: u64,
    pub(crate) entries: u64,
    pub(crate) reentries: u64,
    pub(crate) verts: u64,
    pub(crate) cells: u64,
    pub(crate) failures: u64,
    pub(crate) fallbacks: u64,
    pub(crate) rays_traced: u64,
}

impl Counters {
    pub(crate) fn add(&mut self, o: &Counters) {
        self.rays_hit += o.rays_hit;
        self.segments += o.segments;
        self.entries += o.entries;
        self.reentries += o.reentries;
        self.verts += o.verts;
        self.cells += o.cells;
        self.failures += o.failures;
        self.fallbacks += o.fallbacks;
        self.rays_traced += o.rays_traced;
    }
}
