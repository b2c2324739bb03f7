//! `tetcast report`: turn a replay's JSON report into one page people would
//! rather look at than read.
//!
//! The page is a single self-contained HTML file: the charts are inline SVG
//! written by hand here, the thumbnails are PNG data URIs, the styling is one
//! inline `<style>` block, and nothing is fetched when it is viewed (no
//! script, no font, no link). The same charts are also written as a
//! standalone `.svg` beside the page, so a README can show the picture.
//!
//! Why it looks as it does:
//!
//! * The JSON is read into the replay's own `Report` (`crate::schema`),
//!   whose reading is lenient: a report written by an older or newer
//!   `tetcast replay` still renders.
//! * Both charts share one horizontal scale (frame `i` occupies the band
//!   `[i - 0.5, i + 0.5]`), so the frame-time chart and the configuration
//!   timeline line up frame for frame when stacked.
//! * Frame times far above the budget (a cold first frame, a stall) would
//!   flatten everything else, so the vertical axis stops at a few budgets;
//!   points above it sit on the top edge with a caret and their true value
//!   in the tooltip.
//! * Every miss is one `class="miss"` mark and every frame one
//!   `class="cell"` in the timeline, so what the page shows can be counted
//!   against the JSON.

use crate::cli::ReportArgs;
use crate::output::write_file;
use crate::schema::{FrameRow, Report};
use anyhow::{bail, Context};
use base64::Engine as _;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------- scales

/// A linear map from a data interval `[d0, d1]` to a pixel interval
/// `[r0, r1]` (r1 < r0 for a y axis pointing up).
#[derive(Clone, Copy, Debug)]
pub struct Scale {
    /// Data start.
    pub d0: f64,
    /// Data end.
    pub d1: f64,
    /// Pixel of `d0`.
    pub r0: f64,
    /// Pixel of `d1`.
    pub r1: f64,
}

impl Scale {
    /// The pixel of data value `v` (the interval's start when it is empty).
    pub fn map(&self, v: f64) -> f64 {
        if self.d1 == self.d0 {
            return self.r0;
        }
        self.r0 + (v - self.d0) / (self.d1 - self.d0) * (self.r1 - self.r0)
    }
}

/// The tick step for an axis from 0 to `top`: 1, 2 or 5 times a power of
/// ten, the smallest that needs at most `max_ticks` intervals.
pub fn nice_step(top: f64, max_ticks: usize) -> f64 {
    if !(top.is_finite() && top > 0.0) {
        return 1.0;
    }
    let raw = top / max_ticks.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0] {
        if m * mag >= raw * (1.0 - 1e-12) {
            return m * mag;
        }
    }
    10.0 * mag
}

/// Ticks 0, step, 2 step, ... up to the first multiple of the step at or
/// above `top` (so the last tick covers the data).
pub fn ticks(top: f64, max_ticks: usize) -> Vec<f64> {
    let step = nice_step(top, max_ticks);
    let n = if top > 0.0 && top.is_finite() {
        ((top / step) - 1e-9).ceil().max(1.0) as usize
    } else {
        1
    };
    (0..=n).map(|i| i as f64 * step).collect()
}

/// A tick label with as many decimals as the step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil().max(0.0) as usize
    };
    format!("{v:.decimals$}")
}

// ---------------------------------------------------------------- colours

/// Colour of block size p: dark (p = 1, exact) to light (p = 9, coarsest).
pub fn block_colour(p: u8) -> String {
    const ANCHORS: [[f64; 3]; 4] = [
        [27.0, 42.0, 107.0],
        [38.0, 130.0, 142.0],
        [140.0, 200.0, 90.0],
        [246.0, 226.0, 86.0],
    ];
    let x = (f64::from(p.clamp(1, 9)) - 1.0) / 8.0 * 3.0;
    let i = (x.floor() as usize).min(2);
    let f = x - i as f64;
    let c: Vec<u8> = (0..3)
        .map(|k| (ANCHORS[i][k] + f * (ANCHORS[i + 1][k] - ANCHORS[i][k])).round() as u8)
        .collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn kind_colour(kind: &str) -> &'static str {
    match kind {
        "render" => "#4c78a8",
        "refine" => "#54a24b",
        "idle" => "#c9c3bf",
        _ => "#999999",
    }
}

fn level_colour(l: u8) -> &'static str {
    const C: [&str; 6] = [
        "#b07aa1", "#76b7b2", "#edc948", "#9c755f", "#ff9da7", "#59a14f",
    ];
    C[usize::from(l) % C.len()]
}

