//! The cost model: predicted frame time of every configuration, learned
//! online from measured frames.
//!
//! # Model
//!
//! A frame of configuration (ℓ, p) costs about
//!
//! ```text
//! time ≈ load · (fixed(ℓ) + rays(p) · per_ray(ℓ))
//! ```
//!
//! where `fixed(ℓ)` is the work independent of the ray count (boundary
//! transform and sort, per the paper's step 1–2), `per_ray(ℓ)` the mean cost
//! of a ray through level ℓ from the current view, and `load` a single
//! factor shared by all configurations: how fast the machine is right now.
//!
//! # What is stored
//!
//! * For every configuration that was ever rendered, an exponentially
//!   weighted (geometric) mean of its frame time divided by the load at the
//!   time of measurement (its *normalized* time). A measured configuration is
//!   predicted from its own mean: no model error.
//! * The shared `load` factor. Each frame's log-residual `e = ln(t/pred)`
//!   is split: a share `load_gain` moves the load (so every configuration,
//!   measured or not, follows a change of machine speed), and a share `gain`
//!   of the rest moves the configuration's own mean. A residual larger than
//!   `surprise_threshold` times the running noise level is a *surprise*
//!   (another process took a core, the view jumped): then the larger
//!   `surprise_*` gains apply, so that a step change is absorbed in a frame
//!   or two, while ordinary noise is averaged over several frames.
//! * The noise level: a running mean absolute log-residual.
//!
//! # Unmeasured configurations
//!
//! From the measured configurations of the same level, `fixed` and
//! `per_ray` are fitted by recency-weighted least squares over ray count,
//! once at least two block sizes with ray counts differing by 20 % were
//! measured. With a single measured block size the split is unknown and the
//! prediction leans pessimistic: towards more rays, all cost is taken as
//! per-ray; towards fewer rays, a share `fixed_share_prior` is taken as
//! fixed. A level with no measurement is predicted from the nearest measured
//! level at the same ray count, scaled by the ratio of cell counts to a
//! power between 1/3 (a ray crosses about cells^(1/3) cells) and 1 (the
//! paper's step 1, transforming the mesh, is linear in cells): 0.45
//! towards finer levels, 1/3 towards coarser. Both lean pessimistic, and a
//! configuration is never predicted cheaper than a measured one it
//! dominates (no more cells, no more rays), so that extrapolation errs
//! towards predicting too long: a too-long prediction costs some error for
//! a frame, a too-short one costs a deadline miss. A pessimistic model
//! corrects itself as the controller climbs towards finer configurations;
//! an optimistic one would need a miss to learn.
//!
//! Nothing is predicted before the first measurement.

#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::{ConfigSet, SchedError, MAX_CONFIGS, MAX_LEVELS};
use heapless::Vec;

/// The noise level never drops below 1 % (log units), so that in a
/// noise-free run a tiny drift is not a "surprise".
const NOISE_FLOOR: f64 = 0.01;

/// A fitted fixed cost is at most this share of the cheapest measured frame
/// of its level.
const MAX_FIXED_SHARE: f64 = 0.9;

