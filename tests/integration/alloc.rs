//! A warm renderer allocates nothing per frame.
//!
//! This binary installs a counting global allocator (it has its own test
//! binary so that no other test's allocations can interfere). Allocations
//! are counted from every thread, the rayon workers included, while the
//! global `ARMED` flag is set, and each is recorded with its backtrace, so a
//! failure says what allocated. It runs without libtest (`harness =
//! false`), so no harness thread allocates inside a window.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use tetcast_core::demo::{demo_mesh_sized, DemoSize};
use tetcast_core::render::camera::{Camera, Projection};
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{
    Mode, OpticsKind, Quantity, Reconstruct, RenderOptions, Renderer, Scene,
};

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

/// Build a renderer for the Small demo, render every view once to warm it,
/// then render the views again, four rounds in varying order, with the
/// counter armed.
fn measure(lazy: bool) -> Measured {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let (lo, hi) = mesh.bounds();
    let (lo, hi) = (
        [lo.x as f64, lo.y as f64, lo.z as f64],
        [hi.x as f64, hi.y as f64, hi.z as f64],
    );
    let (slo, shi) = mesh.active_field().and_then(|f| f.range()).unwrap();
    let tf = TransferFunction::auto(slo as f64, shi as f64, mesh.diagonal() as f64);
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
                let st = r.render_mode(s, *w, *h, mode(k + round));
                stats.push(st.map(|st| (st.grows, st.walk_failures)).map_err(|_| ()));
            }
        }
        // A block anytime run started and continued twice on one view.
        let (s, w, h) = &scenes[0];
        for m in [5, 6, 6] {
            let st = r.render_mode(s, *w, *h, mode(m));
            stats.push(st.map(|st| (st.grows, st.walk_failures)).map_err(|_| ()));
        }
        ARMED.store(false, Ordering::SeqCst);
    });
    let allocs = std::mem::take(&mut *RECORDS.lock().unwrap());
    for st in &stats {
        let (grows, failures) = st.expect("render");
        assert_eq!(failures, 0);
        assert_eq!(grows, 0, "a warm frame grew a buffer");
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
    println!("alloc: warm frames allocate nothing (lazy and eager): ok");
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
}
