//! Scale: load, topology, the first exact frame, the level-of-detail build
//! and peak memory on generated warped grids ([`tetcast_core::synthetic`],
//! what `tetcast gen` writes) of growing size, with the scaling exponent
//! of each (the least-squares slope of log time, or log peak RSS, against
//! log cells: 1 is linear).
//!
//! `cargo bench -p tetcast-benches --bench scale` runs 1 M cells. The big
//! sizes need minutes and gigabytes each, so they are opt-in:
//! `TETCAST_SCALE_BIG=1` adds 8 M and 50 M cells (121^3 and 216^3 points),
//! and `TETCAST_SCALE_CELLS=200k,1M,8M` sets the list outright. Each size's
//! files are written to a temporary folder and removed after.
//! `TETCAST_SCALE_ONCE=1` runs each stage once, timed directly, instead of
//! criterion's ten samples or more (a 50 M level-of-detail build takes
//! minutes), and `TETCAST_SCALE_LOD_MAX=8M` leaves the level-of-detail stage
//! out above that many cells. Every figure printed says how many runs it is
//! the median of.
//!
//! - **load** is `io::load` of the PLOT3D pair (read, parse, `Mesh::new`
//!   with its topology); **topology** the topology build alone;
//!   **first frame** a new renderer and its first exact 512² frame;
//!   **lod** the default pyramid (25, 50, 75, 90 %).
//! - **Peak RSS** is the kernel's high-water mark (`VmHWM`), reset before
//!   each stage through `/proc/self/clear_refs` where the kernel allows it,
//!   so each stage's peak is its own (otherwise the figure is the process
//!   peak so far, printed as such).

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use std::cell::RefCell;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tetcast_benches::scene_for;
use tetcast_core::io::{self, LoadOptions};
use tetcast_core::lod::{self, LodOptions};
use tetcast_core::progress::Silent;
use tetcast_core::render::{RenderOptions, Renderer};
use tetcast_core::synthetic::{parse_count, WarpedGrid};
use tetcast_core::topology::build_adjacency;

/// The stages measured, in order.
const STAGES: [&str; 4] = ["load", "topology", "first_frame", "lod"];
const FRAME: u32 = 512;

fn sizes() -> Vec<u64> {
    if let Ok(list) = std::env::var("TETCAST_SCALE_CELLS") {
        let v: Vec<u64> = list.split(',').filter_map(parse_count).collect();
        if !v.is_empty() {
            return v;
        }
        eprintln!("scale: TETCAST_SCALE_CELLS={list:?} has no counts; using 1M");
    }
    let mut v = vec![1_000_000];
    if std::env::var_os("TETCAST_SCALE_BIG").is_some() {
        v.extend([8_640_000, 50_000_000]);
    }
    v
}

/// Reset the peak-RSS mark; whether the kernel allowed it.
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The peak RSS in bytes (`VmHWM`), if known.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = s
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// What one size measured: per stage, the mean seconds per run and the
/// peak RSS.
#[derive(Default)]
struct Row {
    cells: u64,
    seconds: [Vec<f64>; 4],
    peak: [Option<u64>; 4],
}

fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied()
}

/// The least-squares slope of `ln y` against `ln x`.
fn exponent(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Time `iters` runs of `f` for criterion, keeping the mean per run.
fn timed<T>(iters: u64, seconds: &RefCell<Vec<f64>>, mut f: impl FnMut() -> T) -> Duration {
    let start = Instant::now();
    for _ in 0..iters {
        criterion::black_box(f());
    }
    let d = start.elapsed();
    seconds
        .borrow_mut()
        .push(d.as_secs_f64() / iters.max(1) as f64);
    d
}

/// Whether each stage runs once (`TETCAST_SCALE_ONCE`).
fn once() -> bool {
    std::env::var_os("TETCAST_SCALE_ONCE").is_some()
}

/// The largest mesh the level-of-detail stage runs on
/// (`TETCAST_SCALE_LOD_MAX`, default: every size).
fn lod_max() -> u64 {
    std::env::var("TETCAST_SCALE_LOD_MAX")
        .ok()
        .and_then(|s| parse_count(&s))
        .unwrap_or(u64::MAX)
}

/// One stage: through criterion, or run once and timed directly.
fn stage<T>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    name: String,
    seconds: &RefCell<Vec<f64>>,
    mut f: impl FnMut() -> T,
) {
    if once() {
        timed(1, seconds, &mut f);
    } else {
        g.bench_function(name, |b| {
            b.iter_custom(|iters| timed(iters, seconds, &mut f))
        });
    }
}

