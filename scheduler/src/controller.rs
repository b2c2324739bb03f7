//! [`FrameController`]: anything that decides frames, the
//! [`Scheduler`] or a baseline rule ([`baseline`](crate::baseline)), so
//! that the host's replay and the simulation drive them alike.

use crate::{Decision, FrameRecord, Outcome, SchedError, Scheduler, Ticks};

/// Anything that decides frames: the scheduler, or a baseline rule. Each
/// keeps a [`FrameLog`](crate::FrameLog) of its frames and hands back the
/// record of every frame that ends, so a caller keeps no record of its own.
pub trait FrameController {
    /// Decide the frame beginning at `now`; `moving` says whether the
    /// camera moved since the last frame.
    fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision;
    /// The frame begun last ended at `now` with `outcome`: learn from it
    /// and return its record ([`SchedError::NoFrameInProgress`] if no frame
    /// was begun).
    fn end_frame(&mut self, now: Ticks, outcome: &Outcome) -> Result<FrameRecord, SchedError>;
}

impl FrameController for Scheduler {
    fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision {
        Scheduler::begin_frame(self, now, moving)
    }
    fn end_frame(&mut self, now: Ticks, outcome: &Outcome) -> Result<FrameRecord, SchedError> {
        Scheduler::end_frame(self, now, *outcome)
    }
}