/// Tuning of the [`CostModel`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostParams {
    /// Weight of a new measurement in a configuration's own mean (0, 1].
    pub gain: f64,
    /// Share of a log-residual that moves the shared load factor [0, 1].
    pub load_gain: f64,
    /// [`gain`](Self::gain) on a surprise.
    pub surprise_gain: f64,
    /// [`load_gain`](Self::load_gain) on a surprise.
    pub surprise_load_gain: f64,
    /// A residual is a surprise when |ln(t/pred)| exceeds this many times
    /// the running noise level.
    pub surprise_threshold: f64,
    /// Smoothing of the running noise level (0, 1].
    pub noise_smoothing: f64,
    /// Noise level (mean |ln(t/pred)|) assumed before any measurement.
    pub initial_noise: f64,
    /// Share of a single measured frame's time taken as fixed when
    /// extrapolating to fewer rays [0, 1].
    pub fixed_share_prior: f64,
    /// A level never measured is predicted from the nearest measured
    /// level at the same ray count, scaled by the cell ratio to this power
    /// when the level is finer. A ray crosses about cells^(1/3) cells and
    /// the fixed cost grows like cells, so the truth lies between 1/3 and 1
    /// and nearer 1/3 when rays dominate; above 1/3 is pessimistic.
    pub cell_exponent_up: f64,
    /// ...and to this power when the level is coarser (1/3 is pessimistic:
    /// the time shrinks at least that fast).
    pub cell_exponent_down: f64,
    /// Measurements older than this many observed frames weigh e⁻¹ in a
    /// level's fit.
    pub recency: f64,
    /// A measured configuration is predicted from its own mean and its
    /// level's fit, weighted n_eff : `prior_weight`, where n_eff is its
    /// number of measurements faded by e^(−age/recency): few or old
    /// measurements give way to what the level's other configurations say.
    pub prior_weight: f64,
    /// A configuration's first `warmup` measurements only average into its
    /// own mean (gain 1/n): their residuals are its own estimation error,
    /// not a change of load, and move neither the load nor the noise level.
    pub warmup: u32,
}

impl Default for CostParams {
    fn default() -> Self {
        CostParams {
            gain: 0.03,
            load_gain: 0.1,
            surprise_gain: 0.5,
            surprise_load_gain: 0.9,
            surprise_threshold: 3.0,
            noise_smoothing: 0.05,
            initial_noise: 0.1,
            fixed_share_prior: 0.5,
            cell_exponent_up: 0.45,
            cell_exponent_down: 1.0 / 3.0,
            recency: 300.0,
            warmup: 4,
            prior_weight: 1.0,
        }
    }
}

fn unit(x: f64) -> bool {
    x.is_finite() && (0.0..=1.0).contains(&x)
}

impl CostParams {
    /// Check every parameter is in range.
    pub fn validate(&self) -> Result<(), SchedError> {
        let bad = |name| Err(SchedError::InvalidParameter { name });
        if !(unit(self.gain) && self.gain > 0.0) {
            return bad("gain");
        }
        if !unit(self.load_gain) {
            return bad("load_gain");
        }
        if !(unit(self.surprise_gain) && self.surprise_gain > 0.0) {
            return bad("surprise_gain");
        }
        if !unit(self.surprise_load_gain) {
            return bad("surprise_load_gain");
        }
        if !(self.surprise_threshold.is_finite() && self.surprise_threshold > 0.0) {
            return bad("surprise_threshold");
        }
        if !(unit(self.noise_smoothing) && self.noise_smoothing > 0.0) {
            return bad("noise_smoothing");
        }
        if !(self.initial_noise.is_finite() && self.initial_noise > 0.0) {
            return bad("initial_noise");
        }
        if !unit(self.fixed_share_prior) {
            return bad("fixed_share_prior");
        }
        for (x, name) in [
            (self.cell_exponent_up, "cell_exponent_up"),
            (self.cell_exponent_down, "cell_exponent_down"),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return bad(name);
            }
        }
        if !(self.recency.is_finite() && self.recency > 0.0) {
            return bad("recency");
        }
        if !(self.prior_weight.is_finite() && self.prior_weight >= 0.0) {
            return bad("prior_weight");
        }
        Ok(())
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Stat {
    /// Normalized mean time (seconds / load).
    mean: f64,
    /// Measurements so far (saturating).
    n: u32,
    /// Observation count at the last measurement.
    last: u64,
}

/// A level's fitted cost, in normalized seconds.
#[derive(Clone, Copy, Debug)]
struct Fit {
    fixed: f64,
    per_ray: f64,
    identified: bool,
    /// The most recent measurement: rays and normalized time.
    r0: f64,
    m0: f64,
}

/// A level's cost as the model sees it now, in seconds at the current load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelFit {
    /// Fixed cost per frame (0 when not identified).
    pub fixed: f64,
    /// Cost per ray (all cost taken as per-ray when not identified).
    pub per_ray: f64,
    /// Whether fixed and per-ray cost were separated by measurements at two
    /// block sizes.
    pub identified: bool,
}

