//! `tetcast replay`: play a camera path at a target frame rate under a frame
//! controller, and account every frame against its budget.
//!
//! Frame `i` shows the path at time `start + i / hz`. Each frame is decided
//! by the controller, rendered, and its real duration measured with the
//! monotonic clock (`clock::WallClock`; tests run the loop on the
//! scheduler's mock clock instead); the controller is told that duration.
//! The timeline the controller (and the records) see is that of a display
//! paced at the target rate: frame `i` begins at `i / hz` and ends its
//! measured duration later,
//! so times from a stop to the exact image are what a paced viewer would
//! show. (A real viewer would also slip after an overrun; that is not
//! modelled.)
//!
//! The knobs are the block size p in 1..=9 and (unless `--no-levels`) the
//! level of detail: level 0 is the mesh as loaded, the others come from its
//! pyramid, one renderer each (all built before the loop, `crate::levels`).
//! The error model is calibrated on first use (`crate::calibrate`), or the
//! `--errors` table from `tetcast tradeoff`, or the default ordering.
//! The renderers of every level (and the exact one) share the
//! process's workers ([`Workers`](tetcast_core::render::Workers)): one
//! pool and one set of per-thread scratch, and the whole loop runs inside
//! one session on them, so a warm frame of any level allocates nothing.
//! Each frame makes the 8-bit display image a viewer would show
//! ([`Output::Display`]), and the raw image too only when `--check-exact`
//! or `--frames-out` reads it. Scheduler decisions map to frames as
//! follows:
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

mod clock;
mod controller;

pub use clock::{FrameClock, WallClock};
#[cfg(feature = "view")]
pub use controller::tetcast_params;
pub use controller::{build_controller, choose_errors, Errors};

