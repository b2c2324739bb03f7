//! What the controller knows when it decides a frame: [`Knowledge`] holds
//! the configurations, their errors, the cost model and this frame's
//! predictions, the parameters, the margin and the deadline's overrun
//! allowance. The selection rules ([`fit`](crate::fit),
//! [`expected`](crate::expected)) and refinement planning
//! ([`refine`](crate::refine)) read it; only the
//! [`Scheduler`](crate::Scheduler) changes it, between decisions.

use crate::cost::{CostModel, Predictions};
use crate::margin::Margin;
use crate::{Config, ConfigSet, ControllerParams, ErrorModel, SchedError, Ticks, MAX_CONFIGS};
use heapless::Vec;

/// The controller's models and this frame's predictions.
#[derive(Clone, Debug)]
pub(crate) struct Knowledge {
    pub(crate) set: ConfigSet,
    pub(crate) errors: ErrorModel,
    pub(crate) cost: CostModel,
    pub(crate) params: ControllerParams,
    /// Predictions of every configuration, refreshed before each decision.
    pub(crate) preds: Predictions,
    /// Configuration indices from least to most error.
    pub(crate) by_error: Vec<u8, MAX_CONFIGS>,
    /// The configuration of the first frame, before any prediction: the
    /// coarsest level at the largest block.
    pub(crate) cold_start: usize,
    pub(crate) margin: Margin,
    /// Time cut frames take past their deadline (seconds, slowly decaying
    /// maximum).
    pub(crate) overrun: f64,
}

impl Knowledge {
    /// Cold: no measurement, no prediction.
    pub(crate) fn new(
        set: ConfigSet,
        errors: ErrorModel,
        params: ControllerParams,
    ) -> Result<Knowledge, SchedError> {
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
        let overrun = params.initial_overrun.as_secs_f64();
        Ok(Knowledge {
            margin: Margin::new(&params),
            set,
            errors,
            cost,
            params,
            preds: Predictions::default(),
            by_error,
            cold_start,
            overrun,
        })
    }

    /// Refresh the predictions from the cost model.
    pub(crate) fn predict_all(&mut self) {
        self.cost.predict_all(&self.set, &mut self.preds);
    }

    /// Configuration indices from least to most error.
    pub(crate) fn by_error(&self) -> impl Iterator<Item = usize> + '_ {
        self.by_error.iter().map(|&i| usize::from(i))
    }

    /// The current margin.
    pub(crate) fn margin(&self) -> f64 {
        self.margin.value(&self.params)
    }

    /// Expected error of configuration `i` (infinite when unknown).
    pub(crate) fn err(&self, i: usize) -> f64 {
        self.errors.error(i).unwrap_or(f64::INFINITY)
    }

    /// Predicted seconds of configuration `i` (infinite when unknown).
    pub(crate) fn pred(&self, i: usize) -> f64 {
        self.preds.get(i).unwrap_or(f64::INFINITY)
    }

    /// Whether configuration `i`'s prediction × `margin` fits in `share`
    /// of the budget.
    pub(crate) fn fits(&self, i: usize, share: f64, margin: f64) -> bool {
        self.preds
            .get(i)
            .is_some_and(|p| p * margin <= self.budget_secs() * share)
    }

    /// The budget in seconds.
    pub(crate) fn budget_secs(&self) -> f64 {
        self.params.budget.as_secs_f64()
    }

    /// The current hysteresis band (see
    /// [`ControllerParams::hysteresis_per_noise`]).
    pub(crate) fn hysteresis(&self) -> f64 {
        let p = &self.params;
        (p.hysteresis_per_noise * self.cost.noise()).clamp(p.hysteresis_min, p.hysteresis_max)
    }

    /// The deadline of anytime frames: `budget × deadline_fraction`, less
    /// the time cut frames were seen to take past their deadline (the
    /// renderer finishes the work in hand and reconstructs the image after
    /// it), but never below half the budget.
    pub(crate) fn deadline(&self) -> Ticks {
        let b = self.budget_secs();
        let d = (b * self.params.deadline_fraction - self.overrun).max(0.5 * b);
        Ticks::from_secs_f64(d)
    }

    /// The fixed per-frame time of `level` (seconds), if the cost model
    /// has separated it from the ray time, else 0.
    pub(crate) fn identified_fixed(&self, level: u8) -> f64 {
        self.preds
            .level(level)
            .filter(|f| f.identified)
            .map_or(0.0, |f| f.fixed)
    }
}
