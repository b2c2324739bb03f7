//! A warm renderer allocates nothing per frame.
//!
//! This binary installs a counting global allocator (it has its own test
//! binary so that no other test's allocations can interfere). Allocations
//! are counted from every thread, the rayon workers included, while the
//! global `ARMED` flag is set, and each is recorded with its backtrace, so a
//! failure says what allocated. It runs without libtest (`harness =
//! false`), so no harness thread allocates inside a window.
//!
//! Three loops are measured: every mode on varied small views (lazy and
//! eager), every mode at 1920x1080 making the raw and the display image,
//! and a replay-like loop over three levels of detail, one renderer each
//! on the process's shared workers, switching level and block size from
//! frame to frame; and the first frame of each level after
//! `Renderer::warm`, as a loop's first timed frames are.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use tetcast_core::demo::{demo_mesh_sized, DemoSize};
use tetcast_core::lod::{build_level, LodOptions};
use tetcast_core::render::camera::{Camera, Projection};
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{
    FrameStats, Mode, OpticsKind, Output, Quantity, Reconstruct, RenderError, RenderOptions,
    Renderer, Scene,
};
use tetcast_core::Mesh;

struct Counting;

static ARMED: AtomicBool = AtomicBool::new(false);
/// Armed allocations: size and backtrace.
static RECORDS: Mutex<Vec<(usize, String)>> = Mutex::new(Vec::new());

thread_local! {
    // Set while this thread records an allocation (which allocates).
    static BUSY: Cell<bool> = const { Cell::new(false) };
}

