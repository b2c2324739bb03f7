//! Time: [`Ticks`] (nanoseconds, for instants and durations alike) and the
//! [`Clock`] the scheduler reads them from: [`MonotonicClock`] (with the
//! `std` feature) or [`MockClock`], which tests and simulations advance by
//! hand so that every run is deterministic.
//!
//! ```
//! use tetcast_scheduler::{Clock, MockClock, Ticks};
//! let clock = MockClock::new();
//! let t0 = clock.now();
//! clock.advance(Ticks::from_millis(33));
//! assert_eq!(clock.now() - t0, Ticks::from_micros(33_000));
//! ```

use core::cell::Cell;
use core::ops::{Add, AddAssign, Sub};

/// A time or duration in nanosecond ticks.
///
/// One type for both instants (ticks since the clock's origin) and durations
/// keeps the arithmetic simple; subtraction saturates at zero so that a clock
/// read out of order never produces a huge wrapped duration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Ticks(pub u64);

impl Ticks {
    /// Zero ticks.
    pub const ZERO: Ticks = Ticks(0);
    /// Ticks per second.
    pub const PER_SECOND: u64 = 1_000_000_000;

    /// From nanoseconds.
    pub const fn from_nanos(n: u64) -> Ticks {
        Ticks(n)
    }
    /// From microseconds.
    pub const fn from_micros(us: u64) -> Ticks {
        Ticks(us * 1_000)
    }
    /// From milliseconds.
    pub const fn from_millis(ms: u64) -> Ticks {
        Ticks(ms * 1_000_000)
    }
    /// From (non-negative, finite) seconds; other values give zero.
    pub fn from_secs_f64(s: f64) -> Ticks {
        if s.is_finite() && s > 0.0 {
            Ticks((s * Self::PER_SECOND as f64) as u64)
        } else {
            Ticks::ZERO
        }
    }
    /// As seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / Self::PER_SECOND as f64
    }
    /// As milliseconds.
    pub fn as_millis_f64(self) -> f64 {
        self.0 as f64 / 1e6
    }
}

impl Add for Ticks {
    type Output = Ticks;
    fn add(self, o: Ticks) -> Ticks {
        Ticks(self.0.saturating_add(o.0))
    }
}

impl AddAssign for Ticks {
    fn add_assign(&mut self, o: Ticks) {
        *self = *self + o;
    }
}

impl Sub for Ticks {
    type Output = Ticks;
    fn sub(self, o: Ticks) -> Ticks {
        Ticks(self.0.saturating_sub(o.0))
    }
}

/// A monotonic source of time.
pub trait Clock {
    /// The current time, never less than an earlier reading.
    fn now(&self) -> Ticks;
}

/// The real monotonic clock, counting from its creation (`std::time::Instant`).
#[cfg(feature = "std")]
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: std::time::Instant,
}

#[cfg(feature = "std")]
impl MonotonicClock {
    /// A clock whose zero is now.
    pub fn new() -> Self {
        MonotonicClock {
            origin: std::time::Instant::now(),
        }
    }
}

#[cfg(feature = "std")]
impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(feature = "std")]
impl Clock for MonotonicClock {
    fn now(&self) -> Ticks {
        Ticks(self.origin.elapsed().as_nanos().min(u64::MAX as u128) as u64)
    }
}

/// A clock that only moves when told to: for deterministic tests and
/// simulations.
#[derive(Debug, Default)]
pub struct MockClock {
    now: Cell<Ticks>,
}

impl MockClock {
    /// A mock clock at zero.
    pub fn new() -> Self {
        Self::default()
    }
    /// Move the clock forward by `d`.
    pub fn advance(&self, d: Ticks) {
        self.now.set(self.now.get() + d);
    }
    /// Set the clock to `t`, if that is not earlier than now (it stays
    /// monotonic).
    pub fn set(&self, t: Ticks) {
        if t > self.now.get() {
            self.now.set(t);
        }
    }
}

impl Clock for MockClock {
    fn now(&self) -> Ticks {
        self.now.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_arithmetic_saturates() {
        assert_eq!(Ticks(5) - Ticks(7), Ticks::ZERO);
        assert_eq!(Ticks(u64::MAX) + Ticks(1), Ticks(u64::MAX));
        assert_eq!(Ticks::from_millis(2), Ticks::from_micros(2000));
        assert_eq!(Ticks::from_secs_f64(0.5).0, 500_000_000);
        assert_eq!(Ticks::from_secs_f64(f64::NAN), Ticks::ZERO);
        assert!((Ticks::from_millis(1500).as_secs_f64() - 1.5).abs() < 1e-12);
    }

    #[test]
    fn mock_clock_moves_only_forward_by_hand() {
        let c = MockClock::new();
        assert_eq!(c.now(), Ticks::ZERO);
        c.advance(Ticks::from_millis(10));
        c.set(Ticks::from_millis(4));
        assert_eq!(c.now(), Ticks::from_millis(10));
        c.set(Ticks::from_millis(12));
        assert_eq!(c.now(), Ticks::from_millis(12));
    }
}
