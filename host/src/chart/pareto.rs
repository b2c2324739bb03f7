//! The Pareto chart of `tetcast tradeoff`: error against time (log scale),
//! every configuration a point coloured by level of detail and shaped by
//! reconstruction, the non-dominated ones joined by a staircase, ringed and
//! labelled.
//!
//! Every configuration is one `<g class="point">` translated to its place,
//! with its name in `data-config` and a tooltip; a frontier point also
//! holds a `class="ring"` and has one `class="label"` text, so what the
//! chart shows can be checked against the table.

use super::colour::series_colour;
use super::labels::place_labels;
use super::scale::{nice_step, tick_label, ticks, LogScale, Scale};
use super::svg::{document, esc};
use std::fmt::Write as _;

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
pub struct Point {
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

/// Chart size in pixels.
pub const SIZE: (f64, f64) = (1100.0, 700.0);
/// Plot margins: left (error labels), right, top (title), bottom (time
/// labels).
const ML: f64 = 84.0;
const MR: f64 = 20.0;
const MT: f64 = 48.0;
const MB: f64 = 64.0;
/// Half size of a point's marker and of a frontier point's ring, pixels.
const POINT: f64 = 4.0;
const RING: f64 = 8.0;
/// Label width per character and height, pixels (13 px text, generously).
const LABEL_CHAR_W: i32 = 7;
const LABEL_H: i32 = 13;

/// The plot's two axes.
struct Axes {
    /// Time, log scale, with some room on both sides of the points.
    xs: LogScale,
    /// Time range shown (points outside are drawn at its ends).
    t: (f64, f64),
    /// Error, from a little below zero to a little above the largest.
    ys: Scale,
    /// Largest error shown.
    emax: f64,
}

impl Axes {
    fn new(points: &[Point]) -> Axes {
        let (w, h) = SIZE;
        let tmin = points
            .iter()
            .map(|p| p.time_ms)
            .fold(f64::INFINITY, f64::min);
        let tmax = points.iter().map(|p| p.time_ms).fold(0.0, f64::max);
        let t = if tmin.is_finite() && tmin > 0.0 && tmax >= tmin {
            (tmin / 1.25, tmax * 1.6)
        } else {
            (0.1, 1000.0)
        };
        let emax = points.iter().map(|p| p.error_pct).fold(0.0, f64::max);
        let emax = if emax > 0.0 { emax * 1.12 } else { 1.0 };
        Axes {
            xs: LogScale::new(t.0, t.1, ML, w - MR),
            t,
            ys: Scale {
                d0: -emax * 0.03,
                d1: emax,
                r0: h - MB,
                r1: MT,
            },
            emax,
        }
    }

    /// The pixel of a point.
    fn at(&self, p: &Point) -> (f64, f64) {
        (
            self.xs.map(p.time_ms.clamp(self.t.0, self.t.1)),
            self.ys.map(p.error_pct),
        )
    }
}

/// The chart as a standalone SVG document. `level_names` gives the levels
/// in legend order with their names.
pub fn pareto_svg(title: &str, points: &[Point], level_names: &[(usize, String)]) -> String {
    let (w, h) = SIZE;
    let a = Axes::new(points);
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<text x="{:.1}" y="30" text-anchor="middle" font-size="18" fill="#222">{}</text>"##,
        w / 2.0,
        esc(title)
    );
    axes(&mut s, &a);
    // The frontier under the points: a staircase in time order.
    let mut front: Vec<&Point> = points.iter().filter(|p| p.frontier).collect();
    front.sort_by(|p, q| p.time_ms.total_cmp(&q.time_ms));
    let mut stairs = Vec::new();
    for (k, p) in front.iter().enumerate() {
        let (x, y) = a.at(p);
        if k > 0 {
            stairs.push(format!("{x:.1},{:.1}", a.at(front[k - 1]).1));
        }
        stairs.push(format!("{x:.1},{y:.1}"));
    }
    let _ = write!(
        s,
        r##"<polyline class="frontier" points="{}" fill="none" stroke="#000" stroke-opacity="0.55" stroke-width="2"/>"##,
        stairs.join(" ")
    );
    // The others first, so no point covers a frontier point's ring.
    for p in points.iter().filter(|p| !p.frontier) {
        point(&mut s, &a, p);
    }
    for p in &front {
        point(&mut s, &a, p);
    }
    labels(&mut s, &a, points, &front);
    legend(&mut s, level_names);
    document(w, h, &s)
}