/// What one observation did to the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// The full-frame time the observation stands for (a cut frame's time
    /// scaled up to all its rays), in seconds.
    pub equivalent_secs: f64,
    /// ln(equivalent / prediction before the update), if there was a
    /// prediction.
    pub log_residual: Option<f64>,
    /// Whether the residual counted as a surprise (fast gains applied).
    pub surprise: bool,
    /// Whether this was the configuration's first measurement.
    pub first: bool,
}

/// Predictions for every configuration of a set at one moment, in seconds;
/// filled by [`CostModel::predict_all`] without allocating.
#[derive(Clone, Debug)]
pub struct Predictions {
    secs: [Option<f64>; MAX_CONFIGS],
    len: usize,
    levels: [Option<LevelFit>; MAX_LEVELS],
}

impl Default for Predictions {
    fn default() -> Self {
        Predictions {
            secs: [None; MAX_CONFIGS],
            len: 0,
            levels: [None; MAX_LEVELS],
        }
    }
}

impl Predictions {
    /// Predicted seconds of the configuration at `index` (None before any
    /// measurement).
    pub fn get(&self, index: usize) -> Option<f64> {
        if index < self.len {
            self.secs.get(index).copied().flatten()
        } else {
            None
        }
    }
    /// Number of configurations covered.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True before the first [`CostModel::predict_all`].
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Whether any configuration has a prediction.
    pub fn any(&self) -> bool {
        self.secs.iter().take(self.len).any(Option::is_some)
    }
    /// The fitted cost of `level`, if it was measured.
    pub fn level(&self, level: u8) -> Option<LevelFit> {
        self.levels.get(usize::from(level)).copied().flatten()
    }
    /// Predicted seconds per ray at `level`: the level's own fit if it was
    /// measured, else the nearest measured level's, scaled by cells like
    /// frame times.
    pub fn per_ray(&self, level: u8) -> Option<f64> {
        self.level(level).map(|f| f.per_ray)
    }
}

/// The online cost model (see the [module documentation](self)).
///
/// ```
/// use tetcast_scheduler::{ConfigSet, CostModel, CostParams, LevelInfo};
/// let set = ConfigSet::grid(100, 100, &[LevelInfo::new(1000)], &[1, 2, 4]).unwrap();
/// let mut m = CostModel::new(&set, CostParams::default()).unwrap();
/// assert_eq!(m.predict(&set, 0), None);
/// let i = set.index_of(0, 2).unwrap();
/// m.observe(&set, i, set.rays(i).unwrap(), 0.010, false);
/// assert!((m.predict(&set, i).unwrap() - 0.010).abs() < 1e-12);
/// // Four times the rays, all cost taken as per-ray: pessimistic 40 ms.
/// assert!((m.predict(&set, 0).unwrap() - 0.040).abs() < 1e-9);
/// ```
#[derive(Clone, Debug)]
pub struct CostModel {
    params: CostParams,
    stats: Vec<Stat, MAX_CONFIGS>,
    load: f64,
    noise: f64,
    observations: u64,
}

