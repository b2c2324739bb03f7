//! `tetcast view`: an interactive window on a mesh, driven by the frame
//! scheduler, as the GUI of Farias et al. was.
//!
//! Drag with the left button to orbit, turn the wheel to zoom, `f` to cycle
//! the mesh's fields, `t` the transfer-function presets, `+`/`-` or `1`..`9`
//! (10 to 90 Hz) to change the target rate, `r` to reset the view, `o` to
//! switch the overlay off and on, `h` for help, `q` or Esc to quit. The
//! overlay (`view::overlay`, off with `--no-overlay`) and the window title
//! show the frame rate, the target, the level and block size p on screen,
//! and the frames over budget so far.
//!
//! Each frame asks the scheduler (`tetcast_scheduler::Scheduler`, blocks
//! 1..=9 on every level of detail, as under replay: `crate::levels`, one
//! renderer per level, and the calibrated error model of
//! `crate::calibrate` unless `--errors` says otherwise) what to draw, given
//! whether anything changed since the last frame:
//!
//! * `Render(config)`: a block frame of the configuration's level cut at
//!   its deadline, `Mode::BlockAnytime { p, Bilinear }`, as under replay's
//!   `tetcast` controller: the scheduler picks level and p by expected
//!   error to hold the rate while the view moves.
//! * `Refine(step)`: the camera is still; the step's target block is traced
//!   as a block anytime run, cut at the deadline and resumed on the next
//!   frames, and shown when complete, coarse to exact over a few frames.
//! * `Idle`: the exact image is up; nothing is rendered and the image stays.
//!
//! The mapping is replay's own (`crate::frame`).
//!
//! The scheduler is told the render time only; input, the blit, the
//! overlay and pacing to the target rate are outside it. Frames of level 0
//! render inside its renderer's `Renderer::session`, so they allocate
//! nothing; frames of the other levels enter their own renderer's pool from
//! outside, as under replay. The window lives on that session's worker
//! thread because minifb's window may not cross threads. The calibrated
//! errors are of the initial field and transfer function; after `f` or `t`
//! the scheduler keeps ranking by them. Key presses arrive through minifb's key callback (a tap
//! between two frames is not lost), pointer and wheel are polled; neither
//! allocates. The title (a C string for X) is rebuilt four times a second.
//!
//! `--record` writes the session as a camera path (`tetcast replay --path`):
//! a keyframe on every frame whose camera changed, plus one at the end of
//! each still period, so holds replay as holds. Interactive sessions stamp
//! keyframes with the wall clock; scripted ones (`--script`) with the paced
//! timeline, frame i at i / hz, so the same script records the same path.
//!
//! `--script`, `--frames`, `--screenshot`, `--camera-out` and `--tf-out`
//! exist for tests and demonstrations: a scripted session can be checked
//! against `tetcast render` of the final camera and transfer function. The
//! screenshot is read back from the X server (`view::grab`), falling back to
//! the framebuffer (with a warning) where that fails.

mod grab;
mod input;
mod orbit;
mod overlay;
mod presets;
mod record;
mod script;

use crate::args::{camera_arg, check_hz, check_parent, parse_size, tf_arg};
use crate::cli::ViewArgs;
use crate::frame::{render_decision, FrameResult};
use crate::levels::LoopMeshes;
use crate::output::{write_file, write_png};
use crate::path::{CameraPath, MAX_FRAMES};
use crate::replay::{choose_errors, tetcast_params, Errors};
use anyhow::{bail, Context};
use input::{next_rate, KeyPresses, HELP};
use input::{Action, FrameInput};
use minifb::{Window, WindowOptions};
use orbit::Orbit;
use overlay::{Overlay, OverlayInfo};
use presets::{tf_json, Presets};
use record::Recorder;
use script::{Player, Script};
use std::path::Path;
use std::time::{Duration, Instant};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Output, Quantity, RenderOptions, Renderer, Scene};
use tetcast_scheduler::{ConfigSet, Decision, MonotonicClock, Scheduler, Ticks};

/// The view's background (frames are composited over black).
const BACKGROUND: [f32; 3] = [0.0; 3];

/// Largest window side.
const MAX_SIDE: u32 = 4096;

