//! Deadline accounting: one [`FrameRecord`] per frame, and [`Summary`]
//! statistics over any sequence of them.
//!
//! Every controller keeps a [`FrameLog`] and returns a record from every
//! [`end_frame`](crate::FrameController::end_frame). The host may keep them all (a
//! `Vec` outside the scheduler) and call [`Summary::from_records`], or keep
//! the last N in a [`History`], a fixed-capacity ring buffer. Summaries are
//! computed in one pass with a fixed-size histogram, so neither allocates.

#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::{Config, ConfigSet, Decision, ErrorModel, Outcome, SchedError, Ticks};
use core::borrow::Borrow;
use heapless::Deque;

/// What kind of frame a record describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// A full frame of one configuration.
    Render,
    /// A refinement step on a still camera.
    Refine,
    /// Nothing rendered: the final image is on screen.
    Idle,
}

/// The account of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRecord {
    /// Frame number, from 0.
    pub frame: u64,
    /// When the frame began.
    pub start: Ticks,
    /// Render, refinement step, or idle.
    pub kind: FrameKind,
    /// The configuration rendered (for a refinement step: its target; for
    /// an idle frame: the configuration on screen, or the default
    /// `Config::new(0, 0)` if none).
    pub config: Config,
    /// Predicted frame time, if the controller had a prediction.
    pub predicted: Option<Ticks>,
    /// Measured frame time.
    pub actual: Ticks,
    /// The budget the frame had.
    pub budget: Ticks,
    /// Rays traced.
    pub rays: u64,
    /// Whether the frame was cut at its deadline before tracing all rays.
    pub cut: bool,
    /// Whether the frame was a probe (see
    /// [`RenderFrame::probe`](crate::RenderFrame::probe)).
    pub probe: bool,
    /// Expected error of the image on screen after this frame.
    pub error: f64,
    /// Set on the frame that put the exact image (level 0, block 1) on
    /// screen during a still period: the time since the camera stopped.
    pub time_to_exact: Option<Ticks>,
}

impl FrameRecord {
    /// The frame finished within budget.
    pub fn hit(&self) -> bool {
        self.actual <= self.budget
    }
    /// The frame overran its budget.
    pub fn missed(&self) -> bool {
        !self.hit()
    }
    /// By how much the frame overran (zero on a hit).
    pub fn overrun(&self) -> Ticks {
        self.actual - self.budget
    }
    /// How much budget was left (zero on a miss).
    pub fn slack(&self) -> Ticks {
        self.budget - self.actual
    }
    /// actual / predicted, if there was a (non-zero) prediction.
    pub fn prediction_ratio(&self) -> Option<f64> {
        self.predicted
            .filter(|p| p.0 > 0)
            .map(|p| self.actual.as_secs_f64() / p.as_secs_f64())
    }
}

/// A frame begun and not yet ended: what its record needs from the
/// beginning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Begun {
    /// What the controller decided.
    pub decision: Decision,
    /// When the frame began.
    pub start: Ticks,
    /// Whether the camera moved since the frame before.
    pub moving: bool,
}

/// A controller's account of its frames: the frame in progress, the frames
/// ended, which image is on screen and its expected error, and each still
/// period's time from the stop to the exact image. Every
/// [`FrameController`](crate::FrameController) keeps one and hands back
/// the [`FrameRecord`] it builds, so that every controller's frames are
/// accounted the same way and there is one record of them.
#[derive(Clone, Copy, Debug)]
pub struct FrameLog {
    shown: Option<usize>,
    /// Whether the image on screen is all of `shown`'s samples (false after
    /// a cut frame: then it is partly a coarser grid's).
    whole: bool,
    error: f64,
    still_since: Option<Ticks>,
    exact_done: bool,
    frames: u64,
    begun: Option<Begun>,
}

impl FrameLog {
    /// No frame yet, nothing on screen (its error is the worst of the
    /// model).
    pub fn new(errors: &ErrorModel) -> FrameLog {
        FrameLog {
            shown: None,
            whole: false,
            error: errors.worst(),
            still_since: None,
            exact_done: false,
            frames: 0,
            begun: None,
        }
    }

    /// Index of the configuration on screen (possibly a cut frame of it).
    pub fn shown(&self) -> Option<usize> {
        self.shown
    }

    /// Expected error of the image on screen.
    pub fn error(&self) -> f64 {
        self.error
    }

    /// Frames ended.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The frame in progress, if one was begun and not ended.
    pub fn begun(&self) -> Option<Begun> {
        self.begun
    }

    /// A frame began at `start` with `decision`; a frame begun before and
    /// never ended is forgotten.
    pub fn begin(&mut self, start: Ticks, moving: bool, decision: Decision) {
        self.begun = Some(Begun {
            decision,
            start,
            moving,
        });
    }

