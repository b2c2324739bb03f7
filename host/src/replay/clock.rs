//! The replay's time: the scheduler's ticks and the instant the renderer's
//! deadlines count from, read together at the start of a frame, so that a
//! test can run the loop on the scheduler's mock clock and force every
//! deadline to have passed (the cut is then certain, not a matter of the
//! machine's speed).

use std::time::Instant;
use tetcast_scheduler::{Clock, MonotonicClock, Outcome, Ticks};

/// The start of a frame.
#[derive(Clone, Copy, Debug)]
pub struct FrameStart {
    /// The clock's reading.
    pub at: Ticks,
    /// The instant the frame's renderer deadline counts from.
    pub instant: Instant,
}

/// Where the replay loop reads its time.
pub trait FrameClock {
    /// A frame begins.
    fn begin(&self) -> FrameStart;
    /// The frame begun at `at`, which did `outcome`, has been rendered:
    /// the reading at its end.
    fn end(&self, at: Ticks, outcome: &Outcome) -> Ticks;
}

/// The monotonic clock: frames take the time they take.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallClock(MonotonicClock);

impl FrameClock for WallClock {
    fn begin(&self) -> FrameStart {
        FrameStart {
            at: self.0.now(),
            instant: Instant::now(),
        }
    }

    fn end(&self, _at: Ticks, _outcome: &Outcome) -> Ticks {
        self.0.now()
    }
}

/// For tests: a frame takes `base` plus `per_ray` for each ray its outcome
/// reports, on the scheduler's mock clock, and every renderer deadline has
/// passed when the frame begins (its instant is a second ago), so every
/// frame with a deadline is cut as soon as the renderer looks.
#[cfg(test)]
pub struct RayClock {
    /// The mock clock the scheduler reads.
    pub clock: tetcast_scheduler::MockClock,
    /// What every frame takes.
    pub base: Ticks,
    /// What each ray takes, nanoseconds.
    pub per_ray_ns: u64,
}

#[cfg(test)]
impl FrameClock for RayClock {
    fn begin(&self) -> FrameStart {
        let now = Instant::now();
        FrameStart {
            at: self.clock.now(),
            instant: now
                .checked_sub(std::time::Duration::from_secs(1))
                .unwrap_or(now),
        }
    }

    fn end(&self, at: Ticks, outcome: &Outcome) -> Ticks {
        let rays = Ticks(outcome.rays.saturating_mul(self.per_ray_ns));
        self.clock.set(at + self.base + rays);
        self.clock.now()
    }
}
