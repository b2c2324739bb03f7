//! The safety margin predictions are multiplied by before they are held
//! against the budget: [`Margin`], an estimator of the upper quantile of
//! actual / predicted at the target miss rate.
//!
//! `ln m = trim + z_ρ · max(0, s_fast − k · s_slow)`: a feedback *trim*
//! that tracks exceedances (a stochastic quantile tracker), plus a
//! feed-forward *transient* term that jumps when the recent one-sided spread
//! of the prediction errors rises over its long-run level. ARCHITECTURE.md
//! ("Scheduler") says why it has both parts.

#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::ControllerParams;

/// z such that P(N(0,1) > z) = p, for 0 < p < 0.5 (Abramowitz & Stegun
/// 26.2.23, |error| < 4.5e-4).
pub(crate) fn normal_upper_quantile(p: f64) -> f64 {
    let p = p.clamp(1e-12, 0.5);
    let t = (-2.0 * p.ln()).sqrt();
    t - (2.515517 + 0.802853 * t + 0.010328 * t * t)
        / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t)
}

/// The margin's state. The tuning (bounds, gains, smoothing, target) is
/// read from the [`ControllerParams`] passed to each call.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Margin {
    /// z_ρ, the normal upper quantile at the target miss rate.
    z: f64,
    /// Fast (recent) mean of twice the squared under-prediction.
    fast2: f64,
    /// Slow (long-run) mean of the same.
    slow2: f64,
    /// The feedback trim, in log units.
    trim: f64,
}

impl Margin {
    /// Before any measurement: the trim at `initial_margin`, no spread.
    pub(crate) fn new(p: &ControllerParams) -> Margin {
        Margin {
            z: normal_upper_quantile(p.target_miss_rate),
            fast2: 0.0,
            slow2: 0.0,
            trim: p.initial_margin.ln(),
        }
    }

    /// z_ρ of the target miss rate.
    pub(crate) fn z(&self) -> f64 {
        self.z
    }

    /// exp(trim + z·max(0, s_fast − k·s_slow)), clamped to
    /// [`margin_min`, `margin_max`].
    pub(crate) fn value(&self, p: &ControllerParams) -> f64 {
        let (ff, trim) = self.parts(p);
        let lo = p.margin_min.ln();
        let hi = p.margin_max.ln();
        (trim + ff).clamp(lo, hi).exp()
    }

    /// The two parts of the margin's logarithm: the transient feed-forward
    /// z·max(0, s_fast − k·s_slow), and the feedback trim.
    pub(crate) fn parts(&self, p: &ControllerParams) -> (f64, f64) {
        let excess = (self.fast2.sqrt() - p.spread_excess * self.slow2.sqrt()).max(0.0);
        (self.z * excess, self.trim)
    }

    /// Learn from one frame: `residual` is its ln(actual / predicted) (if
    /// it had a prediction), `exceeded` whether it counts as an exceedance.
    pub(crate) fn adapt(&mut self, p: &ControllerParams, residual: Option<f64>, exceeded: bool) {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::SplitMix64;
    use crate::Ticks;

    /// Run the margin on independent prediction errors ln(actual /
    /// predicted) drawn by `draw`, a frame exceeding when its error is over
    /// ln(margin): the median of ln(margin) after a warm-up, and the share
    /// of frames that exceeded.
    fn settle(rho: f64, mut draw: impl FnMut(&mut SplitMix64) -> f64) -> (f64, f64) {
        let mut p = ControllerParams::new(Ticks::from_millis(33));
        p.target_miss_rate = rho;
        let mut m = Margin::new(&p);
        let mut rng = SplitMix64::new(7);
        let (warmup, frames) = (10_000, 40_000);
        let mut logs = std::vec::Vec::with_capacity(frames);
        let mut exceeded = 0u32;
        for f in 0..warmup + frames {
            let e = draw(&mut rng);
            let q = m.value(&p).ln();
            let over = e > q;
            if f >= warmup {
                logs.push(q);
                exceeded += u32::from(over);
            }
            m.adapt(&p, Some(e), over);
        }
        logs.sort_by(f64::total_cmp);
        (logs[frames / 2], f64::from(exceeded) / frames as f64)
    }

    #[test]
    fn the_margin_settles_at_the_quantile_of_the_prediction_error() {
        // The trim is a quantile tracker: on independent errors, ln(margin)
        // settles at the (1 − ρ) quantile of the error, whatever its
        // distribution, within the tracker's step (half of it here). The
        // quantiles are analytic: a(1 − 2ρ) for a uniform error on
        // [−a, a], σ·z(ρ) for a normal one.
        let step = ControllerParams::new(Ticks::from_millis(33)).margin_gain;
        let mut cases: std::vec::Vec<(&str, f64, f64, f64)> = std::vec::Vec::new();
        for (rho, z) in [(0.01, 2.326348), (0.05, 1.644854)] {
            for a in [0.2, 0.5] {
                let (q, rate) = settle(rho, |g| g.uniform(-a, a));
                cases.push(("uniform", rho, q - a * (1.0 - 2.0 * rho), rate));
            }
            for sigma in [0.1, 0.2] {
                let normal = |g: &mut SplitMix64| {
                    let (u, v) = (1.0 - g.next_f64(), g.next_f64());
                    sigma * (-2.0 * u.ln()).sqrt() * (core::f64::consts::TAU * v).cos()
                };
                let (q, rate) = settle(rho, normal);
                cases.push(("normal", rho, q - sigma * z, rate));
            }
        }
        for (dist, rho, off, rate) in cases {
            assert!(
                off.abs() <= step / 2.0,
                "{dist}, ρ {rho}: ln margin off by {off}"
            );
            assert!(
                (rate - rho).abs() <= 0.1 * rho,
                "{dist}, ρ {rho}: rate {rate}"
            );
        }
    }

    #[test]
    fn quantile_approximation() {
        assert!((normal_upper_quantile(0.01) - 2.326).abs() < 1e-3);
        assert!((normal_upper_quantile(0.05) - 1.645).abs() < 1e-3);
        assert!(normal_upper_quantile(0.5).abs() < 1e-3);
    }
}