    /// The frame in progress ended at `end` with `outcome`, against
    /// `budget`: account it.
    pub fn end(
        &mut self,
        set: &ConfigSet,
        errors: &ErrorModel,
        end: Ticks,
        budget: Ticks,
        outcome: &Outcome,
    ) -> Result<FrameRecord, SchedError> {
        let Begun {
            decision,
            start,
            moving,
        } = self.begun.take().ok_or(SchedError::NoFrameInProgress)?;
        let frame = self.frames;
        self.frames += 1;
        let decision = &decision;
        if moving {
            self.still_since = None;
            self.exact_done = false;
        } else if self.still_since.is_none() {
            self.still_since = Some(start);
        }
        let (kind, config) = match decision {
            Decision::Render(r) => {
                self.shown = Some(r.index);
                self.whole = !(outcome.cut && outcome.rays < r.rays);
                self.error = if self.whole {
                    errors.error(r.index).unwrap_or(self.error)
                } else {
                    errors.cut_error(set, r.index, outcome.rays, r.rays)
                };
                (FrameKind::Render, r.config)
            }
            Decision::Refine(s) => {
                if !outcome.cut || outcome.rays >= s.rays {
                    self.shown = Some(s.target_index);
                    self.whole = true;
                    self.error = errors.error(s.target_index).unwrap_or(self.error);
                }
                (FrameKind::Refine, s.target)
            }
            Decision::Idle => (
                FrameKind::Idle,
                self.shown
                    .and_then(|i| set.config(i))
                    .unwrap_or(Config::new(0, 0)),
            ),
        };
        let mut time_to_exact = None;
        if let Some(since) = self.still_since {
            // A cut frame of the exact configuration is not the exact image.
            let exact = self.whole
                && self
                    .shown
                    .and_then(|i| set.config(i))
                    .is_some_and(|c| c.is_exact());
            let complete = !(matches!(decision, Decision::Render(_)) && outcome.cut);
            if exact && complete && !self.exact_done {
                self.exact_done = true;
                time_to_exact = Some(end - since);
            }
        }
        Ok(FrameRecord {
            frame,
            start,
            kind,
            config,
            predicted: decision.predicted(),
            actual: end - start,
            budget,
            rays: outcome.rays,
            cut: outcome.cut,
            probe: matches!(decision, Decision::Render(r) if r.probe),
            error: self.error,
            time_to_exact,
        })
    }
}

/// Statistics over a sequence of frames.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Summary {
    /// Frames counted.
    pub frames: u64,
    /// Frames over budget.
    pub misses: u64,
    /// Frames cut at their deadline.
    pub cuts: u64,
    /// misses / frames (0 for no frames).
    pub miss_rate: f64,
    /// Median frame time.
    pub p50: Ticks,
    /// 95th percentile frame time.
    pub p95: Ticks,
    /// 99th percentile frame time.
    pub p99: Ticks,
    /// Longest frame time.
    pub max: Ticks,
    /// Longest run of consecutive misses.
    pub longest_miss_run: u64,
    /// Mean expected error of the image on screen.
    pub mean_error: f64,
    /// Worst expected error of the image on screen.
    pub worst_error: f64,
    /// Changes of configuration between consecutive full frames (probes
    /// left out).
    pub switches: u64,
    /// Still periods that reached the exact image.
    pub exact_reached: u64,
    /// Mean time from stop to exact over those.
    pub mean_time_to_exact: Option<Ticks>,
    /// Longest time from stop to exact.
    pub max_time_to_exact: Option<Ticks>,
}

const BINS: usize = 2400;
const BIN_RATIO: f64 = 1.01;
const BIN_BASE_NANOS: f64 = 1_000.0;

/// One-pass, fixed-size accumulator of a [`Summary`]. Percentiles come from
/// a log histogram with 1 % bins from 1 µs up (reported at the bin's
/// geometric centre, so within 0.5 %, and never above the true maximum);
/// everything else is exact.
#[derive(Clone, Debug)]
pub struct SummaryBuilder {
    frames: u64,
    misses: u64,
    cuts: u64,
    run: u64,
    longest_run: u64,
    err_sum: f64,
    err_max: f64,
    max: Ticks,
    below: u64,
    hist: [u32; BINS],
    switches: u64,
    last_render: Option<(u8, u8)>,
    exact_n: u64,
    exact_sum: f64,
    exact_max: Ticks,
}

impl Default for SummaryBuilder {
    fn default() -> Self {
        SummaryBuilder {
            frames: 0,
            misses: 0,
            cuts: 0,
            run: 0,
            longest_run: 0,
            err_sum: 0.0,
            err_max: 0.0,
            max: Ticks::ZERO,
            below: 0,
            hist: [0; BINS],
            switches: 0,
            last_render: None,
            exact_n: 0,
            exact_sum: 0.0,
            exact_max: Ticks::ZERO,
        }
    }
}

