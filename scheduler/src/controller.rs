//! The per-frame controller: [`Scheduler`].
//!
//! See the [crate documentation](crate) for why it looks the way it does.

use crate::cost::{CostModel, CostParams, Predictions};
use crate::record::{FrameRecord, ShownTracker};
use crate::{Clock, Config, ConfigSet, ErrorModel, SchedError, Ticks, MAX_CONFIGS};
use heapless::Vec;

/// Tuning of the [`Scheduler`]. [`ControllerParams::new`] gives the
/// defaults for a budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerParams {
    /// Time allowed per frame.
    pub budget: Ticks,
    /// Wanted share of frames slower than predicted × margin, (0, 0.5).
    /// Misses are bounded by it (a miss is such a frame, unless nothing
    /// fits the budget).
    pub target_miss_rate: f64,
    /// Hysteresis band h: a configuration with less error replaces the
    /// current one only if its predicted time × margin fits in (1 − h) of
    /// the budget. h follows the noise: `hysteresis_per_noise` × the cost
    /// model's noise level (mean |ln(actual/predicted)|), clamped to
    /// [`hysteresis_min`, `hysteresis_max`] ⊂ [0, 1).
    pub hysteresis_per_noise: f64,
    /// Smallest hysteresis band.
    pub hysteresis_min: f64,
    /// Largest hysteresis band.
    pub hysteresis_max: f64,
    /// ...and only after it did so on this many consecutive frames (≥ 1).
    pub dwell: u32,
    /// Smallest margin (≥ 1 keeps "predicted within budget" honest).
    pub margin_min: f64,
    /// Largest margin.
    pub margin_max: f64,
    /// Step of the margin's feedback trim, in log units per exceedance.
    pub margin_gain: f64,
    /// Margin before any measurement (the trim's starting point), in
    /// [`margin_min`, `margin_max`].
    pub initial_margin: f64,
    /// Smoothing of the fast (recent) one-sided spread of prediction
    /// errors (0, 1].
    pub spread_fast: f64,
    /// Smoothing of the slow (long-run) one-sided spread (0, spread_fast].
    pub spread_slow: f64,
    /// The feed-forward part responds to the fast spread in excess of this
    /// many times the slow one (≥ 1): only to a real rise in prediction
    /// error, not to the fast estimate's own jitter.
    pub spread_excess: f64,
    /// Anytime frames: every full frame carries the deadline
    /// `budget × deadline_fraction` and is cut there, as the last line of
    /// defence against a wrong prediction.
    pub anytime: bool,
    /// With anytime frames: choose the least *expected* error, counting the
    /// frames the noise will cut at the deadline, instead of the least error
    /// predicted to fit with the margin.
    pub expected_error: bool,
    /// Deadline of anytime frames and refinement steps, as a share of the
    /// budget (0, 1].
    pub deadline_fraction: f64,
    /// Share of a cut frame's rays the renderer traces before it looks at
    /// the deadline, [0, 1): its first level (tetcast's block anytime
    /// frames trace the `4p` grid first, a sixteenth of the rays). A frame
    /// whose floor alone is predicted over the deadline is not chosen by
    /// the expected-error rule: it would miss.
    pub cut_floor: f64,
    /// Share of a full frame's ray time the floor is assumed to take,
    /// [`cut_floor`](Self::cut_floor)..=1: 0.25 by default, the floor's ray
    /// share to the power 1/2 — the paper's Table 4 has frame time falling
    /// like the square root of the ray count (rays that share cells share
    /// their cost), so a sixteenth of the rays takes a quarter of the time.
    /// Linear would be optimistic there, and an optimistic floor is a miss.
    /// A floor of a quarter of the frame also survives the machine getting
    /// twice as slow within a frame for any frame predicted at up to twice
    /// the deadline.
    pub cut_floor_time: f64,
    /// Share of the target miss rate spent on probes [0, 1]: at most one
    /// probe per 1/(probe_share × target_miss_rate) frames (200 by
    /// default); 0 turns probing off.
    pub probe_share: f64,
    /// A probe is allowed for a configuration predicted at most this share
    /// over the budget (≥ 0): extrapolations are pessimistic, so some that
    /// look over budget are not.
    pub probe_slack: f64,
    /// On a still camera, a refinement step (a finer block on the level on
    /// screen, or a finer level) is skipped in favour of a step to a finer
    /// level predicted at most this many times as long (≥ 1; 1 visits
    /// every step).
    pub refine_skip: f64,
    /// Refine on still frames (else a still frame is treated as moving).
    pub refine: bool,
    /// Cost model tuning.
    pub cost: CostParams,
}

