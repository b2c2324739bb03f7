//! The per-frame controller, [`Scheduler`]: each frame it refreshes the
//! predictions, decides (a moving frame by the selection rule, a still
//! one by refinement planning), and when the frame ends it learns from the
//! measured time and accounts the frame.
//!
//! ARCHITECTURE.md ("Scheduler") says why it looks the way it does.

use crate::cost::{CostModel, Predictions};
use crate::fit::{self, Choice, Pick};
use crate::knowledge::Knowledge;
#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::record::{FrameLog, FrameRecord};
use crate::refine::{self, Step};
use crate::{
    expected, Clock, Config, ConfigSet, ControllerParams, Decision, ErrorModel, Outcome,
    RenderFrame, Rule, SchedError, Ticks,
};

/// The frame scheduler.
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
/// // The host renders; here a frame costs 2 ms + 0.5 µs per ray.
/// let cost = |rays: u64| Ticks::from_micros(2_000 + rays / 2);
/// let mut last = None;
/// for _ in 0..20 {
///     let d = s.begin(&clock, true);
///     let rays = d.rays();
///     clock.advance(cost(rays));
///     let rec = s.end(&clock, Outcome::complete(rays)).unwrap();
///     clock.advance(rec.slack()); // wait for the next frame
///     last = Some(rec);
/// }
/// // It settled on the least-error configuration whose frame fits.
/// let set = s.set();
/// let truth = (0..set.len())
///     .filter(|&i| cost(set.rays(i).unwrap()) <= s.budget())
///     .min_by(|&a, &b| s.errors().error(a).unwrap().total_cmp(&s.errors().error(b).unwrap()))
///     .unwrap();
/// let last = last.unwrap();
/// assert!(last.hit() && last.config == set.config(truth).unwrap(), "{last:?}");
/// assert!(s.end(&clock, Outcome::complete(0)).is_err()); // no frame in progress
/// ```
#[derive(Clone, Debug)]
pub struct Scheduler {
    k: Knowledge,
    choice: Choice,
    still: bool,
    step: Option<Step>,
    last_cut: Option<(usize, u64)>,
    log: FrameLog,
    last_time_to_exact: Option<Ticks>,
}

impl Scheduler {
    /// A cold scheduler. All memory it will ever use is allocated here (in
    /// fact, inline in the value).
    pub fn new(
        set: ConfigSet,
        errors: ErrorModel,
        params: ControllerParams,
    ) -> Result<Scheduler, SchedError> {
        let k = Knowledge::new(set, errors, params)?;
        let log = FrameLog::new(&k.errors);
        Ok(Scheduler {
            k,
            choice: Choice::default(),
            still: false,
            step: None,
            last_cut: None,
            log,
            last_time_to_exact: None,
        })
    }

