//! The host's charts, written as SVG by hand: the replay report's
//! frame-time chart and configuration timeline, and the Pareto chart of
//! `tetcast tradeoff`.
//!
//! Why SVG written here rather than a plotting crate:
//!
//! * The report inlines its charts in an HTML page that fetches nothing,
//!   and its tests count the chart's elements by class (one miss mark per
//!   missed frame, one cell per frame), so the markup has to be ours.
//! * SVG text is drawn by whatever shows the file, so no font is needed
//!   where it is written; a bitmap chart would need a system font (or one
//!   shipped with the binary) for its text.
//! * The charts need lines, rectangles, circles, paths and text, and two
//!   kinds of axis; that is a few hundred lines.
//!
//! One file per concept: `scale` (linear and log axes, ticks), `svg`
//! (escaping, the document), `colour`, `labels` (placing point labels),
//! `replay` (what the replay charts read, their shared frame axis and
//! documents), `frame_time`, `timeline` and `pareto`. The chart
//! functions take their own input types and import nothing else of the
//! host, so every caller maps its data onto them.

mod colour;
mod frame_time;
mod labels;
mod pareto;
mod replay;
mod scale;
mod svg;
mod timeline;

pub use pareto::{pareto_svg, Marker, Point};
pub use replay::{frame_time_svg, standalone_svg, timeline_svg};
pub use svg::esc;