/// What a session ends with.
struct Finish {
    frames: u64,
    misses: u64,
    camera: Camera,
    field: Option<String>,
    preset: String,
    tf: TransferFunction,
    /// The image on screen, if any.
    shown: Option<Shown>,
    /// Frames that put up a new image, per level.
    levels_shown: Vec<u64>,
    screenshot: Option<(Vec<u8>, &'static str)>,
    path: CameraPath,
    hz: f64,
}

/// The image on screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Shown {
    /// Its level of detail and block size.
    level: usize,
    block: u8,
    /// Whether it is of the current scene (false: the view changed after
    /// it was rendered).
    current: bool,
}

/// Open the window, with a clear error where there is no X display.
fn open_window(title: &str, w: u32, h: u32) -> anyhow::Result<Window> {
    let opts = WindowOptions {
        resize: false,
        ..WindowOptions::default()
    };
    let display = std::env::var("DISPLAY").unwrap_or_default();
    Window::new(title, w as usize, h as usize, opts).map_err(|e| {
        anyhow::anyhow!(
            "cannot open a window on the X display {display:?}: {e}; tetcast view needs X11 \
             (without a screen, run it under Xvfb)"
        )
    })
}

/// Check the arguments that need no mesh and no window; the window size.
fn check_args(a: &ViewArgs) -> anyhow::Result<(u32, u32)> {
    check_hz(a.hz)?;
    let (w, h) = parse_size(&a.size)?;
    if w > MAX_SIDE || h > MAX_SIDE {
        bail!("--size {}: a window side is at most {MAX_SIDE}", a.size);
    }
    match a.frames {
        Some(0) => bail!("--frames 0: give at least one frame"),
        Some(n) if n > MAX_FRAMES => {
            bail!("--frames {n}: a session has at most {MAX_FRAMES} frames")
        }
        _ => {}
    }
    for p in [&a.record, &a.screenshot, &a.camera_out, &a.tf_out]
        .into_iter()
        .flatten()
    {
        check_parent(p)?;
    }
    Ok((w, h))
}

/// The scheduler of a view over `set` at `hz`: as replay's `tetcast`
/// controller, block frames cut at the deadline, chosen by expected error.
fn scheduler(set: &ConfigSet, errors: &Errors, hz: f64, tail: Ticks) -> anyhow::Result<Scheduler> {
    let params = tetcast_params(Ticks::from_secs_f64(1.0 / hz), tail);
    Scheduler::new(set.clone(), errors.model.clone(), params)
        .map_err(|e| anyhow::anyhow!("scheduler: {e}"))
}

/// Show the frame `r` just rendered: its 8-bit display image into the
/// window's `0RGB` buffer (the one place the viewer reads the renderer's
/// image).
fn blit(r: &Renderer, fb: &mut [u32]) {
    for (d, &[cr, cg, cb, _]) in fb.iter_mut().zip(r.display_image()) {
        *d = u32::from(cr) << 16 | u32::from(cg) << 8 | u32::from(cb);
    }
}

/// What the user turns: the mesh and its fields, the transfer-function
/// presets, the scene and the target rate.
struct Controls {
    /// The mesh and its levels (each with every field).
    meshes: LoopMeshes,
    user_tf: Option<(String, TransferFunction)>,
    presets: Presets,
    preset_idx: usize,
    fields: Vec<String>,
    field_idx: usize,
    scene: Scene,
    hz: f64,
}

impl Controls {
    /// The controls at the start of a session of `a` on `meshes`.
    fn new(a: &ViewArgs, meshes: LoopMeshes, (w, h): (u32, u32)) -> anyhow::Result<Controls> {
        let loaded = &meshes.loaded;
        let camera = camera_arg(a.camera.as_deref(), loaded)?;
        camera
            .view(w, h)
            .with_context(|| format!("camera for a {w}x{h} view"))?;
        let user_tf = match a.tf.as_deref() {
            None | Some("auto") => None,
            Some(p) => Some((p.to_string(), tf_arg(Some(p), loaded)?)),
        };
        let presets = Presets::new(loaded, user_tf.as_ref())?;
        let fields: Vec<String> = loaded
            .mesh
            .field_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let field_idx = loaded
            .mesh
            .active_field()
            .and_then(|f| fields.iter().position(|n| *n == f.name))
            .unwrap_or(0);
        let scene = Scene {
            camera,
            tf: presets.items[0].1.clone(),
            optics: OpticsKind::EmissionAbsorption,
            quantity: Quantity::Color,
            eps: None,
        };
        Ok(Controls {
            meshes,
            user_tf,
            presets,
            preset_idx: 0,
            fields,
            field_idx,
            scene,
            hz: a.hz,
        })
    }

