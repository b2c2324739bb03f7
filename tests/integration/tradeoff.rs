//! `tetcast tradeoff` run as a user runs it (the built binary), its files
//! checked against truths recomputed here: p = 1 has no error, the Pareto
//! column is exactly the brute-force non-dominated set of the CSV's own
//! numbers, the error table is what the scheduler accepts for replay's
//! configuration set and carries the CSV's bilinear errors, the montage
//! decodes at its stated size and its first tile is the exact image of the
//! auto camera rendered here, and the chart draws every configuration once
//! where its time and error put it, and rings and labels exactly the
//! frontier.

use std::path::{Path, PathBuf};
use std::process::Command;
use tetcast_core::demo::demo_mesh;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::display8;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_scheduler::{ConfigSet, ErrorModel, ErrorTable, LevelInfo};

use crate::tetcast;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tetcast-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// One CSV row, by column name.
struct Row(std::collections::HashMap<String, String>);

impl Row {
    fn s(&self, k: &str) -> &str {
        self.0.get(k).unwrap_or_else(|| panic!("no column {k}"))
    }
    fn f(&self, k: &str) -> f64 {
        self.s(k)
            .parse()
            .unwrap_or_else(|_| panic!("{k}: {:?}", self.s(k)))
    }
    fn u(&self, k: &str) -> u32 {
        self.s(k).parse().unwrap()
    }
}

fn read_csv(p: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            assert_eq!(v.len(), head.len(), "{l}");
            Row(head
                .iter()
                .cloned()
                .zip(v.iter().map(|s| s.to_string()))
                .collect())
        })
        .collect()
}

#[test]
fn tradeoff_demo_outputs_agree_with_recomputed_truths() {
    let out = tmp("tradeoff");
    let (w, h) = (64u32, 64u32);
    let res = Command::new(tetcast())
        .args(["tradeoff", "demo", "--size", "64x64", "--views", "1"])
        .args(["--levels", "0", "--repeats", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&res.stdout);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(res.status.success(), "{stdout}\n{stderr}");
    for f in [
        "tradeoff.md",
        "tradeoff.csv",
        "errors.txt",
        "pareto.svg",
        "montage.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
        assert!(
            stdout.contains(&out.join(f).display().to_string()),
            "{f} not listed:\n{stdout}"
        );
    }

    // The table: level 0 only, p = 1 once, every larger block twice.
    let rows = read_csv(&out.join("tradeoff.csv"));
    assert_eq!(rows.len(), 1 + 8 * 2);
    let cells = demo_mesh().unwrap().tets().len() as u64;
    let mut exact_ms = None;
    for r in &rows {
        assert_eq!(r.u("level"), 0);
        assert_eq!(r.s("cells").parse::<u64>().unwrap(), cells);
        let mean = (r.f("mae_r_pct") + r.f("mae_g_pct") + r.f("mae_b_pct")) / 3.0;
        assert!((mean - r.f("mae_mean_pct")).abs() < 1e-12);
        assert!(r.f("time_ms_min") <= r.f("time_ms_median"));
        assert!(r.f("time_ms_median") <= r.f("time_ms_max"));
        if r.u("block") == 1 {
            assert_eq!(r.s("reconstruction"), "none");
            for k in ["mae_r_pct", "mae_g_pct", "mae_b_pct", "rmse"] {
                assert_eq!(r.f(k), 0.0, "p = 1: {k}");
            }
            assert_eq!(r.f("psnr_db"), f64::INFINITY);
            assert_eq!(r.f("speedup"), 1.0);
            exact_ms = Some(r.f("time_ms_median"));
        } else {
            assert!(["nearest", "bilinear"].contains(&r.s("reconstruction")));
            // A 64 x 64 view of the demo has detail no coarser grid keeps.
            assert!(r.f("mae_mean_pct") > 0.0, "p = {}", r.u("block"));
            let psnr = -20.0 * r.f("rmse").log10();
            assert!((psnr - r.f("psnr_db")).abs() < 1e-9);
        }
    }
    let exact_ms = exact_ms.expect("a p = 1 row");
    for r in &rows {
        let s = exact_ms / r.f("time_ms_median");
        assert!((s - r.f("speedup")).abs() <= 1e-9 * s);
    }

    // The Pareto column is the brute-force non-dominated set.
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.f("time_ms_median"), r.f("mae_mean_pct")))
        .collect();
    for (i, r) in rows.iter().enumerate() {
        let (t, e) = pts[i];
        let dominated = pts
            .iter()
            .enumerate()
            .any(|(j, &(t2, e2))| j != i && t2 <= t && e2 <= e && (t2 < t || e2 < e));
        assert_eq!(r.s("pareto") == "true", !dominated, "row {i}");
    }
    // The exact image is never beaten on error, so it is on the frontier.
    assert_eq!(rows[0].s("pareto"), "true");

    check_chart(&out, &rows);

    // The error table: replay's set (level 0, blocks 1..=9) accepts it, and
    // it holds the bilinear (and p = 1) errors of the CSV.
    let text = std::fs::read_to_string(out.join("errors.txt")).unwrap();
    assert!(text.starts_with('#'));
    let table = ErrorTable::parse(&text).unwrap();
    let blocks: Vec<u8> = (1..=9).collect();
    let set = ConfigSet::grid(w, h, &[LevelInfo::new(cells)], &blocks).unwrap();
    let model = ErrorModel::from_table(&set, &table).unwrap();
    for r in rows.iter().filter(|r| r.s("reconstruction") != "nearest") {
        let i = set.index_of(0, r.u("block") as u8).unwrap();
        let e = model.error(i).unwrap();
        assert!(
            (e - r.f("mae_mean_pct")).abs() < 1e-6,
            "p = {}",
            r.u("block")
        );
    }

    check_montage(&out, (w, h));
    std::fs::remove_dir_all(&out).ok();
}

