//! The replay report's configuration timeline: one strip per frame
//! coloured by block size, then strips for kind, level of detail, camera
//! and misses, over the frame axis of the frame-time chart, with a legend.
//!
//! Every frame is one `class="cell"` in the block strip, so what the chart
//! shows can be counted against the report.

use super::colour::{block_colour, kind_colour, level_colour, MISS, MOVING, STILL};
use super::replay::{runs, x_axis, x_scale, ML};
use super::svg::esc;
use crate::schema::{FrameRow, Report};
use std::collections::BTreeSet;
use std::fmt::Write as _;

/// The strips, top to bottom.
const ROWS: [&str; 5] = ["block p", "kind", "level", "camera", "miss"];
/// Strip height, gap between strips, top of the first strip.
const ROW_H: f64 = 22.0;
const GAP: f64 = 6.0;
const TOP: f64 = 30.0;

/// Top of strip `k`.
fn y_of(k: usize) -> f64 {
    TOP + k as f64 * (ROW_H + GAP)
}

/// The timeline's content and height.
pub(super) fn timeline_parts(r: &Report) -> (String, f64) {
    let f = &r.frames;
    let n = f.len();
    let axis_y = y_of(ROWS.len()) - GAP + 2.0;
    let legend_y = axis_y + 36.0;
    let h = legend_y + 22.0;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<text x="{ML}" y="18" font-size="14" font-weight="bold" fill="#222">Configuration per frame: {} controller, {} frames</text>"##,
        esc(&r.controller),
        n
    );
    for (k, name) in ROWS.iter().enumerate() {
        let _ = write!(
            s,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end" font-size="11" fill="#444">{name}</text>"##,
            ML - 6.0,
            y_of(k) + ROW_H / 2.0 + 4.0
        );
    }
    strips(&mut s, f);
    x_axis(&mut s, n, axis_y);
    legend(&mut s, f, legend_y);
    (s, h)
}

/// The five strips.
fn strips(s: &mut String, f: &[FrameRow]) {
    let xs = x_scale(f.len());
    let band = (xs.r1 - xs.r0) / f.len().max(1) as f64;
    // Block size: one cell per frame (idle frames show the block on screen,
    // faded).
    let y0 = y_of(0);
    for (i, fr) in f.iter().enumerate() {
        let op = if fr.kind == "idle" { 0.45 } else { 1.0 };
        let _ = write!(
            s,
            r##"<rect class="cell" x="{:.2}" y="{y0:.1}" width="{:.2}" height="{ROW_H}" fill="{}" fill-opacity="{op}"><title>frame {}: {}, level {}, {:.2} ms</title></rect>"##,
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
            r##"<rect x="{:.2}" y="{:.1}" width="{:.2}" height="{ROW_H}" fill="{fill}"><title>frames {}..{}: {label}</title></rect>"##,
            xs.map(a as f64 - 0.5),
            y_of(k),
            (b - a) as f64 * band,
            f[a].frame,
            f[b - 1].frame
        );
    };
    for (a, b, kind) in runs(f.iter().map(|f| f.kind.clone())) {
        strip(s, 1, a, b, kind_colour(&kind), &esc(&kind));
    }
    for (a, b, level) in runs(f.iter().map(|f| f.level)) {
        strip(s, 2, a, b, level_colour(level), &format!("level {level}"));
    }
    for (a, b, moving) in runs(f.iter().map(|f| f.moving)) {
        let (c, l) = if moving {
            (MOVING, "moving")
        } else {
            (STILL, "still")
        };
        strip(s, 3, a, b, c, l);
    }
    let _ = write!(
        s,
        r##"<rect x="{ML}" y="{:.1}" width="{:.1}" height="{ROW_H}" fill="#f4f4f4"/>"##,
        y_of(4),
        xs.r1 - xs.r0
    );
    for (i, fr) in f.iter().enumerate().filter(|(_, f)| !f.hit()) {
        let _ = write!(
            s,
            r##"<rect x="{:.2}" y="{:.1}" width="{:.2}" height="{ROW_H}" fill="{MISS}"><title>frame {}: {:.2} ms over {:.2} ms</title></rect>"##,
            xs.map(i as f64 - 0.5),
            y_of(4),
            band.max(1.5),
            fr.frame,
            fr.actual_ms,
            fr.budget_ms
        );
    }
}

/// The legend: every block size, the kinds, the levels seen, the camera.
fn legend(s: &mut String, f: &[FrameRow], legend_y: f64) {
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
        swatch(s, &mut lx, &block_colour(p), &label);
    }
    lx += 12.0;
    for k in ["render", "refine", "idle"] {
        swatch(s, &mut lx, kind_colour(k), k);
    }
    lx += 12.0;
    let levels: BTreeSet<u8> = f.iter().map(|f| f.level).collect();
    for l in levels {
        swatch(s, &mut lx, level_colour(l), &format!("level {l}"));
    }
    lx += 12.0;
    swatch(s, &mut lx, MOVING, "moving");
    swatch(s, &mut lx, STILL, "still");
}