impl SummaryBuilder {
    /// An empty accumulator.
    pub fn new() -> SummaryBuilder {
        SummaryBuilder::default()
    }

    /// Count one frame.
    pub fn push(&mut self, r: &FrameRecord) {
        self.frames += 1;
        if r.missed() {
            self.misses += 1;
            self.run += 1;
            self.longest_run = self.longest_run.max(self.run);
        } else {
            self.run = 0;
        }
        if r.cut {
            self.cuts += 1;
        }
        self.err_sum += r.error;
        self.err_max = self.err_max.max(r.error);
        self.max = self.max.max(r.actual);
        let ns = r.actual.0 as f64;
        if ns < BIN_BASE_NANOS {
            self.below += 1;
        } else {
            let b = ((ns / BIN_BASE_NANOS).ln() / BIN_RATIO.ln()) as usize;
            if let Some(slot) = self.hist.get_mut(b.min(BINS - 1)) {
                *slot = slot.saturating_add(1);
            }
        }
        if r.kind == FrameKind::Render && !r.probe {
            let knobs = (r.config.level, r.config.block);
            if self.last_render.is_some_and(|k| k != knobs) {
                self.switches += 1;
            }
            self.last_render = Some(knobs);
        }
        if let Some(t) = r.time_to_exact {
            self.exact_n += 1;
            self.exact_sum += t.as_secs_f64();
            self.exact_max = self.exact_max.max(t);
        }
    }

    fn percentile(&self, q: f64) -> Ticks {
        if self.frames == 0 {
            return Ticks::ZERO;
        }
        let rank = ((q * self.frames as f64).ceil() as u64).clamp(1, self.frames);
        let mut seen = self.below;
        if seen >= rank {
            return Ticks::ZERO;
        }
        for (i, &n) in self.hist.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                let ns = BIN_BASE_NANOS * BIN_RATIO.powf(i as f64 + 0.5);
                return Ticks::from_nanos(ns as u64).min(self.max);
            }
        }
        self.max
    }

    /// The summary so far.
    pub fn finish(&self) -> Summary {
        let f = self.frames.max(1) as f64;
        Summary {
            frames: self.frames,
            misses: self.misses,
            cuts: self.cuts,
            miss_rate: if self.frames == 0 {
                0.0
            } else {
                self.misses as f64 / f
            },
            p50: self.percentile(0.50),
            p95: self.percentile(0.95),
            p99: self.percentile(0.99),
            max: self.max,
            longest_miss_run: self.longest_run,
            mean_error: if self.frames == 0 {
                0.0
            } else {
                self.err_sum / f
            },
            worst_error: self.err_max,
            switches: self.switches,
            exact_reached: self.exact_n,
            mean_time_to_exact: (self.exact_n > 0)
                .then(|| Ticks::from_secs_f64(self.exact_sum / self.exact_n as f64)),
            max_time_to_exact: (self.exact_n > 0).then_some(self.exact_max),
        }
    }
}

impl Summary {
    /// Summarize any sequence of records (owned or borrowed).
    ///
    /// ```
    /// use tetcast_scheduler::{Config, FrameKind, FrameRecord, Summary, Ticks};
    /// let rec = |ms, err| FrameRecord {
    ///     frame: 0, start: Ticks::ZERO, kind: FrameKind::Render, config: Config::new(0, 1),
    ///     predicted: None, actual: Ticks::from_millis(ms), budget: Ticks::from_millis(30),
    ///     rays: 0, cut: false, probe: false, error: err, time_to_exact: None,
    /// };
    /// let s = Summary::from_records([rec(20, 1.0), rec(40, 3.0), rec(45, 2.0), rec(10, 0.0)]);
    /// assert_eq!(s.misses, 2);
    /// assert_eq!(s.longest_miss_run, 2);
    /// assert_eq!(s.mean_error, 1.5);
    /// assert_eq!(s.worst_error, 3.0);
    /// ```
    pub fn from_records<I>(records: I) -> Summary
    where
        I: IntoIterator,
        I::Item: Borrow<FrameRecord>,
    {
        let mut b = SummaryBuilder::new();
        for r in records {
            b.push(r.borrow());
        }
        b.finish()
    }
}

/// The last `N` frame records, in a fixed-capacity ring buffer.
#[derive(Clone, Debug, Default)]
pub struct History<const N: usize> {
    buf: Deque<FrameRecord, N>,
}

