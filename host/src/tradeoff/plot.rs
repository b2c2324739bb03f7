//! The Pareto chart of `tetcast tradeoff`: error against time, every
//! configuration a point, the non-dominated ones joined and labelled.
//!
//! One drawing function serves both outputs: the SVG backend writes text as
//! plain `<text>` elements, and the bitmap backend is wrapped in
//! [`PixelText`] so its text comes from the built-in pixel font (no system
//! font, see [`super::font`]). The PNG is encoded by the `image` crate the
//! host already uses, so plotters needs none of its encoder features.

use super::font::PixelText;
use anyhow::Context;
use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use tetcast_core::io::write_atomic;

/// Which configurations no other configuration beats: `flags[i]` is true
/// when no `j` has `time[j] <= time[i]` and `error[j] <= error[i]` with one
/// of the two strictly smaller. Equal points are both on the frontier.
pub fn frontier(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            !points
                .iter()
                .any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

/// How a configuration reconstructs its image, for the marker shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// p = 1: no reconstruction (square).
    Exact,
    /// Nearest sample (circle).
    Nearest,
    /// Bilinear (triangle).
    Bilinear,
}

/// One configuration on the chart.
#[derive(Clone, Debug)]
pub struct ChartPoint {
    /// Median frame time, ms.
    pub time_ms: f64,
    /// Mean absolute error, percent (mean of R, G, B).
    pub error_pct: f64,
    /// Level of detail (colour).
    pub level: usize,
    /// Reconstruction (shape).
    pub marker: Marker,
    /// Short name, written beside frontier points.
    pub label: String,
    /// Non-dominated.
    pub frontier: bool,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn colour(level: usize) -> RGBColor {
    PALETTE[level % PALETTE.len()]
}

/// Chart size in pixels.
pub const CHART_SIZE: (u32, u32) = (1100, 700);

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// An upward triangle of circumradius `r` pixels about (0, 0).
fn triangle(r: i32) -> Vec<(i32, i32)> {
    let (x, y) = ((f64::from(r) * 0.866).round() as i32, r / 2);
    vec![(0, -r), (x, y), (-x, y)]
}

/// Give a series the legend mark of `marker`.
fn set_legend<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    marker: Marker,
    style: ShapeStyle,
) {
    match marker {
        Marker::Exact => {
            anno.legend(move |at| EmptyElement::at(at) + Rectangle::new([(-4, -4), (4, 4)], style))
        }
        Marker::Nearest => {
            anno.legend(move |at| EmptyElement::at(at) + Circle::new((0, 0), 4, style))
        }
        Marker::Bilinear => anno.legend(move |at| {
            let mut t = triangle(5);
            t.push(t[0]);
            EmptyElement::at(at) + PathElement::new(t, style)
        }),
    };
}

type Chart<'a, 'b, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<
        plotters::coord::combinators::LogCoord<f64>,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// Draw `points` with the shape of `marker` (a series of one element type).
fn draw_markers<'a, 'b, 'c, DB: DrawingBackend + 'a>(
    chart: &'c mut Chart<'a, 'b, DB>,
    points: impl Iterator<Item = &'b ChartPoint>,
    marker: Marker,
    size: i32,
    style: ShapeStyle,
) -> Result<&'c mut SeriesAnno<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let at: Vec<(f64, f64)> = points.map(|p| (p.time_ms, p.error_pct)).collect();
    match marker {
        Marker::Exact => {
            chart.draw_series(at.into_iter().map(|c| {
                EmptyElement::at(c) + Rectangle::new([(-size, -size), (size, size)], style)
            }))
        }
        Marker::Nearest => chart.draw_series(
            at.into_iter()
                .map(|c| EmptyElement::at(c) + Circle::new((0, 0), size, style)),
        ),
        Marker::Bilinear if style.filled => chart.draw_series(
            at.into_iter()
                .map(|c| EmptyElement::at(c) + Polygon::new(triangle(size + 1), style)),
        ),
        Marker::Bilinear => chart.draw_series(at.into_iter().map(|c| {
            let mut t = triangle(size + 1);
            t.push(t[0]);
            EmptyElement::at(c) + PathElement::new(t, style)
        })),
    }
}

/// Label width per character and height, pixels (both fonts, generously).
const LABEL_CHAR_W: i32 = 7;
const LABEL_H: i32 = 12;

type Rect = (i32, i32, i32, i32);

/// A placed label: the top left of its text, and a leader line (from the
/// point to the label) when it sits away from its point.
pub type Placed = ((i32, i32), Option<((i32, i32), (i32, i32))>);