    /// Do `act` (other than quit, reset, overlay and help) with the
    /// renderers of level 0 (`r`) and the others (`coarser`); whether the
    /// scene changed.
    fn apply(
        &mut self,
        act: Action,
        (r, coarser): (&mut Renderer, &mut [Renderer]),
        sched: &mut Scheduler,
    ) -> anyhow::Result<bool> {
        match act {
            Action::NextTf => {
                self.preset_idx = (self.preset_idx + 1) % self.presets.items.len();
                self.scene.tf = self.presets.items[self.preset_idx].1.clone();
                Ok(true)
            }
            Action::NextField if self.fields.len() > 1 => {
                self.field_idx = (self.field_idx + 1) % self.fields.len();
                let name = &self.fields[self.field_idx];
                self.meshes.loaded.mesh.select_field(name);
                for m in &mut self.meshes.levels {
                    m.select_field(name);
                }
                let renderers = std::iter::once(r).chain(coarser.iter_mut());
                for (l, (r, m)) in renderers.zip(self.meshes.meshes()).enumerate() {
                    if let Some(f) = m.active_field() {
                        r.set_scalars(&f.values)
                            .with_context(|| format!("field {name}, level {l}"))?;
                    }
                }
                // The presets follow the field's range; a --tf file stays
                // as given.
                self.presets = Presets::new(&self.meshes.loaded, self.user_tf.as_ref())?;
                self.scene.tf = self.presets.items[self.preset_idx].1.clone();
                Ok(true)
            }
            Action::RateUp | Action::RateDown | Action::Rate(_) => {
                let new = next_rate(self.hz, act);
                if new != self.hz {
                    self.hz = new;
                    sched
                        .set_budget(Ticks::from_secs_f64(1.0 / self.hz))
                        .map_err(|e| anyhow::anyhow!("scheduler: {e}"))?;
                }
                Ok(false)
            }
            Action::NextField | Action::Quit | Action::Reset | Action::Overlay | Action::Help => {
                Ok(false)
            }
        }
    }

    /// The active field's name, or `-`.
    fn field(&self) -> &str {
        self.fields.get(self.field_idx).map_or("-", |s| s.as_str())
    }

    /// The transfer function preset's name.
    fn preset(&self) -> &str {
        &self.presets.items[self.preset_idx].0
    }
}

/// The window title's frame rate, measured over half a second, and when
/// the title was last set.
struct TitleClock {
    fps: f64,
    frames: u64,
    since: Instant,
    set_at: Instant,
}

impl TitleClock {
    fn new() -> TitleClock {
        TitleClock {
            fps: 0.0,
            frames: 0,
            since: Instant::now(),
            set_at: Instant::now(),
        }
    }

    /// Count a frame.
    fn frame(&mut self) {
        self.frames += 1;
        let since = self.since.elapsed().as_secs_f64();
        if since >= 0.5 {
            self.fps = self.frames as f64 / since;
            self.frames = 0;
            self.since = Instant::now();
        }
    }

    /// Whether the title is due: changed, or four times a second.
    fn due(&self, changed: bool) -> bool {
        changed || self.set_at.elapsed() >= Duration::from_millis(250)
    }
}

