//! A simulation harness: a renderer with a known cost surface, load traces,
//! and a runner that drives any [`FrameController`] through them on a
//! [`MockClock`].
//!
//! The scheduler's tests and the benches use it to compare controllers
//! (the [`Scheduler`](crate::Scheduler) and the
//! [baselines](crate::baseline)) on identical traces: the trace's randomness is drawn once
//! per frame from a seeded [`SplitMix64`], whatever the controller decides,
//! so every controller meets the same load, noise and camera motion.
//!
//! ```
//! use tetcast_scheduler::sim::{Scenario, Trace};
//! use tetcast_scheduler::{ControllerParams, Scheduler, VtkRule};
//! let sc = Scenario::paper_like().unwrap();
//! let trace = Trace::steady(300);
//! let mut ours = Scheduler::new(sc.set.clone(), sc.errors.clone(), ControllerParams::new(sc.budget)).unwrap();
//! let mut vtk = VtkRule::new(&sc.set, &sc.errors, sc.budget, 0).unwrap();
//! let a = sc.run(&mut ours, &trace, |_| {}).unwrap();
//! let b = sc.run(&mut vtk, &trace, |_| {}).unwrap();
//! assert!(a.misses < b.misses);
//! assert!(a.mean_error < b.mean_error);
//! ```

#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::record::SummaryBuilder;
use crate::{
    Clock, ConfigSet, Decision, ErrorModel, FrameController, FrameRecord, LevelInfo, MockClock,
    Outcome, SchedError, Summary, Ticks, MAX_LEVELS,
};
use heapless::Vec;

/// SplitMix64: a tiny, seeded, deterministic generator (Steele, Lea and
/// Flood's splittable generator finalizer).
#[derive(Clone, Copy, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// The true cost of the simulated renderer. Per level ℓ: a fixed time
/// F(ℓ) and the ray time S(ℓ) of a frame of `rays_ref` rays; a frame of
/// `rays` rays takes, at load 1, mean view, no noise,
///
/// ```text
/// F(ℓ) + S(ℓ) · (rays / rays_ref)^β
/// ```
///
/// β = 1 is the textbook ray caster (time linear in rays); the paper's
/// Table 4 measures times falling about like 1/p, β ≈ 1/2 (neighbouring
/// rays share lazily transformed cells, so fewer rays cost more each).
/// A trace scales the ray part by its view factor, the whole by load and
/// noise.
#[derive(Clone, Debug)]
pub struct CostSurface {
    levels: Vec<(f64, f64), MAX_LEVELS>,
    rays_ref: f64,
    exponent: f64,
}

impl CostSurface {
    /// From `(F, S)` seconds per level, the reference ray count and β.
    pub fn new(
        levels: &[(f64, f64)],
        rays_ref: u64,
        exponent: f64,
    ) -> Result<CostSurface, SchedError> {
        let mut v = Vec::new();
        for &(f, r) in levels {
            if !(f.is_finite() && f >= 0.0 && r.is_finite() && r >= 0.0) {
                return Err(SchedError::InvalidParameter {
                    name: "cost surface",
                });
            }
            v.push((f, r)).map_err(|_| SchedError::TooManyLevels)?;
        }
        if rays_ref == 0 || !(exponent.is_finite() && exponent > 0.0) {
            return Err(SchedError::InvalidParameter {
                name: "cost surface",
            });
        }
        Ok(CostSurface {
            levels: v,
            rays_ref: rays_ref as f64,
            exponent,
        })
    }

    /// From cell counts: F = `fixed_per_cell` · cells (transforming the
    /// mesh), S = `ray_secs_per_cbrt_cell` · cells^(1/3) (a ray crosses
    /// about cells^(1/3) cells).
    pub fn from_cells(
        levels: &[LevelInfo],
        rays_ref: u64,
        exponent: f64,
        fixed_per_cell: f64,
        ray_secs_per_cbrt_cell: f64,
    ) -> Result<CostSurface, SchedError> {
        let mut v: Vec<(f64, f64), MAX_LEVELS> = Vec::new();
        for l in levels {
            let c = l.cells as f64;
            v.push((fixed_per_cell * c, ray_secs_per_cbrt_cell * c.cbrt()))
                .map_err(|_| SchedError::TooManyLevels)?;
        }
        Self::new(&v, rays_ref, exponent)
    }