/// The chart: one point per configuration, ringed exactly on the frontier,
/// placed by its time (left to right) and error (bottom to top), and the
/// frontier's names as its labels.
fn check_chart(out: &Path, rows: &[Row]) {
    let svg = std::fs::read_to_string(out.join("pareto.svg")).unwrap();
    assert!(
        svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1100\" height=\"700\"")
    );
    assert!(!out.join("pareto.png").exists(), "the chart is SVG only");
    let label_of = |r: &Row| match r.s("reconstruction") {
        "none" => "L0 p1".to_string(),
        "nearest" => format!("L0 p{} n", r.u("block")),
        _ => format!("L0 p{} b", r.u("block")),
    };
    // (config, x, y, ringed) of every <g class="point">.
    let points: Vec<(String, f64, f64, bool)> = svg
        .split("<g class=\"point\" data-config=\"")
        .skip(1)
        .map(|g| {
            let (name, rest) = g.split_once('"').unwrap();
            let xy = rest.split_once("translate(").unwrap().1;
            let (x, y) = xy.split_once(')').unwrap().0.split_once(' ').unwrap();
            let body = g.split_once("</g>").unwrap().0;
            let ring = body.contains("class=\"ring\"");
            (
                name.to_string(),
                x.parse().unwrap(),
                y.parse().unwrap(),
                ring,
            )
        })
        .collect();
    assert_eq!(points.len(), rows.len(), "one point per configuration");
    let drawn: Vec<&(String, f64, f64, bool)> = rows
        .iter()
        .map(|r| {
            let label = label_of(r);
            let mut of = points.iter().filter(|p| p.0 == label);
            let p = of.next().unwrap_or_else(|| panic!("{label} not drawn"));
            assert!(of.next().is_none(), "{label} drawn twice");
            assert_eq!(p.3, r.s("pareto") == "true", "{label}: ring");
            p
        })
        .collect();
    for (i, a) in rows.iter().enumerate() {
        for (j, b) in rows.iter().enumerate() {
            if a.f("time_ms_median") < b.f("time_ms_median") {
                assert!(
                    drawn[i].1 <= drawn[j].1,
                    "{} right of {}",
                    drawn[i].0,
                    drawn[j].0
                );
            }
            if a.f("mae_mean_pct") < b.f("mae_mean_pct") {
                assert!(
                    drawn[i].2 >= drawn[j].2,
                    "{} above {}",
                    drawn[i].0,
                    drawn[j].0
                );
            }
        }
    }
    // The exact image (no error) is lowest, the largest error highest.
    let ys: Vec<f64> = drawn.iter().map(|p| p.2).collect();
    assert!(ys.iter().all(|&y| y <= drawn[0].2) && ys.iter().any(|&y| y < drawn[0].2));
    let labels: Vec<&str> = svg
        .split("<text class=\"label\"")
        .skip(1)
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0))
        .collect();
    let mut want: Vec<String> = rows
        .iter()
        .filter(|r| r.s("pareto") == "true")
        .map(label_of)
        .collect();
    let mut got: Vec<String> = labels.iter().map(|l| l.to_string()).collect();
    want.sort();
    got.sort();
    assert_eq!(got, want, "the labels are the frontier's");
    // The staircase visits every frontier point.
    let stairs = svg
        .split_once("<polyline class=\"frontier\" points=\"")
        .unwrap()
        .1
        .split_once('"')
        .unwrap()
        .0;
    for p in drawn.iter().filter(|p| p.3) {
        assert!(
            stairs
                .split(' ')
                .any(|v| v == format!("{:.1},{:.1}", p.1, p.2)),
            "{} not on the staircase",
            p.0
        );
    }
}

