//! The controller's tuning: [`ControllerParams`], with the defaults for a
//! budget and the range check every [`Scheduler`](crate::Scheduler) runs
//! on construction.

use crate::cost::CostParams;
use crate::{SchedError, Ticks};

/// The selection rule of moving frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Rule {
    /// The fitting rule: the least error predicted to fit the budget with
    /// the margin. Frames carry no deadline and are never cut.
    #[default]
    Fit,
    /// The fitting rule's choice, but every full frame carries the deadline
    /// `budget × deadline_fraction` and is cut there: the deadline as the
    /// last line of defence against a wrong prediction.
    FitWithDeadline,
    /// Anytime frames chosen by expected error: every full frame carries
    /// the deadline and is cut there, and the choice is the least
    /// *expected* error over the noise, counting the frames the noise will
    /// cut as the coarser image their traced rays make
    /// ([`ErrorModel::cut_error`](crate::ErrorModel::cut_error)).
    ExpectedError,
}

impl Rule {
    /// Whether full frames carry the anytime deadline and are cut there.
    pub fn anytime(self) -> bool {
        match self {
            Rule::Fit => false,
            Rule::FitWithDeadline | Rule::ExpectedError => true,
        }
    }
}

/// Tuning of the [`Scheduler`](crate::Scheduler). [`ControllerParams::new`] gives the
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
    /// How moving frames are chosen, and whether they carry the deadline.
    pub rule: Rule,
    /// Deadline of anytime frames and refinement steps, as a share of the
    /// budget (0, 1].
    pub deadline_fraction: f64,
    /// What a cut frame is expected to take past its deadline before one
    /// has been measured (the finishing of the image, which grows with
    /// its pixels): the host measures it before the loop. The allowance
    /// the deadline leaves for it starts here and then follows the frames
    /// (a slowly decaying maximum). Below the budget.
    pub initial_overrun: Ticks,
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
    /// within [2 %, 15 %], dwell 2, margin in [1, 4] starting at 1.1, the
    /// fitting rule without deadline ([`Rule::Fit`]), refinement on.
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
            rule: Rule::Fit,
            deadline_fraction: 1.0,
            initial_overrun: Ticks::ZERO,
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
        if self.initial_overrun >= self.budget {
            return bad("initial_overrun");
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