    /// F(ℓ) in seconds (0 for an unknown level).
    pub fn fixed(&self, level: u8) -> f64 {
        self.levels.get(usize::from(level)).map_or(0.0, |l| l.0)
    }

    /// Seconds for the rays of a frame of `rays` rays at `level`.
    pub fn ray_secs(&self, level: u8, rays: u64) -> f64 {
        let s = self.levels.get(usize::from(level)).map_or(0.0, |l| l.1);
        s * (rays as f64 / self.rays_ref).powf(self.exponent)
    }

    /// Rays a frame at `level` traces in `secs` of ray time (the inverse of
    /// [`ray_secs`](Self::ray_secs)).
    pub fn rays_in(&self, level: u8, secs: f64) -> f64 {
        let s = self.levels.get(usize::from(level)).map_or(0.0, |l| l.1);
        if s <= 0.0 || secs <= 0.0 {
            return 0.0;
        }
        self.rays_ref * (secs / s).powf(1.0 / self.exponent)
    }

    /// Seconds of a full frame at load 1, mean view, no noise.
    pub fn frame_secs(&self, level: u8, rays: u64) -> f64 {
        self.fixed(level) + self.ray_secs(level, rays)
    }
}

/// How the machine's speed changes over a trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Load {
    /// Always 1.
    Steady,
    /// 1 before frame `at`, `factor` from then on (another process takes a
    /// core: factor 2).
    Step {
        /// First slow frame.
        at: u64,
        /// Slowdown.
        factor: f64,
    },
    /// `factor` during frames `from..until`, 1 otherwise.
    Burst {
        /// First slow frame.
        from: u64,
        /// First frame fast again.
        until: u64,
        /// Slowdown.
        factor: f64,
    },
}

/// When the camera moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Always moving.
    Moving,
    /// Repeatedly `moving` frames of motion, then `still` frames still.
    Cycle {
        /// Moving frames per cycle.
        moving: u64,
        /// Still frames per cycle.
        still: u64,
    },
}

/// A load trace: length, machine load, frame-time noise, view-dependent
/// cost, camera motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trace {
    /// Frames to run.
    pub frames: u64,
    /// Machine load.
    pub load: Load,
    /// Per-frame multiplicative noise, uniform in [1 − noise, 1 + noise).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Per-ray cost swings by ± this share as the camera orbits.
    pub view_swing: f64,
    /// Frames per orbit.
    pub view_period: u64,
    /// Camera motion.
    pub motion: Motion,
}

impl Trace {
    /// Constant load, no noise, always moving.
    pub fn steady(frames: u64) -> Trace {
        Trace {
            frames,
            load: Load::Steady,
            noise: 0.0,
            seed: 1,
            view_swing: 0.0,
            view_period: 1,
            motion: Motion::Moving,
        }
    }
    /// The machine becomes `factor` times slower at frame `at`.
    pub fn step(frames: u64, at: u64, factor: f64) -> Trace {
        Trace {
            load: Load::Step { at, factor },
            ..Trace::steady(frames)
        }
    }
    /// Constant load with uniform noise of ± `amplitude`.
    pub fn noisy(frames: u64, amplitude: f64, seed: u64) -> Trace {
        Trace {
            noise: amplitude,
            seed,
            ..Trace::steady(frames)
        }
    }
    /// The same trace with camera motion `motion`.
    pub fn with_motion(self, motion: Motion) -> Trace {
        Trace { motion, ..self }
    }
    /// The same trace with noise ± `amplitude` from `seed`.
    pub fn with_noise(self, amplitude: f64, seed: u64) -> Trace {
        Trace {
            noise: amplitude,
            seed,
            ..self
        }
    }
    /// The same trace with per-ray cost swinging ± `swing` over `period`
    /// frames.
    pub fn with_view(self, swing: f64, period: u64) -> Trace {
        Trace {
            view_swing: swing,
            view_period: period.max(1),
            ..self
        }
    }

    /// Machine load at `frame`.
    pub fn load_at(&self, frame: u64) -> f64 {
        match self.load {
            Load::Steady => 1.0,
            Load::Step { at, factor } => {
                if frame >= at {
                    factor
                } else {
                    1.0
                }
            }
            Load::Burst {
                from,
                until,
                factor,
            } => {
                if (from..until).contains(&frame) {
                    factor
                } else {
                    1.0
                }
            }
        }
    }