use crate::args::{check_hz, check_parent, parse_size, tf_arg};
use crate::cli::ReplayArgs;
use crate::frame::{render_decision, FrameResult};
use crate::levels::LoopMeshes;
use crate::load::{load, Loaded};
use crate::output::{write_file, write_png};
use crate::path::{self, CameraPath, GenParams, PathKind};
use crate::schema::{FrameRow, ReplaySummary, Report};
use anyhow::{bail, Context};
use indicatif::ProgressBar;
use std::io::IsTerminal;
use std::path::Path;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::{compare, display8, ImageError};
use tetcast_core::render::{OpticsKind, Output, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;
use tetcast_scheduler::{FrameController, Ticks};

const NOTE: &str = "block size p in 1..=9 on each level of detail replayed; controller tetcast cuts block frames at its deadline, the others never cut moving frames; refinement steps are cut at the deadline and resumed, the image on screen staying until a step completes";

/// The replay's background (frames are composited over black).
const BACKGROUND: [f32; 3] = [0.0; 3];

/// Everything a replay's loop needs, built before it starts.
struct Replay {
    /// The mesh as the user named it.
    name: String,
    /// The camera path and its name in the report.
    path: CameraPath,
    path_name: String,
    /// Image size.
    size: (u32, u32),
    /// Frames to play.
    frames: u64,
    /// The scene; its camera follows the path.
    scene: Scene,
    /// The budget, and the controller over the configurations and their
    /// error model (it keeps the record of the frames shown).
    budget: Ticks,
    controller: Box<dyn FrameController + Send>,
    /// The error model it chooses by, and how to print its numbers.
    errors: Errors,
    /// Cells of each level replayed (level 0 first).
    cells: Vec<u64>,
    /// One renderer per level, level 0 first.
    renderers: Vec<Renderer>,
    /// With --check-exact: a renderer of its own for the exact images, so
    /// that the frames' renderers keep their runs' samples.
    exact: Option<Renderer>,
    /// How many renderers were warmed before the loop, and what warming
    /// found.
    warmed: (usize, crate::levels::Warmed),
}

/// Run `tetcast replay`.
pub fn run(a: &ReplayArgs) -> anyhow::Result<()> {
    run_with(a, WallClock::default())
}

/// Run `tetcast replay` on `clock`.
pub fn run_with<C: FrameClock + Send>(a: &ReplayArgs, clock: C) -> anyhow::Result<()> {
    check_hz(a.hz)?;
    for p in [&a.report, &a.csv, &a.html].into_iter().flatten() {
        check_parent(p)?;
    }
    let loaded = load(&LoopMeshes::level0_args(&a.mesh, a.no_levels))?;
    let path = replay_path(a, &loaded.mesh, None)?;
    let mut rp = {
        // The meshes are needed only until the renderers are built.
        let lm = LoopMeshes::with_loaded(loaded, &a.mesh, a.no_levels)?;
        prepare(a, &lm, path)?
    };
    print_header(&rp, a);
    let bar = progress_bar(rp.frames);
    let rows = play(&mut rp, a, clock, &bar);
    bar.finish_and_clear();
    let rows = rows?;
    let summary = ReplaySummary::from_frames(&rows);
    summary.print(|e| rp.errors.show(e));
    write_outputs(&rp, a, summary, rows)
}

/// A replay of `loaded` as `a` asks, on `clock`, printing nothing and
/// writing no file but `--frames-out`'s: the report `--report` writes.
/// `path`, with its name in the report, replaces `a.path` when given.
pub fn report<C: FrameClock + Send>(
    a: &ReplayArgs,
    loaded: &Loaded,
    path: Option<(CameraPath, String)>,
    clock: C,
) -> anyhow::Result<Report> {
    check_hz(a.hz)?;
    let path = replay_path(a, &loaded.mesh, path)?;
    let mut rp = {
        let own = Loaded {
            mesh: loaded.mesh.clone(),
            name: loaded.name.clone(),
            load_time: loaded.load_time,
        };
        let lm = LoopMeshes::with_loaded(own, &a.mesh, a.no_levels)?;
        prepare(a, &lm, path)?
    };
    let rows = play(&mut rp, a, clock, &ProgressBar::hidden())?;
    let summary = ReplaySummary::from_frames(&rows);
    Ok(report_of(&rp, a, summary, rows))
}

/// The path a replay plays (`given`, else `a`'s, around `mesh`), with its
/// frame count bounded before any level of detail is built for it.
fn replay_path(
    a: &ReplayArgs,
    mesh: &Mesh,
    given: Option<(CameraPath, String)>,
) -> anyhow::Result<(CameraPath, String)> {
    let path = match given {
        Some(p) => p,
        None => camera_path(a, mesh, replay_size(a)?)?,
    };
    path.0.frames_at(a.hz)?;
    Ok(path)
}

/// The `--size` of `a`, if given.
fn replay_size(a: &ReplayArgs) -> anyhow::Result<Option<(u32, u32)>> {
    a.size.as_deref().map(parse_size).transpose()
}

/// The camera path: a file, or one generated around the mesh.
fn camera_path(
    a: &ReplayArgs,
    mesh: &Mesh,
    size: Option<(u32, u32)>,
) -> anyhow::Result<(CameraPath, String)> {
    Ok(match PathKind::parse(&a.path) {
        Some(pk) => {
            let (w, h) = size.unwrap_or((512, 512));
            let params = GenParams::of(&a.motion, pk, [w, h]);
            let p = path::generate(pk, &Camera::framing(mesh), &params)?;
            (p, format!("{} ({:.2} s)", a.path, params.seconds))
        }
        None => (CameraPath::read(Path::new(&a.path))?, a.path.clone()),
    })
}

/// Load, build the path, the scene, the configurations, the controller
/// and the renderers: everything before the first frame.
fn prepare(
    a: &ReplayArgs,
    lm: &LoopMeshes,
    (path, path_name): (CameraPath, String),
) -> anyhow::Result<Replay> {
    let loaded = &lm.loaded;
    let size_arg = replay_size(a)?;
    let frames = path.frames_at(a.hz)?;
    let (w, h) = size_arg.unwrap_or((path.size[0], path.size[1]));
    let scene = Scene {
        camera: path.camera_at(path.start()),
        tf: tf_arg(a.tf.as_deref(), loaded)?,
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    if let Some(dir) = &a.frames_out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let set = lm.config_set((w, h))?;
    let opts = RenderOptions {
        lazy: a.lazy,
        threads: a.threads,
        max_width: w,
        max_height: h,
        ..RenderOptions::default()
    };
    let mut renderers = lm.renderers(opts)?;
    // The calibration reads the raw image (the renderers' default output).
    let errors = choose_errors(&a.errors, &set, &mut renderers, &scene, lm)?;
    let budget = Ticks::from_secs_f64(1.0 / a.hz);
    // What the frames make: the display image, and the raw one that the
    // comparison and the frame files read.
    let output = if a.check_exact || a.frames_out.is_some() {
        Output::Both {
            background: BACKGROUND,
        }
    } else {
        Output::Display {
            background: BACKGROUND,
        }
    };
    for r in &mut renderers {
        r.set_output(output);
    }
    let mut exact = if a.check_exact {
        Some(Renderer::new(&loaded.mesh, opts).context("preparing the exact renderer")?)
    } else {
        None
    };
    // Every renderer the loop uses, warm before the first timed frame.
    let mut all: Vec<&mut Renderer> = renderers.iter_mut().chain(exact.as_mut()).collect();
    let warmed = (all.len(), crate::levels::warm(&mut all, &scene, (w, h))?);
    let controller = build_controller(a.controller, &set, &errors.model, budget, warmed.1.tail)?;
    Ok(Replay {
        name: loaded.name.clone(),
        frames,
        path,
        path_name,
        size: (w, h),
        scene,
        cells: lm.cells(),
        budget,
        controller,
        errors,
        renderers,
        exact,
        warmed,
    })
}

fn print_header(rp: &Replay, a: &ReplayArgs) {
    let (w, h) = rp.size;
    println!(
        "replay          {}, path {}, {} frames at {} Hz (budget {:.2} ms), {w}x{h}, controller {}",
        rp.name,
        rp.path_name,
        rp.frames,
        a.hz,
        rp.budget.as_millis_f64(),
        a.controller.name()
    );
    if rp.cells.len() > 1 {
        let list: Vec<String> = rp.cells.iter().map(|c| c.to_string()).collect();
        println!(
            "                block size 1..=9 on {} levels of detail ({} cells)",
            rp.cells.len(),
            list.join(", ")
        );
    } else {
        println!("                block size 1..=9 on one level of detail");
    }
    println!("                error model: {}", rp.errors.what);
    let (n, wm) = rp.warmed;
    println!(
        "                warmed {n} renderer{} at {w}x{h} in {:.1} ms (an untimed block 9 frame each at the start camera); a cut frame finishes {:.2} ms after its deadline",
        if n == 1 { "" } else { "s" },
        wm.took.as_secs_f64() * 1e3,
        wm.tail.as_secs_f64() * 1e3
    );
}

/// A progress bar on a terminal, else a hidden one.
fn progress_bar(n: u64) -> ProgressBar {
    if std::io::stdout().is_terminal() && std::io::stderr().is_terminal() {
        let b = ProgressBar::new(n);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {msg}")
        {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    }
}

/// The frame loop, inside one render session on the workers every level
/// shares: each frame is decided
/// by the controller, rendered, timed on `clock`, and accounted; the rows
/// are the records of every frame.
fn play<C: FrameClock + Send>(
    rp: &mut Replay,
    a: &ReplayArgs,
    clock: C,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<FrameRow>> {
    let (n, (w, h), budget) = (rp.frames, rp.size, rp.budget);
    let Replay {
        path,
        scene,
        controller: ctl,
        renderers,
        exact,
        ..
    } = rp;
    let (first, coarser) = renderers.split_at_mut(1);
    let Some(r) = first.first_mut() else {
        bail!("no mesh to replay");
    };
    let mut rows: Vec<FrameRow> = Vec::with_capacity(n as usize);
    let mut shown = vec![[0f32; 4]; (w * h) as usize];
    let keep_image = a.check_exact || a.frames_out.is_some();
    r.session(move |r| {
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
            let start = clock.begin();
            let decision = ctl.begin_frame(vstart, moving);
            let frame = render_decision(
                &decision,
                start.instant,
                |level| match level {
                    0 => Ok(&mut *r),
                    l => coarser.get_mut(l - 1).with_context(|| {
                        format!("frame {i}: the controller chose level {l}, which is not loaded")
                    }),
                },
                scene,
                (w, h),
                || format!("frame {i}, t = {t:.3} s"),
            )?;
            let FrameResult { outcome, show } = frame.result;
            let dt = clock.end(start.at, &outcome) - start.at;
            // Everything below is outside the timed frame.
            let vend = vstart + dt;
            let rec = ctl
                .end_frame(vend, &outcome)
                .map_err(|e| anyhow::anyhow!("frame {i}: {e}"))?;
            let (level, block) = frame.plan.map_or((0, None), |p| (p.level, Some(p.block)));
            if show && keep_image {
                let rl = if level == 0 { &*r } else { &coarser[level - 1] };
                rl.copy_rows(&mut shown);
            }
            let real = match exact.as_mut() {
                None => None,
                // Idle, or a refinement step not yet complete: the same
                // image of the same view as the last frame.
                Some(_) if !show => last_real,
                // The exact configuration, all traced: the exact image.
                Some(_) if block == Some(1) && level == 0 && !outcome.cut => {
                    Some(compare(&shown, &shown, BACKGROUND))
                }
                Some(x) => {
                    x.render(scene, w, h)
                        .with_context(|| format!("exact frame {i} (t = {t:.3} s)"))?;
                    Some(compare(x.image(), &shown, BACKGROUND))
                }
            };
            last_real = real;
            if let Some(dir) = &a.frames_out {
                let rgb: Vec<u8> = shown
                    .iter()
                    .flat_map(|&p| display8(p, BACKGROUND))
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
        Ok(rows)
    })
}

/// The report of a replay whose frames were `rows`.
fn report_of(rp: &Replay, a: &ReplayArgs, summary: ReplaySummary, rows: Vec<FrameRow>) -> Report {
    Report {
        mesh: rp.name.clone(),
        path: rp.path_name.clone(),
        controller: a.controller.name(),
        hz: a.hz,
        size: [rp.size.0, rp.size.1],
        cells: rp.cells.clone(),
        note: NOTE.to_string(),
        summary,
        frames: rows,
    }
}

/// The CSV, the JSON report and the HTML page, as asked for.
fn write_outputs(
    rp: &Replay,
    a: &ReplayArgs,
    summary: ReplaySummary,
    rows: Vec<FrameRow>,
) -> anyhow::Result<()> {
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
        let report = report_of(rp, a, summary, rows);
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
        println!("wrote           {} frames to {}", rp.frames, dir.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::controller::error_model;
    use super::*;
    use crate::frame::BLOCKS;
    use tetcast_scheduler::{ConfigSet, LevelInfo};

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

    /// The default pyramid of the demo mesh, built once into a temporary
    /// folder of these tests (never the user's cache folder).
    fn pyramid_file() -> &'static str {
        static FILE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
        FILE.get_or_init(|| {
            let dir =
                std::env::temp_dir().join(format!("tetcast-replay-lod-{}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let file = dir.join("demo.lod");
            let mesh = tetcast_core::demo::demo_mesh().unwrap();
            let opts = tetcast_core::lod::LodOptions::default();
            crate::pyramid::build_or_load(&mesh, "demo", &opts, &file).unwrap();
            file.to_str().unwrap().to_string()
        })
    }

    /// `args` of a replay with the levels of detail in the loop, from the
    /// tests' own pyramid.
    fn replaying(extra: &[&str]) -> ReplayArgs {
        let mut v = vec!["--lod-file", pyramid_file()];
        v.extend_from_slice(extra);
        args(&v)
    }

    #[test]
    fn refinement_keeps_the_image_on_screen_until_each_step_completes() {
        let dir = std::env::temp_dir().join(format!("tetcast-refine-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = dir.join("r.json");
        // Stopped from 1 s to 1.3 s at a 2 ms budget, on the mock clock: a
        // frame takes 0.1 ms and 2 us a ray (the exact image would take
        // 6.2 ms), and every deadline has passed when the frame begins, so
        // each refinement frame is cut after the items its workers owe, and
        // the steps span several frames each. Under tetcast (the default)
        // the moving frames are cut too, so the exact configuration's cut
        // frame must not count as the exact image.
        let a = replaying(&[
            "--path",
            "stop-and-go",
            "--seconds",
            "1.3",
            "--hz",
            "500",
            "--size",
            "64x48",
            "--threads",
            "2",
            "--report",
            report.to_str().unwrap(),
            "--check-exact",
        ]);
        let clock = clock::RayClock {
            clock: tetcast_scheduler::MockClock::new(),
            base: Ticks::from_micros(100),
            per_ray_ns: 2000,
        };
        run_with(&a, clock).unwrap();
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
        assert!(
            cut_steps > 0,
            "no refinement step was cut past its deadline"
        );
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
            let a = replaying(&[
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
