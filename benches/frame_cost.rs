//! The cost of a frame as the pixels and the rays grow (issue 13): on SPX,
//! the demo and the Blunt Fin, at 512², 1024², 1920x1080 and 3840x2160, an
//! empty frame (the camera looking away), block frames of p = 9, 5 and 3,
//! and the exact frame, each making the 8-bit display image a viewer shows.
//! For each it prints the rays traced and the time per traced ray, and per
//! data set the least-squares fit of `t = a + b rays + c pixels`, with `a`
//! (the fixed cost of a frame) and `c` (the cost of a pixel) meant to be
//! tiny.
//!
//! `TETCAST_DATA=../shared/data cargo bench -p tetcast-benches --bench frame_cost`
//!
//! Criterion times each case with few samples (3840x2160 exact frames are
//! timed once, in the table only); the table's times are medians of a few
//! warm frames in the same process. Every frame runs inside one render
//! session, as a frame loop's do. `-- --test` (criterion's test mode), or
//! `cargo test --bench frame_cost`, runs every case once at small sizes,
//! to check that the bench runs.

use criterion::Criterion;
use std::time::{Duration, Instant};
use tetcast_benches::{load_dataset, scene_for};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::{Mode, Output, Reconstruct, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;

/// The frame kinds, by name and mode.
fn kinds() -> [(&'static str, Mode); 5] {
    let block = |p| Mode::Block {
        p,
        reconstruct: Reconstruct::Bilinear,
    };
    [
        ("empty", block(9)),
        ("p=9", block(9)),
        ("p=5", block(5)),
        ("p=3", block(3)),
        ("exact", Mode::Exact),
    ]
}

/// One row of the table.
struct Row {
    size: (u32, u32),
    kind: &'static str,
    rays: u64,
    pixels: u64,
    seconds: f64,
}

/// The camera of `sc` turned to look straight away from the mesh.
fn away(sc: &Scene) -> Scene {
    let c = sc.camera;
    let target = std::array::from_fn(|a| 2.0 * c.eye[a] - c.target[a]);
    Scene {
        camera: Camera { target, ..c },
        ..sc.clone()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Solve the least-squares fit `t = a + b rays + c pixels`: (a, b, c),
/// in relative terms (each row weighted by `1 / t^2`), so that the small
/// frames, where `a` and `c` show, weigh as much as the exact ones.
fn fit(rows: &[Row]) -> Option<[f64; 3]> {
    let all: Vec<&Row> = rows.iter().collect();
    fit_with(&all, |r| [1.0, r.rays as f64, r.pixels as f64])
}

/// The fit `t = a + c pixels` of the empty frames alone (no ray enters the
/// mesh, so their samples cost a store each): (a, c).
fn fit_empty(rows: &[Row]) -> Option<[f64; 2]> {
    let empty: Vec<&Row> = rows.iter().filter(|r| r.kind == "empty").collect();
    let [a, _, c] = fit_with(&empty, |r| [1.0, 0.0, r.pixels as f64])?;
    Some([a, c])
}

/// Weighted least squares over `x(row)`, by the normal equations and
/// Cramer's rule; a column of zeros is solved as zero.
fn fit_with(rows: &[&Row], x: impl Fn(&Row) -> [f64; 3]) -> Option<[f64; 3]> {
    let mut m = [[0.0f64; 3]; 3];
    let mut v = [0.0f64; 3];
    for r in rows {
        let x = x(r);
        let w = 1.0 / (r.seconds * r.seconds).max(1e-18);
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += w * x[i] * x[j];
            }
            v[i] += w * x[i] * r.seconds;
        }
    }
    for (i, row) in m.iter_mut().enumerate() {
        if row[i] == 0.0 {
            row[i] = 1.0;
        }
    }
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if d.abs() < 1e-300 {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = v[i];
        }
        *o = det(&mk) / d;
    }
    Some(out)
}

fn main() {
    // Criterion's test mode: `-- --test`, or a run without `--bench` (as
    // `cargo test --bench frame_cost` makes).
    let args: Vec<String> = std::env::args().collect();
    let test = args.iter().any(|a| a == "--test") || !args.iter().any(|a| a == "--bench");
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .configure_from_args();
    let sizes: &[(u32, u32)] = if test {
        &[(64, 64), (96, 54)]
    } else {
        &[(512, 512), (1024, 1024), (1920, 1080), (3840, 2160)]
    };
    let frames = if test { 1 } else { 5 };
    let mut sets: Vec<(&str, Mesh)> = Vec::new();
    if let Some(m) = load_dataset("spx") {
        sets.push(("spx", m));
    }
    match tetcast_core::demo::demo_mesh() {
        Ok(m) => sets.push(("demo", m)),
        Err(e) => eprintln!("skipped demo: {e}"),
    }
    if let Some(m) = load_dataset("bluntfin") {
        sets.push(("bluntfin", m));
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut tables = Vec::new();
    for (name, m) in &sets {
        let sc = scene_for(m);
        let empty = away(&sc);
        let mut rows = Vec::new();
        for &(w, h) in sizes {
            let opts = RenderOptions {
                max_width: w,
                max_height: h,
                ..RenderOptions::default()
            };
            let mut r = Renderer::new(m, opts).expect("renderer");
            r.set_output(Output::Display {
                background: [0.0; 3],
            });
            let mut g = c.benchmark_group(format!("frame_cost/{name}/{w}x{h}"));
            for (kind, mode) in kinds() {
                let s = if kind == "empty" { &empty } else { &sc };
                let huge_exact = kind == "exact" && w * h > 1920 * 1080;
                if !huge_exact {
                    g.bench_function(kind, |b| {
                        b.iter_custom(|n| {
                            r.session(|r| {
                                let t = Instant::now();
                                for _ in 0..n {
                                    r.render_mode(s, w, h, mode).expect("render");
                                }
                                t.elapsed()
                            })
                        })
                    });
                }
                // The table's own figure: the median of a few warm frames
                // (one for a 3840x2160 exact frame).
                let n = if huge_exact { 1 } else { frames };
                let (seconds, st) = r.session(|r| {
                    let mut st = r.render_mode(s, w, h, mode).expect("render");
                    let mut times = Vec::new();
                    for _ in 0..n {
                        let t = Instant::now();
                        st = r.render_mode(s, w, h, mode).expect("render");
                        times.push(t.elapsed().as_secs_f64());
                    }
                    (median(times), st)
                });
                rows.push(Row {
                    size: (w, h),
                    kind,
                    rays: st.rays_traced,
                    pixels: st.pixels,
                    seconds,
                });
            }
            g.finish();
        }
        tables.push((*name, rows));
    }
    println!("\n# Frame cost, {threads} threads, display image (8-bit RGBA), median of {frames} warm frames\n");
    for (name, rows) in &tables {
        println!("## {name}\n");
        println!("| size | frame | rays traced | ms | ns per traced ray |");
        println!("|---|---|---|---|---|");
        for r in rows {
            println!(
                "| {}x{} | {} | {} | {:.3} | {:.1} |",
                r.size.0,
                r.size.1,
                r.kind,
                r.rays,
                r.seconds * 1e3,
                r.seconds * 1e9 / r.rays.max(1) as f64
            );
        }
        match fit(rows) {
            Some([a, b, cp]) => println!(
                "\nfit t = a + b rays + c pixels (relative least squares): a = {:.3} ms, b = {:.1} ns per ray, c = {:.3} ns per pixel\n",
                a * 1e3,
                b * 1e9,
                cp * 1e9
            ),
            None => println!("\nfit: singular (too few distinct sizes)\n"),
        }
        if let Some([a, cp]) = fit_empty(rows) {
            println!(
                "empty frames alone, t = a + c pixels: a = {:.3} ms, c = {:.3} ns per pixel\n",
                a * 1e3,
                cp * 1e9
            );
        }
    }
    c.final_summary();
}
