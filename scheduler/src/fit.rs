//! The fitting rule: the least-error configuration whose prediction × the
//! margin fits the budget, held against flicker by hysteresis and dwell,
//! with probes for exploration; and [`Choice`], the selection state both
//! rules share (the current configuration, the dwell count, the probe
//! credit).
//!
//! ARCHITECTURE.md ("Scheduler") gives the reasons and the selection
//! property this rule keeps.

use crate::knowledge::Knowledge;

/// A configuration chosen for a moving frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pick {
    /// Its index in the set.
    pub(crate) index: usize,
    /// A probe: one frame to learn its cost; the current choice stays.
    pub(crate) probe: bool,
}

impl Pick {
    /// The choice `index`.
    pub(crate) fn choice(index: usize) -> Pick {
        Pick {
            index,
            probe: false,
        }
    }
    /// A probe of `index`.
    pub(crate) fn probe(index: usize) -> Pick {
        Pick { index, probe: true }
    }
}

/// The selection state of moving frames.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Choice {
    /// The configuration chosen for moving frames (not a probe).
    pub(crate) current: Option<usize>,
    /// Consecutive frames a better configuration has qualified.
    pub(crate) pending: u32,
    /// Credit for probes, one probe per unit.
    pub(crate) probe_credit: f64,
}

impl Choice {
    /// Exploration, for a current configuration that fits and has no
    /// better neighbour fitting with headroom: the least-error configuration
    /// with less error than `cur_err`, unmeasured or measured fewer than
    /// `warmup` times (one unlucky sample must not bar it for good), that
    /// is `eligible`, if the probe credit allows.
    ///
    /// The credit grows by `rate` per frame; `eligible` is the rule's own
    /// condition on a candidate (the fitting rule: its deliberately
    /// pessimistic prediction × margin within `probe_slack` over the
    /// budget; the expected-error rule: its floor fits). The fitting rule's
    /// rate is `probe_share × target_miss_rate`, so probes, the only frames
    /// it chooses over budget while something cheaper fits, spend at most
    /// that share of the miss budget.
    pub(crate) fn probe_candidate<F>(
        &mut self,
        k: &Knowledge,
        cur_err: f64,
        rate: f64,
        eligible: F,
    ) -> Option<usize>
    where
        F: Fn(&Knowledge, usize) -> bool,
    {
        self.probe_credit = (self.probe_credit + rate).min(1.0);
        if self.probe_credit < 1.0 {
            return None;
        }
        let warmup = k.params.cost.warmup.max(1);
        k.by_error()
            .take_while(|&i| k.err(i) < cur_err)
            .find(|&i| k.cost.samples(i) < warmup && eligible(k, i))
    }
}

/// The fitting rule: keep the current configuration while it fits; move
/// to less error only with headroom and after `dwell` frames; drop at
/// once, to the least-error configuration that fits, when it does not fit;
/// if nothing fits, take the cheapest.
pub(crate) fn choose(k: &Knowledge, st: &mut Choice) -> Pick {
    let m = k.margin();
    let best_fit = k.by_error().find(|&i| k.fits(i, 1.0, m));
    let cheapest = {
        let mut best: Option<(usize, f64)> = None;
        for i in k.by_error() {
            if let Some(p) = k.preds.get(i) {
                if best.is_none_or(|(_, b)| b > p) {
                    best = Some((i, p));
                }
            }
        }
        best.map_or(k.cold_start, |(i, _)| i)
    };
    let choice = match st.current {
        Some(cur) if k.fits(cur, 1.0, m) => {
            let cur_err = k.err(cur);
            let cur_pred = k.pred(cur);
            let dominated = best_fit
                .filter(|&b| k.err(b) < cur_err && k.preds.get(b).is_some_and(|p| p <= cur_pred));
            let up = k
                .by_error()
                .take_while(|&i| k.err(i) < cur_err)
                .find(|&i| k.fits(i, 1.0 - k.hysteresis(), m));
            if let Some(d) = dominated {
                st.pending = 0;
                d
            } else if let Some(u) = up {
                st.pending += 1;
                if st.pending >= k.params.dwell {
                    st.pending = 0;
                    u
                } else {
                    cur
                }
            } else {
                st.pending = 0;
                let rate = k.params.probe_share * k.params.target_miss_rate;
                let limit = k.budget_secs() * (1.0 + k.params.probe_slack);
                let fits = |k: &Knowledge, i: usize| k.preds.get(i).is_some_and(|t| t * m <= limit);
                if let Some(p) = st.probe_candidate(k, k.err(cur), rate, fits) {
                    st.probe_credit -= 1.0;
                    return Pick::probe(p);
                }
                cur
            }
        }
        _ => {
            st.pending = 0;
            best_fit.unwrap_or(cheapest)
        }
    };
    debug_assert!(
        k.fits(choice, 1.0, m) || k.preds.get(choice) == k.preds.get(cheapest),
        "chose a configuration over budget while a cheaper one exists"
    );
    Pick::choice(choice)
}