impl ControllerParams {
    /// Defaults for `budget`: 1 % target, hysteresis 1 × the noise level
    /// within [2 %, 15 %], dwell 2, margin in [1, 4] starting at 1.1, no
    /// anytime frames, refinement on.
    pub fn new(budget: Ticks) -> ControllerParams {
        ControllerParams {
            budget,
            target_miss_rate: 0.01,
            hysteresis_per_noise: 1.0,
            hysteresis_min: 0.02,
            hysteresis_max: 0.15,
            dwell: 2,
            margin_min: 1.0,
            margin_max: 4.0,
            margin_gain: 0.05,
            initial_margin: 1.1,
            spread_fast: 0.1,
            spread_slow: 0.005,
            spread_excess: 1.5,
            anytime: false,
            expected_error: true,
            deadline_fraction: 1.0,
            cut_floor: 1.0 / 16.0,
            cut_floor_time: 0.25,
            probe_share: 0.5,
            probe_slack: 0.25,
            refine_skip: 2.0,
            refine: true,
            cost: CostParams::default(),
        }
    }

    /// Check every parameter is in range.
    pub fn validate(&self) -> Result<(), SchedError> {
        let bad = |name| Err(SchedError::InvalidParameter { name });
        if self.budget == Ticks::ZERO {
            return bad("budget");
        }
        if !(self.target_miss_rate > 0.0 && self.target_miss_rate < 0.5) {
            return bad("target_miss_rate");
        }
        if !(self.hysteresis_per_noise.is_finite() && self.hysteresis_per_noise >= 0.0) {
            return bad("hysteresis_per_noise");
        }
        if !(self.hysteresis_min >= 0.0 && self.hysteresis_min < 1.0) {
            return bad("hysteresis_min");
        }
        if !(self.hysteresis_max >= self.hysteresis_min && self.hysteresis_max < 1.0) {
            return bad("hysteresis_max");
        }
        if self.dwell == 0 {
            return bad("dwell");
        }
        if !(self.margin_min.is_finite() && self.margin_min > 0.0) {
            return bad("margin_min");
        }
        if !(self.margin_max.is_finite() && self.margin_max >= self.margin_min) {
            return bad("margin_max");
        }
        if !(self.margin_gain.is_finite() && self.margin_gain >= 0.0) {
            return bad("margin_gain");
        }
        if !(self.initial_margin >= self.margin_min && self.initial_margin <= self.margin_max) {
            return bad("initial_margin");
        }
        if !(self.spread_fast > 0.0 && self.spread_fast <= 1.0) {
            return bad("spread_fast");
        }
        if !(self.spread_slow > 0.0 && self.spread_slow <= self.spread_fast) {
            return bad("spread_slow");
        }
        if !(self.spread_excess.is_finite() && self.spread_excess >= 1.0) {
            return bad("spread_excess");
        }
        if !(self.cut_floor >= 0.0 && self.cut_floor < 1.0) {
            return bad("cut_floor");
        }
        if !(self.cut_floor_time >= self.cut_floor && self.cut_floor_time <= 1.0) {
            return bad("cut_floor_time");
        }
        if !(self.deadline_fraction > 0.0 && self.deadline_fraction <= 1.0) {
            return bad("deadline_fraction");
        }
        if !(self.probe_share >= 0.0 && self.probe_share <= 1.0) {
            return bad("probe_share");
        }
        if !(self.probe_slack.is_finite() && self.probe_slack >= 0.0) {
            return bad("probe_slack");
        }
        if !(self.refine_skip.is_finite() && self.refine_skip >= 1.0) {
            return bad("refine_skip");
        }
        self.cost.validate()
    }
}

/// A full frame to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderFrame {
    /// The configuration, with a deadline if anytime frames are on.
    pub config: Config,
    /// Its index in the [`ConfigSet`].
    pub index: usize,
    /// Rays it traces.
    pub rays: u64,
    /// Predicted time (None on a cold start).
    pub predicted: Option<Ticks>,
    /// A probe: one frame of a little-measured configuration, to learn its
    /// cost (see [`ControllerParams::probe_share`]); the controller returns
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
    /// Its index in the [`ConfigSet`].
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

#[derive(Clone, Copy, Debug)]
struct InFlight {
    decision: Decision,
    start: Ticks,
    moving: bool,
}

#[derive(Clone, Copy, Debug)]
struct Step {
    target: usize,
    base: Option<usize>,
    remaining: u64,
    /// Some frame of this step already ran (next frame resumes).
    resume: bool,
}

/// z such that P(N(0,1) > z) = p, for 0 < p < 0.5 (Abramowitz & Stegun
/// 26.2.23, |error| < 4.5e-4).
fn normal_upper_quantile(p: f64) -> f64 {
    let p = p.clamp(1e-12, 0.5);
    let t = (-2.0 * p.ln()).sqrt();
    t - (2.515517 + 0.802853 * t + 0.010328 * t * t)
        / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t)
}