/// The montage: its first tile is the exact frame of the auto camera.
fn check_montage(out: &Path, (w, h): (u32, u32)) {
    let montage = image::open(out.join("montage.png")).unwrap().to_rgb8();
    // Exact, p = 3 nearest, p = 9 nearest, p = 9 bilinear (no coarse level).
    assert_eq!(montage.width(), 4 * w);
    assert!(montage.height() > h);
    // Its first tile is the exact image of the auto camera, rendered here.
    let mesh = demo_mesh().unwrap();
    let f = mesh.active_field().unwrap();
    let scene = Scene {
        camera: Camera::framing(&mesh),
        tf: TransferFunction::auto_from_values(&f.values, mesh.diagonal() as f64),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    let mut r = Renderer::new(
        &mesh,
        RenderOptions {
            threads: 2,
            max_width: w,
            max_height: h,
            ..Default::default()
        },
    )
    .unwrap();
    r.render(&scene, w, h).unwrap();
    let strip = montage.height() - h;
    let mut differ = 0;
    // Column 0 of later tiles is the separator; tile 0 has none.
    for y in 0..h {
        for x in 0..w {
            let want = display8(r.pixel(x, y), [0.0; 3]);
            differ += usize::from(montage.get_pixel(x, strip + y).0 != want);
        }
    }
    assert_eq!(differ, 0, "montage tile 0 differs from the exact frame");
}

#[test]
fn tradeoff_refuses_bad_arguments() {
    let out = tmp("tradeoff-bad");
    for (args, needle) in [
        (&["--blocks", "0"][..], "--blocks"),
        (&["--blocks", "2..12"][..], "--blocks"),
        (&["--views", "0"][..], "--views"),
        (&["--levels", "9"][..], "--levels"),
        (&["--size", "64"][..], "--size"),
        (&["--repeats", "0"][..], "--repeats"),
    ] {
        let res = Command::new(tetcast())
            .args(["tradeoff", "demo", "--out"])
            .arg(&out)
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert!(!res.status.success(), "{args:?} accepted");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    let res = Command::new(tetcast())
        .args(["tradeoff", "/nonexistent/mesh.vtu", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!res.status.success());
    assert!(String::from_utf8_lossy(&res.stderr).contains("/nonexistent/mesh.vtu"));
    assert!(!out.exists(), "nothing is written on bad arguments");
}
