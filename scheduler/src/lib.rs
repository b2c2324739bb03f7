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
//! ## Design record: why the controller looks like this
//!
//! **Choose by error, constrained by time.** The paper's system trades
//! accuracy for speed within a hard bound T per frame. Among the
//! configurations whose predicted time × margin fits the budget, the
//! controller takes the least expected error. Error is an offline property
//! of the data set (measured per configuration against the exact image), so
//! it is a table; time is an online property of the machine and the view,
//! so it is learned.
//!
//! **Learn time per configuration, share what is common.** A configuration
//! that was rendered is predicted from its own running mean (shrunk towards
//! its level's fit while it has few or old measurements), so the choice the
//! controller sits on is predicted without model error. Everything else
//! comes from the structure `load · (fixed(ℓ) + rays · per_ray(ℓ))`: the
//! load factor is shared by all configurations, so a machine that gets
//! twice as slow moves every prediction at once, not only the one being
//! rendered; unmeasured configurations are extrapolated from measured ones
//! by ray and cell count, deliberately pessimistically (a too-long guess
//! costs a little error, a too-short one a miss). Most of an ordinary
//! residual goes to the shared load and little to the configuration's own
//! mean: what changes from frame to frame (machine load, view) changes for
//! all configurations at once, while a configuration's cost relative to the
//! others is learnt from its first few measurements. Residuals far outside
//! the running noise level are treated as change, not noise, and absorbed
//! with large gains (see [`cost`]).
//!
//! **A margin that targets a miss rate.** Predictions err; the margin m
//! turns "predicted ≤ budget" into "actual ≤ budget with probability about
//! 1 − ρ" (ρ = [`ControllerParams::target_miss_rate`], 1 %). It has two
//! parts, `ln m = trim + z_ρ · max(0, s_fast − 1.5 s_slow)`:
//!
//! * the feedback *trim*, a stochastic quantile tracker of the ratio
//!   actual / predicted: each frame whose time exceeded prediction × margin
//!   raises it by η(1 − ρ), each other frame lowers it by ηρ, so that
//!   exceedances settle at rate ρ whatever the noise distribution.
//!   Exceedance rather than the miss itself drives it because exceedance is
//!   informative on every frame: a configuration chosen with slack rarely
//!   misses, and counting only misses would wind the margin down until a
//!   finer configuration starts missing. A miss implies an exceedance
//!   whenever the chosen configuration fitted, so misses stay at or below
//!   ρ (in the simulations well below it: configurations are discrete, so
//!   the chosen one usually has some slack);
//! * a feed-forward *transient* term: z_ρ (the normal quantile) times the
//!   excess of the recent one-sided spread of ln(actual / predicted) over
//!   its long-run level (only under-predictions count: over-predictions
//!   never cause a miss). It is zero in a steady state and jumps when
//!   predictions suddenly go wrong (a step in load, a new view), before the
//!   trim has seen enough exceedances.
//!
//! The margin is clamped to [`margin_min`, `margin_max`] = [1, 4], the trim
//! with anti-windup.
//!
//! **Hysteresis only upwards.** On noise, the choice must not flicker
//! between neighbours. Leaving the current configuration for one with less
//! error requires that one to fit in (1 − h) of the budget on `dwell` (2)
//! consecutive frames, where the band h follows the measured noise (1 × the
//! mean |ln(actual/predicted)|, within [2 %, 15 %]): a quiet machine can run
//! close to the budget, a noisy one keeps its distance. The current one is
//! kept as long as it fits. When it stops fitting, the controller drops at
//! once to the least-error configuration that fits: deadlines first.
//!
//! **Probes, paid from the miss budget.** Extrapolation is pessimistic on
//! purpose, so a configuration near the budget that was never (or only once
//! or twice) measured could look too expensive for ever. When the current
//! configuration fits and nothing better fits with headroom, the controller
//! may render one frame of the least-error little-measured configuration
//! predicted at most 25 % over the budget. Probes are rate-limited by a
//! credit that grows by half the target miss rate per frame (one probe per
//! 200 frames at most), so they spend at most half the miss budget; they
//! are marked ([`RenderFrame::probe`]), do not move the margin, and leave
//! the current choice alone.
//!
//! **The selection property.** On every frame that is not a probe (with
//! `probe_share = 0`, on every frame): *if the chosen configuration's
//! prediction × margin exceeds the budget, no configuration is predicted
//! cheaper.*
//!
//! **Refinement is a different kind of frame.** On a still camera the
//! picture can only get better: the controller issues [`RefineStep`]s:
//! progressive samples at the level on screen (finer blocks, costing only
//! the extra rays), then finer levels, until the least-error configuration
//! (the exact image, level 0 at block 1) is on screen, and then
//! [`Decision::Idle`]. Each step takes as much as fits in a frame and is
//! cut at the deadline and resumed if it does not fit, so the camera can
//! move again at any frame; when it does, the next frame drops back at once
//! to the moving choice. A step (a finer block on the level on screen, or a
//! finer level) that costs nearly as much as a step to a finer level
//! (within [`ControllerParams::refine_skip`] = 2×) is skipped: its image
//! would soon be replaced, so it would only delay the exact image. Records
//! give the time from stop to exact.
//!
//! **Anytime frames** (optional, [`Rule::FitWithDeadline`] and
//! [`Rule::ExpectedError`]): every frame
//! carries a deadline and is cut there; the model learns from the cut frame
//! (the rays traced in the time taken), and the cut counts as an exceedance
//! for the margin. With [`Rule::ExpectedError`] the deadline is more than a
//! last line of defence:
//! since no frame can miss, the choice is the least *expected* error over
//! the noise, a cut frame counting as the coarser image its traced rays
//! make ([`ErrorModel::cut_error`]). A configuration whose mean time is a
//! little over budget, cut on most frames after 95 % of its rays, then
//! beats every configuration that fits: the discrete set of (ℓ, p) becomes
//! a continuum, and no budget is left unused for safety. This is what beats
//! both VTK's rule and the best fixed configuration at once in the
//! simulation bench. It needs a renderer that can cut a block frame with its
//! traced rays spread over the image (the cut error model assumes it);
//! exploration is by probes as in the fitting rule, paid in error, one per
//! 20 frames while less-error configurations are under-sampled. A cut frame
//! always traces its floor first ([`ControllerParams::cut_floor`], the `4p`
//! grid), which is assumed to take a quarter of the frame's ray time
//! ([`ControllerParams::cut_floor_time`]); a configuration whose floor is not
//! predicted to end by the deadline is not chosen, and when none is, the
//! fitting rule chooses. Known weakness: when the machine gets much slower
//! at once (2.5× in the property tests) on a data set whose fixed per-frame
//! costs dominate, frames cut on their floor overstate the full frame's
//! time, the shared load follows, and the rule can sit on an over-predicted
//! configuration and miss where the fitting rule does not; the property
//! tests compare the two rules on noisy but steady load only.
//!
//! **No allocation after construction.** Every table is a fixed-capacity
//! `heapless::Vec` (at most [`MAX_CONFIGS`] configurations, [`MAX_LEVELS`]
//! levels) inside the [`Scheduler`] value, summaries use a fixed histogram,
//! and [`History`] is a fixed ring. The crate is `no_std`; the default
//! `std` feature adds the monotonic clock and std's float functions
//! (without it, the crate's own, in `math`).
//!
//! ## Why time looks like this
//! A controller that reads `std::time::Instant` directly can only be tested
//! with sleeps and tolerances. Reading time through a trait, with a
//! [`MockClock`] that tests advance by hand (after embassy's time-driver
//! split), makes every scheduler test deterministic: the same inputs give the
//! same frames, bit for bit, on any machine and under any load.
//!
//! ```
//! use tetcast_scheduler::{Clock, MockClock, Ticks};
//! let clock = MockClock::new();
//! let t0 = clock.now();
//! clock.advance(Ticks::from_millis(33));
//! assert_eq!(clock.now() - t0, Ticks::from_micros(33_000));
//! ```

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