    /// View factor on the per-ray cost at `frame`.
    pub fn view_at(&self, frame: u64) -> f64 {
        let phase = (frame % self.view_period) as f64 / self.view_period as f64;
        1.0 + self.view_swing * (core::f64::consts::TAU * phase).sin()
    }

    /// Whether the camera moves at `frame`.
    pub fn moving_at(&self, frame: u64) -> bool {
        match self.motion {
            Motion::Moving => true,
            Motion::Cycle { moving, still } => frame % (moving + still).max(1) < moving,
        }
    }
}

/// A simulated data set and renderer: configurations, their true errors
/// (the error model the scheduler is also given, as if measured offline),
/// their true cost, and the budget.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The configurations.
    pub set: ConfigSet,
    /// Their errors.
    pub errors: ErrorModel,
    /// Their true cost.
    pub surface: CostSurface,
    /// The frame budget.
    pub budget: Ticks,
    /// Share of a cut frame's rays traced before the deadline is looked at
    /// (the renderer's first level: 1/16, the `4p` grid of a block anytime
    /// frame). A frame whose floor takes longer than the deadline ends when
    /// the floor is done.
    pub cut_floor: f64,
}

impl Scenario {
    /// A scenario from its parts; the surface must cover every level.
    pub fn new(
        set: ConfigSet,
        errors: ErrorModel,
        surface: CostSurface,
        budget: Ticks,
    ) -> Result<Scenario, SchedError> {
        if surface.levels.len() < set.levels().len() {
            return Err(SchedError::InvalidParameter {
                name: "cost surface",
            });
        }
        if errors.len() != set.len() {
            return Err(SchedError::InvalidParameter { name: "errors" });
        }
        if budget == Ticks::ZERO {
            return Err(SchedError::InvalidParameter { name: "budget" });
        }
        Ok(Scenario {
            set,
            errors,
            surface,
            budget,
            cut_floor: 1.0 / 16.0,
        })
    }

    /// A scenario after the paper: a 512² image; five levels with 0, 25,
    /// 50, 75 and 90 % of a million-cell mesh simplified away (the paper's
    /// simplification rates); blocks 1 to 9 (the paper's range); 30 Hz.
    /// The full frame (level 0, block 1) takes 150 ms at load 1, 4 % of it
    /// fixed, and times fall like 1/p (β = 1/2), as in the paper's Table 4
    /// (Blunt Fin: 2.8 s at p = 1, 1.6 s at 2, 1.2 s at 3, 0.4 s at 9). The
    /// errors are the default model.
    pub fn paper_like() -> Result<Scenario, SchedError> {
        Self::five_levels(0.006, 0.5)
    }

    /// The same data set on a textbook ray caster: time linear in rays
    /// (β = 1), 10 ms of the full frame's 150 ms fixed.
    pub fn rays_linear() -> Result<Scenario, SchedError> {
        Self::five_levels(0.010, 1.0)
    }

    fn five_levels(fixed0: f64, exponent: f64) -> Result<Scenario, SchedError> {
        let levels = [1_000_000u64, 750_000, 500_000, 250_000, 100_000].map(LevelInfo::new);
        let set = ConfigSet::grid(512, 512, &levels, &[1, 2, 3, 4, 5, 6, 7, 8, 9])?;
        let rays_ref = 512 * 512;
        let surface = CostSurface::from_cells(
            &levels,
            rays_ref,
            exponent,
            fixed0 / 1e6,
            (0.150 - fixed0) / 1e6f64.cbrt(),
        )?;
        let errors = ErrorModel::default_for(&set);
        Scenario::new(set, errors, surface, Ticks::from_nanos(1_000_000_000 / 30))
    }

    /// True seconds of configuration `index` at `load`, mean view, no noise.
    pub fn true_secs(&self, index: usize, load: f64) -> f64 {
        match (self.set.config(index), self.set.rays(index)) {
            (Some(c), Some(r)) => load * self.surface.frame_secs(c.level, r),
            _ => f64::INFINITY,
        }
    }

