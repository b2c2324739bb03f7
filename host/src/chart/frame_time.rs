//! The replay report's frame-time chart: measured and predicted time per
//! frame against the budget, with misses, still-camera stretches and the
//! exact images after stops marked.
//!
//! Frame times far above the budget (a cold first frame, a stall) would
//! flatten everything else, so the vertical axis stops at a few budgets;
//! points above it sit on the top edge with a caret and their true value
//! in the tooltip. Every miss is one `class="miss"` mark, so what the chart
//! shows can be counted against the report.

use super::colour::{ACTUAL, EXACT, MISS, PREDICTED};
use super::replay::{runs, x_axis, x_scale, ML, MR, W};
use super::scale::{nice_step, tick_label, ticks, Scale};
use super::svg::esc;
use crate::schema::{FrameRow, Report};
use std::fmt::Write as _;

/// Where things go: the chart's height, margins, scales and budget.
struct Layout {
    /// Chart height.
    h: f64,
    /// Top margin.
    mt: f64,
    /// Bottom margin.
    mb: f64,
    /// Frames.
    xs: Scale,
    /// Milliseconds, 0 to `top_tick`.
    ys: Scale,
    /// Where the vertical axis stops.
    top_tick: f64,
    /// The largest value shown (at most four budgets).
    cap: f64,
    /// The vertical tick step.
    step: f64,
    /// Width of one frame's band.
    band: f64,
    /// The largest budget of any frame.
    budget: f64,
}

impl Layout {
    fn new(f: &[FrameRow]) -> Layout {
        let n = f.len();
        let h = 300.0;
        let (mt, mb) = (34.0, 42.0);
        let xs = x_scale(n);
        let budget = f.iter().map(|f| f.budget_ms).fold(0.0f64, f64::max);
        let data_max = f
            .iter()
            .flat_map(|f| std::iter::once(f.actual_ms).chain(f.predicted_ms))
            .fold(budget, f64::max);
        // Stop at a few budgets so one stall does not flatten the chart.
        let cap = if budget > 0.0 {
            data_max.min(4.0 * budget)
        } else {
            data_max
        };
        let top_tick = *ticks(cap * 1.05, 6).last().unwrap_or(&1.0);
        Layout {
            h,
            mt,
            mb,
            xs,
            ys: Scale {
                d0: 0.0,
                d1: top_tick,
                r0: h - mb,
                r1: mt,
            },
            top_tick,
            cap,
            step: nice_step(cap * 1.05, 6),
            band: (xs.r1 - xs.r0) / n.max(1) as f64,
            budget,
        }
    }

    /// The pixel of `v` ms, clamped to the chart.
    fn yc(&self, v: f64) -> f64 {
        self.ys.map(v.clamp(0.0, self.top_tick))
    }
}

/// The frame-time chart's content and height.
pub(super) fn frame_time_parts(r: &Report) -> (String, f64) {
    let f = &r.frames;
    let l = Layout::new(f);
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<text x="{ML}" y="18" font-size="14" font-weight="bold" fill="#222">Frame time (ms) at {} Hz, budget {:.1} ms</text>"##,
        r.hz, l.budget
    );
    still_shading(&mut s, f, &l);
    axes(&mut s, f.len(), &l);
    lines(&mut s, f, &l);
    marks(&mut s, f, &l);
    legend(&mut s);
    (s, l.h)
}

/// Shading behind the frames where the camera stood still.
fn still_shading(s: &mut String, f: &[FrameRow], l: &Layout) {
    for (a, b, moving) in runs(f.iter().map(|f| f.moving)) {
        if !moving {
            let x0 = l.xs.map(a as f64 - 0.5);
            let _ = write!(
                s,
                r##"<rect class="still" x="{x0:.1}" y="{}" width="{:.1}" height="{:.1}" fill="#e6ecf7"/>"##,
                l.mt,
                (b - a) as f64 * l.band,
                l.h - l.mb - l.mt
            );
        }
    }
}

/// The grid with its millisecond labels, the frame axis and its name.
fn axes(s: &mut String, n: usize, l: &Layout) {
    for v in ticks(l.cap * 1.05, 6) {
        let y = l.ys.map(v);
        let _ = write!(
            s,
            r##"<line x1="{ML}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="11" fill="#444">{}</text>"##,
            W - MR,
            ML - 6.0,
            y + 4.0,
            tick_label(v, l.step)
        );
    }
    let _ = write!(
        s,
        r##"<line x1="{ML}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#888"/>"##,
        l.h - l.mb,
        W - MR,
        l.h - l.mb
    );
    x_axis(s, n, l.h - l.mb);
    let _ = write!(
        s,
        r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="11" fill="#444">frame</text>"##,
        (ML + W - MR) / 2.0,
        l.h - 6.0
    );
}