fn bench(c: &mut Criterion) {
    let mut rows = Vec::new();
    for cells in sizes() {
        let grid = match WarpedGrid::with_cells(cells) {
            Ok(g) => g,
            Err(e) => {
                eprintln!("scale: {cells} cells: {e}");
                continue;
            }
        };
        let n = grid.cells() as u64;
        let dir = std::env::temp_dir().join(format!("tetcast-scale-{}-{n}", std::process::id()));
        let xyz: PathBuf = dir.join("gridxyz.bin");
        let q = dir.join("gridq.bin");
        if let Err(e) = std::fs::create_dir_all(&dir).and_then(|_| grid.write_plot3d(&xyz, &q)) {
            eprintln!("scale: writing {}: {e}", dir.display());
            continue;
        }
        let mut row = Row {
            cells: n,
            ..Row::default()
        };
        let stage_times: [RefCell<Vec<f64>>; 4] = Default::default();
        let mut g = c.benchmark_group("scale");
        g.sample_size(10);
        g.throughput(Throughput::Elements(n));
        let opts = LoadOptions { q: Some(q.clone()) };

        reset_peak();
        stage(&mut g, format!("load/{n}"), &stage_times[0], || {
            io::load(&xyz, &opts)
        });
        row.peak[0] = peak_rss();
        let mesh = match io::load(&xyz, &opts) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("scale: {e}");
                continue;
            }
        };

        reset_peak();
        let nv = mesh.vertex_count();
        stage(&mut g, format!("topology/{n}"), &stage_times[1], || {
            build_adjacency(nv, mesh.tets()).map(|a| a.boundary.len())
        });
        row.peak[1] = peak_rss();

        reset_peak();
        let scene = scene_for(&mesh);
        let ropts = RenderOptions {
            max_width: FRAME,
            max_height: FRAME,
            ..Default::default()
        };
        stage(&mut g, format!("first_frame/{n}"), &stage_times[2], || {
            Renderer::new(&mesh, ropts)
                .and_then(|mut r| r.render(&scene, FRAME, FRAME).map(|s| s.walk_failures))
        });
        row.peak[2] = peak_rss();

        reset_peak();
        let lopts = LodOptions::default();
        if n <= lod_max() {
            stage(&mut g, format!("lod/{n}"), &stage_times[3], || {
                lod::build_pyramid(&mesh, &lopts, &Silent).map(|p| p.len())
            });
            row.peak[3] = peak_rss();
        }
        g.finish();
        for (s, t) in row.seconds.iter_mut().zip(stage_times) {
            *s = t.into_inner();
        }
        rows.push(row);
        drop(mesh);
        std::fs::remove_dir_all(&dir).ok();
    }
    report(&rows, reset_peak());
}

fn report(rows: &[Row], per_stage_peak: bool) {
    println!("\nscale: median seconds per run [of how many runs] and peak RSS per stage");
    println!(
        "{:>11} {:>24} {:>24} {:>24} {:>24}",
        "cells", STAGES[0], STAGES[1], STAGES[2], STAGES[3]
    );
    for r in rows {
        let cols: Vec<String> = (0..4)
            .map(|s| {
                let k = r.seconds[s].len();
                let t = median(&r.seconds[s]).map_or("-".into(), |t| format!("{t:.3} s [{k}]"));
                let m = r.peak[s].map_or("-".into(), |b| {
                    format!(
                        "{:.0} MB ({:.0} B/cell)",
                        b as f64 / 1e6,
                        b as f64 / r.cells as f64
                    )
                });
                format!("{t} {m}")
            })
            .collect();
        println!(
            "{:>11} {:>24} {:>24} {:>24} {:>24}",
            r.cells, cols[0], cols[1], cols[2], cols[3]
        );
    }
    if !per_stage_peak {
        println!("(the peak could not be reset: each figure is the process peak so far)");
    }
    println!("scaling exponents (time; peak RSS):");
    for (s, name) in STAGES.iter().enumerate() {
        let t: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((r.cells as f64, median(&r.seconds[s])?)))
            .collect();
        let m: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((r.cells as f64, r.peak[s]? as f64)))
            .collect();
        let show = |e: Option<f64>| e.map_or("n/a (one size)".into(), |e| format!("{e:.2}"));
        println!(
            "  {name:>12}: {}; {}",
            show(exponent(&t)),
            show(exponent(&m))
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