    /// The configuration set.
    pub fn set(&self) -> &ConfigSet {
        &self.k.set
    }
    /// The error model.
    pub fn errors(&self) -> &ErrorModel {
        &self.k.errors
    }
    /// The cost model.
    pub fn cost(&self) -> &CostModel {
        &self.k.cost
    }
    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.k.params
    }
    /// The budget.
    pub fn budget(&self) -> Ticks {
        self.k.params.budget
    }
    /// Change the budget (e.g. a new target frame rate).
    pub fn set_budget(&mut self, budget: Ticks) -> Result<(), SchedError> {
        if budget == Ticks::ZERO {
            return Err(SchedError::InvalidParameter { name: "budget" });
        }
        self.k.params.budget = budget;
        Ok(())
    }
    /// Frames completed.
    pub fn frames(&self) -> u64 {
        self.log.frames()
    }
    /// The configuration chosen for moving frames (index into the set).
    pub fn current(&self) -> Option<usize> {
        self.choice.current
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
        self.log.error()
    }

    /// The record of shown frames.
    pub fn log(&self) -> &FrameLog {
        &self.log
    }

    /// The safety margin predictions are multiplied by:
    /// exp(trim + z·max(0, s_fast − k·s_slow)), clamped to
    /// [margin_min, margin_max] (see ARCHITECTURE.md, "Scheduler").
    pub fn margin(&self) -> f64 {
        self.k.margin()
    }

    /// The two parts of the margin's logarithm: the transient feed-forward
    /// z·max(0, s_fast − k·s_slow), and the feedback trim.
    pub fn margin_parts(&self) -> (f64, f64) {
        self.k.margin.parts(&self.k.params)
    }

    /// The current prediction (seconds) of the configuration at `index`.
    pub fn predict(&self, index: usize) -> Option<f64> {
        self.k.cost.predict(&self.k.set, index)
    }

    /// The predictions used by the last decision.
    pub fn predictions(&self) -> &Predictions {
        &self.k.preds
    }

    /// The current hysteresis band (see
    /// [`ControllerParams::hysteresis_per_noise`]).
    pub fn hysteresis(&self) -> f64 {
        self.k.hysteresis()
    }

    /// Begin a frame at `now`; `moving` says whether the camera moved since
    /// the last frame. A frame begun and never ended is forgotten.
    pub fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision {
        let decision = if moving || !self.k.params.refine {
            self.still = false;
            self.step = None;
            self.decide_render()
        } else {
            if !self.still {
                self.still = true;
                self.step = None;
                if let Some((idx, traced)) = self.last_cut {
                    let planned = self.k.set.rays(idx).unwrap_or(traced);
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
        self.log.begin(now, moving, decision);
        decision
    }

    /// [`begin_frame`](Self::begin_frame) reading the time from `clock`.
    pub fn begin<C: Clock + ?Sized>(&mut self, clock: &C, moving: bool) -> Decision {
        self.begin_frame(clock.now(), moving)
    }

    /// End the frame begun last, at `now`, with what the host did; learn
    /// from it and account it.
    pub fn end_frame(&mut self, now: Ticks, outcome: Outcome) -> Result<FrameRecord, SchedError> {
        let f = self.log.begun().ok_or(SchedError::NoFrameInProgress)?;
        let elapsed = now - f.start;
        match f.decision {
            Decision::Render(r) => self.learn_render(&r, elapsed, outcome),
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
        let rec = self.log.end(
            &self.k.set,
            &self.k.errors,
            now,
            self.k.params.budget,
            &outcome,
        )?;
        if rec.time_to_exact.is_some() {
            self.last_time_to_exact = rec.time_to_exact;
        }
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

    /// Learn from a full frame `r` that took `elapsed`: the cost model, the
    /// overrun past the deadline, the margin, and where a cut left off.
    fn learn_render(&mut self, r: &RenderFrame, elapsed: Ticks, outcome: Outcome) {
        let k = &mut self.k;
        let secs = elapsed.as_secs_f64();
        let cut = outcome.cut && outcome.rays < r.rays;
        // What a cut frame took past its deadline: a running maximum that
        // forgets slowly (1 % a frame), so the next deadlines leave room
        // for it.
        k.overrun *= 0.99;
        if let (true, Some(d)) = (cut, r.config.deadline) {
            let past = (elapsed.as_secs_f64() - d.as_secs_f64()).max(0.0);
            k.overrun = k.overrun.max(past);
        }
        let floor_rays = (k.params.cut_floor * r.rays as f64).ceil() as u64;
        // A frame cut on its floor stands for the full frame by the floor's
        // share of the time, not of the rays (the floor's rays are the
        // costly ones: they transform the cells).
        let model_rays = if cut && outcome.rays <= floor_rays {
            ((r.rays as f64 * k.params.cut_floor_time).round() as u64).max(outcome.rays)
        } else {
            outcome.rays
        };
        let obs = k.cost.observe(&k.set, r.index, model_rays, secs, cut);
        let exceeded = match (obs, r.predicted) {
            // With a tolerance of 0.1 % for tick rounding: a noise-free
            // frame at margin 1 is no exceedance.
            (Some(o), Some(p)) => o.equivalent_secs > p.as_secs_f64() * k.margin() * (1.0 + 1e-3),
            _ => false,
        };
        // A probe's error is the extrapolation's, not the noise the margin
        // is for.
        if !r.probe {
            let residual = obs.and_then(|o| o.log_residual);
            // The expected-error rule cuts frames on purpose: its margin
            // guards the floor against misses, so a cut that ended in time
            // is no exceedance.
            let over = if k.params.rule == Rule::ExpectedError {
                elapsed > k.params.budget
            } else {
                exceeded || cut
            };
            k.margin.adapt(&k.params, residual, over);
        }
        self.last_cut = if cut {
            Some((r.index, outcome.rays))
        } else {
            None
        };
    }

    fn decide_render(&mut self) -> Decision {
        self.k.predict_all();
        let k = &self.k;
        let pick = if k.preds.any() {
            match k.params.rule {
                Rule::ExpectedError => expected::choose(k, &mut self.choice),
                Rule::Fit | Rule::FitWithDeadline => fit::choose(k, &mut self.choice),
            }
        } else {
            Pick::choice(k.cold_start)
        };
        if !pick.probe {
            self.choice.current = Some(pick.index);
        }
        let i = pick.index;
        let mut config = k.set.config(i).unwrap_or(Config::new(0, 0));
        if k.params.rule.anytime() {
            config = config.with_deadline(k.deadline());
        }
        Decision::Render(RenderFrame {
            config,
            index: i,
            rays: k.set.rays(i).unwrap_or(0),
            predicted: k.preds.get(i).map(Ticks::from_secs_f64),
            probe: pick.probe,
        })
    }

    fn decide_still(&mut self) -> Decision {
        self.k.predict_all();
        if self.step.is_none() {
            let Some(shown) = self.log.shown() else {
                // Nothing on screen to refine yet.
                return self.decide_render();
            };
            if shown == self.k.errors.best_index() {
                return Decision::Idle;
            }
            self.step = Some(refine::plan_step(&self.k, shown));
        }
        match self.step {
            Some(step) => refine::decision(&self.k, step),
            None => Decision::Idle,
        }
    }
}
