//! Refinement planning on a still camera: from the image on screen, the
//! next [`Step`] towards the exact image (progressive samples at the level
//! on screen, or a finer level from scratch), skipping steps whose image a
//! finer level's would soon replace at little more cost
//! ([`ControllerParams::refine_skip`](crate::ControllerParams::refine_skip)),
//! and the [`RefineStep`] decision that carries it out.

use crate::knowledge::Knowledge;
use crate::{Config, Decision, RefineStep, Ticks, MAX_LEVELS};
use heapless::Vec;

/// A refinement step in progress.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Step {
    /// The image being built.
    pub(crate) target: usize,
    /// The finished image the step adds samples to, if any.
    pub(crate) base: Option<usize>,
    /// Rays still to trace.
    pub(crate) remaining: u64,
    /// Some frame of this step already ran (next frame resumes).
    pub(crate) resume: bool,
}

impl Step {
    /// Render `target` from scratch.
    fn fresh(k: &Knowledge, target: usize) -> Step {
        Step {
            target,
            base: None,
            remaining: k.set.rays(target).unwrap_or(0),
            resume: false,
        }
    }
}

/// Comparisons of an optional running best, keyed by its second element.
trait RunningBest<K: PartialOrd> {
    fn is_none_or_smaller_than(&self, k: K) -> bool;
    fn is_none_or_larger_than(&self, k: K) -> bool;
}

impl<K: PartialOrd + Copy> RunningBest<K> for Option<(usize, K)> {
    fn is_none_or_smaller_than(&self, k: K) -> bool {
        self.is_none_or(|(_, b)| b < k)
    }
    fn is_none_or_larger_than(&self, k: K) -> bool {
        self.is_none_or(|(_, b)| b > k)
    }
}

/// Among `candidates` (configurations of one level, all finer than what is
/// on screen), the finest whose step fits in one frame, else the coarsest:
/// the next step is never skipped, only merged.
fn pick_step<I, F>(k: &Knowledge, candidates: I, fits: F) -> Option<usize>
where
    I: Iterator<Item = usize>,
    F: Fn(usize) -> bool,
{
    let mut coarsest: Option<(usize, u8)> = None;
    let mut finest_fit: Option<(usize, u8)> = None;
    for i in candidates {
        let Some(o) = k.set.config(i) else {
            continue;
        };
        if coarsest.is_none_or_smaller_than(o.block) {
            coarsest = Some((i, o.block));
        }
        if fits(i) && finest_fit.is_none_or_larger_than(o.block) {
            finest_fit = Some((i, o.block));
        }
    }
    finest_fit.or(coarsest).map(|(i, _)| i)
}

/// The next step from the image `shown`.
pub(crate) fn plan_step(k: &Knowledge, shown: usize) -> Step {
    let m = k.margin();
    let share = k.params.deadline_fraction;
    let avail = k.budget_secs() * share;
    let final_idx = k.errors.best_index();
    let Some(c) = k.set.config(shown) else {
        return Step::fresh(k, final_idx);
    };
    // Progressive samples: a finer block at the same level, costing the
    // extra rays only.
    let base_rays = k.set.rays(shown).unwrap_or(0);
    let per_ray = k.preds.per_ray(c.level);
    let extra = |i: usize| k.set.rays(i).unwrap_or(0).saturating_sub(base_rays);
    let finer_blocks = k
        .set
        .indices_at_level(c.level)
        .filter(|&i| k.set.config(i).is_some_and(|o| o.block < c.block));
    let progressive = pick_step(k, finer_blocks, |i| {
        per_ray.is_some_and(|r| extra(i) as f64 * r * m <= avail)
    });
    let level_step = plan_level_step(k, shown, c.level, share, m);
    match (progressive, level_step) {
        // A finer level's step within `refine_skip` times the cost of the
        // progressive one replaces it: the progressive image would soon be
        // replaced by that level's.
        (Some(t), Some(l))
            if per_ray.is_some_and(|r| k.pred(l) <= k.params.refine_skip * extra(t) as f64 * r) =>
        {
            Step::fresh(k, l)
        }
        (Some(t), _) => Step {
            target: t,
            base: Some(shown),
            remaining: extra(t),
            resume: false,
        },
        (None, Some(l)) => Step::fresh(k, l),
        (None, None) => Step::fresh(k, final_idx),
    }
}

/// The step to a finer level than `level` (of the image `shown`), from
/// scratch, or `None` at level 0 (or when no finer level has a
/// configuration).
fn plan_level_step(k: &Knowledge, shown: usize, level: u8, share: f64, m: f64) -> Option<usize> {
    // At each finer level, the step target is picked among the blocks that
    // improve on the image on screen (all of them if none does). Levels are
    // skipped when a finer one costs at most `refine_skip` times as much:
    // rendering a level that is soon replaced only delays the exact image.
    let shown_err = k.err(shown);
    let target_at = |level: u8| {
        let any_better = k.set.indices_at_level(level).any(|i| k.err(i) < shown_err);
        let candidates = k
            .set
            .indices_at_level(level)
            .filter(move |&i| !any_better || k.err(i) < shown_err);
        pick_step(k, candidates, |i| k.fits(i, share, m))
    };
    let mut finer: Vec<u8, MAX_LEVELS> = Vec::new();
    for l in 0..level {
        if k.set.indices_at_level(l).next().is_some() {
            // Cannot fail: fewer than MAX_LEVELS levels.
            let _ = finer.push(l);
        }
    }
    // `finer` runs from the finest level to the next finer one.
    let t_next = target_at(*finer.last()?)?;
    let limit = k.pred(t_next) * k.params.refine_skip;
    for &l in &finer {
        if let Some(t) = target_at(l) {
            if k.pred(t) <= limit {
                return Some(t);
            }
        }
    }
    Some(t_next)
}

/// The decision that carries out `step`, with the deadline.
pub(crate) fn decision(k: &Knowledge, step: Step) -> Decision {
    let target = k
        .set
        .config(step.target)
        .unwrap_or(Config::new(0, 0))
        .with_deadline(k.deadline());
    let fresh = step.base.is_none() && !step.resume;
    let predicted = if fresh {
        k.preds.get(step.target)
    } else {
        k.preds
            .per_ray(target.level)
            .map(|r| r * step.remaining as f64)
    };
    Decision::Refine(RefineStep {
        target,
        target_index: step.target,
        base: step.base.and_then(|b| k.set.config(b)),
        rays: step.remaining,
        resume: step.resume,
        predicted: predicted.map(Ticks::from_secs_f64),
    })
}
