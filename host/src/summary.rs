//! The replay's summary, made from its frames alone: `tetcast replay`
//! prints and writes it, and `tetcast report` recomputes it for a report
//! that carries none, so both count misses, runs, switches and
//! configurations the same way and name configurations alike
//! ([`FrameRow::config`]). The counts are those of the scheduler crate's
//! `Summary` over the same frames (a test checks that).

use crate::schema::{FrameRow, ReplaySummary, Report, StopRow};
use std::collections::BTreeMap;

/// Nearest-rank percentile of sorted values.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// The longest run of consecutive misses.
fn longest_miss_run(rows: &[FrameRow]) -> u64 {
    let (mut run, mut longest) = (0u64, 0u64);
    for r in rows {
        run = if r.hit() { 0 } else { run + 1 };
        longest = longest.max(run);
    }
    longest
}

/// Changes of (level, block) between consecutive moving frames rendered
/// in full (probes left out).
fn switches(rows: &[FrameRow]) -> u64 {
    let mut last: Option<(u8, u8)> = None;
    let mut n = 0;
    for r in rows.iter().filter(|r| r.kind == "render" && !r.probe) {
        let knobs = (r.level, r.block);
        if last.is_some_and(|k| k != knobs) {
            n += 1;
        }
        last = Some(knobs);
    }
    n
}

/// Each stop of the camera, with the time to the exact image after it.
fn stops(rows: &[FrameRow]) -> Vec<StopRow> {
    let mut stops: Vec<StopRow> = Vec::new();
    let mut prev_moving = true;
    for r in rows {
        if !r.moving && prev_moving && r.frame > 0 {
            stops.push(StopRow {
                at: r.t,
                exact_after_ms: None,
            });
        }
        if let (Some(ms), Some(stop)) = (r.time_to_exact_ms, stops.last_mut()) {
            stop.exact_after_ms.get_or_insert(ms);
        }
        prev_moving = r.moving;
    }
    stops
}

impl ReplaySummary {
    /// The summary of `rows`.
    pub fn from_frames(rows: &[FrameRow]) -> ReplaySummary {
        let n = rows.len();
        let mut times: Vec<f64> = rows.iter().map(|r| r.actual_ms).collect();
        times.sort_by(f64::total_cmp);
        let misses = rows.iter().filter(|r| !r.hit()).count() as u64;
        let mut configs = BTreeMap::new();
        for r in rows {
            *configs.entry(r.config()).or_insert(0.0) += 1.0 / n.max(1) as f64;
        }
        let error_sum = rows.iter().fold(0.0, |acc, r| acc + r.error_estimate);
        let maes: Vec<f64> = rows.iter().filter_map(|r| r.real_mae).collect();
        let psnrs: Vec<f64> = rows.iter().filter_map(|r| r.real_psnr).collect();
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        ReplaySummary {
            frames: n as u64,
            misses,
            miss_rate: if n == 0 {
                0.0
            } else {
                misses as f64 / n as f64
            },
            p50_ms: percentile(&times, 0.50),
            p95_ms: percentile(&times, 0.95),
            p99_ms: percentile(&times, 0.99),
            max_ms: times.last().copied().unwrap_or(0.0),
            longest_miss_run: longest_miss_run(rows),
            switches: switches(rows),
            mean_error_estimate: if n == 0 { 0.0 } else { error_sum / n as f64 },
            configs,
            stops: stops(rows),
            real_mae_mean: mean(&maes),
            real_mae_worst: maes.iter().copied().reduce(f64::max),
            real_psnr_mean: mean(&psnrs),
            real_psnr_worst: psnrs.iter().copied().reduce(f64::min),
        }
    }