fn overlap(a: Rect, b: Rect) -> i64 {
    let w = (a.2.min(b.2) - a.0.max(b.0)).max(0);
    let h = (a.3.min(b.3) - a.1.max(b.1)).max(0);
    i64::from(w) * i64::from(h)
}

/// Where to write the labels of points at pixels `at` with box `sizes`,
/// inside `area` (x0, y0, x1, y1): for each, the top left of its text and,
/// when it had to move away from its point, a leader line. Greedy in the
/// given order: the first candidate position, nearest first, that overlaps
/// no point (labelled or among `others`) and no label placed before it;
/// failing that, the one that overlaps least.
pub fn place_labels(
    at: &[(i32, i32)],
    sizes: &[(i32, i32)],
    others: &[(i32, i32)],
    area: Rect,
) -> Vec<Placed> {
    let mut taken: Vec<Rect> = at
        .iter()
        .map(|&(x, y)| (x - 9, y - 9, x + 9, y + 9))
        .collect();
    taken.extend(others.iter().map(|&(x, y)| (x - 5, y - 5, x + 5, y + 5)));
    let mut out = Vec::with_capacity(at.len());
    for (&(x, y), &(w, h)) in at.iter().zip(sizes) {
        let mut best: Option<(i64, i32, Rect)> = None;
        'search: for r in [12, 24, 40, 60, 85] {
            for (dx, dy) in [
                (1, -1),
                (1, 1),
                (-1, -1),
                (-1, 1),
                (1, 0),
                (-1, 0),
                (0, -1),
                (0, 1),
            ] {
                let x0 = match dx {
                    1 => x + r,
                    -1 => x - r - w,
                    _ => x - w / 2,
                };
                let y0 = match dy {
                    1 => y + r,
                    -1 => y - r - h,
                    _ => y - h / 2,
                };
                let b = (x0, y0, x0 + w, y0 + h);
                let outside = b.0 < area.0 || b.1 < area.1 || b.2 > area.2 || b.3 > area.3;
                let cost = taken.iter().map(|&t| overlap(t, b)).sum::<i64>()
                    + if outside { 1 << 40 } else { 0 };
                if best.map_or(true, |(c, _, _)| cost < c) {
                    best = Some((cost, r, b));
                }
                if cost == 0 {
                    break 'search;
                }
            }
        }
        let Some((_, r, b)) = best else {
            continue;
        };
        taken.push(b);
        let leader = (r > 12).then(|| {
            let to = (x.clamp(b.0, b.2), y.clamp(b.1, b.3));
            ((x, y), to)
        });
        out.push(((b.0, b.1), leader));
    }
    out
}

