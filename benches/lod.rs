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
use tetcast_benches::{load_dataset, scene_for};
use tetcast_core::lod::delaunay::Delaunay;
use tetcast_core::lod::{self, LodOptions};
use tetcast_core::progress::Silent;
use tetcast_core::render::metrics::compare;
use tetcast_core::render::{RenderOptions, Renderer, Scene};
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

/// Render `m` with `scene` at SIZE², returning the warm frame time and the
/// display image.
fn render(m: &Mesh, scene: &Scene) -> Option<(f64, Vec<[f32; 4]>, u64)> {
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
    Some((best, r.image().to_vec(), failures))
}

fn accuracy(name: &str) {
    let Some(m) = load_dataset(name) else {
        return;
    };
    if m.active_field().is_none() {
        return;
    }
    let scene = scene_for(&m);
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
        let p = match lod::build_pyramid(&m, &opts, &Silent) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{name}: {e}");
                continue;
            }
        };
        for l in p.levels() {
            let s = &l.stats;
            let Some((t, img, fails)) = render(&l.mesh, &scene) else {
                eprintln!("{name} {}%: does not render", s.percent);
                continue;
            };
            let e = compare(&ref_img, &img, [0.0; 3]);
            println!(
                "{:<9} {:>4}% {:>8} {:>9} {:>7.2} {:>8.3}% {:>9.1} {:>24} {:>7.2} {:>7.2} {:>4} {:>5}",
                if simplify_boundary { "simpl." } else { "kept" },
                s.percent,
                s.vertices,
                s.tets,
                s.build_seconds,
                100.0 * s.coverage,
                t * 1e3,
                format!("{:.2}, {:.2}, {:.2}", e.mae[0] * 100.0, e.mae[1] * 100.0, e.mae[2] * 100.0),
                e.rmse * 255.0,
                e.psnr,
                (e.max * 255.0).round() as u8,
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