impl CostModel {
    /// A cold model for `set`.
    pub fn new(set: &ConfigSet, params: CostParams) -> Result<CostModel, SchedError> {
        params.validate()?;
        let mut stats = Vec::new();
        for _ in 0..set.len() {
            stats
                .push(Stat::default())
                .map_err(|_| SchedError::TooManyConfigs)?;
        }
        Ok(CostModel {
            params,
            stats,
            load: 1.0,
            noise: params.initial_noise.max(NOISE_FLOOR),
            observations: 0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &CostParams {
        &self.params
    }

    /// The shared load factor (1 at the start; 2 means the machine got
    /// twice as slow since, as far as the model could tell).
    pub fn load(&self) -> f64 {
        self.load
    }

    /// The running noise level: mean |ln(actual/predicted)|.
    pub fn noise(&self) -> f64 {
        self.noise
    }

    /// Frames observed so far.
    pub fn observations(&self) -> u64 {
        self.observations
    }

    /// How many times the configuration at `index` was measured
    /// (saturating).
    pub fn samples(&self, index: usize) -> u32 {
        self.stats.get(index).map_or(0, |s| s.n)
    }

    /// Whether the configuration at `index` was ever measured.
    pub fn measured(&self, index: usize) -> bool {
        self.stats.get(index).is_some_and(|s| s.n > 0)
    }

    fn fit_level(&self, set: &ConfigSet, level: u8) -> Option<Fit> {
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut count = 0u32;
        let (mut rmin, mut rmax) = (f64::INFINITY, 0.0f64);
        let mut min_mean = f64::INFINITY;
        let mut anchor: Option<(u64, f64, f64)> = None;
        for i in set.indices_at_level(level) {
            let (Some(s), Some(r)) = (self.stats.get(i), set.rays(i)) else {
                continue;
            };
            if s.n == 0 || r == 0 {
                continue;
            }
            let x = r as f64;
            let y = s.mean;
            let age = self.observations.saturating_sub(s.last) as f64;
            let w = (-age / self.params.recency).exp().max(1e-12);
            sw += w;
            sx += w * x;
            sy += w * y;
            sxx += w * x * x;
            sxy += w * x * y;
            count += 1;
            rmin = rmin.min(x);
            rmax = rmax.max(x);
            min_mean = min_mean.min(y);
            let newer = match anchor {
                None => true,
                Some((l, _, _)) => l < s.last,
            };
            if newer {
                anchor = Some((s.last, x, y));
            }
        }
        let (_, r0, m0) = anchor?;
        if count >= 2 && rmax >= 1.2 * rmin {
            let mx = sx / sw;
            let my = sy / sw;
            let var = sxx / sw - mx * mx;
            let cov = sxy / sw - mx * my;
            // Least-squares intercept, clamped so that the fixed part stays
            // below every measured frame, then the slope given it.
            let a_ls = if var > 0.0 { my - cov / var * mx } else { 0.0 };
            let a = if a_ls.is_finite() {
                a_ls.clamp(0.0, MAX_FIXED_SHARE * min_mean)
            } else {
                0.0
            };
            let b = if sxx > 0.0 {
                ((sxy - a * sx) / sxx).max(0.0)
            } else {
                0.0
            };
            debug_assert!(a >= 0.0 && b >= 0.0);
            Some(Fit {
                fixed: a,
                per_ray: b.max(0.0),
                identified: true,
                r0,
                m0,
            })
        } else {
            Some(Fit {
                fixed: 0.0,
                per_ray: if r0 > 0.0 { m0 / r0 } else { 0.0 },
                identified: false,
                r0,
                m0,
            })
        }
    }

    fn in_level(&self, fit: &Fit, rays: u64) -> f64 {
        let r = rays as f64;
        if fit.identified {
            fit.fixed + r * fit.per_ray
        } else if r >= fit.r0 {
            fit.m0 * r / fit.r0
        } else {
            let phi = self.params.fixed_share_prior;
            fit.m0 * (phi + (1.0 - phi) * r / fit.r0)
        }
    }

    fn fits(&self, set: &ConfigSet) -> [Option<Fit>; MAX_LEVELS] {
        let mut fits = [None; MAX_LEVELS];
        for (l, slot) in fits.iter_mut().enumerate().take(set.levels().len()) {
            if let Ok(level) = u8::try_from(l) {
                *slot = self.fit_level(set, level);
            }
        }
        fits
    }

    /// The nearest measured level's fit, carried over to `level`: every
    /// time scaled by the cell ratio to `cell_exponent_up` (finer) or
    /// `cell_exponent_down` (coarser).
    fn borrow_level(&self, set: &ConfigSet, fits: &[Option<Fit>], level: u8) -> Option<Fit> {
        let n = set.levels().len();
        let l = usize::from(level);
        for d in 1..n {
            for cand in [l.checked_sub(d), l.checked_add(d).filter(|&c| c < n)] {
                let Some(c) = cand else { continue };
                let Some(Some(fit)) = fits.get(c) else {
                    continue;
                };
                let from = set.levels().get(c)?.cells as f64;
                let to = set.levels().get(l)?.cells as f64;
                let ratio = to / from;
                let e = if ratio >= 1.0 {
                    self.params.cell_exponent_up
                } else {
                    self.params.cell_exponent_down
                };
                let k = ratio.powf(e);
                return Some(Fit {
                    fixed: fit.fixed * k,
                    per_ray: fit.per_ray * k,
                    identified: fit.identified,
                    r0: fit.r0,
                    m0: fit.m0 * k,
                });
            }
        }
        None
    }

    fn predict_norm(&self, set: &ConfigSet, fits: &[Option<Fit>], index: usize) -> Option<f64> {
        let s = self.stats.get(index)?;
        let c = set.config(index)?;
        let rays = set.rays(index)?;
        if s.n > 0 {
            // Own mean, shrunk towards the level's fit by the weight of the
            // evidence: n measurements, fading with age.
            let age = self.observations.saturating_sub(s.last) as f64;
            let n_eff = f64::from(s.n) * (-age / self.params.recency).exp();
            let w = n_eff / (n_eff + self.params.prior_weight);
            return match fits.get(usize::from(c.level)) {
                Some(Some(fit)) if w < 1.0 => {
                    let structural = self.in_level(fit, rays);
                    if structural > 0.0 && s.mean > 0.0 {
                        Some(s.mean.powf(w) * structural.powf(1.0 - w))
                    } else {
                        Some(s.mean)
                    }
                }
                _ => Some(s.mean),
            };
        }
        let raw = match fits.get(usize::from(c.level)) {
            Some(Some(fit)) => self.in_level(fit, rays),
            _ => {
                let fit = self.borrow_level(set, fits, c.level)?;
                self.in_level(&fit, rays)
            }
        };
        Some(raw.max(self.dominated_floor(set, c.level, rays)))
    }

    /// The largest measured (normalized) time among configurations that an
    /// unmeasured one at (`level`, `rays`) dominates: no more cells, no more
    /// rays. Extrapolation never predicts a configuration cheaper than
    /// that.
    fn dominated_floor(&self, set: &ConfigSet, level: u8, rays: u64) -> f64 {
        let cells = set.cells(level).unwrap_or(0);
        let mut floor = 0.0f64;
        for (i, st) in self.stats.iter().enumerate() {
            if st.n == 0 {
                continue;
            }
            let (Some(o), Some(r)) = (set.config(i), set.rays(i)) else {
                continue;
            };
            if r <= rays && set.cells(o.level).unwrap_or(u64::MAX) <= cells {
                floor = floor.max(st.mean);
            }
        }
        floor
    }

    /// Predicted seconds of every configuration, written into `out`.
    pub fn predict_all(&self, set: &ConfigSet, out: &mut Predictions) {
        debug_assert_eq!(set.len(), self.stats.len());
        let fits = self.fits(set);
        out.len = set.len().min(MAX_CONFIGS);
        for (i, slot) in out.secs.iter_mut().enumerate() {
            *slot = if i < out.len {
                self.predict_norm(set, &fits, i).map(|t| t * self.load)
            } else {
                None
            };
        }
        for (l, slot) in out.levels.iter_mut().enumerate() {
            *slot = None;
            let Ok(level) = u8::try_from(l) else { continue };
            if l >= set.levels().len() {
                continue;
            }
            let fit = match fits.get(l).copied().flatten() {
                Some(f) => Some(f),
                None => self.borrow_level(set, &fits, level),
            };
            *slot = fit.map(|f| self.level_fit_secs(&f));
        }
    }

    fn level_fit_secs(&self, f: &Fit) -> LevelFit {
        LevelFit {
            fixed: f.fixed * self.load,
            per_ray: f.per_ray * self.load,
            identified: f.identified,
        }
    }

    /// Predicted seconds of the configuration at `index`.
    pub fn predict(&self, set: &ConfigSet, index: usize) -> Option<f64> {
        let fits = self.fits(set);
        self.predict_norm(set, &fits, index).map(|t| t * self.load)
    }

    /// The fitted cost of `level` (its own measurements only), in seconds
    /// at the current load.
    pub fn level_fit(&self, set: &ConfigSet, level: u8) -> Option<LevelFit> {
        self.fit_level(set, level).map(|f| self.level_fit_secs(&f))
    }

    /// Learn from a rendered frame of the configuration at `index` that
    /// traced `traced` rays in `secs` seconds, `cut` if it was stopped at
    /// its deadline before tracing all its rays.
    ///
    /// A cut frame stands for a full frame of
    /// `fixed + (secs − fixed) · planned / traced` seconds (with the level's
    /// fitted fixed cost, or none if not identified, which is pessimistic);
    /// a frame cut before any ray is taken as twice as long as predicted.
    /// Returns None, learning nothing, for a non-positive or non-finite
    /// time or an unknown index.
    pub fn observe(
        &mut self,
        set: &ConfigSet,
        index: usize,
        traced: u64,
        secs: f64,
        cut: bool,
    ) -> Option<Observation> {
        if !(secs.is_finite() && secs > 0.0) {
            return None;
        }
        let planned = set.rays(index)?;
        let fits = self.fits(set);
        let before = self.predict_norm(set, &fits, index).map(|t| t * self.load);
        let level = set.config(index)?.level;
        let equivalent = if !cut || traced >= planned {
            secs
        } else if traced == 0 {
            2.0 * secs.max(before.unwrap_or(secs))
        } else {
            let fixed = match fits.get(usize::from(level)).copied().flatten() {
                Some(f) if f.identified => f.fixed * self.load,
                _ => 0.0,
            };
            let scale = planned as f64 / traced as f64;
            if fixed < secs {
                fixed + (secs - fixed) * scale
            } else {
                secs * scale
            }
        };
        if !(equivalent.is_finite() && equivalent > 0.0) {
            return None;
        }
        self.observations += 1;
        let now = self.observations;
        let p = self.params;
        let load = self.load;
        let noise = self.noise;
        let stat = self.stats.get_mut(index)?;
        if stat.n == 0 {
            stat.mean = equivalent / load;
            stat.n = 1;
            stat.last = now;
            return Some(Observation {
                equivalent_secs: equivalent,
                log_residual: before.map(|b| (equivalent / b).ln()),
                surprise: false,
                first: true,
            });
        }
        let pred = load * stat.mean;
        let e = (equivalent / pred).ln();
        if stat.n < p.warmup {
            stat.n += 1;
            stat.mean *= (equivalent / pred).powf(1.0 / f64::from(stat.n));
            stat.last = now;
            return Some(Observation {
                equivalent_secs: equivalent,
                log_residual: Some(e),
                surprise: false,
                first: false,
            });
        }
        let surprise = e.abs() > p.surprise_threshold * noise;
        let (gain, load_gain) = if surprise {
            (p.surprise_gain, p.surprise_load_gain)
        } else {
            (p.gain, p.load_gain)
        };
        let new_load = (load * (load_gain * e).exp()).clamp(1e-9, 1e9);
        // In the log domain, like the load: the two shares of a residual
        // then add up, and over a run the residuals sum to the change of
        // this configuration's prediction, which keeps the load factor from
        // drifting on noise (a linear mean would let it drift by the
        // Jensen gap, E[ln x] < ln E[x], every frame).
        stat.mean *= (equivalent / (new_load * stat.mean)).powf(gain);
        stat.n = stat.n.saturating_add(1);
        stat.last = now;
        self.load = new_load;
        let clipped = e.abs().min(p.surprise_threshold * noise);
        self.noise =
            ((1.0 - p.noise_smoothing) * noise + p.noise_smoothing * clipped).max(NOISE_FLOOR);
        Some(Observation {
            equivalent_secs: equivalent,
            log_residual: Some(e),
            surprise,
            first: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LevelInfo;

    fn set() -> ConfigSet {
        ConfigSet::grid(
            90,
            90,
            &[LevelInfo::new(27_000), LevelInfo::new(1_000)],
            &[1, 3, 9],
        )
        .unwrap()
    }

    /// True cost: fixed 0.5 ms + 1 µs per ray at level 0; level 1: 0.1 ms + 0.4 µs.
    fn truth(set: &ConfigSet, i: usize) -> f64 {
        let c = set.config(i).unwrap();
        let r = set.rays(i).unwrap() as f64;
        if c.level == 0 {
            0.0005 + r * 1e-6
        } else {
            0.0001 + r * 0.4e-6
        }
    }

    #[test]
    fn two_blocks_identify_fixed_and_per_ray() {
        let s = set();
        let mut m = CostModel::new(&s, CostParams::default()).unwrap();
        for b in [9, 3] {
            let i = s.index_of(0, b).unwrap();
            m.observe(&s, i, s.rays(i).unwrap(), truth(&s, i), false);
        }
        let f = m.level_fit(&s, 0).unwrap();
        assert!(f.identified);
        assert!((f.fixed - 0.0005).abs() < 1e-9, "{f:?}");
        assert!((f.per_ray - 1e-6).abs() < 1e-12);
        let i = s.index_of(0, 1).unwrap();
        assert!((m.predict(&s, i).unwrap() - truth(&s, i)).abs() < 1e-9);
    }

    #[test]
    fn single_block_extrapolates_pessimistically() {
        let s = set();
        let mut m = CostModel::new(&s, CostParams::default()).unwrap();
        let i3 = s.index_of(0, 3).unwrap();
        m.observe(&s, i3, s.rays(i3).unwrap(), truth(&s, i3), false);
        for b in [1, 9] {
            let i = s.index_of(0, b).unwrap();
            assert!(m.predict(&s, i).unwrap() >= truth(&s, i), "block {b}");
        }
        // Level 1 borrowed from level 0, scaled by cells^0.3: pessimistic.
        for b in [1, 3, 9] {
            let i = s.index_of(1, b).unwrap();
            assert!(
                m.predict(&s, i).unwrap() >= truth(&s, i),
                "level 1 block {b}"
            );
        }
    }

    #[test]
    fn load_step_moves_every_prediction() {
        let s = set();
        let mut m = CostModel::new(&s, CostParams::default()).unwrap();
        for i in 0..s.len() {
            for _ in 0..5 {
                m.observe(&s, i, s.rays(i).unwrap(), truth(&s, i), false);
            }
        }
        let i = s.index_of(0, 3).unwrap();
        let o = m
            .observe(&s, i, s.rays(i).unwrap(), 2.0 * truth(&s, i), false)
            .unwrap();
        assert!(o.surprise);
        for j in 0..s.len() {
            let ratio = m.predict(&s, j).unwrap() / truth(&s, j);
            assert!(ratio > 1.8, "config {j}: {ratio}");
        }
    }

    #[test]
    fn cut_frame_stands_for_a_longer_frame() {
        let s = set();
        let mut m = CostModel::new(&s, CostParams::default()).unwrap();
        let i = s.index_of(0, 1).unwrap();
        let r = s.rays(i).unwrap();
        let o = m.observe(&s, i, r / 2, 0.005, true).unwrap();
        assert!((o.equivalent_secs - 0.010).abs() < 1e-12);
        assert!(m.observe(&s, i, 0, 0.0, true).is_none());
        assert!(m.observe(&s, i, 0, f64::NAN, false).is_none());
    }
}