    /// The least-error configuration whose true time at `load` fits in
    /// `share` of the budget, or the cheapest.
    pub fn best_fitting(&self, load: f64, share: f64) -> usize {
        let budget = self.budget.as_secs_f64() * share;
        let mut best: Option<usize> = None;
        let mut cheapest = 0;
        for i in 0..self.set.len() {
            let t = self.true_secs(i, load);
            if t < self.true_secs(cheapest, load) {
                cheapest = i;
            }
            let e = self.errors.error(i).unwrap_or(f64::INFINITY);
            let better = match best {
                None => true,
                Some(b) => e < self.errors.error(b).unwrap_or(f64::INFINITY),
            };
            if t <= budget && better {
                best = Some(i);
            }
        }
        best.unwrap_or(cheapest)
    }

    /// Execute `decision` on the simulated renderer: (seconds, rays traced,
    /// cut). A refinement step's rays cost what they cost on average in a
    /// full frame of the target configuration; a step from scratch (no
    /// base, not resumed) pays the level's fixed time too.
    pub fn execute(
        &self,
        decision: &Decision,
        load: f64,
        view: f64,
        noise: f64,
    ) -> (f64, u64, bool) {
        let (level, rays, full, setup, deadline) = match decision {
            Decision::Render(r) => (r.config.level, r.rays, r.rays, true, r.config.deadline),
            Decision::Refine(s) => (
                s.target.level,
                s.rays,
                self.set.rays(s.target_index).unwrap_or(s.rays),
                s.base.is_none() && !s.resume,
                s.target.deadline,
            ),
            Decision::Idle => return (0.0, 0, false),
        };
        let k = load * noise;
        let fixed = if setup {
            k * self.surface.fixed(level)
        } else {
            0.0
        };
        let full_ray_secs = k * view * self.surface.ray_secs(level, full);
        let per_ray = if full > 0 {
            full_ray_secs / full as f64
        } else {
            0.0
        };
        let ray_secs = |r: u64| {
            if r == full {
                full_ray_secs
            } else if matches!(decision, Decision::Render(_)) {
                k * view * self.surface.ray_secs(level, r)
            } else {
                r as f64 * per_ray
            }
        };
        let secs = fixed + ray_secs(rays);
        match deadline.map(Ticks::as_secs_f64) {
            Some(d) if secs > d => {
                let left = d - fixed;
                let traced = if left <= 0.0 {
                    0.0
                } else if matches!(decision, Decision::Render(_)) {
                    self.surface.rays_in(level, left / (k * view))
                } else if per_ray > 0.0 {
                    left / per_ray
                } else {
                    0.0
                };
                // The floor is traced whatever the deadline.
                let floor = (self.cut_floor * rays as f64).ceil();
                if traced < floor {
                    let floor_secs = fixed
                        + if matches!(decision, Decision::Render(_)) {
                            k * view * self.surface.ray_secs(level, floor as u64)
                        } else {
                            floor * per_ray
                        };
                    (floor_secs.max(d), floor as u64, true)
                } else {
                    (d, (traced as u64).min(rays), true)
                }
            }
            _ => (secs, rays, false),
        }
    }

    /// Run `ctl` through `trace`, frames paced at the budget (a frame that
    /// ends early waits for the next period). Every record the controller
    /// returns goes to `on_record`; the summary of the run is returned.
    pub fn run<C, F>(
        &self,
        ctl: &mut C,
        trace: &Trace,
        mut on_record: F,
    ) -> Result<Summary, SchedError>
    where
        C: FrameController + ?Sized,
        F: FnMut(&FrameRecord),
    {
        let clock = MockClock::new();
        let mut rng = SplitMix64::new(trace.seed);
        let mut summary = SummaryBuilder::new();
        for frame in 0..trace.frames {
            let noise = 1.0 + trace.noise * (2.0 * rng.next_f64() - 1.0);
            let moving = trace.moving_at(frame);
            let start = clock.now();
            let decision = ctl.begin_frame(start, moving);
            let (secs, rays, cut) =
                self.execute(&decision, trace.load_at(frame), trace.view_at(frame), noise);
            clock.advance(Ticks::from_secs_f64(secs));
            let end = clock.now();
            let outcome = Outcome { rays, cut };
            let rec = ctl.end_frame(end, &outcome)?;
            summary.push(&rec);
            on_record(&rec);
            clock.advance(self.budget - (end - start));
        }
        Ok(summary.finish())
    }
}
