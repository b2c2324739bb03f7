//! [`FrameController`]: anything that decides frames, the
//! [`Scheduler`] or a baseline rule ([`baseline`](crate::baseline)), so
//! that the host's replay and the simulation drive them alike.

use crate::{Decision, Outcome, Scheduler, Ticks};

/// Anything that decides frames: the scheduler, or a baseline rule.
pub trait FrameController {
    /// Decide the frame beginning at `now`.
    fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision;
    /// The frame begun last ended at `now` with `outcome`.
    fn end_frame(&mut self, now: Ticks, outcome: &Outcome);
}

impl FrameController for Scheduler {
    fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision {
        Scheduler::begin_frame(self, now, moving)
    }
    fn end_frame(&mut self, now: Ticks, outcome: &Outcome) {
        // The runner keeps its own records; a missing begin cannot happen
        // here.
        let _ = Scheduler::end_frame(self, now, *outcome);
    }
}