/// Run `tetcast view`.
pub fn run(a: &ViewArgs) -> anyhow::Result<()> {
    let (w, h) = check_args(a)?;
    let script = a.script.as_deref().map(Script::load).transpose()?;
    if std::env::var_os("DISPLAY")
        .filter(|d| !d.is_empty())
        .is_none()
    {
        bail!("no X display: DISPLAY is not set (tetcast view needs X11; without a screen, run it under Xvfb)");
    }
    let meshes = LoopMeshes::load(&a.mesh, a.no_levels)?;
    let mut controls = Controls::new(a, meshes, (w, h))?;
    let opts = RenderOptions {
        threads: a.threads,
        max_width: w,
        max_height: h,
        ..RenderOptions::default()
    };
    let lm = &controls.meshes;
    let mut renderers = lm.renderers(opts)?;
    let set = lm.config_set((w, h))?;
    let errors = choose_errors(&a.errors, &set, &mut renderers, &controls.scene, lm)?;
    // The window shows the 8-bit display image, made straight by the
    // reconstruction (the calibration above read the raw one).
    for r in &mut renderers {
        r.set_output(Output::Display {
            background: BACKGROUND,
        });
    }
    let warmed = {
        let mut all: Vec<&mut Renderer> = renderers.iter_mut().collect();
        crate::levels::warm(&mut all, &controls.scene, (w, h))?
    };
    let mut sched = scheduler(&set, &errors, a.hz, warmed.tail)?;
    let end_frame = match (&script, a.frames) {
        (_, Some(n)) => Some(n),
        (Some(s), None) => Some(s.end(a.hz)),
        (None, None) => None,
    };
    let scripted = script.is_some();
    let player = script.map(Player::new);
    println!(
        "view            {}, {w}x{h}, {} Hz, {} levels of detail, {}",
        controls.meshes.loaded.name,
        a.hz,
        renderers.len(),
        if scripted {
            "scripted"
        } else {
            "drag = orbit, wheel = zoom, f/t = field/transfer function, +/- = rate, q = quit"
        }
    );
    println!("error model     {}", errors.what);
    println!(
        "warmed          {} renderers in {:.1} ms (an untimed block 9 frame each); a cut frame finishes {:.2} ms after its deadline",
        renderers.len(),
        warmed.took.as_secs_f64() * 1e3,
        warmed.tail.as_secs_f64() * 1e3
    );
    let session = Session {
        size: (w, h),
        end_frame,
        player,
        want_shot: a.screenshot.is_some(),
        overlay: !a.no_overlay,
    };
    let (first, coarser) = renderers.split_at_mut(1);
    let Some(r) = first.first_mut() else {
        bail!("no mesh to view");
    };
    let f = r.session(|r| session.run((r, coarser), &mut sched, &mut controls))?;
    print_finish(&f);
    write_outputs(a, f, (w, h))
}

/// A session's settings.
struct Session {
    size: (u32, u32),
    /// Stop after this many frames.
    end_frame: Option<u64>,
    /// The script driving the session, if any.
    player: Option<Player>,
    /// Read the window back at the end.
    want_shot: bool,
    /// Start with the overlay on.
    overlay: bool,
}