/// The frame scheduler (see the [crate documentation](crate)).
///
/// ```
/// use tetcast_scheduler::{
///     ConfigSet, ControllerParams, Decision, ErrorModel, LevelInfo, MockClock, Outcome,
///     Scheduler, Ticks, Clock,
/// };
/// let set = ConfigSet::grid(256, 256, &[LevelInfo::new(100_000), LevelInfo::new(20_000)], &[1, 2, 4])
///     .unwrap();
/// let errors = ErrorModel::default_for(&set);
/// let mut s = Scheduler::new(set, errors, ControllerParams::new(Ticks::from_millis(33))).unwrap();
/// let clock = MockClock::new();
/// let mut last = None;
/// for _ in 0..20 {
///     let d = s.begin(&clock, true);
///     // The host renders; here a frame costs 2 ms + 0.5 µs per ray.
///     let rays = d.rays();
///     clock.advance(Ticks::from_micros(2_000 + rays / 2));
///     let rec = s.end(&clock, Outcome::complete(rays)).unwrap();
///     clock.advance(rec.slack()); // wait for the next frame
///     last = Some(rec);
/// }
/// // 256² rays (35 ms) do not fit; the controller settled on block 2 (10 ms).
/// let last = last.unwrap();
/// assert!(last.hit() && last.config.block == 2, "{last:?}");
/// assert!(s.end(&clock, Outcome::complete(0)).is_err()); // no frame in progress
/// ```
#[derive(Clone, Debug)]
pub struct Scheduler {
    set: ConfigSet,
    errors: ErrorModel,
    cost: CostModel,
    params: ControllerParams,
    by_error: Vec<u8, MAX_CONFIGS>,
    cold_start: usize,
    preds: Predictions,
    z: f64,
    fast2: f64,
    slow2: f64,
    trim: f64,
    current: Option<usize>,
    pending: u32,
    probe_credit: f64,
    frame: u64,
    in_flight: Option<InFlight>,
    still: bool,
    step: Option<Step>,
    last_cut: Option<(usize, u64)>,
    tracker: ShownTracker,
    last_time_to_exact: Option<Ticks>,
    /// Time cut frames take past their deadline (seconds, slowly decaying
    /// maximum).
    overrun: f64,
}

impl Scheduler {
    /// A cold scheduler. All memory it will ever use is allocated here (in
    /// fact, inline in the value).
    pub fn new(
        set: ConfigSet,
        errors: ErrorModel,
        params: ControllerParams,
    ) -> Result<Scheduler, SchedError> {
        params.validate()?;
        if errors.len() != set.len() {
            return Err(SchedError::InvalidParameter { name: "errors" });
        }
        let cost = CostModel::new(&set, params.cost)?;
        let mut by_error: Vec<u8, MAX_CONFIGS> = Vec::new();
        for i in 0..set.len() {
            let i = u8::try_from(i).map_err(|_| SchedError::TooManyConfigs)?;
            by_error.push(i).map_err(|_| SchedError::TooManyConfigs)?;
        }
        by_error.sort_unstable_by(|&a, &b| {
            let ea = errors.error(usize::from(a)).unwrap_or(f64::INFINITY);
            let eb = errors.error(usize::from(b)).unwrap_or(f64::INFINITY);
            ea.total_cmp(&eb).then(a.cmp(&b))
        });
        // Cold start: the coarsest level at the largest block.
        let mut cold_start = 0;
        let key = |i: usize| {
            let c = set.config(i).unwrap_or(Config::new(0, 0));
            (
                set.cells(c.level).unwrap_or(u64::MAX),
                set.rays(i).unwrap_or(u64::MAX),
            )
        };
        for i in 0..set.len() {
            if key(i) < key(cold_start) {
                cold_start = i;
            }
        }
        let tracker = ShownTracker::new(&errors);
        Ok(Scheduler {
            z: normal_upper_quantile(params.target_miss_rate),
            fast2: 0.0,
            slow2: 0.0,
            trim: params.initial_margin.ln(),
            set,
            errors,
            cost,
            params,
            by_error,
            cold_start,
            preds: Predictions::default(),
            current: None,
            pending: 0,
            probe_credit: 0.0,
            frame: 0,
            in_flight: None,
            still: false,
            step: None,
            last_cut: None,
            tracker,
            last_time_to_exact: None,
            overrun: 0.0,
        })
    }

