//! The image-space lever (issue 4): the paper's Table 4 on this machine,
//! progressive refinement, anytime frames and adaptive sampling, each with
//! its error against the exact image. Prints Markdown tables.
//!
//! `TETCAST_DATA=../shared/data cargo bench -p tetcast-benches --bench image_space`
//!
//! Times are medians of `FRAMES` frames after a warm-up, in one process, so
//! ratios against the exact frame of the same run are what to quote.

use std::time::{Duration, Instant};
use tetcast_benches::{load_dataset, scene_for};
use tetcast_core::render::adaptive::render_adaptive;
use tetcast_core::render::metrics::compare;
use tetcast_core::render::{FrameStats, Mode, Reconstruct, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;

const FRAMES: usize = 5;
const SIZE: u32 = 512;
const BG: [f32; 3] = [0.0; 3];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median frame time of `mode`, and the last frame's stats.
fn time_mode(r: &mut Renderer, sc: &Scene, mode: impl Fn() -> Mode) -> (f64, FrameStats) {
    let mut last = FrameStats::default();
    let mut times = Vec::new();
    for i in 0..=FRAMES {
        let t = Instant::now();
        last = r.render_mode(sc, SIZE, SIZE, mode()).expect("render");
        if i > 0 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    (median(times), last)
}

fn main() {
    // Criterion passes --bench; nothing else is taken.
    let mut sets: Vec<(&str, Mesh)> = Vec::new();
    if let Ok(m) = tetcast_core::demo::demo_mesh() {
        sets.push(("demo", m));
    }
    for name in ["bluntfin", "combustion", "post"] {
        if let Some(m) = load_dataset(name) {
            sets.push((name, m));
        }
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("# Image-space approximation, {SIZE}x{SIZE}, {threads} threads, median of {FRAMES} frames\n");
    for (name, m) in &sets {
        let sc = scene_for(m);
        let opts = RenderOptions {
            max_width: SIZE,
            max_height: SIZE,
            ..RenderOptions::default()
        };
        let mut r = Renderer::new(m, opts).expect("renderer");
        let (t_exact, st) = time_mode(&mut r, &sc, || Mode::Exact);
        let exact = r.image().to_vec();
        println!(
            "## {name}: exact {:.1} ms, {} segments, {} walk failures\n",
            t_exact * 1e3,
            st.segments,
            st.walk_failures
        );
        println!("| p | rays | nearest ms | x faster | nearest error (R, G, B %) | PSNR dB | bilinear ms | bilinear error (R, G, B %) | PSNR dB | fixed ms (projection + reconstruction) |");
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for p in [1u32, 2, 3, 5, 7, 9] {
            let (tn, sn) = time_mode(&mut r, &sc, || Mode::Block {
                p,
                reconstruct: Reconstruct::Nearest,
            });
            let en = compare(&exact, r.image(), BG);
            let (tb, _) = time_mode(&mut r, &sc, || Mode::Block {
                p,
                reconstruct: Reconstruct::Bilinear,
            });
            let eb = compare(&exact, r.image(), BG);
            println!(
                "| {p} | {} | {:.1} | {:.1} | {:.2}, {:.2}, {:.2} | {:.1} | {:.1} | {:.2}, {:.2}, {:.2} | {:.1} | {:.1} |",
                sn.rays_traced,
                tn * 1e3,
                t_exact / tn,
                en.mae[0] * 100.0, en.mae[1] * 100.0, en.mae[2] * 100.0, en.psnr,
                tb * 1e3,
                eb.mae[0] * 100.0, eb.mae[1] * 100.0, eb.mae[2] * 100.0, eb.psnr,
                (sn.t_project + sn.t_reconstruct) * 1e3
            );
        }
        // Adaptive against uniform bilinear at (about) equal rays.
        println!("\n| adaptive p | rays | ms | error (R, G, B %) | PSNR dB | of which reconstruction ms |");
        println!("|---|---|---|---|---|---|");
        for p in [3u32, 5, 9] {
            let mut times = Vec::new();
            let mut last = None;
            for i in 0..=FRAMES {
                let t = Instant::now();
                let a = render_adaptive(&mut r, &sc, SIZE, SIZE, p, BG).expect("adaptive");
                if i > 0 {
                    times.push(t.elapsed().as_secs_f64());
                }
                last = Some(a);
            }
            let a = last.expect("frames");
            let e = compare(&exact, r.image(), BG);
            println!(
                "| {p} | {} | {:.1} | {:.2}, {:.2}, {:.2} | {:.1} | {:.1} |",
                a.frame.rays_traced,
                median(times) * 1e3,
                e.mae[0] * 100.0,
                e.mae[1] * 100.0,
                e.mae[2] * 100.0,
                e.psnr,
                a.t_reconstruct * 1e3
            );
        }
        // Progressive refinement of a still view.
        println!("\n| refinement step | grid | rays so far | time so far ms | error (R, G, B %) | PSNR dB |");
        println!("|---|---|---|---|---|---|");
        let mut total_t = 0.0;
        let mut rays = 0;
        for n in 0..4 {
            let t = Instant::now();
            let st = r
                .render_mode(
                    &sc,
                    SIZE,
                    SIZE,
                    Mode::Refine {
                        restart: n == 0,
                        reconstruct: Reconstruct::Bilinear,
                    },
                )
                .expect("refine");
            total_t += t.elapsed().as_secs_f64();
            rays += st.rays_traced;
            let e = compare(&exact, r.image(), BG);
            println!(
                "| {} | {} | {rays} | {:.1} | {:.2}, {:.2}, {:.2} | {:.1} |",
                n + 1,
                st.step,
                total_t * 1e3,
                e.mae[0] * 100.0,
                e.mae[1] * 100.0,
                e.mae[2] * 100.0,
                e.psnr
            );
        }
        // Anytime frames.
        println!("\n| deadline ms | frame ms | overrun p50 / max ms | rays | grid | error (R, G, B %) | PSNR dB |");
        println!("|---|---|---|---|---|---|---|");
        let mut d = 5.0f64;
        loop {
            let mut overruns = Vec::new();
            let mut times = Vec::new();
            let mut st = FrameStats::default();
            for i in 0..=FRAMES {
                let t = Instant::now();
                let deadline = t + Duration::from_secs_f64(d / 1e3);
                st = r
                    .render_mode(
                        &sc,
                        SIZE,
                        SIZE,
                        Mode::Anytime {
                            deadline,
                            restart: true,
                            reconstruct: Reconstruct::Bilinear,
                        },
                    )
                    .expect("anytime");
                if i > 0 {
                    times.push(t.elapsed().as_secs_f64());
                    overruns.push(st.overrun);
                }
            }
            let e = compare(&exact, r.image(), BG);
            let omax = overruns.iter().copied().fold(0.0, f64::max);
            println!(
                "| {d:.0} | {:.1} | {:.2} / {:.2} | {} | {} | {:.2}, {:.2}, {:.2} | {:.1} |",
                median(times) * 1e3,
                median(overruns) * 1e3,
                omax * 1e3,
                st.rays_traced,
                st.step,
                e.mae[0] * 100.0,
                e.mae[1] * 100.0,
                e.mae[2] * 100.0,
                e.psnr
            );
            if d >= t_exact * 1e3 * 1.5 {
                break;
            }
            d *= 2.0;
        }
        println!();
    }
}
