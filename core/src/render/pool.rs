//! The process's render workers: one rayon pool and one set of per-thread
//! scratch, shared by every renderer built for the same thread count.
//!
//! ## Why it looks like this
//! A frame loop that switches levels of detail renders with several
//! renderers, one per level. Had each its own pool, a frame of any but one
//! of them would enter its pool from outside, through rayon's global queue,
//! which allocates a block every 63 jobs; and each pool's threads and
//! scratch would sit idle while another level renders. So the workers are
//! the process's: [`Workers::shared`] hands every renderer of a thread count
//! the same [`Workers`] (kept while any renderer holds it), and a frame loop
//! that runs inside one [`Workers::install`] starts every frame, of every
//! level, on a worker thread, whose own deque is reused.
//!
//! A frame's counters are its own (summed from the workers' tasks, never
//! kept in the shared scratch), so frames of different renderers may even
//! run on the same workers at once: each task locks the scratch of the
//! thread it runs on, and holds it only while it runs no other job.

use super::tile::Scratch;
use super::types::RenderError;
use std::sync::{Arc, Mutex, Weak};

/// A thread pool and one scratch per worker thread.
pub struct Workers {
    pool: rayon::ThreadPool,
    pub(super) scratch: Vec<Mutex<Scratch>>,
}

/// The workers alive in this process, by thread count.
static SHARED: Mutex<Vec<(usize, Weak<Workers>)>> = Mutex::new(Vec::new());

impl Workers {
    /// New workers of `threads` threads (0: one per core), shared with no
    /// one.
    pub fn new(threads: usize) -> Result<Workers, RenderError> {
        let threads = resolve(threads);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| RenderError::Threads(e.to_string()))?;
        Ok(Workers {
            pool,
            scratch: (0..threads).map(|_| Mutex::new(Scratch::new())).collect(),
        })
    }

    /// The process's workers of `threads` threads (0: one per core): the
    /// same ones for every caller while any of them holds them.
    pub fn shared(threads: usize) -> Result<Arc<Workers>, RenderError> {
        let threads = resolve(threads);
        let mut live = match SHARED.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        live.retain(|(_, w)| w.strong_count() > 0);
        if let Some(w) = live
            .iter()
            .find(|(n, _)| *n == threads)
            .and_then(|(_, w)| w.upgrade())
        {
            return Ok(w);
        }
        let w = Arc::new(Workers::new(threads)?);
        live.push((threads, Arc::downgrade(&w)));
        Ok(w)
    }

    /// Number of worker threads.
    pub fn threads(&self) -> usize {
        self.scratch.len()
    }

    /// Run `f` on one of the worker threads. Frames rendered inside (by any
    /// renderer on these workers) start on a worker and allocate nothing
    /// once warm; a frame loop runs inside one call.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }
}

/// The thread count `threads` asks for (0: one per core).
fn resolve(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
}
