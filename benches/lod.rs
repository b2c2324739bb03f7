//! Levels of detail: the Delaunay tetrahedralization's speed, and accuracy
//! against frame time per level (the paper's Figures 7 and 8).
//!
//! `cargo bench -p tetcast-benches --bench lod` prints:
//! 1. the time to tetrahedralize 100,000 random points and a 100,000-point
//!    grid (co-spherical and coplanar everywhere), one core;
//! 2. with `TETCAST_DATA`, for Blunt Fin, Combustion and Post, each level
//!    interior-only and interior-and-boundary: vertices, cells, build time,
//!    volume coverage, the 512² exact frame time, and the error of the 8-bit
//!    image (over black) against level 0's: mean absolute error per channel
//!    in % of 255 (the paper's measure), RMSE, PSNR and the largest error.
//!    The paper reports (1.86%, 1.18%, 9.06%) for the Post at 75%
//!    interior-only.

use std::time::Instant;
use tetcast_benches::load_dataset;
use tetcast_core::lod::delaunay::Delaunay;
use tetcast_core::lod::{self, LodOptions};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;

const SIZE: u32 = 512;

fn delaunay_timing() {
    let mut s = 7u64;
    let mut f = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let random: Vec<[f64; 3]> = (0..100_000).map(|_| [f(), f(), f()]).collect();
    let mut grid = Vec::new();
    for i in 0..50 {
        for j in 0..50 {
            for k in 0..40 {
                grid.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    for (name, pts) in [("random", &random), ("grid", &grid)] {
        let mut best = f64::INFINITY;
        let mut cells = 0;
        for _ in 0..3 {
            let t = Instant::now();
            let d = match Delaunay::new(pts) {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("delaunay {name}: {e}");
                    return;
                }
            };
            best = best.min(t.elapsed().as_secs_f64());
            cells = d.tets().count();
        }
        println!(
            "delaunay {name:>6}: {} points -> {cells} cells in {best:.3} s (best of 3, one core)",
            pts.len()
        );
    }
}

/// The 8-bit display value of a premultiplied pixel over black.
fn display(p: [f32; 4]) -> [u8; 3] {
    [0, 1, 2].map(|c| (p[c].clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Image error of `b` against `a` (8-bit over black): mean absolute error
/// per channel in % of 255, RMSE (of 255), PSNR in dB, largest error.
struct ImageError {
    mae: [f64; 3],
    rmse: f64,
    psnr: f64,
    max: u8,
}

fn image_error(a: &[[u8; 3]], b: &[[u8; 3]]) -> ImageError {
    let n = a.len().max(1) as f64;
    let mut sum = [0.0f64; 3];
    let mut sq = 0.0f64;
    let mut max = 0u8;
    for (x, y) in a.iter().zip(b) {
        for c in 0..3 {
            let d = x[c].abs_diff(y[c]);
            sum[c] += d as f64;
            sq += (d as f64) * (d as f64);
            max = max.max(d);
        }
    }
    let mse = sq / (3.0 * n);
    ImageError {
        mae: sum.map(|s| 100.0 * s / n / 255.0),
        rmse: mse.sqrt(),
        psnr: if mse > 0.0 {
            10.0 * (255.0f64 * 255.0 / mse).log10()
        } else {
            f64::INFINITY
        },
        max,
    }
}

/// Render `m` with `scene` at SIZE², returning the warm frame time and the
/// display image.
fn render(m: &Mesh, scene: &Scene) -> Option<(f64, Vec<[u8; 3]>, u64)> {
    let mut r = Renderer::new(
        m,
        RenderOptions {
            max_width: SIZE,
            max_height: SIZE,
            ..RenderOptions::default()
        },
    )
    .ok()?;
    r.render(scene, SIZE, SIZE).ok()?;
    let mut best = f64::INFINITY;
    let mut failures = 0;
    for _ in 0..3 {
        let t = Instant::now();
        let st = r.render(scene, SIZE, SIZE).ok()?;
        best = best.min(t.elapsed().as_secs_f64());
        failures = st.walk_failures;
    }
    let mut img = Vec::with_capacity((SIZE * SIZE) as usize);
    for j in 0..SIZE {
        for i in 0..SIZE {
            img.push(display(r.pixel(i, j)));
        }
    }
    Some((best, img, failures))
}

fn accuracy(name: &str) {
    let Some(m) = load_dataset(name) else {
        return;
    };
    let (lo, hi) = m.bounds();
    let Some(values) = m.active_field().map(|f| f.values.clone()) else {
        return;
    };
    let scene = Scene {
        camera: Camera::auto(lo.as_dvec3().to_array(), hi.as_dvec3().to_array()),
        tf: TransferFunction::auto_from_values(&values, m.diagonal() as f64),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    let Some((t0, ref_img, f0)) = render(&m, &scene) else {
        eprintln!("{name}: level 0 does not render");
        return;
    };
    println!("\n{name}: {SIZE}x{SIZE} exact, errors against level 0 (8-bit over black)");
    println!(
        "{:<9} {:>5} {:>8} {:>9} {:>7} {:>9} {:>9} {:>24} {:>7} {:>7} {:>4} {:>5}",
        "boundary",
        "simpl",
        "verts",
        "cells",
        "build s",
        "coverage",
        "frame ms",
        "MAE r,g,b (% of 255)",
        "RMSE",
        "PSNR",
        "max",
        "fails"
    );
    println!(
        "{:<9} {:>4}% {:>8} {:>9} {:>7} {:>8.3}% {:>9.1} {:>24} {:>7} {:>7} {:>4} {:>5}",
        "original",
        0,
        m.vertex_count(),
        m.tet_count(),
        "-",
        100.0,
        t0 * 1e3,
        "-",
        "-",
        "-",
        "-",
        f0
    );
    for simplify_boundary in [false, true] {
        let opts = LodOptions {
            simplify_boundary,
            ..LodOptions::default()
        };
        let p = match lod::build_pyramid(&m, &opts, &mut |_| {}) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{name}: {e}");
                continue;
            }
        };
        for l in &p.levels {
            let s = &l.stats;
            let Some((t, img, fails)) = render(&l.mesh, &scene) else {
                eprintln!("{name} {}%: does not render", s.percent);
                continue;
            };
            let e = image_error(&ref_img, &img);
            println!(
                "{:<9} {:>4}% {:>8} {:>9} {:>7.2} {:>8.3}% {:>9.1} {:>24} {:>7.2} {:>7.2} {:>4} {:>5}",
                if simplify_boundary { "simpl." } else { "kept" },
                s.percent,
                s.vertices,
                s.tets,
                s.build_seconds,
                100.0 * s.coverage,
                t * 1e3,
                format!("{:.2}, {:.2}, {:.2}", e.mae[0], e.mae[1], e.mae[2]),
                e.rmse,
                e.psnr,
                e.max,
                fails
            );
        }
    }
    if name == "post" {
        println!("paper, Post 75% interior only: MAE (1.86%, 1.18%, 9.06%)");
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a test run (`cargo test --benches`)
    // does not, and gets only the quick part.
    let full = std::env::args().any(|a| a == "--bench");
    delaunay_timing();
    if !full {
        return;
    }
    for name in ["bluntfin", "combustion", "post"] {
        accuracy(name);
    }
}
