//! `tetcast replay`: play a camera path at a target frame rate under a frame
//! controller, and account every frame against its budget.
//!
//! Frame `i` shows the path at time `start + i / hz`. Each frame is decided
//! by the controller, rendered, and its real duration measured with the
//! monotonic clock; the controller is told that duration. The timeline the
//! controller (and the records) see is that of a display paced at the target
//! rate: frame `i` begins at `i / hz` and ends its measured duration later,
//! so times from a stop to the exact image are what a paced viewer would
//! show. (A real viewer would also slip after an overrun; that is not
//! modelled.)
//!
//! The knobs are the block size p in 1..=9 and (unless `--no-levels`) the
//! level of detail: level 0 is the mesh as loaded, the others come from its
//! pyramid, one renderer each (all built before the loop). The error model
//! is the `--errors` table from `tetcast tradeoff`, else the default
//! ordering. Frames of level 0 run inside its renderer's session; frames of
//! other levels enter their own renderer's pool from outside, which costs
//! rayon an allocation every 63 of them. Scheduler decisions map to frames
//! as follows:
//!
//! * `Render(config)`: a block frame, `Mode::Block { p, Bilinear }`
//!   (p = 1: the exact image);
//! * `Refine(step)`: a run of block anytime frames of the step's target
//!   (`resume`), each cut at the step's deadline, the next continuing
//!   where it stopped without projecting again, until the run completes.
//!   The image on screen stays until then, so a refinement never shows a
//!   coarser image, and since even a run's floor may be cut, its frames
//!   end at the deadline. A step that adds a finer block at the same level
//!   starts from the base's samples when the renderer's run of the base is
//!   finished and its block is twice or four times the step's (2 to 1, 4 to
//!   2 or 1, 6 to 3, 8 to 4 or 2); other blocks do not nest, and the step
//!   traces its whole grid. A step that resumes the last moving frame, cut
//!   at its deadline, continues that frame's run.
//! * `Idle`: nothing rendered; the last image stays on screen.
//!
//! The `tetcast` controller puts a deadline (92 % of the budget, less what
//! cut frames were seen to take past it) on every
//! frame it renders, `Mode::BlockAnytime`, and chooses by the scheduler's
//! expected-error rule; `tetcast-fit` chooses by fit and renders moving
//! frames without deadlines. Refinement steps carry the scheduler's
//! deadline under both.

use crate::args::{check_hz, check_parent, parse_size, tf_arg};
use crate::cli::{ControllerKind, ReplayArgs};
use crate::frame::{render_decision, FrameResult, BLOCKS, DEADLINE_FRACTION};
use crate::load::load;
use crate::output::{write_file, write_png};
use crate::path::{self, CameraPath, GenParams, PathKind};
use crate::schema::{FrameRow, ReplaySummary, Report};
use anyhow::{bail, Context};
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::{compare, display8, ImageError};
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_scheduler::record::ShownTracker;
use tetcast_scheduler::sim::{FixedConfig, FrameController, VtkRule};
use tetcast_scheduler::{
    Clock, ConfigSet, ControllerParams, ErrorModel, ErrorTable, LevelInfo, MonotonicClock,
    Scheduler, Ticks,
};

/// Build the controller `kind` over `set` for `budget`.
pub fn build_controller(
    kind: ControllerKind,
    set: &ConfigSet,
    errors: &ErrorModel,
    budget: Ticks,
) -> anyhow::Result<Box<dyn FrameController + Send>> {
    Ok(match kind {
        ControllerKind::Tetcast | ControllerKind::TetcastFit => {
            let mut p = ControllerParams::new(budget);
            if kind == ControllerKind::Tetcast {
                p.anytime = true;
                p.expected_error = true;
                p.deadline_fraction = DEADLINE_FRACTION;
            }
            Box::new(
                Scheduler::new(set.clone(), errors.clone(), p)
                    .map_err(|e| anyhow::anyhow!("scheduler: {e}"))?,
            )
        }
        ControllerKind::VtkRule => {
            Box::new(VtkRule::new(set, 0, budget).map_err(|e| anyhow::anyhow!("vtk-rule: {e}"))?)
        }
        ControllerKind::Fixed(l, p) => {
            if usize::from(l) >= set.levels().len() {
                bail!(
                    "--controller fixed:{l},{p}: level {l} is not replayed (levels 0..={})",
                    set.levels().len() - 1
                );
            }
            Box::new(
                FixedConfig::new(set, l, p).map_err(|e| anyhow::anyhow!("fixed:{l},{p}: {e}"))?,
            )
        }
    })
}