impl Counting {
    fn note(&self, size: usize) {
        if !ARMED.load(Ordering::SeqCst) {
            return;
        }
        // `try_with`: the thread-local may be gone while a thread exits.
        let reentrant = BUSY.try_with(|b| b.replace(true)).unwrap_or(true);
        if reentrant {
            return;
        }
        let bt = std::backtrace::Backtrace::force_capture().to_string();
        let name = std::thread::current().name().map(str::to_owned);
        let mut r = RECORDS.lock().unwrap_or_else(|p| p.into_inner());
        r.push((size, format!("{size} bytes on thread {name:?}:\n{bt}")));
        drop(r);
        let _ = BUSY.try_with(|b| b.set(false));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.note(layout.size());
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        self.note(layout.size());
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.note(new_size);
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn cam(eye: [f64; 3], target: [f64; 3], projection: Projection) -> Camera {
    Camera {
        eye,
        target,
        up: [0.0, 0.0, 1.0],
        projection,
    }
}

/// How many frame modes the measurement cycles through.
const MODES: usize = 7;

/// The `i`-th frame mode: exact, block, a refinement step, an anytime
/// frame with an ample deadline, one with a deadline already past, a block
/// anytime frame cut at once, and a frame of a block anytime run (which
/// continues the one before it when that was of the same view).
fn mode(i: usize) -> Mode {
    let now = std::time::Instant::now();
    match i % MODES {
        0 => Mode::Exact,
        1 => Mode::Block {
            p: 3,
            reconstruct: Reconstruct::Bilinear,
        },
        2 => Mode::Refine {
            restart: i.is_multiple_of(2),
            reconstruct: Reconstruct::Nearest,
        },
        3 => Mode::Anytime {
            deadline: now + std::time::Duration::from_secs(60),
            restart: true,
            reconstruct: Reconstruct::Bilinear,
        },
        4 => Mode::Anytime {
            deadline: now,
            restart: true,
            reconstruct: Reconstruct::Nearest,
        },
        5 => Mode::BlockAnytime {
            p: 2,
            deadline: now,
            reconstruct: Reconstruct::Bilinear,
            resume: false,
        },
        _ => Mode::BlockAnytime {
            p: 2,
            deadline: now,
            reconstruct: Reconstruct::Bilinear,
            resume: true,
        },
    }
}

/// What one measurement found.
struct Measured {
    frames: usize,
    /// Every armed allocation: size and backtrace.
    allocs: Vec<(usize, String)>,
}

/// The bounds of `mesh` and its automatic transfer function.
fn bounds_tf(mesh: &Mesh) -> ([f64; 3], [f64; 3], TransferFunction) {
    let (lo, hi) = mesh.bounds();
    let (lo, hi) = (
        [lo.x as f64, lo.y as f64, lo.z as f64],
        [hi.x as f64, hi.y as f64, hi.z as f64],
    );
    let (slo, shi) = mesh.active_field().and_then(|f| f.range()).unwrap();
    let tf = TransferFunction::auto(slo as f64, shi as f64, mesh.diagonal() as f64);
    (lo, hi, tf)
}

/// The colour scene of `camera`.
fn scene(camera: Camera, tf: &TransferFunction) -> Scene {
    Scene {
        camera,
        tf: tf.clone(),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    }
}

/// Armed frames' results: growths and walk failures must be zero.
type Checked = Vec<Result<(u64, u64), ()>>;

fn check(stats: &Checked) {
    for st in stats {
        let (grows, failures) = st.expect("render");
        assert_eq!(failures, 0);
        assert_eq!(grows, 0, "a warm frame grew a buffer");
    }
}

/// Record a frame's result.
fn push(stats: &mut Checked, st: Result<FrameStats, RenderError>) {
    stats.push(st.map(|st| (st.grows, st.walk_failures)).map_err(|_| ()));
}

/// A block anytime run started and continued twice on one view.
fn run_on(r: &mut Renderer, (s, w, h): (&Scene, u32, u32), stats: &mut Checked) {
    for m in [5, 6, 6] {
        push(stats, r.render_mode(s, w, h, mode(m)));
    }
}

/// The armed allocations, after the frames' results are checked.
fn measured(stats: &Checked) -> Measured {
    let allocs = std::mem::take(&mut *RECORDS.lock().unwrap());
    check(stats);
    Measured {
        frames: stats.len(),
        allocs,
    }
}

/// Build a renderer for the Small demo, render every view once to warm it,
/// then render the views again, four rounds in varying order, with the
/// counter armed.
fn measure(lazy: bool) -> Measured {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let (lo, hi, tf) = bounds_tf(&mesh);
    let persp = |fov| Projection::Perspective { fov_y_deg: fov };
    let ortho = |h| Projection::Orthographic { height: h };
    use OpticsKind as O;
    use Quantity as Q;
    // Different cameras, projections, sizes, optics and quantities, eyes
    // inside the mesh, and early termination.
    #[rustfmt::skip]
    let views: Vec<(Camera, u32, u32, OpticsKind, Quantity, Option<f64>)> = vec![
        (Camera::auto(lo, hi), 64, 64, O::EmissionAbsorption, Q::Color, None),
        (cam([0.0, -4.0, 1.0], [0.0, 0.0, 0.0], ortho(2.5)), 48, 40, O::Absorption, Q::Color, Some(0.01)),
        (cam([-3.0, 2.0, 2.0], [0.0, 0.0, 0.0], persp(40.0)), 32, 64, O::Emission, Q::Color, None),
        (cam([3.0, 0.0, 0.3], [0.0, 0.0, 0.0], ortho(2.2)), 64, 17, O::MaxIntensity, Q::Color, None),
        (cam([2.0, 3.0, -1.5], [0.0, 0.0, 0.0], persp(35.0)), 50, 50, O::EmissionAbsorption, Q::Thickness, None),
        (cam([0.5, 0.6, 0.0], [0.0, 0.6, 0.1], persp(100.0)), 40, 40, O::EmissionAbsorption, Q::Crossings, None),
        (cam([0.5, 0.6, 0.0], [1.5, -0.2, 0.1], ortho(1.0)), 33, 31, O::EmissionAbsorption, Q::Color, Some(0.05)),
    ];
    let mut r = Renderer::new(
        &mesh,
        RenderOptions {
            lazy,
            threads: 2,
            max_width: 64,
            max_height: 64,
            ..Default::default()
        },
    )
    .unwrap();
    let scenes: Vec<(Scene, u32, u32)> = views
        .iter()
        .map(|&(camera, w, h, optics, quantity, eps)| {
            let s = Scene {
                camera,
                tf: tf.clone(),
                optics,
                quantity,
                eps,
            };
            (s, w, h)
        })
        .collect();
    // Warm up inside a session too, so the workers' own deques have grown.
    r.session(|r| {
        for (k, (s, w, h)) in scenes.iter().enumerate() {
            for m in 0..MODES {
                r.render_mode(s, *w, *h, mode(k + m)).unwrap();
            }
        }
    });
    let rounds = 4;
    let mut stats = Vec::with_capacity(rounds * scenes.len() + 3);
    RECORDS.lock().unwrap().reserve(64);
    // Frame loops run inside one session (`Renderer::session`): frames then
    // start on a worker thread and never touch rayon's global job queue.
    r.session(|r| {
        ARMED.store(true, Ordering::SeqCst);
        for round in 0..rounds {
            for k in 0..scenes.len() {
                let (s, w, h) = &scenes[(k * (round + 1) + round) % scenes.len()];
                push(&mut stats, r.render_mode(s, *w, *h, mode(k + round)));
            }
        }
        let (s, w, h) = &scenes[0];
        run_on(r, (s, *w, *h), &mut stats);
        ARMED.store(false, Ordering::SeqCst);
    });
    measured(&stats)
}

/// Every mode at 1920x1080, making both images, on a view of the Small
/// demo from afar (a few rays, the frame's full-size work all the same)
/// and on one looking away from it (nothing to trace).
fn measure_1080p() -> Measured {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let (lo, hi, tf) = bounds_tf(&mesh);
    let near = Camera::auto(lo, hi);
    let far = |k: f64| Camera {
        eye: std::array::from_fn(|a| near.target[a] + (near.eye[a] - near.target[a]) * k),
        ..near
    };
    let away = Camera {
        target: far(2.0).eye,
        ..far(1.5)
    };
    let (w, h) = (1920, 1080);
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
    r.set_output(Output::Both {
        background: [0.1, 0.2, 0.3],
    });
    let scenes = [scene(far(6.0), &tf), scene(away, &tf)];
    r.session(|r| {
        for (k, s) in scenes.iter().enumerate() {
            for m in 0..MODES {
                r.render_mode(s, w, h, mode(k + m)).unwrap();
            }
        }
    });
    let mut stats = Vec::with_capacity(2 * MODES + 3);
    r.session(|r| {
        ARMED.store(true, Ordering::SeqCst);
        for m in 0..MODES {
            for (k, s) in scenes.iter().enumerate() {
                push(&mut stats, r.render_mode(s, w, h, mode(k + m + 1)));
            }
        }
        run_on(r, (&scenes[0], w, h), &mut stats);
        ARMED.store(false, Ordering::SeqCst);
    });
    measured(&stats)
}

/// A replay's loop: three levels of detail of the Small demo (the mesh, and
/// levels of 50 and 25 % of its vertices), one renderer each on the shared
/// workers, making the display image; the frames switch level, block size
/// and kind (block, exact, cut block anytime frames, runs) on a moving
/// and then a still camera, all inside one session.
fn measure_levels(mesh: &Mesh, levels: &[Mesh]) -> Measured {
    let (lo, hi, tf) = bounds_tf(mesh);
    let (w, h) = (96, 80);
    let mut rs = display_renderers(mesh, levels, (w, h));
    let workers = rs[0].workers();
    assert!(
        rs.iter()
            .all(|r| std::sync::Arc::ptr_eq(&r.workers(), &workers)),
        "the levels' renderers do not share one pool"
    );
    let base = Camera::auto(lo, hi);
    // A short orbit, then the last view held.
    let cams: Vec<Camera> = (0..12)
        .map(|i| {
            let a = (i.min(8) as f64) * 0.15;
            let d = [base.eye[0] - base.target[0], base.eye[1] - base.target[1]];
            let mut eye = base.eye;
            eye[0] = base.target[0] + d[0] * a.cos() - d[1] * a.sin();
            eye[1] = base.target[1] + d[0] * a.sin() + d[1] * a.cos();
            Camera { eye, ..base }
        })
        .collect();
    let scenes: Vec<Scene> = cams.iter().map(|&c| scene(c, &tf)).collect();
    // Frame i: (level, mode).
    let frame = |i: usize| -> (usize, Mode) {
        let now = std::time::Instant::now();
        let p = [9u32, 4, 6, 2, 3, 1, 8, 5, 7][i % 9];
        let level = (i * 7 + i / 3) % 3;
        let m = match i % 4 {
            0 => Mode::Block {
                p,
                reconstruct: Reconstruct::Bilinear,
            },
            1 if p == 1 => Mode::Exact,
            1 => Mode::Block {
                p,
                reconstruct: Reconstruct::Nearest,
            },
            2 => Mode::BlockAnytime {
                p,
                deadline: now,
                reconstruct: Reconstruct::Bilinear,
                resume: false,
            },
            _ => Mode::BlockAnytime {
                p: p.min(4),
                deadline: now,
                reconstruct: Reconstruct::Bilinear,
                resume: true,
            },
        };
        (level, m)
    };
    let n = 36;
    let run = |rs: &mut [Renderer], stats: &mut Checked| {
        for i in 0..n {
            let (level, m) = frame(i);
            let s = &scenes[i % scenes.len()];
            push(stats, rs[level].render_mode(s, w, h, m));
        }
    };
    let mut warm = Vec::with_capacity(n);
    workers.install(|| run(&mut rs, &mut warm));
    let mut stats = Vec::with_capacity(n);
    workers.install(|| {
        ARMED.store(true, Ordering::SeqCst);
        run(&mut rs, &mut stats);
        ARMED.store(false, Ordering::SeqCst);
    });
    check(&warm);
    measured(&stats)
}

/// The Small demo and levels of 50 and 25 % of its vertices.
fn demo_levels() -> (Mesh, Vec<Mesh>) {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let opts = LodOptions::default();
    let levels: Vec<Mesh> = [50.0, 25.0]
        .iter()
        .map(|&pc| build_level(&mesh, pc, &opts).unwrap().mesh)
        .collect();
    (mesh, levels)
}

/// One renderer per level, `mesh` first, on 2 threads for `w x h` frames,
/// making the display image.
fn display_renderers(mesh: &Mesh, levels: &[Mesh], (w, h): (u32, u32)) -> Vec<Renderer> {
    let ro = RenderOptions {
        threads: 2,
        max_width: w,
        max_height: h,
        ..Default::default()
    };
    let mut rs: Vec<Renderer> = std::iter::once(mesh)
        .chain(levels)
        .map(|m| Renderer::new(m, ro).unwrap())
        .collect();
    for r in &mut rs {
        r.set_output(Output::Display {
            background: [0.0; 3],
        });
    }
    rs
}

/// The first timed frames of a loop (issue 13: a level's first frame
/// missed its budget): fresh renderers of the three levels at 1280x720 on
/// a close view,
/// each warmed once (`Renderer::warm`, as replay and view do before
/// their loops), then the first frame of each level, a moving frame cut at
/// its deadline as the scheduler's are, with the counter armed. `warm`
/// false leaves the warming out, to show that the check can fail.
fn measure_first_frames(mesh: &Mesh, levels: &[Mesh], warm: bool) -> Measured {
    let (lo, hi, tf) = bounds_tf(mesh);
    let (w, h) = (1280, 720);
    let mut rs = display_renderers(mesh, levels, (w, h));
    // Close to the mesh's side, so the faces nearest the eye cover much of
    // the screen and the face bins outgrow what a renderer starts with.
    let c: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
    let eye = [c[0], lo[1] - 0.02 * (hi[1] - lo[1]), c[2]];
    let start = scene(
        cam(eye, c, Projection::Perspective { fov_y_deg: 70.0 }),
        &tf,
    );
    let workers = rs[0].workers();
    if warm {
        workers.install(|| {
            for r in &mut rs {
                r.warm(&start, w, h).unwrap();
            }
        });
    }
    let mut stats = Vec::with_capacity(rs.len());
    workers.install(|| {
        ARMED.store(true, Ordering::SeqCst);
        for (l, r) in rs.iter_mut().enumerate() {
            let mode = Mode::BlockAnytime {
                p: 2 + l as u32,
                deadline: std::time::Instant::now(),
                reconstruct: Reconstruct::Bilinear,
                resume: false,
            };
            push(&mut stats, r.render_mode(&start, w, h, mode));
        }
        ARMED.store(false, Ordering::SeqCst);
    });
    let allocs = std::mem::take(&mut *RECORDS.lock().unwrap());
    if warm {
        check(&stats);
    }
    Measured {
        frames: stats.len(),
        allocs,
    }
}

fn report(m: &Measured, what: &str) -> String {
    let bytes: usize = m.allocs.iter().map(|a| a.0).sum();
    format!(
        "{what}: {} allocations ({bytes} bytes) in {} warm frames; the first:\n{}",
        m.allocs.len(),
        m.frames,
        m.allocs.first().map(|a| a.1.as_str()).unwrap_or("")
    )
}

/// No test harness (`harness = false`): libtest's own thread allocates
/// while a test runs (its "running for over 60 seconds" notice on a loaded
/// machine, for one), and that must not land in an armed window. So this
/// binary is a plain program on one thread plus the renderer's workers.
fn main() {
    warm_frames_allocate_nothing();
    println!("alloc: warm frames allocate nothing (lazy and eager; at 1920x1080; over three levels of detail; the first frames of warmed renderers): ok");
}

fn warm_frames_allocate_nothing() {
    // The check means something only if an armed allocation is seen.
    ARMED.store(true, Ordering::SeqCst);
    let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(1000));
    ARMED.store(false, Ordering::SeqCst);
    drop(v);
    let probe = std::mem::take(&mut *RECORDS.lock().unwrap()).len();
    assert!(probe >= 1, "an armed allocation was not counted");
    for lazy in [true, false] {
        let m = measure(lazy);
        assert!(
            m.allocs.is_empty(),
            "{}",
            report(&m, &format!("lazy = {lazy}"))
        );
    }
    let m = measure_1080p();
    assert!(m.allocs.is_empty(), "{}", report(&m, "1920x1080"));
    let (mesh, levels) = demo_levels();
    let m = measure_levels(&mesh, &levels);
    assert!(m.allocs.is_empty(), "{}", report(&m, "levels of detail"));
    let m = measure_first_frames(&mesh, &levels, true);
    assert!(
        m.allocs.is_empty(),
        "{}",
        report(&m, "first frames, warmed")
    );
    // Cold, the same first frames do allocate (the face bins grow to the
    // close view): the check above can fail.
    let m = measure_first_frames(&mesh, &levels, false);
    assert!(
        !m.allocs.is_empty(),
        "the first frames of cold renderers allocated nothing: the warmed check shows nothing"
    );
}
