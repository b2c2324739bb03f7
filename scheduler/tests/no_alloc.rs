//! The scheduler never allocates after construction: a counting global
//! allocator watches thousands of frames (moving, still, anytime, cut)
//! driven through the simulation harness, with summaries and a history.
//!
//! Runs without the test harness (`harness = false`), so no other thread
//! allocates while counting.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use tetcast_scheduler::sim::{Motion, Scenario, Trace};
use tetcast_scheduler::{ControllerParams, History, Rule, Scheduler, Summary, VtkRule};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    let sc = Scenario::paper_like().expect("scenario");
    let mut ours = Scheduler::new(
        sc.set.clone(),
        sc.errors.clone(),
        ControllerParams::new(sc.budget),
    )
    .expect("scheduler");
    let mut p = ControllerParams::new(sc.budget);
    p.rule = Rule::ExpectedError;
    let mut anytime = Scheduler::new(sc.set.clone(), sc.errors.clone(), p).expect("scheduler");
    let mut vtk = VtkRule::new(&sc.set, &sc.errors, sc.budget, 0).expect("vtk");
    let mut history: Box<History<256>> = Box::default();
    let traces = [
        Trace::step(2000, 1000, 2.0)
            .with_noise(0.2, 1)
            .with_view(0.3, 300),
        Trace::noisy(2000, 0.1, 2).with_motion(Motion::Cycle {
            moving: 100,
            still: 60,
        }),
    ];

    // The counter counts.
    COUNTING.store(true, Ordering::SeqCst);
    let probe = std::hint::black_box(vec![1u8; 16]);
    COUNTING.store(false, Ordering::SeqCst);
    drop(probe);
    assert_eq!(ALLOCATIONS.swap(0, Ordering::SeqCst), 1);

    COUNTING.store(true, Ordering::SeqCst);
    let mut frames = 0u64;
    for trace in &traces {
        for s in [&mut ours, &mut anytime] {
            let summary = sc
                .run(s, trace, |r| {
                    history.push(*r);
                    frames += 1;
                })
                .expect("run");
            assert!(summary.frames > 0);
        }
        sc.run(&mut vtk, trace, |_| {}).expect("run");
    }
    let tail: Summary = history.summary();
    COUNTING.store(false, Ordering::SeqCst);

    let n = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(n, 0, "{n} allocations in {frames} frames");
    assert_eq!(tail.frames, 256);
    println!("no_alloc: 0 allocations in {frames} scheduler frames");
}
