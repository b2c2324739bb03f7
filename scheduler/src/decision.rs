//! What the controller tells the host each frame ([`Decision`]: a full
//! frame, a refinement step or nothing) and what the host reports back
//! ([`Outcome`]).

use crate::{Config, Ticks};

/// A full frame to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderFrame {
    /// The configuration, with a deadline if the rule makes anytime frames
    /// ([`Rule::anytime`](crate::Rule::anytime)).
    pub config: Config,
    /// Its index in the [`ConfigSet`](crate::ConfigSet).
    pub index: usize,
    /// Rays it traces.
    pub rays: u64,
    /// Predicted time (None on a cold start).
    pub predicted: Option<Ticks>,
    /// A probe: one frame of a little-measured configuration, to learn its
    /// cost (see [`ControllerParams::probe_share`](crate::ControllerParams::probe_share)); the controller returns
    /// to its choice afterwards unless the probe showed a better fit.
    pub probe: bool,
}

/// One refinement step on a still camera.
///
/// The host keeps the image on screen and works towards `target`:
///
/// * `base: Some(b)`, `resume: false`: progressive samples. The image of
///   `b` (same level, coarser block) is on screen; trace the samples of
///   `target`'s finer block grid that `b` lacks (`rays` of them, as the
///   scheduler counts: `rays(target) − rays(b)`; a host whose grids do not
///   nest may re-trace some), then show the result.
/// * `base: None`, `resume: false`: a finer level. Render `target` from
///   scratch (level setup and all its `rays`), keeping the old image on
///   screen until it is complete.
/// * `resume: true`: the previous frame of this step (or the last moving
///   frame, if it was cut) stopped at its deadline; continue it, tracing the
///   `rays` still missing.
///
/// Every step carries `target.deadline`; the host cuts the frame there and
/// reports how many rays it traced. A step left incomplete is resumed on
/// the next still frame; when the camera moves, it is abandoned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineStep {
    /// The image being built, with the step's deadline.
    pub target: Config,
    /// Its index in the [`ConfigSet`](crate::ConfigSet).
    pub target_index: usize,
    /// The finished image the step adds samples to, if any.
    pub base: Option<Config>,
    /// Rays still to trace for this step.
    pub rays: u64,
    /// Whether this continues a step cut in an earlier frame.
    pub resume: bool,
    /// Predicted time for all `rays`.
    pub predicted: Option<Ticks>,
}

/// What to do this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    /// Render a full frame.
    Render(RenderFrame),
    /// Refine the still image.
    Refine(RefineStep),
    /// The final image is on screen; render nothing.
    Idle,
}

impl Decision {
    /// The configuration rendered or refined towards.
    pub fn config(&self) -> Option<Config> {
        match self {
            Decision::Render(r) => Some(r.config),
            Decision::Refine(s) => Some(s.target),
            Decision::Idle => None,
        }
    }
    /// The predicted time.
    pub fn predicted(&self) -> Option<Ticks> {
        match self {
            Decision::Render(r) => r.predicted,
            Decision::Refine(s) => s.predicted,
            Decision::Idle => None,
        }
    }
    /// The deadline the host must cut the frame at, if any.
    pub fn deadline(&self) -> Option<Ticks> {
        self.config().and_then(|c| c.deadline)
    }
    /// Rays the frame should trace (if not cut).
    pub fn rays(&self) -> u64 {
        match self {
            Decision::Render(r) => r.rays,
            Decision::Refine(s) => s.rays,
            Decision::Idle => 0,
        }
    }
}

/// What the host reports when a frame is done.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Outcome {
    /// Rays actually traced.
    pub rays: u64,
    /// The frame was stopped at its deadline (possibly short of its rays).
    pub cut: bool,
}

impl Outcome {
    /// A frame that traced all `rays`.
    pub fn complete(rays: u64) -> Outcome {
        Outcome { rays, cut: false }
    }
    /// A frame cut at its deadline after `rays`.
    pub fn cut(rays: u64) -> Outcome {
        Outcome { rays, cut: true }
    }
}
