//! The baseline controllers the scheduler is compared with, real
//! controllers the host's replay can run in its place: [`VtkRule`], the
//! image-sample-distance rule of VTK's ray-cast mappers, and
//! [`FixedConfig`], always the same configuration.

use crate::{
    Config, ConfigSet, Decision, FrameController, Outcome, RenderFrame, SchedError, Ticks,
};
use heapless::Vec;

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
    budget: f64,
    distance: f64,
    start: Ticks,
}

impl VtkRule {
    /// The rule on `level` of `set`, starting at distance 1 (VTK's default).
    pub fn new(set: &ConfigSet, level: u8, budget: Ticks) -> Result<VtkRule, SchedError> {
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
            budget: budget.as_secs_f64(),
            distance: 1.0,
            start: Ticks::ZERO,
        })
    }

    /// The current image sample distance.
    pub fn distance(&self) -> f64 {
        self.distance
    }
}

impl FrameController for VtkRule {
    fn begin_frame(&mut self, now: Ticks, _moving: bool) -> Decision {
        self.start = now;
        let want = self.distance.round().clamp(1.0, 9.0);
        let Some(mut pick) = self.blocks.first().copied() else {
            return Decision::Idle;
        };
        for &b in &self.blocks {
            let d = (f64::from(b.0) - want).abs();
            let dp = (f64::from(pick.0) - want).abs();
            if d < dp || (d == dp && b.0 > pick.0) {
                pick = b;
            }
        }
        Decision::Render(RenderFrame {
            config: Config::new(self.level, pick.0),
            index: pick.1,
            rays: pick.2,
            predicted: None,
            probe: false,
        })
    }

    fn end_frame(&mut self, now: Ticks, _outcome: &Outcome) {
        let t_last = (now - self.start).as_secs_f64();
        if t_last > 0.0 {
            self.distance = (self.distance * (t_last / self.budget).sqrt()).clamp(1.0, 10.0);
        }
    }
}

/// Always the same configuration.
#[derive(Clone, Copy, Debug)]
pub struct FixedConfig {
    frame: RenderFrame,
}

impl FixedConfig {
    /// Always `(level, block)` of `set`.
    pub fn new(set: &ConfigSet, level: u8, block: u8) -> Result<FixedConfig, SchedError> {
        let index = set
            .index_of(level, block)
            .ok_or(SchedError::UnknownLevel { level })?;
        Ok(Self::at_index(set, index))
    }

    /// Always the configuration at `index` of `set` (clamped to the set).
    pub fn at_index(set: &ConfigSet, index: usize) -> FixedConfig {
        let index = index.min(set.len().saturating_sub(1));
        FixedConfig {
            frame: RenderFrame {
                config: set.config(index).unwrap_or(Config::new(0, 0)),
                index,
                rays: set.rays(index).unwrap_or(0),
                predicted: None,
                probe: false,
            },
        }
    }

    /// The configuration.
    pub fn config(&self) -> Config {
        self.frame.config
    }
}

impl FrameController for FixedConfig {
    fn begin_frame(&mut self, _now: Ticks, _moving: bool) -> Decision {
        Decision::Render(self.frame)
    }
    fn end_frame(&mut self, _now: Ticks, _outcome: &Outcome) {}
}
