//! The renderer's public vocabulary: what a frame renders ([`Scene`]), how
//! the renderer is built ([`RenderOptions`]), what one call traces
//! ([`Mode`]) and what can go wrong ([`RenderError`]).

use super::camera::{Camera, CameraError};
use super::cells::MAX_CELLS;
use super::tf::TransferFunction;
use std::time::Instant;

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

/// What a frame's reconstruction writes ([`Renderer::set_output`](super::Renderer::set_output)).
///
/// The display image is what a window shows: 8-bit RGBA, row-major, each
/// pixel `[r, g, b, 255]` with `r = round(255 clamp(C + (1 - A) bg))`
/// ([`display_rgba8`](super::metrics::display_rgba8)), bit for bit what
/// [`display8`](super::metrics::display8) makes of the raw image. The raw
/// image is the `(C, A)` values (or the quantity in R) that EXR output,
/// image comparison and the diagnostics read. A frame makes only what is
/// asked for: a frame loop that shows its frames asks for the display
/// image alone and never touches an `f32` image of the full size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Output {
    /// The raw image only ([`Renderer::image`](super::Renderer::image)); the default.
    Raw,
    /// The display image only ([`Renderer::display_image`](super::Renderer::display_image)), over
    /// `background`.
    Display {
        /// Background RGB in `[0, 1]`.
        background: [f32; 3],
    },
    /// Both images.
    Both {
        /// Background RGB of the display image.
        background: [f32; 3],
    },
}

impl Output {
    /// Whether frames make the raw image.
    pub fn raw(self) -> bool {
        !matches!(self, Output::Display { .. })
    }

    /// The display image's background, when frames make it.
    pub fn display(self) -> Option<[f32; 3]> {
        match self {
            Output::Raw => None,
            Output::Display { background } | Output::Both { background } => Some(background),
        }
    }
}

/// What one call to [`Renderer::render_mode`](super::Renderer::render_mode) traces.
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
    /// the same `p`, camera view and shading (transfer function, optics,
    /// quantity, `eps` and scalars all unchanged), or, when the previous run
    /// was of `2p` or `4p` on this view and shading and finished, starts
    /// from that run's samples (its grid is this one's
    /// first levels); else it starts over. [`FrameStats::resumed`](super::FrameStats::resumed) says
    /// which, and [`FrameStats::rays_left`](super::FrameStats::rays_left) what the run has still to trace.
    /// A continuing frame reuses the previous frame's projection and traces
    /// only the (level, tile) items the run has not. In a run even the floor
    /// may be cut, but each worker traces one item before it looks at the
    /// deadline, so a run always ends. A cut frame of a run leaves the image
    /// as it was ([`FrameStats::step`](super::FrameStats::step) 0) and skips the fill, and the frame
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
    /// new view; a changed shading (transfer function, optics, quantity,
    /// `eps`, scalars) starts over by itself.
    Refine {
        /// Start over (a new view).
        restart: bool,
        /// Reconstruction of the levels not yet complete.
        reconstruct: Reconstruct,
    },
    /// Trace only the pixels marked in the sample mask ([`Renderer::mask_mut`](super::Renderer::mask_mut)),
    /// and leave reconstruction to the caller ([`Renderer::samples_at`](super::Renderer::samples_at)):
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

/// The largest image side a renderer takes ([`RenderOptions::max_width`]
/// and `max_height`): below `2^16`, so that pixel coordinates fit the face
/// boxes' `u16` and the sample store's exact division.
pub const MAX_SIDE: u32 = 16384;

/// Whether a `w x h` image is one a renderer can take: each side in
/// `1..=MAX_SIDE`.
pub fn size_in_range(w: u32, h: u32) -> bool {
    let sides = 1..=MAX_SIDE;
    sides.contains(&w) && sides.contains(&h)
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
    #[error("mesh too large for the renderer: {0} tetrahedra (at most {MAX_CELLS})")]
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
    /// A capacity (`RenderOptions::max_width`, `max_height`) outside
    /// `1..=MAX_SIDE`.
    #[error("renderer capacity {w}x{h}: each side must be in 1..={MAX_SIDE}")]
    Capacity {
        /// Asked capacity width.
        w: u32,
        /// Asked capacity height.
        h: u32,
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
