//! What the replay charts read, the frame axis they share, and the
//! documents they go into: each chart as an `<svg>` element for the HTML
//! page, and both stacked in one standalone SVG file.
//!
//! Both charts share one horizontal scale (frame `i` occupies the band
//! `[i - 0.5, i + 0.5]`), so the frame-time chart and the configuration
//! timeline line up frame for frame when stacked.
//!
//! The charts read the replay report's one schema ([`Report`], the type
//! `replay` writes and `report` reads), so what a frame's hit and
//! configuration are is decided in one place, `schema`.

use super::frame_time::frame_time_parts;
use super::scale::{nice_step, tick_label, ticks, Scale};
use super::svg::{document, esc, FONT};
use super::timeline::timeline_parts;
use crate::schema::Report;
use std::fmt::Write as _;

/// Chart width in pixels (both charts).
pub(super) const W: f64 = 960.0;
/// Left margin (axis labels).
pub(super) const ML: f64 = 64.0;
/// Right margin.
pub(super) const MR: f64 = 16.0;

/// Runs of equal keys: (first index, past-the-end index, key).
pub(super) fn runs<K: PartialEq + Clone>(
    keys: impl IntoIterator<Item = K>,
) -> Vec<(usize, usize, K)> {
    let mut out: Vec<(usize, usize, K)> = Vec::new();
    for (i, k) in keys.into_iter().enumerate() {
        match out.last_mut() {
            Some(last) if last.2 == k => last.1 = i + 1,
            _ => out.push((i, i + 1, k)),
        }
    }
    out
}

/// The shared horizontal scale: frame i is centred in band i.
pub(super) fn x_scale(n: usize) -> Scale {
    Scale {
        d0: -0.5,
        d1: n as f64 - 0.5,
        r0: ML,
        r1: W - MR,
    }
}

/// Frame-number ticks below a chart at `y`.
pub(super) fn x_axis(s: &mut String, n: usize, y: f64) {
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
        r##"<svg width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="{FONT}" class="chart">{inner}</svg>"##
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

/// Both charts stacked in one standalone SVG document, under a title line.
pub fn standalone_svg(r: &Report) -> String {
    let (a, ha) = frame_time_parts(r);
    let (b, hb) = timeline_parts(r);
    let head = format!(
        "tetcast replay: {} on {}, {}x{}, {} controller",
        r.mesh_file_name(),
        r.path,
        r.size[0],
        r.size[1],
        r.controller
    );
    let total = 30.0 + ha + hb;
    document(
        W,
        total,
        &format!(
            r##"<text x="{ML}" y="20" font-size="15" fill="#222">{}</text><svg y="30" width="{W}" height="{ha}">{a}</svg><svg y="{}" width="{W}" height="{hb}">{b}</svg>"##,
            esc(&head),
            30.0 + ha,
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_bands_tile_the_plot() {
        let x = x_scale(10);
        // Band 0 starts at the left edge, the last ends at the right, and
        // centres are equally spaced.
        assert_eq!(x.map(-0.5), ML);
        assert!((x.map(9.5) - (W - MR)).abs() < 1e-9);
        let w = (W - MR - ML) / 10.0;
        assert!((x.map(3.0) - (ML + 3.5 * w)).abs() < 1e-9);
    }

    #[test]
    fn runs_split_on_change() {
        assert_eq!(
            runs([1, 1, 2, 2, 2, 1]),
            vec![(0, 2, 1), (2, 5, 2), (5, 6, 1)]
        );
        assert!(runs(Vec::<u8>::new()).is_empty());
    }
}