const MOVING: &str = "#f0b35a";
const STILL: &str = "#7f9fcf";
const MISS: &str = "#d62728";
const ACTUAL: &str = "#1f5fa8";
const PREDICTED: &str = "#e08a00";
const EXACT: &str = "#2ca02c";

/// Escape text for XML and HTML.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Runs of equal keys: (first index, past-the-end index, key).
fn runs<K: PartialEq + Clone>(keys: impl IntoIterator<Item = K>) -> Vec<(usize, usize, K)> {
    let mut out: Vec<(usize, usize, K)> = Vec::new();
    for (i, k) in keys.into_iter().enumerate() {
        match out.last_mut() {
            Some(last) if last.2 == k => last.1 = i + 1,
            _ => out.push((i, i + 1, k)),
        }
    }
    out
}

// ---------------------------------------------------------------- charts

/// Chart width in pixels (both charts).
const W: f64 = 960.0;
/// Left margin (axis labels).
const ML: f64 = 64.0;
/// Right margin.
const MR: f64 = 16.0;

/// The shared horizontal scale: frame i is centred in band i.
fn x_scale(n: usize) -> Scale {
    Scale {
        d0: -0.5,
        d1: n as f64 - 0.5,
        r0: ML,
        r1: W - MR,
    }
}

/// Frame-number ticks below a chart at `y`.
fn x_axis(s: &mut String, n: usize, y: f64) {
    let xs = x_scale(n);
    let last = n.saturating_sub(1) as f64;
    let tk = ticks(last.max(1.0), 10);
    let step = nice_step(last.max(1.0), 10);
    for v in tk.into_iter().filter(|&v| v <= last + 1e-9) {
        let x = xs.map(v);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{y:.1}" x2="{x:.1}" y2="{:.1}" stroke="#888"/><text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="11" fill="#444">{}</text>"##,
            y + 4.0,
            y + 16.0,
            tick_label(v, step)
        );
    }
}

/// An `<svg>` element of the chart width around `inner`.
fn wrap(inner: &str, h: f64) -> String {
    format!(
        r##"<svg width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="Helvetica, Arial, sans-serif" class="chart">{inner}</svg>"##
    )
}

/// The frame-time chart as one `<svg>` element.
pub fn frame_time_svg(r: &Report) -> String {
    let (inner, h) = frame_time_parts(r);
    wrap(&inner, h)
}

/// The configuration timeline as one `<svg>` element: a strip per frame
/// coloured by block size, then kind, level of detail, camera and misses,
/// with a legend.
pub fn timeline_svg(r: &Report) -> String {
    let (inner, h) = timeline_parts(r);
    wrap(&inner, h)
}