    /// The configuration set.
    pub fn set(&self) -> &ConfigSet {
        &self.set
    }
    /// The error model.
    pub fn errors(&self) -> &ErrorModel {
        &self.errors
    }
    /// The cost model.
    pub fn cost(&self) -> &CostModel {
        &self.cost
    }
    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }
    /// The budget.
    pub fn budget(&self) -> Ticks {
        self.params.budget
    }
    /// Change the budget (e.g. a new target frame rate).
    pub fn set_budget(&mut self, budget: Ticks) -> Result<(), SchedError> {
        if budget == Ticks::ZERO {
            return Err(SchedError::InvalidParameter { name: "budget" });
        }
        self.params.budget = budget;
        Ok(())
    }
    /// Frames completed.
    pub fn frames(&self) -> u64 {
        self.frame
    }
    /// The configuration chosen for moving frames (index into the set).
    pub fn current(&self) -> Option<usize> {
        self.current
    }
    /// Whether the camera is in a still period.
    pub fn is_still(&self) -> bool {
        self.still
    }
    /// The most recent time from a stop to the exact image.
    pub fn last_time_to_exact(&self) -> Option<Ticks> {
        self.last_time_to_exact
    }
    /// Expected error of the image on screen.
    pub fn shown_error(&self) -> f64 {
        self.tracker.error()
    }

    /// The safety margin predictions are multiplied by:
    /// exp(trim + z·max(0, s_fast − k·s_slow)), clamped to
    /// [margin_min, margin_max] (see the crate documentation).
    pub fn margin(&self) -> f64 {
        let (ff, trim) = self.margin_parts();
        let lo = self.params.margin_min.ln();
        let hi = self.params.margin_max.ln();
        (trim + ff).clamp(lo, hi).exp()
    }

    /// The two parts of the margin's logarithm: the transient feed-forward
    /// z·max(0, s_fast − k·s_slow), and the feedback trim.
    pub fn margin_parts(&self) -> (f64, f64) {
        let excess = (self.fast2.sqrt() - self.params.spread_excess * self.slow2.sqrt()).max(0.0);
        (self.z * excess, self.trim)
    }

    /// The current prediction (seconds) of the configuration at `index`.
    pub fn predict(&self, index: usize) -> Option<f64> {
        self.cost.predict(&self.set, index)
    }

    /// The predictions used by the last decision.
    pub fn predictions(&self) -> &Predictions {
        &self.preds
    }

    /// The current hysteresis band (see
    /// [`ControllerParams::hysteresis_per_noise`]).
    pub fn hysteresis(&self) -> f64 {
        let p = &self.params;
        (p.hysteresis_per_noise * self.cost.noise()).clamp(p.hysteresis_min, p.hysteresis_max)
    }

    fn budget_secs(&self) -> f64 {
        self.params.budget.as_secs_f64()
    }

    /// The deadline of anytime frames: `budget × deadline_fraction`, less
    /// the time cut frames were seen to take past their deadline (the
    /// renderer finishes the work in hand and reconstructs the image after
    /// it), but never below half the budget.
    fn deadline(&self) -> Ticks {
        let b = self.budget_secs();
        let d = (b * self.params.deadline_fraction - self.overrun).max(0.5 * b);
        Ticks::from_secs_f64(d)
    }

    /// Begin a frame at `now`; `moving` says whether the camera moved since
    /// the last frame. A frame begun and never ended is forgotten.
    pub fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision {
        self.in_flight = None;
        let decision = if moving || !self.params.refine {
            self.still = false;
            self.step = None;
            self.decide_render()
        } else {
            if !self.still {
                self.still = true;
                self.step = None;
                if let Some((idx, traced)) = self.last_cut {
                    let planned = self.set.rays(idx).unwrap_or(traced);
                    self.step = Some(Step {
                        target: idx,
                        base: None,
                        remaining: planned.saturating_sub(traced),
                        resume: true,
                    });
                }
            }
            self.decide_still()
        };
        self.in_flight = Some(InFlight {
            decision,
            start: now,
            moving,
        });
        decision
    }

    /// [`begin_frame`](Self::begin_frame) reading the time from `clock`.
    pub fn begin<C: Clock + ?Sized>(&mut self, clock: &C, moving: bool) -> Decision {
        self.begin_frame(clock.now(), moving)
    }

    /// End the frame begun last, at `now`, with what the host did; learn
    /// from it and account it.
    pub fn end_frame(&mut self, now: Ticks, outcome: Outcome) -> Result<FrameRecord, SchedError> {
        let f = self.in_flight.take().ok_or(SchedError::NoFrameInProgress)?;
        let elapsed = now - f.start;
        let secs = elapsed.as_secs_f64();
        match f.decision {
            Decision::Render(r) => {
                let cut = outcome.cut && outcome.rays < r.rays;
                // What a cut frame took past its deadline: a running
                // maximum that forgets slowly (1 % a frame), so the next
                // deadlines leave room for it.
                self.overrun *= 0.99;
                if let (true, Some(d)) = (cut, r.config.deadline) {
                    let past = (elapsed.as_secs_f64() - d.as_secs_f64()).max(0.0);
                    self.overrun = self.overrun.max(past);
                }
                let floor_rays = (self.params.cut_floor * r.rays as f64).ceil() as u64;
                // A frame cut on its floor stands for the full frame by the
                // floor's share of the time, not of the rays (the floor's
                // rays are the costly ones: they transform the cells).
                let model_rays = if cut && outcome.rays <= floor_rays {
                    ((r.rays as f64 * self.params.cut_floor_time).round() as u64).max(outcome.rays)
                } else {
                    outcome.rays
                };
                let obs = self.cost.observe(&self.set, r.index, model_rays, secs, cut);
                let exceeded = match (obs, r.predicted) {
                    // With a tolerance of 0.1 % for tick rounding: a
                    // noise-free frame at margin 1 is no exceedance.
                    (Some(o), Some(p)) => {
                        o.equivalent_secs > p.as_secs_f64() * self.margin() * (1.0 + 1e-3)
                    }
                    _ => false,
                };
                // A probe's error is the extrapolation's, not the noise the
                // margin is for.
                if !r.probe {
                    let residual = obs.and_then(|o| o.log_residual);
                    // The expected-error rule cuts frames on purpose: its
                    // margin guards the floor against misses, so a cut that
                    // ended in time is no exceedance.
                    let over = if self.params.anytime && self.params.expected_error {
                        elapsed > self.params.budget
                    } else {
                        exceeded || cut
                    };
                    self.adapt_margin(residual, over);
                }
                self.last_cut = if cut {
                    Some((r.index, outcome.rays))
                } else {
                    None
                };
            }
            Decision::Refine(_) => {
                self.last_cut = None;
                if let Some(step) = self.step.as_mut() {
                    if !outcome.cut || outcome.rays >= step.remaining {
                        self.step = None;
                    } else {
                        step.remaining -= outcome.rays;
                        step.resume = true;
                    }
                }
            }
            Decision::Idle => {}
        }
        let rec = self.tracker.record(
            &self.set,
            &self.errors,
            self.frame,
            f.start,
            now,
            self.params.budget,
            f.moving,
            &f.decision,
            &outcome,
        );
        if rec.time_to_exact.is_some() {
            self.last_time_to_exact = rec.time_to_exact;
        }
        self.frame += 1;
        Ok(rec)
    }

    /// [`end_frame`](Self::end_frame) reading the time from `clock`.
    pub fn end<C: Clock + ?Sized>(
        &mut self,
        clock: &C,
        outcome: Outcome,
    ) -> Result<FrameRecord, SchedError> {
        self.end_frame(clock.now(), outcome)
    }

    fn adapt_margin(&mut self, residual: Option<f64>, exceeded: bool) {
        let p = &self.params;
        if let Some(e) = residual {
            // One-sided: only under-predictions can cause a miss. Twice the
            // upper semi-variance is the variance for a symmetric error.
            let up2 = 2.0 * e.max(0.0).powi(2);
            self.fast2 += p.spread_fast * (up2 - self.fast2);
            self.slow2 += p.spread_slow * (up2 - self.slow2);
        }
        let hit = if exceeded { 1.0 } else { 0.0 };
        self.trim += p.margin_gain * (hit - p.target_miss_rate);
        // Anti-windup: the trim alone stays within the margin's bounds.
        self.trim = self.trim.clamp(p.margin_min.ln(), p.margin_max.ln());
    }

    fn err(&self, i: usize) -> f64 {
        self.errors.error(i).unwrap_or(f64::INFINITY)
    }

    /// Predicted seconds of configuration `i` (infinite when unknown).
    fn pred(&self, i: usize) -> f64 {
        self.preds.get(i).unwrap_or(f64::INFINITY)
    }

    fn fits(&self, i: usize, share: f64, margin: f64) -> bool {
        self.preds
            .get(i)
            .is_some_and(|p| p * margin <= self.budget_secs() * share)
    }

    fn decide_render(&mut self) -> Decision {
        self.cost.predict_all(&self.set, &mut self.preds);
        let (choice, probe) = if self.preds.any() {
            if self.params.anytime && self.params.expected_error {
                self.select_expected()
            } else {
                self.select()
            }
        } else {
            (self.cold_start, false)
        };
        if !probe {
            self.current = Some(choice);
        }
        let mut config = self.set.config(choice).unwrap_or(Config::new(0, 0));
        if self.params.anytime {
            config = config.with_deadline(self.deadline());
        }
        Decision::Render(RenderFrame {
            config,
            index: choice,
            rays: self.set.rays(choice).unwrap_or(0),
            predicted: self.preds.get(choice).map(Ticks::from_secs_f64),
            probe,
        })
    }

    /// The selection rule (see the crate documentation):
    /// keep the current configuration while it fits; move to less error
    /// only with headroom and after `dwell` frames; drop at once, to the
    /// least-error configuration that fits, when it does not fit; if
    /// nothing fits, take the cheapest.
    fn select(&mut self) -> (usize, bool) {
        let m = self.margin();
        let best_fit = self
            .by_error
            .iter()
            .map(|&i| usize::from(i))
            .find(|&i| self.fits(i, 1.0, m));
        let cheapest = {
            let mut best: Option<(usize, f64)> = None;
            for &i in &self.by_error {
                let i = usize::from(i);
                if let Some(p) = self.preds.get(i) {
                    if best.is_none_or_larger_than(p) {
                        best = Some((i, p));
                    }
                }
            }
            best.map_or(self.cold_start, |(i, _)| i)
        };
        let choice = match self.current {
            Some(cur) if self.fits(cur, 1.0, m) => {
                let cur_err = self.err(cur);
                let cur_pred = self.pred(cur);
                let dominated = best_fit.filter(|&b| {
                    self.err(b) < cur_err && self.preds.get(b).is_some_and(|p| p <= cur_pred)
                });
                let up = self
                    .by_error
                    .iter()
                    .map(|&i| usize::from(i))
                    .take_while(|&i| self.err(i) < cur_err)
                    .find(|&i| self.fits(i, 1.0 - self.hysteresis(), m));
                if let Some(d) = dominated {
                    self.pending = 0;
                    d
                } else if let Some(u) = up {
                    self.pending += 1;
                    if self.pending >= self.params.dwell {
                        self.pending = 0;
                        u
                    } else {
                        cur
                    }
                } else {
                    self.pending = 0;
                    let rate = self.params.probe_share * self.params.target_miss_rate;
                    let limit = self.budget_secs() * (1.0 + self.params.probe_slack);
                    let fits = |s: &Self, i: usize| s.preds.get(i).is_some_and(|t| t * m <= limit);
                    if let Some(p) = self.probe_candidate(self.err(cur), rate, fits) {
                        self.probe_credit -= 1.0;
                        return (p, true);
                    }
                    cur
                }
            }
            _ => {
                self.pending = 0;
                best_fit.unwrap_or(cheapest)
            }
        };
        debug_assert!(
            self.fits(choice, 1.0, m) || self.preds.get(choice) == self.preds.get(cheapest),
            "chose a configuration over budget while a cheaper one exists"
        );
        (choice, false)
    }

    /// Expected error of the image a frame of configuration `i` puts on
    /// screen, if it is cut at the anytime deadline: the mean over the
    /// eight equiprobable quantiles of a log-normal time around the
    /// prediction, with σ from the cost model's noise level (mean |ln
    /// residual| = σ·√(2/π) for a normal) widened by the margin's
    /// feed-forward part. A quantile over the deadline is a cut frame: it
    /// traces the share (D − F)/(t − F) of its rays (F the level's fixed
    /// time) and looks as the error model says a cut frame looks.
    fn expected_error(&self, i: usize, sigma: f64) -> f64 {
        /// Midpoints (in probability) of eight equal bins of N(0, 1).
        const Z: [f64; 8] = [-1.534, -0.887, -0.489, -0.157, 0.157, 0.489, 0.887, 1.534];
        let (Some(pred), Some(c), Some(planned)) =
            (self.preds.get(i), self.set.config(i), self.set.rays(i))
        else {
            return f64::INFINITY;
        };
        let own = self.err(i);
        let d = self.deadline().as_secs_f64();
        let fixed = self.identified_fixed(c.level);
        // The floor (the rays traced before the deadline is looked at) must
        // fit the deadline with the margin, or the frame would miss.
        let floor = self.params.cut_floor;
        if !self.floor_fits(i) {
            return f64::INFINITY;
        }
        let mut sum = 0.0;
        for z in Z {
            let t = pred * (sigma * z).exp();
            sum += if t <= d {
                own
            } else {
                let share = if t > fixed {
                    ((d - fixed) / (t - fixed)).clamp(floor, 1.0)
                } else {
                    floor
                };
                let traced = (planned as f64 * share) as u64;
                self.errors.cut_error(&self.set, i, traced, planned)
            };
        }
        sum / Z.len() as f64
    }

    /// The fixed per-frame time of `level` (seconds), if the cost model
    /// has separated it from the ray time, else 0.
    fn identified_fixed(&self, level: u8) -> f64 {
        self.preds
            .level(level)
            .filter(|f| f.identified)
            .map_or(0.0, |f| f.fixed)
    }

    /// Whether the floor of a cut frame of configuration `i` (see
    /// [`ControllerParams::cut_floor_time`]) is predicted, with the margin,
    /// to end by the deadline.
    fn floor_fits(&self, i: usize) -> bool {
        let (Some(pred), Some(c)) = (self.preds.get(i), self.set.config(i)) else {
            return false;
        };
        let fixed = self.identified_fixed(c.level);
        // The margin, but at least the noise's upper quantile at the target
        // miss rate (the margin's trim only follows real misses here).
        let sigma = self.cost.noise() * core::f64::consts::FRAC_PI_2.sqrt();
        let t = pred * self.margin().max((self.z * sigma).exp());
        let t_floor = fixed.min(t) + self.params.cut_floor_time * (t - fixed).max(0.0);
        t_floor <= self.deadline().as_secs_f64()
    }

    /// The selection rule of anytime frames
    /// ([`ControllerParams::expected_error`]): no frame can miss (it is cut
    /// at the deadline), so the choice is the least *expected* error,
    /// counting the cuts the noise will cause. The current configuration is
    /// kept unless another is better by the hysteresis band, so noise does
    /// not make the choice flicker.
    fn select_expected(&mut self) -> (usize, bool) {
        let (ff, _) = self.margin_parts();
        // σ from the mean absolute log-residual; the feed-forward part
        // widens it after a surprise (z·excess is in log units).
        let sigma = self.cost.noise() * core::f64::consts::FRAC_PI_2.sqrt() + ff;
        // Least expected error; on a tie, the shorter frame (fewer cuts).
        let mut best: Option<(usize, f64)> = None;
        for i in 0..self.set.len() {
            let e = self.expected_error(i, sigma);
            let better = |(b, eb): (usize, f64)| e < eb || (e == eb && self.pred(i) < self.pred(b));
            if e.is_finite() && best.map_or(true, better) {
                best = Some((i, e));
            }
        }
        let Some((b, eb)) = best else {
            // No floor fits the deadline: choose as the fitting rule does.
            return self.select();
        };
        let choice = match self.current {
            Some(cur) if cur != b => {
                let ec = self.expected_error(cur, sigma);
                // Near-ties are common here (a cut frame of block p and a
                // whole one of block 2p can make the same image): the band
                // follows the noise, as in the fitting rule.
                let h = self.hysteresis();
                let tie_cheaper = eb <= ec && self.pred(b) < self.pred(cur) * (1.0 - h);
                if eb < ec * (1.0 - h) || tie_cheaper {
                    self.pending += 1;
                    if self.pending >= self.params.dwell || ec == f64::INFINITY {
                        self.pending = 0;
                        b
                    } else {
                        cur
                    }
                } else {
                    self.pending = 0;
                    cur
                }
            }
            _ => {
                self.pending = 0;
                b
            }
        };
        // Exploration as in the fitting rule, against the expected error
        // of the choice. A probe cannot miss here (it is cut), so it costs
        // at most one frame's error, whatever its prediction: the credit
        // is not drawn from the miss budget but grows by `probe_share` ×
        // 10 % per frame (one probe per 20 frames by default) while
        // under-sampled configurations with less error remain.
        if self.current == Some(choice) {
            let ec = self.expected_error(choice, sigma);
            let rate = 0.1 * self.params.probe_share;
            // Its floor must fit, or the probe would miss.
            if let Some(i) = self.probe_candidate(ec, rate, |s, i| s.floor_fits(i)) {
                self.probe_credit -= 1.0;
                return (i, true);
            }
        }
        (choice, false)
    }

    /// Exploration, for a current configuration that fits and has no
    /// better neighbour fitting with headroom: the least-error configuration
    /// with less error, unmeasured or measured fewer than `warmup` times
    /// (one unlucky sample must not bar it for good), whose (extrapolated, deliberately
    /// pessimistic) prediction × margin is within `probe_slack` over the
    /// budget, if the probe credit allows. The credit grows by
    /// `probe_share × target_miss_rate` per frame, so probes, the only
    /// frames chosen over budget while something cheaper fits, spend at
    /// most that share of the miss budget.
    ///
    /// The credit grows by `rate` per frame; `eligible` is the rule's own
    /// condition on a candidate (the fitting rule: its prediction within
    /// the slack; the expected-error rule: its floor fits).
    fn probe_candidate<F>(&mut self, cur_err: f64, rate: f64, eligible: F) -> Option<usize>
    where
        F: Fn(&Self, usize) -> bool,
    {
        self.probe_credit = (self.probe_credit + rate).min(1.0);
        if self.probe_credit < 1.0 {
            return None;
        }
        let warmup = self.params.cost.warmup.max(1);
        self.by_error
            .iter()
            .map(|&i| usize::from(i))
            .take_while(|&i| self.err(i) < cur_err)
            .find(|&i| self.cost.samples(i) < warmup && eligible(self, i))
    }

    fn decide_still(&mut self) -> Decision {
        self.cost.predict_all(&self.set, &mut self.preds);
        if self.step.is_none() {
            let Some(shown) = self.tracker.shown() else {
                // Nothing on screen to refine yet.
                return self.decide_render();
            };
            if shown == self.errors.best_index() {
                return Decision::Idle;
            }
            self.step = Some(self.plan_step(shown));
        }
        match self.step {
            Some(step) => self.refine_decision(step),
            None => Decision::Idle,
        }
    }

    /// Among `candidates` (configurations of one level, all finer than
    /// what is on screen), the finest whose step fits in one frame, else
    /// the coarsest: the next step is never skipped, only merged.
    fn pick_step<I, F>(&self, candidates: I, fits: F) -> Option<usize>
    where
        I: Iterator<Item = usize>,
        F: Fn(usize) -> bool,
    {
        let mut coarsest: Option<(usize, u8)> = None;
        let mut finest_fit: Option<(usize, u8)> = None;
        for i in candidates {
            let Some(o) = self.set.config(i) else {
                continue;
            };
            if coarsest.is_none_or_smaller_than(o.block) {
                coarsest = Some((i, o.block));
            }
            if fits(i) && finest_fit.is_none_or_larger_than(o.block) {
                finest_fit = Some((i, o.block));
            }
        }
        finest_fit.or(coarsest).map(|(i, _)| i)
    }

    fn plan_step(&self, shown: usize) -> Step {
        let m = self.margin();
        let share = self.params.deadline_fraction;
        let avail = self.budget_secs() * share;
        let final_idx = self.errors.best_index();
        let fresh = |target: usize| Step {
            target,
            base: None,
            remaining: self.set.rays(target).unwrap_or(0),
            resume: false,
        };
        let Some(c) = self.set.config(shown) else {
            return fresh(final_idx);
        };
        // Progressive samples: a finer block at the same level, costing the
        // extra rays only.
        let base_rays = self.set.rays(shown).unwrap_or(0);
        let per_ray = self.preds.per_ray(c.level);
        let extra = |i: usize| self.set.rays(i).unwrap_or(0).saturating_sub(base_rays);
        let finer_blocks = self
            .set
            .indices_at_level(c.level)
            .filter(|&i| self.set.config(i).is_some_and(|o| o.block < c.block));
        let progressive = self.pick_step(finer_blocks, |i| {
            per_ray.is_some_and(|r| extra(i) as f64 * r * m <= avail)
        });
        let level_step = self.plan_level_step(shown, c.level, share, m);
        match (progressive, level_step) {
            // A finer level's step within `refine_skip` times the cost of
            // the progressive one replaces it: the progressive image would
            // soon be replaced by that level's.
            (Some(t), Some(l))
                if per_ray.is_some_and(|r| {
                    self.pred(l) <= self.params.refine_skip * extra(t) as f64 * r
                }) =>
            {
                fresh(l)
            }
            (Some(t), _) => Step {
                target: t,
                base: Some(shown),
                remaining: extra(t),
                resume: false,
            },
            (None, Some(l)) => fresh(l),
            (None, None) => fresh(final_idx),
        }
    }

    /// The step to a finer level than `level` (of the image `shown`), from
    /// scratch, or `None` at level 0 (or when no finer level has a
    /// configuration).
    fn plan_level_step(&self, shown: usize, level: u8, share: f64, m: f64) -> Option<usize> {
        // At each finer level, the step target is picked among the blocks
        // that improve on the image on screen (all of them if none does).
        // Levels are skipped when a finer one costs at most `refine_skip`
        // times as much: rendering a level that is soon replaced only
        // delays the exact image.
        let shown_err = self.err(shown);
        let target_at = |level: u8| {
            let any_better = self
                .set
                .indices_at_level(level)
                .any(|i| self.err(i) < shown_err);
            let candidates = self
                .set
                .indices_at_level(level)
                .filter(move |&i| !any_better || self.err(i) < shown_err);
            self.pick_step(candidates, |i| self.fits(i, share, m))
        };
        let mut finer: Vec<u8, { crate::MAX_LEVELS }> = Vec::new();
        for l in 0..level {
            if self.set.indices_at_level(l).next().is_some() {
                // Cannot fail: fewer than MAX_LEVELS levels.
                let _ = finer.push(l);
            }
        }
        // `finer` runs from the finest level to the next finer one.
        let t_next = target_at(*finer.last()?)?;
        let limit = self.pred(t_next) * self.params.refine_skip;
        for &l in &finer {
            if let Some(t) = target_at(l) {
                if self.pred(t) <= limit {
                    return Some(t);
                }
            }
        }
        Some(t_next)
    }

    fn refine_decision(&self, step: Step) -> Decision {
        let target = self
            .set
            .config(step.target)
            .unwrap_or(Config::new(0, 0))
            .with_deadline(self.deadline());
        let fresh = step.base.is_none() && !step.resume;
        let predicted = if fresh {
            self.preds.get(step.target)
        } else {
            self.preds
                .per_ray(target.level)
                .map(|r| r * step.remaining as f64)
        };
        Decision::Refine(RefineStep {
            target,
            target_index: step.target,
            base: step.base.and_then(|b| self.set.config(b)),
            rays: step.remaining,
            resume: step.resume,
            predicted: predicted.map(Ticks::from_secs_f64),
        })
    }
}

/// Comparisons of an optional running best, keyed by its second element.
trait RunningBest<K: PartialOrd> {
    fn is_none_or_smaller_than(&self, k: K) -> bool;
    fn is_none_or_larger_than(&self, k: K) -> bool;
}

impl<K: PartialOrd + Copy> RunningBest<K> for Option<(usize, K)> {
    fn is_none_or_smaller_than(&self, k: K) -> bool {
        self.map_or(true, |(_, b)| b < k)
    }
    fn is_none_or_larger_than(&self, k: K) -> bool {
        self.map_or(true, |(_, b)| b > k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_approximation() {
        assert!((normal_upper_quantile(0.01) - 2.326).abs() < 1e-3);
        assert!((normal_upper_quantile(0.05) - 1.645).abs() < 1e-3);
        assert!(normal_upper_quantile(0.5).abs() < 1e-3);
    }
}
