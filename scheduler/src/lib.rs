//! # tetcast-scheduler
//!
//! The frame scheduler of tetcast: each frame, it chooses how to render so
//! that the frame meets its time budget with the least expected image error,
//! after Farias, Mitchell, Silva and Wylie, *Time-Critical Rendering of
//! Irregular Grids*. It knows nothing of meshes and depends on no tetcast
//! crate. It sees:
//!
//! * a set of configurations ([`ConfigSet`] of [`Config`]: level of detail
//!   ℓ, block size p; the anytime deadline is attached by the controller),
//!   with the image size and each level's cell count ([`LevelInfo`]);
//! * an error model ([`ErrorModel`]): expected error per configuration,
//!   measured offline ([`ErrorTable`]) or a monotone default;
//! * a cost model ([`CostModel`]), learned online from measured frames;
//! * a clock ([`Clock`]: [`MonotonicClock`], or [`MockClock`] in tests).
//!
//! ## Use
//!
//! ```
//! use tetcast_scheduler::{ConfigSet, ControllerParams, Decision, ErrorModel, LevelInfo, Outcome,
//!                         Scheduler, Ticks};
//! let levels = [LevelInfo::new(200_000), LevelInfo::new(50_000)];
//! let set = ConfigSet::grid(640, 480, &levels, &[1, 2, 3, 5, 7, 9]).unwrap();
//! let errors = ErrorModel::default_for(&set); // or ErrorModel::from_table(&set, &table)
//! let mut sched = Scheduler::new(set, errors, ControllerParams::new(Ticks::from_millis(33))).unwrap();
//! let (t0, moving) = (Ticks::ZERO, true);
//! match sched.begin_frame(t0, moving) {
//!     Decision::Render(f) => { /* render f.config (cut at f.config.deadline if set) */ }
//!     Decision::Refine(step) => { /* add samples towards step.target; cut at its deadline */ }
//!     Decision::Idle => { /* the final image is on screen */ }
//! }
//! let record = sched.end_frame(Ticks::from_millis(12), Outcome::complete(80 * 60)).unwrap();
//! assert!(record.hit());
//! ```
//!
//! The host calls [`Scheduler::begin_frame`] (or [`Scheduler::begin`] with
//! a clock) with whether the camera moved, does what the [`Decision`] says,
//! and reports the rays it traced and whether it was cut to
//! [`Scheduler::end_frame`], which returns the frame's [`FrameRecord`].
//! [`Summary::from_records`] and [`History`] summarize records; [`sim`]
//! simulates a renderer to compare controllers ([`FrameController`]: the
//! scheduler and the [`baseline`] rules).
//!
//! The crate is `no_std`; its default `std` feature adds the monotonic
//! clock ([`MonotonicClock`]) and std's float functions. Nothing allocates
//! after construction. ARCHITECTURE.md ("Scheduler") gives the design: the
//! margin, the selection rules ([`Rule`]), refinement, and the module map.

#![no_std]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

pub mod baseline;
pub mod clock;
pub mod config;
pub mod controller;
pub mod cost;
pub mod decision;
pub mod error;
pub mod error_model;
mod expected;
mod fit;
mod knowledge;
mod margin;
#[cfg(any(test, not(feature = "std")))]
mod math;
pub mod params;
pub mod record;
mod refine;
pub mod scheduler;
pub mod sim;

pub use baseline::{FixedConfig, VtkRule};
#[cfg(feature = "std")]
pub use clock::MonotonicClock;
pub use clock::{Clock, MockClock, Ticks};
pub use config::{rays_for_block, Config, ConfigSet, LevelInfo, MAX_CONFIGS, MAX_LEVELS};
pub use controller::FrameController;
pub use cost::{CostModel, CostParams, LevelFit, Observation, Predictions};
pub use decision::{Decision, Outcome, RefineStep, RenderFrame};
pub use error::SchedError;
pub use error_model::{ErrorEntry, ErrorModel, ErrorSource, ErrorTable};
pub use params::{ControllerParams, Rule};
pub use record::{Begun, FrameKind, FrameLog, FrameRecord, History, Summary, SummaryBuilder};
pub use scheduler::Scheduler;