/// Grid lines, tick labels, the axis lines and their names.
fn axes(s: &mut String, a: &Axes) {
    let (w, h) = SIZE;
    let (x0, x1, y0, y1) = (ML, w - MR, MT, h - MB);
    for v in a.xs.ticks() {
        let x = a.xs.map(v);
        let decimals = (-v.log10().floor()).max(0.0) as usize;
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{y0}" x2="{x:.1}" y2="{y1}" stroke="#ddd"/><line x1="{x:.1}" y1="{y1}" x2="{x:.1}" y2="{:.1}" stroke="#444"/><text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="12" fill="#444">{v:.decimals$}</text>"##,
            y1 + 5.0,
            y1 + 19.0
        );
    }
    let step = nice_step(a.emax, 8);
    for v in ticks(a.emax, 8)
        .into_iter()
        .filter(|&v| v <= a.emax + 1e-9 * a.emax)
    {
        let y = a.ys.map(v);
        let _ = write!(
            s,
            r##"<line x1="{x0}" y1="{y:.1}" x2="{x1}" y2="{y:.1}" stroke="#ddd"/><line x1="{:.1}" y1="{y:.1}" x2="{x0}" y2="{y:.1}" stroke="#444"/><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="12" fill="#444">{}</text>"##,
            x0 - 5.0,
            x0 - 8.0,
            y + 4.0,
            tick_label(v, step)
        );
    }
    let _ = write!(
        s,
        r##"<path d="M{x0},{y0}V{y1}H{x1}" fill="none" stroke="#444"/><text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="13" fill="#222">time per frame, ms (median over views, log scale)</text><text transform="translate(22 {:.1}) rotate(-90)" text-anchor="middle" font-size="13" fill="#222">mean absolute error, % (mean of R, G, B)</text>"##,
        (x0 + x1) / 2.0,
        h - 18.0,
        (y0 + y1) / 2.0
    );
}

/// How a marker is painted.
#[derive(Clone, Copy)]
enum Paint<'a> {
    /// Filled with a colour.
    Fill(&'a str),
    /// A black outline.
    Outline,
}