/// Draw the chart on `root`.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    points: &[ChartPoint],
    level_names: &[(usize, String)],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let tmin = points
        .iter()
        .map(|p| p.time_ms)
        .fold(f64::INFINITY, f64::min);
    let tmax = points.iter().map(|p| p.time_ms).fold(0.0, f64::max);
    let (tmin, tmax) = if tmin.is_finite() && tmin > 0.0 && tmax >= tmin {
        (tmin / 1.25, tmax * 1.6)
    } else {
        (0.1, 1000.0)
    };
    let emax = points.iter().map(|p| p.error_pct).fold(0.0, f64::max);
    let emax = if emax > 0.0 { emax * 1.12 } else { 1.0 };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(18)
        .x_label_area_size(46)
        .y_label_area_size(66)
        .build_cartesian_2d((tmin..tmax).log_scale(), -emax * 0.03..emax)?;
    chart
        .configure_mesh()
        .x_desc("TIME PER FRAME, MS (MEDIAN OVER VIEWS, LOG SCALE)")
        .y_desc("MEAN ABSOLUTE ERROR, % (MEAN OF R, G, B)")
        .x_label_formatter(&|v| {
            if *v >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .y_label_formatter(&|v| format!("{v:.2}"))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;

    // The frontier first, under the points: a staircase in time order.
    let mut front: Vec<&ChartPoint> = points.iter().filter(|p| p.frontier).collect();
    front.sort_by(|a, b| a.time_ms.total_cmp(&b.time_ms));
    let mut stairs = Vec::new();
    for (k, p) in front.iter().enumerate() {
        if k > 0 {
            stairs.push((p.time_ms, front[k - 1].error_pct));
        }
        stairs.push((p.time_ms, p.error_pct));
    }
    chart
        .draw_series(LineSeries::new(stairs, BLACK.mix(0.55).stroke_width(2)))?
        .label("PARETO FRONTIER")
        .legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], BLACK.stroke_width(2)));

    for (level, name) in level_names {
        let c = colour(*level);
        let of = |m: Marker| {
            points
                .iter()
                .filter(move |p| p.level == *level && p.marker == m)
        };
        draw_markers(&mut chart, of(Marker::Exact), Marker::Exact, 4, c.filled())?;
        draw_markers(
            &mut chart,
            of(Marker::Bilinear),
            Marker::Bilinear,
            4,
            c.filled(),
        )?;
        let anno = draw_markers(
            &mut chart,
            of(Marker::Nearest),
            Marker::Nearest,
            4,
            c.filled(),
        )?
        .label(name.clone());
        set_legend(anno, Marker::Nearest, c.filled());
    }
    for (marker, name) in [
        (Marker::Exact, "SQUARE: P = 1"),
        (Marker::Nearest, "CIRCLE: NEAREST"),
        (Marker::Bilinear, "TRIANGLE: BILINEAR"),
    ] {
        let anno =
            draw_markers(&mut chart, std::iter::empty(), marker, 4, BLACK.filled())?.label(name);
        set_legend(anno, marker, BLACK.stroke_width(1));
    }
    // Frontier points: a ring and their name.
    for m in [Marker::Exact, Marker::Nearest, Marker::Bilinear] {
        let ring = front.iter().copied().filter(|p| p.marker == m);
        draw_markers(&mut chart, ring, m, 8, BLACK.stroke_width(1))?;
    }
    // Names, placed where they overlap nothing placed before.
    let at: Vec<(i32, i32)> = front
        .iter()
        .map(|p| chart.backend_coord(&(p.time_ms, p.error_pct)))
        .collect();
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let area = (xr.start, yr.start, xr.end, yr.end);
    let sizes: Vec<(i32, i32)> = front
        .iter()
        .map(|p| (LABEL_CHAR_W * p.label.chars().count() as i32, LABEL_H))
        .collect();
    let others: Vec<(i32, i32)> = points
        .iter()
        .filter(|p| !p.frontier)
        .map(|p| chart.backend_coord(&(p.time_ms, p.error_pct)))
        .collect();
    let placed = place_labels(&at, &sizes, &others, area);
    for (p, (xy, leader)) in front.iter().zip(placed) {
        root.draw(&Text::new(
            p.label.clone(),
            xy,
            ("sans-serif", 13).into_font().color(&BLACK),
        ))?;
        if let Some((from, to)) = leader {
            root.draw(&PathElement::new(vec![from, to], BLACK.mix(0.4)))?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 13))
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Write the chart as SVG and PNG.
pub fn write_charts(
    svg: &Path,
    png: &Path,
    title: &str,
    points: &[ChartPoint],
    level_names: &[(usize, String)],
) -> anyhow::Result<()> {
    let (w, h) = CHART_SIZE;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        draw(&root, title, points, level_names)
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", svg.display()))?;
    }
    write_atomic(svg, text.as_bytes()).with_context(|| format!("writing {}", svg.display()))?;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = PixelText(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
        draw(&root, title, points, level_names)
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", png.display()))?;
    }
    crate::output::write_png(png, w, h, rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_do_not_overlap_when_there_is_room() {
        // Ten points on a tight diagonal, room all around.
        let at: Vec<(i32, i32)> = (0..10).map(|i| (300 + 6 * i, 300 - 5 * i)).collect();
        let sizes = vec![(60, 12); 10];
        let placed = place_labels(&at, &sizes, &[(500, 500)], (0, 0, 800, 600));
        assert_eq!(placed.len(), 10);
        let boxes: Vec<Rect> = placed
            .iter()
            .map(|&((x, y), _)| (x, y, x + 60, y + 12))
            .collect();
        for (i, a) in boxes.iter().enumerate() {
            for (j, b) in boxes.iter().enumerate().skip(i + 1) {
                assert_eq!(overlap(*a, *b), 0, "labels {i} and {j}");
            }
            for (k, &(x, y)) in at.iter().enumerate() {
                assert_eq!(
                    overlap(*a, (x - 9, y - 9, x + 9, y + 9)),
                    0,
                    "label {i}, point {k}"
                );
            }
        }
    }

    #[test]
    fn frontier_by_brute_force_definition() {
        // (time, error): b beats c; a and d trade; e equals d.
        let pts = [(1.0, 5.0), (2.0, 3.0), (3.0, 3.0), (4.0, 0.0), (4.0, 0.0)];
        assert_eq!(frontier(&pts), [true, true, false, true, true]);
        assert!(frontier(&[]).is_empty());
        // Along a diagonal every point is beaten by the first.
        let diag: Vec<(f64, f64)> = (1..6).map(|i| (i as f64, i as f64)).collect();
        assert_eq!(frontier(&diag), [true, false, false, false, false]);
    }
}