/// The budget line, the predicted times (broken where there is no
/// prediction) and the measured times.
fn lines(s: &mut String, f: &[FrameRow], l: &Layout) {
    if l.budget > 0.0 {
        let y = l.yc(l.budget);
        let _ = write!(
            s,
            r##"<line class="budget" x1="{ML}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{MISS}" stroke-width="1.2" stroke-dasharray="6 4"/>"##,
            W - MR
        );
    }
    let mut pred = String::new();
    let mut pen_down = false;
    for (i, fr) in f.iter().enumerate() {
        match fr.predicted_ms {
            Some(p) => {
                let _ = write!(
                    pred,
                    "{}{:.1},{:.1} ",
                    if pen_down { "L" } else { "M" },
                    l.xs.map(i as f64),
                    l.yc(p)
                );
                pen_down = true;
            }
            None => pen_down = false,
        }
    }
    if !pred.is_empty() {
        let _ = write!(
            s,
            r##"<path class="predicted" d="{}" fill="none" stroke="{PREDICTED}" stroke-width="1.3" stroke-dasharray="4 3"/>"##,
            pred.trim_end()
        );
    }
    let pts: Vec<String> = f
        .iter()
        .enumerate()
        .map(|(i, fr)| format!("{:.1},{:.1}", l.xs.map(i as f64), l.yc(fr.actual_ms)))
        .collect();
    let _ = write!(
        s,
        r##"<polyline class="actual" points="{}" fill="none" stroke="{ACTUAL}" stroke-width="1.5"/>"##,
        pts.join(" ")
    );
}

/// Per frame: a caret for a time off the chart, a mark for a miss, a line
/// for the exact image after a stop.
fn marks(s: &mut String, f: &[FrameRow], l: &Layout) {
    let (mt, h, mb) = (l.mt, l.h, l.mb);
    for (i, fr) in f.iter().enumerate() {
        let x = l.xs.map(i as f64);
        if fr.actual_ms > l.top_tick {
            let y = l.ys.map(l.top_tick);
            let _ = write!(
                s,
                r##"<path d="M{:.1},{:.1}L{x:.1},{:.1}L{:.1},{:.1}Z" fill="#444"><title>frame {}: {:.1} ms (off the chart)</title></path><text x="{:.1}" y="{:.1}" font-size="10" fill="#444">{:.0} ms</text>"##,
                x - 4.0,
                y + 6.0,
                y - 1.0,
                x + 4.0,
                y + 6.0,
                fr.frame,
                fr.actual_ms,
                x + 6.0,
                y + 24.0,
                fr.actual_ms
            );
        }
        if !fr.hit() {
            let _ = write!(
                s,
                r##"<circle class="miss" cx="{x:.1}" cy="{:.1}" r="3.5" fill="{MISS}"><title>frame {}: miss, {:.2} ms, {}</title></circle>"##,
                l.yc(fr.actual_ms),
                fr.frame,
                fr.actual_ms,
                esc(&fr.config())
            );
        }
        if let Some(ms) = fr.time_to_exact_ms {
            let _ = write!(
                s,
                r##"<g class="exact"><line x1="{x:.1}" y1="{mt}" x2="{x:.1}" y2="{:.1}" stroke="{EXACT}" stroke-width="1.2"/><text x="{:.1}" y="{:.1}" font-size="11" fill="{EXACT}">exact +{ms:.0} ms</text></g>"##,
                h - mb,
                x + 3.0,
                mt + 40.0
            );
        }
    }
}

/// The legend, one line across the top right: each item a swatch at `lx`
/// and its label after it.
fn legend(s: &mut String) {
    let ly = 14.0;
    let line = |l: f64, paint: String| {
        format!(
            r##"<line x1="{l:.1}" y1="{ly}" x2="{:.1}" y2="{ly}" {paint}/>"##,
            l + 18.0
        )
    };
    let items: [(&str, &dyn Fn(f64) -> String); 5] = [
        ("measured", &|l| {
            line(l, format!(r#"stroke="{ACTUAL}" stroke-width="2""#))
        }),
        ("predicted", &|l| {
            line(
                l,
                format!(r#"stroke="{PREDICTED}" stroke-width="2" stroke-dasharray="4 3""#),
            )
        }),
        ("budget", &|l| {
            line(
                l,
                format!(r#"stroke="{MISS}" stroke-width="1.5" stroke-dasharray="6 4""#),
            )
        }),
        ("miss", &|l| {
            format!(
                r##"<circle cx="{:.1}" cy="{ly}" r="3.5" fill="{MISS}"/>"##,
                l + 9.0
            )
        }),
        ("camera still", &|l| {
            format!(
                r##"<rect x="{l:.1}" y="{:.1}" width="18" height="10" fill="#e6ecf7" stroke="#bbb"/>"##,
                ly - 5.0
            )
        }),
    ];
    let mut lx = W - MR - 470.0;
    for (label, swatch) in items {
        s.push_str(&swatch(lx));
        let _ = write!(
            s,
            r##"<text x="{:.1}" y="{:.1}" font-size="11" fill="#333">{label}</text>"##,
            lx + 22.0,
            ly + 4.0
        );
        lx += 22.0 + 7.0 * label.len() as f64 + 14.0;
    }
}