impl Session {
    /// Open the window and run the frame loop until the end frame, quit or
    /// the window closes: input, the scheduled frame, the title, pacing.
    fn run(
        mut self,
        (r, coarser): (&mut Renderer, &mut [Renderer]),
        sched: &mut Scheduler,
        c: &mut Controls,
    ) -> anyhow::Result<Finish> {
        let (w, h) = self.size;
        let name = c.meshes.loaded.name.clone();
        let mut window = open_window(&format!("tetcast view: {name}"), w, h)?;
        window.set_target_fps(0);
        let keys = KeyPresses::default();
        window.set_input_callback(Box::new(keys.clone()));
        let xid = window.get_window_handle() as usize as u64;
        let mut fb = vec![0u32; (w * h) as usize];
        let mut orbit = Orbit::new(&c.scene.camera);
        let mut recorder = Recorder::new();
        let clock = MonotonicClock::new();
        let t0 = Instant::now();
        let scripted = self.player.is_some();
        let mut vt = 0.0f64; // the paced timeline of scripted sessions
        let mut next = Instant::now();
        let mut prev_cam: Option<Camera> = None;
        let mut prev_down = false;
        let mut prev_pos: Option<(f64, f64)> = None;
        let mut shown: Option<Shown> = None;
        let mut levels_shown = vec![0u64; coarser.len() + 1];
        let mut overlay = Overlay::new(self.overlay, (w, h));
        let mut last_kind = "";
        let (mut misses, mut frames) = (0u64, 0u64);
        let mut title = TitleClock::new();
        let mut changed_title = true;
        loop {
            if self.end_frame.is_some_and(|n| frames >= n) || !window.is_open() {
                break;
            }
            let input = match self.player.as_mut() {
                Some(p) => p.input(frames, w, h),
                None => FrameInput::poll(&window, &keys),
            };
            // Input.
            if prev_down {
                if let (Some(p0), Some(p1)) = (prev_pos, input.pos) {
                    orbit.rotate(p1.0 - p0.0, p1.1 - p0.1, w, h);
                }
            }
            orbit.zoom(input.wheel);
            prev_down = input.down;
            prev_pos = input.pos;
            let (mut scene_changed, mut quit) = (false, false);
            for act in input.actions() {
                match act {
                    Action::Quit => quit = true,
                    Action::Reset => orbit.reset(),
                    Action::Overlay => overlay.on = !overlay.on,
                    Action::Help => println!("{HELP}"),
                    _ => scene_changed |= c.apply(act, (&mut *r, &mut *coarser), sched)?,
                }
                changed_title = true;
            }
            if quit {
                break;
            }
            c.scene.camera = orbit.camera();
            let moving = scene_changed || prev_cam != Some(c.scene.camera);
            prev_cam = Some(c.scene.camera);
            if moving {
                if let Some(s) = shown.as_mut() {
                    s.current = false;
                }
            }

            // The frame, timed for the scheduler.
            let start = Instant::now();
            let decision = sched.begin(&clock, moving);
            let frame = render_decision(
                &decision,
                start,
                |level| match level {
                    0 => Ok(&mut *r),
                    l => coarser.get_mut(l - 1).with_context(|| {
                        format!(
                            "frame {frames}: the scheduler chose level {l}, which is not loaded"
                        )
                    }),
                },
                &c.scene,
                (w, h),
                || format!("frame {frames}"),
            )?;
            let FrameResult { outcome, show } = frame.result;
            let rec = sched
                .end(&clock, outcome)
                .map_err(|e| anyhow::anyhow!("scheduler: {e}"))?;
            misses += u64::from(rec.missed());
            if let Some(plan) = frame.plan.filter(|_| show) {
                let rl = match plan.level {
                    0 => &*r,
                    l => &coarser[l - 1],
                };
                blit(rl, &mut fb);
                overlay.image_replaced();
                shown = Some(Shown {
                    level: plan.level,
                    block: plan.block,
                    current: true,
                });
                levels_shown[plan.level] += 1;
            }
            let kind = match decision {
                Decision::Render(_) => "moving",
                Decision::Refine(_) => "refining",
                Decision::Idle => "exact",
            };
            changed_title |= kind != last_kind;
            last_kind = kind;
            overlay.draw(
                &mut fb,
                &OverlayInfo {
                    fps: title.fps,
                    hz: c.hz,
                    shown: shown.map(|s| (s.level, s.block)),
                    misses,
                    frames: frames + 1,
                },
            );
            window
                .update_with_buffer(&fb, w as usize, h as usize)
                .context("showing the frame")?;
            let t = if scripted {
                vt
            } else {
                t0.elapsed().as_secs_f64()
            };
            recorder.frame(t, c.scene.camera);
            frames += 1;
            vt += 1.0 / c.hz;

            // The title: frame rate, level and p on screen, misses.
            title.frame();
            if title.due(changed_title) {
                let (l, p) = shown.map_or((0, 0), |s| (s.level, s.block));
                window.set_title(&format!(
                    "tetcast view: {name} | {:.1} fps | L{l} p={p} {kind} | misses {misses}/{frames} | {} Hz | {} | tf {}",
                    title.fps,
                    c.hz,
                    c.field(),
                    c.preset()
                ));
                title.set_at = Instant::now();
                changed_title = false;
            }

            // Pace to the target rate.
            next += Duration::from_secs_f64(1.0 / c.hz);
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else {
                next = now;
            }
        }
        let screenshot = if self.want_shot {
            Some(screenshot(&mut window, xid, &fb, w, h))
        } else {
            None
        };
        Ok(Finish {
            frames,
            misses,
            camera: c.scene.camera,
            field: c.fields.get(c.field_idx).cloned(),
            preset: c.preset().to_string(),
            tf: c.scene.tf.clone(),
            shown,
            levels_shown,
            screenshot,
            path: recorder.finish(w, h),
            hz: c.hz,
        })
    }
}

/// Print how the session ended.
fn print_finish(f: &Finish) {
    println!(
        "frames          {} ({} over budget, {:.1}%), target {} Hz at the end",
        f.frames,
        f.misses,
        100.0 * f.misses as f64 / f.frames.max(1) as f64,
        f.hz
    );
    println!("final field     {}", f.field.as_deref().unwrap_or("(none)"));
    println!("final tf        {}", f.preset);
    println!(
        "final camera    {}",
        serde_json::to_string(&f.camera).unwrap_or_default()
    );
    let used: Vec<String> = (f.levels_shown.iter().enumerate())
        .filter(|(_, &n)| n > 0)
        .map(|(l, n)| format!("L{l} {n}"))
        .collect();
    println!(
        "levels shown    {} (frames that put up a new image)",
        used.join(", ")
    );
    match f.shown {
        Some(Shown {
            level: 0,
            block: 1,
            current: true,
        }) => println!("final image     exact (p = 1)"),
        Some(Shown {
            level,
            block,
            current,
        }) => println!(
            "final image     level {level}, block p = {block} {}",
            if current {
                "(not yet refined)"
            } else {
                "of an earlier view"
            }
        ),
        None => println!("final image     none"),
    }
}

