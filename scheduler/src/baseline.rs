//! The baseline controllers the scheduler is compared with, real
//! controllers the host's replay can run in its place: [`VtkRule`], the
//! image-sample-distance rule of VTK's ray-cast mappers, and
//! [`FixedConfig`], always the same configuration.

#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::{
    Config, ConfigSet, Decision, ErrorModel, FrameController, FrameLog, FrameRecord, Outcome,
    RenderFrame, SchedError, Ticks,
};
use heapless::Vec;

/// What a baseline's frames are accounted against (its configurations,
/// their errors, the budget), and its record of them.
#[derive(Clone, Debug)]
struct Ledger {
    set: ConfigSet,
    errors: ErrorModel,
    budget: Ticks,
    log: FrameLog,
}

impl Ledger {
    fn new(set: &ConfigSet, errors: &ErrorModel, budget: Ticks) -> Ledger {
        Ledger {
            set: set.clone(),
            errors: errors.clone(),
            budget,
            log: FrameLog::new(errors),
        }
    }

    /// Note the frame `decision` beginning at `now`, and hand it on.
    fn begin(&mut self, now: Ticks, moving: bool, decision: Decision) -> Decision {
        self.log.begin(now, moving, decision);
        decision
    }

    fn end(&mut self, now: Ticks, outcome: &Outcome) -> Result<FrameRecord, SchedError> {
        self.log
            .end(&self.set, &self.errors, now, self.budget, outcome)
    }
}

/// VTK's rule for its ray-cast mappers' `AutoAdjustSampleDistances`:
/// after each frame, image sample distance ← distance · √(t_last /
/// t_budget), clamped to [1, 10] (`MinimumImageSampleDistance`,
/// `MaximumImageSampleDistance`); the block is the distance rounded, within
/// 1..=9 (the nearest block of the set). No smoothing, no level of detail:
/// it renders one fixed level.
#[derive(Clone, Debug)]
pub struct VtkRule {
    blocks: Vec<(u8, usize, u64), 16>,
    level: u8,
    distance: f64,
    ledger: Ledger,
}

impl VtkRule {
    /// The rule on `level` of `set` (whose configurations have `errors`),
    /// for `budget`, starting at distance 1 (VTK's default).
    pub fn new(
        set: &ConfigSet,
        errors: &ErrorModel,
        budget: Ticks,
        level: u8,
    ) -> Result<VtkRule, SchedError> {
        let mut blocks = Vec::new();
        for i in set.indices_at_level(level) {
            if let (Some(c), Some(r)) = (set.config(i), set.rays(i)) {
                if (1..=9).contains(&c.block) {
                    blocks
                        .push((c.block, i, r))
                        .map_err(|_| SchedError::TooManyConfigs)?;
                }
            }
        }
        if blocks.is_empty() {
            return Err(SchedError::UnknownLevel { level });
        }
        if budget == Ticks::ZERO {
            return Err(SchedError::InvalidParameter { name: "budget" });
        }
        Ok(VtkRule {
            blocks,
            level,
            distance: 1.0,
            ledger: Ledger::new(set, errors, budget),
        })
    }

    /// The current image sample distance.
    pub fn distance(&self) -> f64 {
        self.distance
    }
}

impl FrameController for VtkRule {
    fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision {
        let want = self.distance.round().clamp(1.0, 9.0);
        let Some(mut pick) = self.blocks.first().copied() else {
            return self.ledger.begin(now, moving, Decision::Idle);
        };
        for &b in &self.blocks {
            let d = (f64::from(b.0) - want).abs();
            let dp = (f64::from(pick.0) - want).abs();
            if d < dp || (d == dp && b.0 > pick.0) {
                pick = b;
            }
        }
        let decision = Decision::Render(RenderFrame {
            config: Config::new(self.level, pick.0),
            index: pick.1,
            rays: pick.2,
            predicted: None,
            probe: false,
        });
        self.ledger.begin(now, moving, decision)
    }

    fn end_frame(&mut self, now: Ticks, outcome: &Outcome) -> Result<FrameRecord, SchedError> {
        let rec = self.ledger.end(now, outcome)?;
        let t_last = rec.actual.as_secs_f64();
        if t_last > 0.0 {
            let budget = self.ledger.budget.as_secs_f64();
            self.distance = (self.distance * (t_last / budget).sqrt()).clamp(1.0, 10.0);
        }
        Ok(rec)
    }
}

/// Always the same configuration.
#[derive(Clone, Debug)]
pub struct FixedConfig {
    frame: RenderFrame,
    ledger: Ledger,
}

impl FixedConfig {
    /// Always `(level, block)` of `set` (whose configurations have
    /// `errors`), accounted against `budget`.
    pub fn new(
        set: &ConfigSet,
        errors: &ErrorModel,
        budget: Ticks,
        level: u8,
        block: u8,
    ) -> Result<FixedConfig, SchedError> {
        let index = set
            .index_of(level, block)
            .ok_or(SchedError::UnknownLevel { level })?;
        Ok(Self::at_index(set, errors, budget, index))
    }

    /// Always the configuration at `index` of `set` (clamped to the set).
    pub fn at_index(
        set: &ConfigSet,
        errors: &ErrorModel,
        budget: Ticks,
        index: usize,
    ) -> FixedConfig {
        let index = index.min(set.len().saturating_sub(1));
        FixedConfig {
            frame: RenderFrame {
                config: set.config(index).unwrap_or(Config::new(0, 0)),
                index,
                rays: set.rays(index).unwrap_or(0),
                predicted: None,
                probe: false,
            },
            ledger: Ledger::new(set, errors, budget),
        }
    }

    /// The configuration.
    pub fn config(&self) -> Config {
        self.frame.config
    }
}

impl FrameController for FixedConfig {
    fn begin_frame(&mut self, now: Ticks, moving: bool) -> Decision {
        self.ledger.begin(now, moving, Decision::Render(self.frame))
    }
    fn end_frame(&mut self, now: Ticks, outcome: &Outcome) -> Result<FrameRecord, SchedError> {
        self.ledger.end(now, outcome)
    }
}
