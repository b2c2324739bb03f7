//! `tetcast report`: turn a replay's JSON report into one page people would
//! rather look at than read.
//!
//! The page is a single self-contained HTML file: the charts are inline SVG
//! from `crate::chart`, the thumbnails are PNG data URIs, the styling is one
//! inline `<style>` block, and nothing is fetched when it is viewed (no
//! script, no font, no link). The same charts are also written as a
//! standalone `.svg` beside the page, so a README can show the picture.
//!
//! Why it looks as it does:
//!
//! * The JSON is read into the replay's own `Report` (`crate::schema`),
//!   whose reading is lenient: a report written by an older or newer
//!   `tetcast replay` still renders.
//! * The charts (`crate::chart`) draw the same `Report`.

use crate::chart::{self, esc};
use crate::cli::ReportArgs;
use crate::output::Batch;
use crate::schema::{FrameRow, Report};
use anyhow::{bail, Context};
use base64::Engine as _;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
        esc(r.mesh_file_name()),
        esc(&r.path)
    );
    let _ = write!(
        h,
        "<h1>tetcast replay: {} on {}</h1><p class=\"meta\">{}: controller {}, {} Hz, {}x{}, {} cells. {}</p>",
        esc(r.mesh_file_name()),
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
    h.push_str(&chart::frame_time_svg(r));
    h.push_str(&chart::timeline_svg(r));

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
    // The page and its charts are staged before either replaces an older one.
    let mut files = Batch::default();
    files.add(out, html.as_bytes())?;
    files.add(&svg_path, chart::standalone_svg(rep).as_bytes())?;
    files.commit()?;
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
    let text = tetcast_core::io::read_text(&a.report).context("reading the report")?;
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
}