/// The screenshot, camera, transfer function and recorded path, as asked
/// for.
fn write_outputs(a: &ViewArgs, f: Finish, (w, h): (u32, u32)) -> anyhow::Result<()> {
    if let (Some(out), Some((rgb, source))) = (&a.screenshot, f.screenshot) {
        if is_ppm(out) {
            let mut bytes = format!("P6\n{w} {h}\n255\n").into_bytes();
            bytes.extend_from_slice(&rgb);
            write_file(out, &bytes)?;
        } else {
            write_png(out, w, h, rgb)?;
        }
        println!("screenshot      {} (from the {source})", out.display());
    }
    if let Some(out) = &a.camera_out {
        let json = serde_json::to_string_pretty(&f.camera).context("encoding the camera")?;
        write_file(out, json.as_bytes())?;
        println!("wrote           {}", out.display());
    }
    if let Some(out) = &a.tf_out {
        write_file(out, tf_json(&f.tf).as_bytes())?;
        println!("wrote           {}", out.display());
    }
    if let Some(out) = &a.record {
        f.path.validate().context("the recorded camera path")?;
        write_file(out, f.path.to_json().as_bytes())?;
        println!(
            "recorded        {} ({} keyframes, {:.2} s)",
            out.display(),
            f.path.keyframes.len(),
            f.path.end() - f.path.start()
        );
    }
    Ok(())
}

/// Whether a screenshot goes out as binary PPM (by its extension) rather
/// than PNG: a format a test can read without an image library.
fn is_ppm(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ppm"))
}

/// The window's contents as RGB8: read back from the X server, retried
/// until they match the framebuffer last shown (requests on two connections
/// are not ordered), else the framebuffer itself, with a warning.
fn screenshot(
    window: &mut Window,
    xid: u64,
    fb: &[u32],
    w: u32,
    h: u32,
) -> (Vec<u8>, &'static str) {
    let from_fb: Vec<u8> = fb
        .iter()
        .flat_map(|&p| [(p >> 16) as u8, (p >> 8) as u8, p as u8])
        .collect();
    let mut last = None;
    for attempt in 0..20 {
        match grab::grab_window(xid, w, h) {
            Ok(rgb) if rgb == from_fb => return (rgb, "X server"),
            Ok(rgb) => last = Some(Ok(rgb)),
            Err(e) => last = Some(Err(e)),
        }
        // Show the image again and give the server time.
        let _ = window.update_with_buffer(fb, w as usize, h as usize);
        std::thread::sleep(Duration::from_millis(10 * (attempt + 1)));
    }
    match last {
        Some(Ok(rgb)) => {
            eprintln!(
                "tetcast: warning: the window read back from the X server differs from the image shown; saving the X server's"
            );
            (rgb, "X server, differing from the framebuffer")
        }
        Some(Err(e)) => {
            eprintln!("tetcast: warning: {e:#}; saving the framebuffer instead");
            (from_fb, "framebuffer")
        }
        None => (from_fb, "framebuffer"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_flags_without_a_window() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct T {
            #[command(flatten)]
            a: ViewArgs,
        }
        let args = |extra: &[&str]| {
            let mut v = vec!["t", "demo"];
            v.extend_from_slice(extra);
            T::try_parse_from(v).unwrap().a
        };
        let msg = |a: ViewArgs| format!("{:#}", run(&a).unwrap_err());
        assert!(msg(args(&["--hz", "0"])).contains("--hz"));
        assert!(msg(args(&["--size", "5000x10"])).contains("at most"));
        assert!(msg(args(&["--frames", "0"])).contains("--frames"));
        assert!(msg(args(&["--record", "/nonexistent/p.json"])).contains("does not exist"));
        assert!(msg(args(&["--script", "/nonexistent/s.txt"])).contains("/nonexistent/s.txt"));
    }
}
