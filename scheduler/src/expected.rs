//! The expected-error rule of anytime frames
//! ([`Rule::ExpectedError`](crate::Rule::ExpectedError)): no frame can
//! miss (it is cut at the deadline), so the choice is the least *expected*
//! error over the noise, a cut frame counting as the coarser image its
//! traced rays make. A configuration whose floor (the rays traced before
//! the deadline is looked at) is not predicted to end by the deadline is
//! not chosen; when none is, the fitting rule chooses.
//!
//! ARCHITECTURE.md ("Scheduler") gives the reasons and the known weakness.

use crate::fit::{self, Choice, Pick};
use crate::knowledge::Knowledge;
#[cfg(not(feature = "std"))]
use crate::math::Float;

/// Midpoints (in probability) of eight equal bins of N(0, 1).
const Z: [f64; 8] = [-1.534, -0.887, -0.489, -0.157, 0.157, 0.489, 0.887, 1.534];

/// Expected error of the image a frame of configuration `i` puts on
/// screen, if it is cut at the anytime deadline: the mean over the eight
/// equiprobable quantiles of a log-normal time around the prediction, with
/// σ from the cost model's noise level (mean |ln residual| = σ·√(2/π) for a
/// normal) widened by the margin's feed-forward part. A quantile over the
/// deadline is a cut frame: it traces the share (D − F)/(t − F) of its rays
/// (F the level's fixed time) and looks as the error model says a cut frame
/// looks.
fn expected_error(k: &Knowledge, i: usize, sigma: f64) -> f64 {
    let (Some(pred), Some(c), Some(planned)) = (k.preds.get(i), k.set.config(i), k.set.rays(i))
    else {
        return f64::INFINITY;
    };
    let own = k.err(i);
    let d = k.deadline().as_secs_f64();
    let fixed = k.identified_fixed(c.level);
    // The floor (the rays traced before the deadline is looked at) must
    // fit the deadline with the margin, or the frame would miss.
    let floor = k.params.cut_floor;
    if !floor_fits(k, i) {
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
            k.errors.cut_error(&k.set, i, traced, planned)
        };
    }
    sum / Z.len() as f64
}

/// Whether the floor of a cut frame of configuration `i` (see
/// [`ControllerParams::cut_floor_time`](crate::ControllerParams::cut_floor_time))
/// is predicted, with the margin, to end by the deadline.
fn floor_fits(k: &Knowledge, i: usize) -> bool {
    let (Some(pred), Some(c)) = (k.preds.get(i), k.set.config(i)) else {
        return false;
    };
    let fixed = k.identified_fixed(c.level);
    // The margin, but at least the noise's upper quantile at the target
    // miss rate (the margin's trim only follows real misses here).
    let sigma = k.cost.noise() * core::f64::consts::FRAC_PI_2.sqrt();
    let t = pred * k.margin().max((k.margin.z() * sigma).exp());
    let t_floor = fixed.min(t) + k.params.cut_floor_time * (t - fixed).max(0.0);
    t_floor <= k.deadline().as_secs_f64()
}

/// The expected-error rule. The current configuration is kept unless
/// another is better by the hysteresis band, so noise does not make the
/// choice flicker.
pub(crate) fn choose(k: &Knowledge, st: &mut Choice) -> Pick {
    let (ff, _) = k.margin.parts(&k.params);
    // σ from the mean absolute log-residual; the feed-forward part
    // widens it after a surprise (z·excess is in log units).
    let sigma = k.cost.noise() * core::f64::consts::FRAC_PI_2.sqrt() + ff;
    // Least expected error; on a tie, the shorter frame (fewer cuts).
    let mut best: Option<(usize, f64)> = None;
    for i in 0..k.set.len() {
        let e = expected_error(k, i, sigma);
        let better = |(b, eb): (usize, f64)| e < eb || (e == eb && k.pred(i) < k.pred(b));
        if e.is_finite() && best.is_none_or(better) {
            best = Some((i, e));
        }
    }
    let Some((b, eb)) = best else {
        // No floor fits the deadline: choose as the fitting rule does.
        return fit::choose(k, st);
    };
    let choice = match st.current {
        Some(cur) if cur != b => {
            let ec = expected_error(k, cur, sigma);
            // Near-ties are common here (a cut frame of block p and a
            // whole one of block 2p can make the same image): the band
            // follows the noise, as in the fitting rule.
            let h = k.hysteresis();
            let tie_cheaper = eb <= ec && k.pred(b) < k.pred(cur) * (1.0 - h);
            if eb < ec * (1.0 - h) || tie_cheaper {
                st.pending += 1;
                if st.pending >= k.params.dwell || ec == f64::INFINITY {
                    st.pending = 0;
                    b
                } else {
                    cur
                }
            } else {
                st.pending = 0;
                cur
            }
        }
        _ => {
            st.pending = 0;
            b
        }
    };
    // Exploration as in the fitting rule, against the expected error of
    // the choice. A probe cannot miss here (it is cut), so it costs at most
    // one frame's error, whatever its prediction: the credit is not drawn
    // from the miss budget but grows by `probe_share` × 10 % per frame (one
    // probe per 20 frames by default) while under-sampled configurations
    // with less error remain.
    if st.current == Some(choice) {
        let ec = expected_error(k, choice, sigma);
        let rate = 0.1 * k.params.probe_share;
        // Its floor must fit, or the probe would miss.
        if let Some(i) = st.probe_candidate(k, ec, rate, floor_fits) {
            st.probe_credit -= 1.0;
            return Pick::probe(i);
        }
    }
    Pick::choice(choice)
}
