//! Progress of long work (level-of-detail builds, loads, calibrations),
//! reported by core code and shown by whoever runs it.
//!
//! ## Why a trait
//! The core has no terminal: the host decides whether a report becomes a
//! progress bar (stderr is a terminal), plain lines (it is not), or nothing
//! (tests, benches). The methods take `&self` and the trait is `Sync`, so
//! work that runs in parallel (the levels of a pyramid) reports through one
//! shared reference; an implementation keeps its own interior state.
//!
//! A report is made of steps: [`Progress::start`] names the work and says how
//! many steps it has, each [`Progress::advance`] says how many more are done
//! and what is under way now, and [`Progress::finish`] ends it. Reports are
//! rare (a few per second at most), so they may format strings.

/// A sink for progress reports.
pub trait Progress: Sync {
    /// Work called `task` starts, with `total` steps (0 when unknown).
    fn start(&self, task: &str, total: u64);
    /// `steps` more steps are done; `note` says what is under way now.
    fn advance(&self, steps: u64, note: &str);
    /// The work is finished (or abandoned on an error).
    fn finish(&self);
}

/// Reports nowhere.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64, _: &str) {}
    fn finish(&self) {}
}