impl<const N: usize> History<N> {
    /// An empty history.
    pub fn new() -> Self {
        History { buf: Deque::new() }
    }
    /// Add a record, dropping the oldest when full.
    pub fn push(&mut self, r: FrameRecord) {
        if self.buf.is_full() {
            self.buf.pop_front();
        }
        // Cannot fail: there is room now (or N == 0, where nothing is kept).
        let _ = self.buf.push_back(r);
    }
    /// Records held.
    pub fn len(&self) -> usize {
        self.buf.len()
    }
    /// True if no record is held.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }
    /// Oldest to newest.
    pub fn iter(&self) -> impl Iterator<Item = &FrameRecord> + '_ {
        self.buf.iter()
    }
    /// The newest record.
    pub fn last(&self) -> Option<&FrameRecord> {
        self.buf.back()
    }
    /// Summary of the records held.
    pub fn summary(&self) -> Summary {
        Summary::from_records(self.buf.iter())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(ms: u64) -> FrameRecord {
        FrameRecord {
            frame: 0,
            start: Ticks::ZERO,
            kind: FrameKind::Render,
            config: Config::new(0, 1),
            predicted: Some(Ticks::from_millis(10)),
            actual: Ticks::from_millis(ms),
            budget: Ticks::from_millis(50),
            rays: 1,
            cut: false,
            probe: false,
            error: ms as f64,
            time_to_exact: None,
        }
    }

    #[test]
    fn a_cut_frame_of_the_exact_configuration_is_not_the_exact_image() {
        use crate::{LevelInfo, RenderFrame};
        let set = ConfigSet::grid(64, 64, &[LevelInfo::new(1000)], &[1, 2]).unwrap();
        let errors = ErrorModel::default_for(&set);
        let exact = set.index_of(0, 1).unwrap();
        let render = |rays| {
            Decision::Render(RenderFrame {
                config: Config::new(0, 1),
                index: exact,
                rays,
                predicted: None,
                probe: false,
            })
        };
        let budget = Ticks::from_millis(10);
        let mut log = FrameLog::new(&errors);
        let frame = |log: &mut FrameLog, i: u64, moving, d, outcome: Outcome| {
            let t = Ticks::from_millis(10 * i);
            log.begin(t, moving, d);
            log.end(&set, &errors, t + Ticks::from_millis(5), budget, &outcome)
                .unwrap()
        };
        let full = 64 * 64;
        // Moving, cut after a sixteenth of its rays; then still: the image
        // is not exact while it stays, whatever the configuration.
        frame(&mut log, 0, true, render(full), Outcome::cut(full / 16));
        let idle = frame(&mut log, 1, false, Decision::Idle, Outcome::complete(0));
        assert_eq!(idle.time_to_exact, None);
        assert!(idle.error > errors.error(exact).unwrap());
        // The whole frame is the exact image, stamped once.
        let whole = frame(&mut log, 2, false, render(full), Outcome::complete(full));
        assert_eq!(whole.time_to_exact, Some(Ticks::from_millis(15)));
        let after = frame(&mut log, 3, false, Decision::Idle, Outcome::complete(0));
        assert_eq!(after.time_to_exact, None);
    }

    #[test]
    fn percentiles_within_half_a_percent() {
        let s = Summary::from_records((1..=100).map(rec));
        let close = |t: Ticks, ms: f64| (t.as_millis_f64() - ms).abs() <= ms * 0.006;
        assert!(close(s.p50, 50.0), "{:?}", s.p50);
        assert!(close(s.p95, 95.0), "{:?}", s.p95);
        assert!(close(s.p99, 99.0), "{:?}", s.p99);
        assert_eq!(s.max, Ticks::from_millis(100));
        assert_eq!(s.misses, 50);
        assert_eq!(s.longest_miss_run, 50);
        assert!((s.miss_rate - 0.5).abs() < 1e-12);
        assert_eq!(s.worst_error, 100.0);
    }

    #[test]
    fn history_keeps_the_last_n() {
        let mut h: History<4> = History::new();
        for ms in 1..=10 {
            h.push(rec(ms));
        }
        assert_eq!(h.len(), 4);
        assert_eq!(
            h.iter().next().map(|r| r.actual),
            Some(Ticks::from_millis(7))
        );
        assert_eq!(h.last().map(|r| r.actual), Some(Ticks::from_millis(10)));
        let s = h.summary();
        assert_eq!(s.frames, 4);
        assert_eq!(s.mean_error, 8.5);
    }

    #[test]
    fn empty_summary_is_zero() {
        let s = Summary::from_records(core::iter::empty::<FrameRecord>());
        assert_eq!(s, SummaryBuilder::new().finish());
        assert_eq!(s.frames, 0);
        assert_eq!(s.p99, Ticks::ZERO);
    }

    #[test]
    fn record_arithmetic() {
        let r = rec(60);
        assert!(r.missed());
        assert_eq!(r.overrun(), Ticks::from_millis(10));
        assert_eq!(r.slack(), Ticks::ZERO);
        assert!((r.prediction_ratio().unwrap() - 6.0).abs() < 1e-12);
    }
}