    /// Print the summary, one line each (`tetcast replay`); `expected`
    /// prints an expected error in the error model's unit.
    pub fn print(&self, expected: impl Fn(f64) -> String) {
        let s = self;
        println!("frames          {}", s.frames);
        println!(
            "misses          {} ({:.1}%), longest run {}",
            s.misses,
            s.miss_rate * 100.0,
            s.longest_miss_run
        );
        println!(
            "frame time      p50 {:.2} ms, p95 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            s.p50_ms, s.p95_ms, s.p99_ms, s.max_ms
        );
        let mut used: Vec<_> = s.configs.iter().collect();
        used.sort_by(|a, b| b.1.total_cmp(a.1));
        let used: Vec<String> = used
            .iter()
            .map(|(k, v)| format!("{k} {:.1}%", *v * 100.0))
            .collect();
        println!(
            "configurations  {} ({} switches)",
            used.join(", "),
            s.switches
        );
        println!(
            "expected error  {} (mean of the frames shown)",
            expected(s.mean_error_estimate)
        );
        for stop in &s.stops {
            match stop.exact_after_ms {
                Some(ms) => println!("stop at {:6.2} s exact image after {ms:.1} ms", stop.at),
                None => println!("stop at {:6.2} s exact image not reached", stop.at),
            }
        }
        if let (Some(m), Some(w)) = (s.real_mae_mean, s.real_mae_worst) {
            let psnr = |p: Option<f64>| p.map_or("inf".into(), |p| format!("{p:.1} dB"));
            println!(
                "real error      mean abs RGB {:.3}% mean, {:.3}% worst; PSNR {} mean, {} worst",
                m * 100.0,
                w * 100.0,
                psnr(s.real_psnr_mean),
                psnr(s.real_psnr_worst)
            );
        }
    }
}

impl Report {
    /// The summary as written, or recomputed from the frames when the
    /// report has none.
    pub fn summary_or_recomputed(&self) -> ReplaySummary {
        if self.summary.frames > 0 {
            self.summary.clone()
        } else {
            ReplaySummary::from_frames(&self.frames)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tetcast_scheduler::{Config, FrameKind, FrameRecord, Summary, Ticks};

    #[test]
    fn percentiles_are_nearest_rank() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 0.5), 2.0);
        assert_eq!(percentile(&v, 0.99), 4.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }

    #[test]
    fn summary_from_frames_counts_misses_and_runs() {
        let f: Vec<FrameRow> = [true, false, false, true, false]
            .iter()
            .enumerate()
            .map(|(i, &h)| FrameRow::sample(i as u64, h, true, false))
            .collect();
        let s = ReplaySummary::from_frames(&f);
        assert_eq!((s.frames, s.misses, s.longest_miss_run), (5, 3, 2));
        assert_eq!(s.p50_ms, 50.0);
        assert_eq!(s.configs["render p=3"], 1.0);
    }

    /// The counts agree with the scheduler crate's summary of the records
    /// the rows were made from.
    #[test]
    fn counts_agree_with_the_scheduler_summary() {
        let kinds = [FrameKind::Render, FrameKind::Refine, FrameKind::Idle];
        let records: Vec<FrameRecord> = (0..40u64)
            .map(|i| FrameRecord {
                frame: i,
                start: Ticks::from_millis(10 * i),
                kind: kinds[(i % 7 % 3) as usize],
                config: Config::new((i % 5 / 4) as u8, 1 + (i * 7 % 9) as u8),
                predicted: None,
                actual: Ticks::from_micros(5000 + 3100 * (i * 13 % 7)),
                budget: Ticks::from_millis(20),
                rays: 100 * i,
                cut: i % 3 == 0,
                probe: i % 11 == 5,
                error: 0.1 * (i % 4) as f64,
                time_to_exact: None,
            })
            .collect();
        let rows: Vec<FrameRow> = records
            .iter()
            .map(|r| FrameRow::new(r, r.frame as f64, true, None))
            .collect();
        let ours = ReplaySummary::from_frames(&rows);
        let theirs = Summary::from_records(&records);
        assert!(theirs.misses > 0 && theirs.switches > 0);
        assert_eq!(ours.frames, theirs.frames);
        assert_eq!(ours.misses, theirs.misses);
        assert_eq!(ours.miss_rate, theirs.miss_rate);
        assert_eq!(ours.longest_miss_run, theirs.longest_miss_run);
        assert_eq!(ours.switches, theirs.switches);
        assert_eq!(ours.mean_error_estimate, theirs.mean_error);
    }
}