/// The frame-time chart's content and height.
fn frame_time_parts(r: &Report) -> (String, f64) {
    let f = &r.frames;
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
    let step = nice_step(cap * 1.05, 6);
    let ys = Scale {
        d0: 0.0,
        d1: top_tick,
        r0: h - mb,
        r1: mt,
    };
    let yc = |v: f64| ys.map(v.clamp(0.0, top_tick));
    let band = (xs.r1 - xs.r0) / n.max(1) as f64;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<text x="{ML}" y="18" font-size="14" font-weight="bold" fill="#222">Frame time (ms) at {} Hz, budget {:.1} ms</text>"##,
        r.hz, budget
    );
    // Still camera shading.
    for (a, b, moving) in runs(f.iter().map(|f| f.moving)) {
        if !moving {
            let x0 = xs.map(a as f64 - 0.5);
            let _ = write!(
                s,
                r##"<rect class="still" x="{x0:.1}" y="{mt}" width="{:.1}" height="{:.1}" fill="#e6ecf7"/>"##,
                (b - a) as f64 * band,
                h - mb - mt
            );
        }
    }
    // Grid and y labels.
    for v in ticks(cap * 1.05, 6) {
        let y = ys.map(v);
        let _ = write!(
            s,
            r##"<line x1="{ML}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="11" fill="#444">{}</text>"##,
            W - MR,
            ML - 6.0,
            y + 4.0,
            tick_label(v, step)
        );
    }
    let _ = write!(
        s,
        r##"<line x1="{ML}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#888"/>"##,
        h - mb,
        W - MR,
        h - mb
    );
    x_axis(&mut s, n, h - mb);
    let _ = write!(
        s,
        r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="11" fill="#444">frame</text>"##,
        (ML + W - MR) / 2.0,
        h - 6.0
    );
    // Budget line.
    if budget > 0.0 {
        let y = yc(budget);
        let _ = write!(
            s,
            r##"<line class="budget" x1="{ML}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{MISS}" stroke-width="1.2" stroke-dasharray="6 4"/>"##,
            W - MR
        );
    }
    // Predicted, broken where there is no prediction.
    let mut pred = String::new();
    let mut pen_down = false;
    for (i, fr) in f.iter().enumerate() {
        match fr.predicted_ms {
            Some(p) => {
                let _ = write!(
                    pred,
                    "{}{:.1},{:.1} ",
                    if pen_down { "L" } else { "M" },
                    xs.map(i as f64),
                    yc(p)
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
    // Actual.
    let pts: Vec<String> = f
        .iter()
        .enumerate()
        .map(|(i, fr)| format!("{:.1},{:.1}", xs.map(i as f64), yc(fr.actual_ms)))
        .collect();
    let _ = write!(
        s,
        r##"<polyline class="actual" points="{}" fill="none" stroke="{ACTUAL}" stroke-width="1.5"/>"##,
        pts.join(" ")
    );
    // Clipped points, misses, exact images after stops.
    for (i, fr) in f.iter().enumerate() {
        let x = xs.map(i as f64);
        if fr.actual_ms > top_tick {
            let y = ys.map(top_tick);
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
                yc(fr.actual_ms),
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
    // Legend.
    let mut lx = W - MR - 470.0;
    let ly = 14.0;
    let item = |s: &mut String, lx: &mut f64, swatch: String, label: &str| {
        s.push_str(&swatch);
        let _ = write!(
            s,
            r##"<text x="{:.1}" y="{:.1}" font-size="11" fill="#333">{label}</text>"##,
            *lx + 22.0,
            ly + 4.0
        );
        *lx += 22.0 + 7.0 * label.len() as f64 + 14.0;
    };
    let l = lx;
    item(
        &mut s,
        &mut lx,
        format!(
            r##"<line x1="{l:.1}" y1="{ly}" x2="{:.1}" y2="{ly}" stroke="{ACTUAL}" stroke-width="2"/>"##,
            l + 18.0
        ),
        "measured",
    );
    let l = lx;
    item(
        &mut s,
        &mut lx,
        format!(
            r##"<line x1="{l:.1}" y1="{ly}" x2="{:.1}" y2="{ly}" stroke="{PREDICTED}" stroke-width="2" stroke-dasharray="4 3"/>"##,
            l + 18.0
        ),
        "predicted",
    );
    let l = lx;
    item(
        &mut s,
        &mut lx,
        format!(
            r##"<line x1="{l:.1}" y1="{ly}" x2="{:.1}" y2="{ly}" stroke="{MISS}" stroke-width="1.5" stroke-dasharray="6 4"/>"##,
            l + 18.0
        ),
        "budget",
    );
    let l = lx;
    item(
        &mut s,
        &mut lx,
        format!(
            r##"<circle cx="{:.1}" cy="{ly}" r="3.5" fill="{MISS}"/>"##,
            l + 9.0
        ),
        "miss",
    );
    let l = lx;
    item(
        &mut s,
        &mut lx,
        format!(
            r##"<rect x="{l:.1}" y="{:.1}" width="18" height="10" fill="#e6ecf7" stroke="#bbb"/>"##,
            ly - 5.0
        ),
        "camera still",
    );
    (s, h)
}

/// The timeline's content and height.
fn timeline_parts(r: &Report) -> (String, f64) {
    let f = &r.frames;
    let n = f.len();
    let xs = x_scale(n);
    let band = (xs.r1 - xs.r0) / n.max(1) as f64;
    let (row_h, gap, top) = (22.0, 6.0, 30.0);
    let rows = ["block p", "kind", "level", "camera", "miss"];
    let y_of = |k: usize| top + k as f64 * (row_h + gap);
    let axis_y = y_of(rows.len()) - gap + 2.0;
    let legend_y = axis_y + 36.0;
    let h = legend_y + 22.0;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<text x="{ML}" y="18" font-size="14" font-weight="bold" fill="#222">Configuration per frame: {} controller, {} frames</text>"##,
        esc(&r.controller),
        n
    );
    for (k, name) in rows.iter().enumerate() {
        let _ = write!(
            s,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end" font-size="11" fill="#444">{name}</text>"##,
            ML - 6.0,
            y_of(k) + row_h / 2.0 + 4.0
        );
    }
    // Block size: one cell per frame (idle frames show the block on screen,
    // faded).
    let y0 = y_of(0);
    for (i, fr) in f.iter().enumerate() {
        let op = if fr.kind == "idle" { 0.45 } else { 1.0 };
        let _ = write!(
            s,
            r##"<rect class="cell" x="{:.2}" y="{y0:.1}" width="{:.2}" height="{row_h}" fill="{}" fill-opacity="{op}"><title>frame {}: {}, level {}, {:.2} ms</title></rect>"##,
            xs.map(i as f64 - 0.5),
            band,
            block_colour(fr.block),
            fr.frame,
            esc(&fr.config()),
            fr.level,
            fr.actual_ms
        );
    }
    let strip = |s: &mut String, k: usize, a: usize, b: usize, fill: &str, label: &str| {
        let _ = write!(
            s,
            r##"<rect x="{:.2}" y="{:.1}" width="{:.2}" height="{row_h}" fill="{fill}"><title>frames {}..{}: {label}</title></rect>"##,
            xs.map(a as f64 - 0.5),
            y_of(k),
            (b - a) as f64 * band,
            f[a].frame,
            f[b - 1].frame
        );
    };
    for (a, b, kind) in runs(f.iter().map(|f| f.kind.clone())) {
        strip(&mut s, 1, a, b, kind_colour(&kind), &esc(&kind));
    }
    for (a, b, level) in runs(f.iter().map(|f| f.level)) {
        strip(
            &mut s,
            2,
            a,
            b,
            level_colour(level),
            &format!("level {level}"),
        );
    }
    for (a, b, moving) in runs(f.iter().map(|f| f.moving)) {
        let (c, l) = if moving {
            (MOVING, "moving")
        } else {
            (STILL, "still")
        };
        strip(&mut s, 3, a, b, c, l);
    }
    let _ = write!(
        s,
        r##"<rect x="{ML}" y="{:.1}" width="{:.1}" height="{row_h}" fill="#f4f4f4"/>"##,
        y_of(4),
        xs.r1 - xs.r0
    );
    for (i, fr) in f.iter().enumerate().filter(|(_, f)| !f.hit()) {
        let _ = write!(
            s,
            r##"<rect x="{:.2}" y="{:.1}" width="{:.2}" height="{row_h}" fill="{MISS}"><title>frame {}: {:.2} ms over {:.2} ms</title></rect>"##,
            xs.map(i as f64 - 0.5),
            y_of(4),
            band.max(1.5),
            fr.frame,
            fr.actual_ms,
            fr.budget_ms
        );
    }
    x_axis(&mut s, n, axis_y);
    // Legend: every block size, the kinds, the levels seen, the camera.
    let mut lx = ML;
    let swatch = |s: &mut String, lx: &mut f64, fill: &str, label: &str| {
        let _ = write!(
            s,
            r##"<rect x="{:.1}" y="{:.1}" width="14" height="12" fill="{fill}"/><text x="{:.1}" y="{:.1}" font-size="11" fill="#333">{label}</text>"##,
            *lx,
            legend_y - 10.0,
            *lx + 18.0,
            legend_y
        );
        *lx += 18.0 + 6.5 * label.len() as f64 + 10.0;
    };
    for p in 1..=9u8 {
        let label = if p == 1 {
            "p=1 exact".to_string()
        } else {
            format!("p={p}")
        };
        swatch(&mut s, &mut lx, &block_colour(p), &label);
    }
    lx += 12.0;
    for k in ["render", "refine", "idle"] {
        swatch(&mut s, &mut lx, kind_colour(k), k);
    }
    lx += 12.0;
    let levels: BTreeSet<u8> = f.iter().map(|f| f.level).collect();
    for l in levels {
        swatch(&mut s, &mut lx, level_colour(l), &format!("level {l}"));
    }
    lx += 12.0;
    swatch(&mut s, &mut lx, MOVING, "moving");
    swatch(&mut s, &mut lx, STILL, "still");
    (s, h)
}

/// The mesh's file name without its folder (the folder is the viewer's
/// machine's business, not the picture's).
fn mesh_name(mesh: &str) -> &str {
    Path::new(mesh)
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or(mesh)
}

/// Both charts stacked in one standalone SVG document.
pub fn standalone_svg(r: &Report) -> String {
    let (a, ha) = frame_time_parts(r);
    let (b, hb) = timeline_parts(r);
    let head = format!(
        "tetcast replay: {} on {}, {}x{}, {} controller",
        mesh_name(&r.mesh),
        r.path,
        r.size[0],
        r.size[1],
        r.controller
    );
    let total = 30.0 + ha + hb;
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{total}" viewBox="0 0 {W} {total}" font-family="Helvetica, Arial, sans-serif"><rect width="{W}" height="{total}" fill="#ffffff"/><text x="{ML}" y="20" font-size="15" fill="#222">{}</text><svg y="30" width="{W}" height="{ha}">{a}</svg><svg y="{}" width="{W}" height="{hb}">{b}</svg></svg>
"##,
        esc(&head),
        30.0 + ha,
    )
}

// ---------------------------------------------------------------- thumbnails

/// Width of a thumbnail in pixels (at most the frame's).
pub const THUMB_WIDTH: u32 = 128;
/// At most this many thumbnails.
pub const MAX_THUMBS: usize = 48;

/// Frames to show as thumbnails, each with why: every k-th frame, each miss
/// and its neighbours, each stop and the frame that put the exact image up.
/// Misses and stops come first when there are too many.
pub fn pick_thumbs(f: &[FrameRow], max: usize) -> BTreeMap<usize, BTreeSet<&'static str>> {
    let n = f.len();
    let mut important: BTreeMap<usize, BTreeSet<&'static str>> = BTreeMap::new();
    for (i, fr) in f.iter().enumerate() {
        if !fr.hit() {
            important.entry(i).or_default().insert("miss");
            if i > 0 {
                important.entry(i - 1).or_default().insert("before miss");
            }
            if i + 1 < n {
                important.entry(i + 1).or_default().insert("after miss");
            }
        }
        if i > 0 && !fr.moving && f[i - 1].moving {
            important.entry(i).or_default().insert("stop");
        }
        if fr.time_to_exact_ms.is_some() {
            important.entry(i).or_default().insert("exact");
        }
    }
    // Stops and exact images first, then misses, then the regular ones.
    let rank = |r: &BTreeSet<&str>| {
        if r.contains("stop") || r.contains("exact") {
            0
        } else if r.contains("miss") {
            1
        } else {
            2
        }
    };
    let mut order: Vec<(usize, BTreeSet<&'static str>)> = important.into_iter().collect();
    order.sort_by_key(|(i, r)| (rank(r), *i));
    let mut out: BTreeMap<usize, BTreeSet<&'static str>> = order.into_iter().take(max).collect();
    let k = n.div_ceil(12).max(1);
    let mut regular: Vec<usize> = (0..n).step_by(k).collect();
    if n > 0 && regular.last() != Some(&(n - 1)) {
        regular.push(n - 1);
    }
    for i in regular {
        if out.len() >= max && !out.contains_key(&i) {
            break;
        }
        out.entry(i).or_default();
    }
    out
}

/// One thumbnail: its size and its PNG as a data URI.
struct Thumb {
    w: u32,
    h: u32,
    uri: String,
}

fn thumb(path: &Path) -> anyhow::Result<Thumb> {
    let img = image::open(path).with_context(|| format!("reading the frame {}", path.display()))?;
    let (w0, h0) = (img.width().max(1), img.height().max(1));
    let w = THUMB_WIDTH.min(w0);
    let h = ((f64::from(h0) * f64::from(w) / f64::from(w0)).round() as u32).max(1);
    let small = img.resize_exact(w, h, image::imageops::FilterType::Triangle);
    let mut bytes = Vec::new();
    small
        .to_rgb8()
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .context("encoding a thumbnail")?;
    Ok(Thumb {
        w,
        h,
        uri: format!(
            "data:image/png;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bytes)
        ),
    })
}

// ---------------------------------------------------------------- page

const CSS: &str = "body{font-family:Helvetica,Arial,sans-serif;margin:24px;color:#222;max-width:1000px}\
h1{font-size:20px;margin:0 0 4px}h2{font-size:16px;margin:24px 0 8px}\
.meta{color:#555;font-size:13px;margin:0 0 12px}\
table{border-collapse:collapse;font-size:13px}td,th{padding:3px 10px;border-bottom:1px solid #e4e4e4;text-align:left}\
td.n{text-align:right;font-variant-numeric:tabular-nums}\
.bar{display:inline-block;height:10px;background:#4c78a8;vertical-align:middle}\
.thumbs{display:flex;flex-wrap:wrap;gap:8px}\
figure{margin:0;font-size:11px;color:#333}figure img{display:block;image-rendering:auto;border:2px solid #ccc}\
figure.fig-miss img{border-color:#d62728}figure.fig-exact img{border-color:#2ca02c}\
figcaption{max-width:140px}.why{color:#a33}";

fn row(h: &mut String, name: &str, value: &str) {
    let _ = write!(h, "<tr><th>{name}</th><td class=\"n\">{value}</td></tr>");
}

/// The whole page.
fn page(r: &Report, thumbs: &[(usize, BTreeSet<&'static str>, Thumb)]) -> String {
    let s = r.summary_or_recomputed();
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>tetcast replay: {} on {}</title><style>{CSS}</style></head><body>",
        esc(mesh_name(&r.mesh)),
        esc(&r.path)
    );
    let _ = write!(
        h,
        "<h1>tetcast replay: {} on {}</h1><p class=\"meta\">{}: controller {}, {} Hz, {}x{}, {} cells. {}</p>",
        esc(mesh_name(&r.mesh)),
        esc(&r.path),
        esc(&r.mesh),
        esc(&r.controller),
        r.hz,
        r.size[0],
        r.size[1],
        r.cells
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(" / "),
        esc(&r.note)
    );
    h.push_str(&frame_time_svg(r));
    h.push_str(&timeline_svg(r));

    h.push_str("<h2>Summary</h2><table>");
    row(&mut h, "frames", &s.frames.to_string());
    row(
        &mut h,
        "misses",
        &format!("{} ({:.1}%)", s.misses, s.miss_rate * 100.0),
    );
    row(&mut h, "longest miss run", &s.longest_miss_run.to_string());
    row(
        &mut h,
        "frame time p50 / p95 / p99 / max",
        &format!(
            "{:.2} / {:.2} / {:.2} / {:.2} ms",
            s.p50_ms, s.p95_ms, s.p99_ms, s.max_ms
        ),
    );
    row(&mut h, "configuration switches", &s.switches.to_string());
    row(
        &mut h,
        "mean error estimate (error model)",
        &format!("{:.4}", s.mean_error_estimate),
    );
    if let (Some(m), Some(w)) = (s.real_mae_mean, s.real_mae_worst) {
        row(
            &mut h,
            "real error: mean abs RGB, mean / worst",
            &format!("{:.2}% / {:.2}%", m * 100.0, w * 100.0),
        );
        let db = |p: Option<f64>| p.map_or("identical".into(), |p| format!("{p:.1} dB"));
        row(
            &mut h,
            "real error: PSNR, mean / worst",
            &format!("{} / {}", db(s.real_psnr_mean), db(s.real_psnr_worst)),
        );
    }
    h.push_str("</table>");

    h.push_str(
        "<h2>Configurations</h2><table><tr><th>configuration</th><th>share</th><th></th></tr>",
    );
    let mut configs: Vec<(&String, &f64)> = s.configs.iter().collect();
    configs.sort_by(|a, b| b.1.total_cmp(a.1).then(a.0.cmp(b.0)));
    for (name, share) in configs {
        let _ = write!(
            h,
            "<tr><td>{}</td><td class=\"n\">{:.1}%</td><td><span class=\"bar\" style=\"width:{:.0}px\"></span></td></tr>",
            esc(name),
            share * 100.0,
            (share * 300.0).max(1.0)
        );
    }
    h.push_str("</table>");

    h.push_str("<h2>Stops</h2>");
    if s.stops.is_empty() {
        h.push_str("<p class=\"meta\">The camera never stopped.</p>");
    } else {
        h.push_str("<table><tr><th>stop at</th><th>exact image after</th></tr>");
        for st in &s.stops {
            let after = st
                .exact_after_ms
                .map_or("not reached".into(), |ms| format!("{ms:.1} ms"));
            let _ = write!(
                h,
                "<tr><td class=\"n\">{:.2} s</td><td class=\"n\">{after}</td></tr>",
                st.at
            );
        }
        h.push_str("</table>");
    }

    if !thumbs.is_empty() {
        h.push_str("<h2>Frames</h2><div class=\"thumbs\">");
        for (i, why, t) in thumbs {
            let fr = &r.frames[*i];
            let class = if why.contains("miss") {
                "fig-miss"
            } else if why.contains("exact") {
                "fig-exact"
            } else {
                ""
            };
            let why: Vec<&str> = why.iter().copied().collect();
            let _ = write!(
                h,
                "<figure class=\"{class}\"><img class=\"thumb\" data-frame=\"{}\" width=\"{}\" height=\"{}\" alt=\"frame {}\" src=\"{}\"><figcaption>#{} {} · {:.1} ms<br><span class=\"why\">{}</span></figcaption></figure>",
                fr.frame,
                t.w,
                t.h,
                fr.frame,
                t.uri,
                fr.frame,
                esc(&fr.config()),
                fr.actual_ms,
                why.join(", ")
            );
        }
        h.push_str("</div>");
    }
    h.push_str("</body></html>\n");
    h
}

/// Write the page for `rep` to `out` (and the charts to `out` with `.svg`).
/// Returns the SVG's path and the number of thumbnails.
fn write_report(
    rep: &Report,
    what: &str,
    frames: Option<&Path>,
    out: &Path,
) -> anyhow::Result<(PathBuf, usize)> {
    if rep.frames.is_empty() {
        bail!("{what}: the report has no frames");
    }
    let svg_path = out.with_extension("svg");
    if svg_path == out {
        bail!(
            "--out {}: give the HTML page's name (the charts go beside it as .svg)",
            out.display()
        );
    }
    let mut thumbs = Vec::new();
    if let Some(dir) = frames {
        if !dir.is_dir() {
            bail!("--frames {}: not a folder", dir.display());
        }
        for (i, why) in pick_thumbs(&rep.frames, MAX_THUMBS) {
            let p = dir.join(format!("frame_{:05}.png", rep.frames[i].frame));
            if !p.is_file() {
                bail!(
                    "--frames {}: no {} for frame {} of {what}",
                    dir.display(),
                    p.display(),
                    rep.frames[i].frame
                );
            }
            thumbs.push((i, why, thumb(&p)?));
        }
    }
    let html = page(rep, &thumbs);
    write_file(out, html.as_bytes())?;
    write_file(&svg_path, standalone_svg(rep).as_bytes())?;
    Ok((svg_path, thumbs.len()))
}

/// Write the HTML page of a replay report to `out`, with thumbnails from
/// the `frames` folder when given, and the charts as a standalone SVG
/// beside it (`out` with `.svg`).
///
/// For `tetcast replay --html`.
pub fn write_html(report: &Report, frames: Option<&Path>, out: &Path) -> anyhow::Result<()> {
    write_report(report, "the replay report", frames, out).map(|_| ())
}

/// Read a report from JSON text; `what` names it in errors.
pub fn read_report(text: &str, what: &str) -> anyhow::Result<Report> {
    let value: serde_json::Value =
        serde_json::from_str(text).with_context(|| format!("{what}: not valid JSON"))?;
    serde_json::from_value(value).with_context(|| format!("{what}: not a tetcast replay report"))
}

/// Run `tetcast report`.
pub fn run(a: &ReportArgs) -> anyhow::Result<()> {
    let what = a.report.display().to_string();
    let text = std::fs::read_to_string(&a.report).with_context(|| format!("reading {what}"))?;
    let rep = read_report(&text, &what)?;
    let (svg, n) = write_report(&rep, &what, a.frames.as_deref(), &a.out)?;
    println!(
        "wrote           {} ({} frames, {} thumbnails)",
        a.out.display(),
        rep.frames.len(),
        n
    );
    println!("wrote           {}", svg.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_1_2_5_and_cover() {
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(33.3, 6), 10.0);
        assert_eq!(nice_step(0.7, 7), 0.1);
        assert_eq!(nice_step(120.0, 10), 20.0);
        assert_eq!(nice_step(0.0, 5), 1.0);
        assert_eq!(nice_step(f64::NAN, 5), 1.0);
        // Against the definition: for many tops, the step is m * 10^k with
        // m in {1, 2, 5}, at most max intervals cover the top, and the next
        // smaller nice step would need more.
        let mut top = 0.013;
        while top < 1e5 {
            for max in [3, 6, 10] {
                let s = nice_step(top, max);
                let k = s.log10().floor();
                let m = s / 10f64.powf(k);
                assert!(
                    [1.0, 2.0, 5.0].iter().any(|x| (m - x).abs() < 1e-9),
                    "{top} {max}: {s}"
                );
                assert!(top / s <= max as f64 + 1e-9, "{top} {max}: {s}");
                let smaller = match m.round() as i32 {
                    1 => 0.5 * s,
                    2 => 0.5 * s,
                    _ => 0.4 * s,
                };
                assert!(top / smaller > max as f64 - 1e-9, "{top} {max}: {s}");
            }
            top *= 1.37;
        }
    }

    #[test]
    fn ticks_start_at_zero_and_end_at_or_above_top() {
        assert_eq!(ticks(10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(35.0, 6), vec![0.0, 10.0, 20.0, 30.0, 40.0]);
        assert_eq!(ticks(0.0, 5), vec![0.0, 1.0]);
        for top in [0.3, 1.0, 7.7, 33.3, 99.9, 1234.5] {
            let t = ticks(top, 6);
            let step = t[1] - t[0];
            assert_eq!(t[0], 0.0);
            assert!(*t.last().unwrap() >= top - 1e-9, "{top}: {t:?}");
            assert!(t[t.len() - 2] < top, "{top}: {t:?}");
            assert!(t.windows(2).all(|w| (w[1] - w[0] - step).abs() < 1e-9));
        }
        assert_eq!(tick_label(20.0, 10.0), "20");
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick_label(0.05, 0.05), "0.05");
    }

    #[test]
    fn scales_map_ends_and_midpoints() {
        let y = Scale {
            d0: 0.0,
            d1: 40.0,
            r0: 258.0,
            r1: 34.0,
        };
        assert_eq!(y.map(0.0), 258.0);
        assert_eq!(y.map(40.0), 34.0);
        assert_eq!(y.map(20.0), 146.0);
        let x = x_scale(10);
        // Frame bands tile the plot: band 0 starts at the left edge, the
        // last ends at the right, and centres are equally spaced.
        assert_eq!(x.map(-0.5), ML);
        assert!((x.map(9.5) - (W - MR)).abs() < 1e-9);
        let w = (W - MR - ML) / 10.0;
        assert!((x.map(3.0) - (ML + 3.5 * w)).abs() < 1e-9);
        let flat = Scale {
            d0: 1.0,
            d1: 1.0,
            r0: 5.0,
            r1: 9.0,
        };
        assert_eq!(flat.map(1.0), 5.0);
    }

    #[test]
    fn block_colours_run_dark_to_light() {
        let lum = |p: u8| {
            let c = block_colour(p);
            let v: Vec<f64> = (0..3)
                .map(|k| f64::from(u8::from_str_radix(&c[1 + 2 * k..3 + 2 * k], 16).unwrap()))
                .collect();
            0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]
        };
        assert_eq!(block_colour(1), "#1b2a6b");
        assert_eq!(block_colour(9), "#f6e256");
        assert!((1..9).all(|p| lum(p) < lum(p + 1)));
    }

    fn frame(i: u64, hit: bool, moving: bool, exact: bool) -> FrameRow {
        FrameRow::sample(i, hit, moving, exact)
    }

    #[test]
    fn thumbnails_include_misses_stops_and_ends() {
        let mut f: Vec<FrameRow> = (0..100).map(|i| frame(i, true, i < 60, false)).collect();
        f[20] = frame(20, false, true, false);
        f[70] = frame(70, true, false, true);
        let t = pick_thumbs(&f, 48);
        assert!(t[&20].contains("miss"));
        assert!(t[&19].contains("before miss") && t[&21].contains("after miss"));
        assert!(t[&60].contains("stop"));
        assert!(t[&70].contains("exact"));
        assert!(t.contains_key(&0) && t.contains_key(&99));
        // The cap holds and keeps the important ones first.
        let many: Vec<FrameRow> = (0..100)
            .map(|i| frame(i, i % 2 == 0, true, false))
            .collect();
        let t = pick_thumbs(&many, 10);
        assert_eq!(t.len(), 10);
        assert!(t.values().all(|r| !r.is_empty()));
    }

    #[test]
    fn runs_split_on_change() {
        assert_eq!(
            runs([1, 1, 2, 2, 2, 1]),
            vec![(0, 2, 1), (2, 5, 2), (5, 6, 1)]
        );
        assert!(runs(Vec::<u8>::new()).is_empty());
    }

    #[test]
    fn write_html_reads_lenient_json() {
        let dir = std::env::temp_dir().join(format!("tetcast-report-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("r.html");
        let v = serde_json::json!({
            "mesh": "m<1>", "hz": 30.0, "unknown_field": [1, 2],
            "frames": [
                {"frame": 0, "kind": "render", "block": 4, "actual_ms": 10.0, "budget_ms": 33.3, "moving": true},
                {"frame": 1, "kind": "render", "block": 4, "actual_ms": 40.0, "budget_ms": 33.3, "moving": true},
            ]
        });
        let rep = read_report(&v.to_string(), "r.json").unwrap();
        write_html(&rep, None, &out).unwrap();
        let html = std::fs::read_to_string(&out).unwrap();
        let svg = std::fs::read_to_string(dir.join("r.svg")).unwrap();
        assert!(html.contains("m&lt;1&gt;") && !html.contains("m<1>"));
        // No hit flags: the misses are the frames over budget.
        assert_eq!(svg.matches("class=\"miss\"").count(), 1);
        assert!(svg.starts_with("<svg xmlns="));
        let empty = read_report(r#"{"frames": []}"#, "r.json").unwrap();
        let e = write_html(&empty, None, &out).unwrap_err();
        assert!(e.to_string().contains("no frames"), "{e}");
        let e = read_report(r#"{"frames": 3}"#, "r.json").unwrap_err();
        assert!(e.to_string().contains("not a tetcast replay report"), "{e}");
        let e = read_report("{", "r.json").unwrap_err();
        assert!(e.to_string().contains("not valid JSON"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
    }
}