/// The marker `m` of half size `r` centred on the origin.
fn shape(m: Marker, r: f64, paint: Paint, class: &str) -> String {
    let style = match paint {
        Paint::Fill(c) => format!(r#"fill="{c}""#),
        Paint::Outline => r##"fill="none" stroke="#000""##.to_string(),
    };
    let class = if class.is_empty() {
        String::new()
    } else {
        format!(r#"class="{class}" "#)
    };
    match m {
        Marker::Exact => format!(
            r#"<rect {class}x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" {style}/>"#,
            -r,
            -r,
            2.0 * r,
            2.0 * r
        ),
        Marker::Nearest => format!(r#"<circle {class}r="{r:.1}" {style}/>"#),
        Marker::Bilinear => {
            // An upward triangle of circumradius r + 1, so it looks as big
            // as the square and the circle.
            let r = r + 1.0;
            let (x, y) = (r * 0.866, r / 2.0);
            format!(
                r#"<path {class}d="M0,{:.1}L{x:.1},{y:.1}L{:.1},{y:.1}Z" {style}/>"#,
                -r, -x
            )
        }
    }
}

/// One configuration's mark (ringed on the frontier), with a tooltip.
fn point(s: &mut String, a: &Axes, p: &Point) {
    let (x, y) = a.at(p);
    let _ = write!(
        s,
        r#"<g class="point" data-config="{}" transform="translate({x:.1} {y:.1})"><title>{}: {:.2} ms, {:.3} % error</title>{}"#,
        esc(&p.label),
        esc(&p.label),
        p.time_ms,
        p.error_pct,
        shape(p.marker, POINT, Paint::Fill(series_colour(p.level)), "")
    );
    if p.frontier {
        s.push_str(&shape(p.marker, RING, Paint::Outline, "ring"));
    }
    s.push_str("</g>");
}

/// The frontier points' names, placed where they overlap nothing placed
/// before, with a leader line when they had to move away.
fn labels(s: &mut String, a: &Axes, points: &[Point], front: &[&Point]) {
    let (w, h) = SIZE;
    let px = |p: &Point| {
        let (x, y) = a.at(p);
        (x.round() as i32, y.round() as i32)
    };
    let at: Vec<(i32, i32)> = front.iter().map(|p| px(p)).collect();
    let sizes: Vec<(i32, i32)> = front
        .iter()
        .map(|p| (LABEL_CHAR_W * p.label.chars().count() as i32, LABEL_H))
        .collect();
    let others: Vec<(i32, i32)> = points.iter().filter(|p| !p.frontier).map(px).collect();
    let area = (ML as i32, MT as i32, (w - MR) as i32, (h - MB) as i32);
    for (p, ((x, y), leader)) in front.iter().zip(place_labels(&at, &sizes, &others, area)) {
        if let Some((from, to)) = leader {
            let _ = write!(
                s,
                r##"<line class="leader" x1="{}" y1="{}" x2="{}" y2="{}" stroke="#000" stroke-opacity="0.4"/>"##,
                from.0, from.1, to.0, to.1
            );
        }
        let _ = write!(
            s,
            r##"<text class="label" x="{x}" y="{}" font-size="13" fill="#000">{}</text>"##,
            y + LABEL_H - 3,
            esc(&p.label)
        );
    }
}

/// The legend in the top right corner: the frontier, a colour per level,
/// a shape per reconstruction.
fn legend(s: &mut String, level_names: &[(usize, String)]) {
    let (w, _) = SIZE;
    let mut items: Vec<(String, String)> = vec![(
        r##"<line x1="-9" y1="0" x2="9" y2="0" stroke="#000" stroke-width="2"/>"##.to_string(),
        "Pareto frontier".to_string(),
    )];
    for (level, name) in level_names {
        items.push((
            shape(
                Marker::Nearest,
                POINT,
                Paint::Fill(series_colour(*level)),
                "",
            ),
            name.clone(),
        ));
    }
    for (m, name) in [
        (Marker::Exact, "square: p = 1"),
        (Marker::Nearest, "circle: nearest"),
        (Marker::Bilinear, "triangle: bilinear"),
    ] {
        items.push((shape(m, POINT, Paint::Outline, ""), name.to_string()));
    }
    let longest = items.iter().map(|i| i.1.chars().count()).max().unwrap_or(0);
    let bw = 46.0 + 7.0 * longest as f64;
    let bh = 12.0 + 18.0 * items.len() as f64;
    let (bx, by) = (w - MR - 10.0 - bw, MT + 10.0);
    let _ = write!(
        s,
        r##"<g class="legend"><rect x="{bx:.1}" y="{by:.1}" width="{bw:.1}" height="{bh:.1}" fill="#fff" fill-opacity="0.9" stroke="#000"/>"##
    );
    for (k, (swatch, name)) in items.iter().enumerate() {
        let y = by + 15.0 + 18.0 * k as f64;
        let _ = write!(
            s,
            r##"<g transform="translate({:.1} {y:.1})">{swatch}</g><text x="{:.1}" y="{:.1}" font-size="13" fill="#222">{}</text>"##,
            bx + 20.0,
            bx + 38.0,
            y + 4.5,
            esc(name)
        );
    }
    s.push_str("</g>");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(t: f64, e: f64, level: usize, marker: Marker, label: &str, frontier: bool) -> Point {
        Point {
            time_ms: t,
            error_pct: e,
            level,
            marker,
            label: label.into(),
            frontier,
        }
    }

    #[test]
    fn every_point_drawn_once_where_it_belongs_and_the_frontier_ringed_and_named() {
        let points = [
            pt(50.0, 0.0, 0, Marker::Exact, "L0 p1", true),
            pt(8.0, 0.7, 0, Marker::Bilinear, "L0 p3 b", true),
            pt(9.0, 1.4, 0, Marker::Nearest, "L0 p3 n", false),
            pt(2.0, 3.5, 1, Marker::Bilinear, "L1 p9 b", true),
            pt(3.0, 4.6, 1, Marker::Nearest, "L1 p9 <n>", false),
        ];
        let svg = pareto_svg(
            "demo & co",
            &points,
            &[(0, "level 0".into()), (1, "level 1".into())],
        );
        assert!(svg.starts_with("<svg xmlns=") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("demo &amp; co"));
        assert_eq!(svg.matches(r#"<g class="point""#).count(), points.len());
        assert_eq!(svg.matches(r#"class="ring""#).count(), 3);
        // Each point once, at the pixel of its time and error, in its
        // level's colour, ringed exactly when on the frontier.
        let a = Axes::new(&points);
        for p in &points {
            let (x, y) = a.at(p);
            let head = format!(
                r#"<g class="point" data-config="{}" transform="translate({x:.1} {y:.1})">"#,
                esc(&p.label)
            );
            assert_eq!(svg.matches(&head).count(), 1, "{}", p.label);
            let body = svg
                .split_once(&head)
                .unwrap()
                .1
                .split_once("</g>")
                .unwrap()
                .0;
            assert!(body.contains(series_colour(p.level)), "{}", p.label);
            assert_eq!(body.contains(r#"class="ring""#), p.frontier, "{}", p.label);
        }
        let labels: Vec<&str> = svg
            .split(r#"<text class="label""#)
            .skip(1)
            .map(|t| {
                t.split_once('>')
                    .unwrap()
                    .1
                    .split_once("</text>")
                    .unwrap()
                    .0
            })
            .collect();
        assert_eq!(labels, ["L1 p9 b", "L0 p3 b", "L0 p1"], "fastest first");
        // The staircase joins the three frontier points: 3 + 2 corners.
        let stairs = svg
            .split(r#"<polyline class="frontier" points=""#)
            .nth(1)
            .unwrap();
        let n = stairs.split_once('"').unwrap().0.split(' ').count();
        assert_eq!(n, 5);
    }

    #[test]
    fn no_points_still_make_a_chart() {
        let svg = pareto_svg("empty", &[], &[]);
        assert!(svg.contains("time per frame") && !svg.contains("class=\"point\""));
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }
}