const NOTE: &str = "block size p in 1..=9 on each level of detail replayed; controller tetcast cuts block frames at its deadline, the others never cut moving frames; refinement steps are cut at the deadline and resumed, the image on screen staying until a step completes";

/// The error model for `set` from the `level block error` table in `file`
/// (from `tetcast tradeoff`): entries for configurations not in `set` are
/// left out, and every configuration of `set` must have one.
pub fn error_model(file: &Path, set: &ConfigSet) -> anyhow::Result<ErrorModel> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let table = ErrorTable::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let mut kept = ErrorTable::new();
    for e in &table.entries {
        if set.index_of(e.level, e.block).is_some() {
            kept.push(e.level, e.block, e.error)
                .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
        }
    }
    ErrorModel::from_table(set, &kept).map_err(|e| {
        anyhow::anyhow!(
            "{}: {e} (the table must cover levels 0..={} and blocks 1..=9 at {}x{})",
            file.display(),
            set.levels().len() - 1,
            set.width(),
            set.height()
        )
    })
}

/// Frames of a path of `span` seconds at `hz`: one per tick, both ends
/// included.
pub fn frame_count(span: f64, hz: f64) -> u64 {
    (span * hz + 1e-9).floor() as u64 + 1
}

/// Run `tetcast replay`.
pub fn run(a: &ReplayArgs) -> anyhow::Result<()> {
    check_hz(a.hz)?;
    let kind = a.controller;
    for p in [&a.report, &a.csv, &a.html].into_iter().flatten() {
        check_parent(p)?;
    }
    let mut mesh_args = a.mesh.clone();
    // --lod N replays that one level.
    let levels = !a.no_levels && a.mesh.lod == 0;
    if levels {
        // --lod-file names the pyramid of the levels, not one level.
        mesh_args.lod_file = None;
    }
    let loaded = load(&mesh_args)?;
    let size_arg = a.size.as_deref().map(parse_size).transpose()?;
    let (path, path_name) = match PathKind::parse(&a.path) {
        Some(pk) => {
            let (w, h) = size_arg.unwrap_or((512, 512));
            let params = GenParams {
                deg_per_s: a.deg_per_s,
                elevation_deg: a.elevation,
                seconds: a.seconds.unwrap_or(pk.default_seconds()),
                size: [w, h],
            };
            let p = path::generate(pk, &Camera::framing(&loaded.mesh), &params)?;
            (p, format!("{} ({:.2} s)", a.path, params.seconds))
        }
        None => (CameraPath::read(Path::new(&a.path))?, a.path.clone()),
    };
    let (w, h) = size_arg.unwrap_or((path.size[0], path.size[1]));
    let tf = tf_arg(a.tf.as_deref(), &loaded)?;
    let background = [0.0f32; 3];
    let mut scene = Scene {
        camera: path.camera_at(path.start()),
        tf,
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    if let Some(dir) = &a.frames_out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // Level 0 is the mesh as loaded; unless --no-levels, the pyramid's levels
    // follow it.
    let pyramid = if levels {
        let p =
            crate::pyramid::load_pyramid(&loaded.mesh, &loaded.name, a.mesh.lod_file.as_deref())?;
        p.levels.into_iter().map(|l| l.mesh).collect()
    } else {
        Vec::new()
    };
    let meshes: Vec<&tetcast_core::Mesh> = std::iter::once(&loaded.mesh).chain(&pyramid).collect();
    let infos: Vec<LevelInfo> = meshes
        .iter()
        .map(|m| LevelInfo::new((m.tets().len() as u64).max(1)))
        .collect();
    let cells: Vec<u64> = infos.iter().map(|l| l.cells).collect();
    let set = ConfigSet::grid(w, h, &infos, &BLOCKS)
        .map_err(|e| anyhow::anyhow!("configurations for {w}x{h}: {e}"))?;
    let errors = match &a.errors {
        Some(f) => error_model(f, &set)?,
        None => ErrorModel::default_for(&set),
    };
    let budget = Ticks::from_secs_f64(1.0 / a.hz);
    let mut ctl = build_controller(kind, &set, &errors, budget)?;
    let opts = RenderOptions {
        lazy: a.lazy,
        threads: a.threads,
        max_width: w,
        max_height: h,
        ..RenderOptions::default()
    };
    let mut renderers = Vec::with_capacity(meshes.len());
    for (l, m) in meshes.iter().enumerate() {
        renderers.push(
            Renderer::new(m, opts)
                .with_context(|| format!("preparing level {l} of {}", loaded.name))?,
        );
    }
    // The exact images of --check-exact come from a renderer of their own,
    // so that the frames' renderers keep their runs' samples.
    let mut exact_r = if a.check_exact {
        Some(Renderer::new(&loaded.mesh, opts).context("preparing the exact renderer")?)
    } else {
        None
    };
    let (first, coarser) = renderers.split_at_mut(1);
    let Some(r) = first.first_mut() else {
        bail!("no mesh to replay");
    };
    let n = frame_count(path.end() - path.start(), a.hz);
    println!(
        "replay          {}, path {path_name}, {n} frames at {} Hz (budget {:.2} ms), {w}x{h}, controller {}",
        loaded.name,
        a.hz,
        budget.as_millis_f64(),
        kind.name()
    );
    if cells.len() > 1 {
        let list: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
        println!(
            "                block size 1..=9 on {} levels of detail ({} cells)",
            cells.len(),
            list.join(", ")
        );
    } else {
        println!("                block size 1..=9 on one level of detail");
    }
    let bar = if std::io::stdout().is_terminal() && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(n);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {msg}")
        {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };

    let mut rows: Vec<FrameRow> = Vec::with_capacity(n as usize);
    let mut tracker = ShownTracker::new(&errors);
    let mut shown = vec![[0f32; 4]; (w * h) as usize];
    let keep_image = a.check_exact || a.frames_out.is_some();
    let clock = MonotonicClock::new();
    let result: anyhow::Result<()> = r.session(|r| {
        let mut prev: Option<Camera> = None;
        let mut last_real: Option<ImageError> = None;
        let mut misses = 0u64;
        for i in 0..n {
            let t = path.start() + i as f64 / a.hz;
            let cam = path.camera_at(t);
            let moving = prev != Some(cam);
            prev = Some(cam);
            scene.camera = cam;
            // The paced timeline: frame i begins at i / hz.
            let vstart = Ticks(budget.0.saturating_mul(i));
            let t0 = clock.now();
            let start = Instant::now();
            let decision = ctl.begin_frame(vstart, moving);
            let frame = render_decision(
                &decision,
                start,
                |level| match level {
                    0 => Ok(&mut *r),
                    l => coarser.get_mut(l - 1).with_context(|| {
                        format!("frame {i}: the controller chose level {l}, which is not loaded")
                    }),
                },
                &scene,
                (w, h),
                || format!("frame {i}, t = {t:.3} s"),
            )?;
            let (level, block) = frame.plan.map_or((0, None), |p| (p.level, Some(p.block)));
            let FrameResult { outcome, show } = frame.result;
            let dt = clock.now() - t0;
            // Everything below is outside the timed frame.
            let vend = vstart + dt;
            ctl.end_frame(vend, &outcome);
            let rec = tracker.record(
                &set, &errors, i, vstart, vend, budget, moving, &decision, &outcome,
            );
            if show && keep_image {
                let rl = if level == 0 { &*r } else { &coarser[level - 1] };
                rl.copy_rows(&mut shown);
            }
            let real = match exact_r.as_mut() {
                None => None,
                // Idle, or a refinement step not yet complete: the same
                // image of the same view as the last frame.
                Some(_) if !show => last_real,
                Some(_) if block == Some(1) && level == 0 => {
                    Some(compare(&shown, &shown, background))
                }
                Some(x) => {
                    x.render(&scene, w, h)
                        .with_context(|| format!("exact frame {i} (t = {t:.3} s)"))?;
                    Some(compare(x.image(), &shown, background))
                }
            };
            last_real = real;
            if let Some(dir) = &a.frames_out {
                let rgb: Vec<u8> = shown
                    .iter()
                    .flat_map(|&p| display8(p, background))
                    .collect();
                write_png(&dir.join(format!("frame_{i:05}.png")), w, h, rgb)?;
            }
            misses += u64::from(rec.missed());
            rows.push(FrameRow::new(&rec, t, moving, real.as_ref()));
            bar.inc(1);
            bar.set_message(format!(
                "miss rate {:.1}%",
                100.0 * misses as f64 / (i + 1) as f64
            ));
        }
        Ok(())
    });
    bar.finish_and_clear();
    result?;

    let summary = ReplaySummary::from_frames(&rows);
    summary.print();
    if let Some(csv) = &a.csv {
        let mut text = String::from(FrameRow::CSV_HEADER);
        text.push('\n');
        for row in &rows {
            text.push_str(&row.csv_line());
            text.push('\n');
        }
        write_file(csv, text.as_bytes())?;
        println!("wrote           {}", csv.display());
    }
    if a.report.is_some() || a.html.is_some() {
        let report = Report {
            mesh: loaded.name.clone(),
            path: path_name,
            controller: kind.name(),
            hz: a.hz,
            size: [w, h],
            cells,
            note: NOTE.to_string(),
            summary,
            frames: rows,
        };
        if let Some(out) = &a.report {
            let json = serde_json::to_string_pretty(&report).context("encoding the report")?;
            write_file(out, json.as_bytes())?;
            println!("wrote           {}", out.display());
        }
        if let Some(out) = &a.html {
            crate::report::write_html(&report, a.frames_out.as_deref(), out)?;
            println!("wrote           {}", out.display());
        }
    }
    if let Some(dir) = &a.frames_out {
        println!("wrote           {n} frames to {}", dir.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(extra: &[&str]) -> ReplayArgs {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct T {
            #[command(flatten)]
            a: ReplayArgs,
        }
        let mut v = vec!["t", "demo"];
        v.extend_from_slice(extra);
        T::try_parse_from(v).unwrap().a
    }

    #[test]
    fn refinement_keeps_the_image_on_screen_until_each_step_completes() {
        let dir = std::env::temp_dir().join(format!("tetcast-refine-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = dir.join("r.json");
        // Stopped from 1 s to 1.3 s at a 2 ms budget: the steps of the
        // refinement span several frames each.
        run(&args(&[
            "--path",
            "stop-and-go",
            "--seconds",
            "1.3",
            "--hz",
            "500",
            "--size",
            "128x96",
            "--threads",
            "2",
            "--report",
            report.to_str().unwrap(),
            "--check-exact",
        ]))
        .unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let frames = v["frames"].as_array().unwrap();
        let mae = |f: &serde_json::Value| f["real_mae"].as_f64().unwrap();
        let mut cut_steps = 0;
        for w in frames.windows(2) {
            if w[1]["kind"] == "refine" && w[1]["cut"] == true {
                // Same view, same image: the same error, to the bit.
                assert_eq!(mae(&w[1]), mae(&w[0]), "frame {}", w[1]["frame"]);
                cut_steps += 1;
            }
        }
        assert!(cut_steps > 0, "no refinement step was cut at a 2 ms budget");
        // The exact image is reached, and then nothing is rendered.
        let exact = frames
            .iter()
            .position(|f| f["time_to_exact_ms"].is_number())
            .expect("the exact image is reached");
        assert_eq!(mae(&frames[exact]), 0.0);
        assert!(frames[exact + 1..]
            .iter()
            .take_while(|f| f["moving"] == false)
            .all(|f| f["kind"] == "idle" && mae(f) == 0.0));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn error_tables_load_for_the_replayed_set_only() {
        let dir = std::env::temp_dir().join(format!("tetcast-errors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let set = ConfigSet::grid(
            64,
            64,
            &[LevelInfo::new(1000), LevelInfo::new(500)],
            &BLOCKS,
        )
        .unwrap();
        // Two levels x nine blocks, plus a level the replay does not have.
        let mut text = String::from("# level block error\n");
        for l in 0..3u8 {
            for p in BLOCKS {
                text.push_str(&format!("{l} {p} {}\n", f64::from(l) * 10.0 + f64::from(p)));
            }
        }
        let f = dir.join("errors.txt");
        std::fs::write(&f, &text).unwrap();
        let m = error_model(&f, &set).unwrap();
        for i in 0..set.len() {
            let c = set.config(i).unwrap();
            let want = f64::from(c.level) * 10.0 + f64::from(c.block);
            assert_eq!(m.error(i), Some(want), "{c:?}");
        }
        // A table that misses a configuration: the error names the file.
        std::fs::write(&f, "0 1 0.0\n").unwrap();
        let e = format!("{:#}", error_model(&f, &set).unwrap_err());
        assert!(e.contains("errors.txt") && e.contains("must cover"), "{e}");
        std::fs::write(&f, "0 1 zero\n").unwrap();
        let e = format!("{:#}", error_model(&f, &set).unwrap_err());
        assert!(e.contains("errors.txt"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn frame_counts() {
        assert_eq!(frame_count(4.0, 30.0), 121);
        assert_eq!(frame_count(0.0, 30.0), 1);
    }

    #[test]
    fn bad_flags_are_refused_before_rendering() {
        assert!(run(&args(&["--hz", "0"]))
            .unwrap_err()
            .to_string()
            .contains("--hz"));
        let e = format!(
            "{:#}",
            run(&args(&["--path", "/nonexistent/p.json"])).unwrap_err()
        );
        assert!(e.contains("/nonexistent/p.json"), "{e}");
        let e = format!(
            "{:#}",
            run(&args(&["--report", "/nonexistent/r.json"])).unwrap_err()
        );
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn replays_each_controller_and_writes_records() {
        let dir = std::env::temp_dir().join(format!("tetcast-replay-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = dir.join("r.json");
        let csv = dir.join("f.csv");
        let frames = dir.join("frames");
        let (rs, cs, fs) = (
            report.to_str().unwrap(),
            csv.to_str().unwrap(),
            frames.to_str().unwrap(),
        );
        for ctl in ["tetcast", "vtk-rule", "fixed:3"] {
            let a = args(&[
                "--path",
                "stop-and-go",
                "--seconds",
                "2.5",
                "--hz",
                "8",
                "--size",
                "48x40",
                "--controller",
                ctl,
                "--report",
                rs,
                "--csv",
                cs,
                "--frames-out",
                fs,
                "--check-exact",
            ]);
            run(&a).unwrap();
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
            assert_eq!(v["summary"]["frames"], 21, "{ctl}");
            assert_eq!(v["frames"].as_array().unwrap().len(), 21);
            let stops = v["summary"]["stops"].as_array().unwrap();
            assert_eq!(stops.len(), 1, "{ctl}: {stops:?}");
            assert!(v["summary"]["real_mae_mean"].is_number());
            let lines = std::fs::read_to_string(&csv).unwrap();
            assert_eq!(lines.lines().count(), 22);
            assert!(lines.starts_with("frame,t,moving,kind"));
            assert!(frames.join("frame_00020.png").is_file());
            if ctl == "fixed:3" {
                // Every frame renders block 3 and so differs from the exact
                // image.
                assert!(v["frames"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .all(|f| f["block"] == 3 && f["real_mae"].as_f64().unwrap() > 0.0));
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
