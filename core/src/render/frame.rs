//! The item loop of one frame: (level, tile) items handed out to the
//! workers by one atomic counter.
//!
//! ## Why it looks like this
//! Items go out in level-major order, so every tile gets its coarse
//! samples before any tile gets finer ones, and a deadline is checked
//! between items, never inside one: a cut frame is a set of whole items,
//! recorded in the tile bits. Each worker locks its own scratch once per
//! frame and counts what it does in counters of its own, summed when the
//! workers are done: the scratch is shared by every renderer on the same
//! workers (`pool.rs`), the counters belong to the frame. What always completes before the deadline is looked at is the
//! plan's [`Floor`]: the first level (a full, coarse image), or in a run
//! one item per worker (so a run always ends).

use super::mode::{Floor, Plan};
use super::optics::Optics;
use super::plucker::Proj;
use super::stats::Counters;
use super::store::{SharedOut, TileBits};
use super::tile::{Scratch, TileCtx};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How the items of a frame ended.
pub(crate) struct Traced {
    /// Whether the deadline stopped a worker before the last item.
    pub(crate) cut: bool,
    /// Seconds past the deadline at which the last worker stopped (0 with
    /// no deadline, or when the work ended before it).
    pub(crate) overrun: f64,
    /// What the workers did.
    pub(crate) counters: Counters,
}

/// Trace the items of `plan` over the frame's tiles (call inside the
/// renderer's pool; one task per scratch). Items whose tile bit is set were
/// traced by an earlier frame and are skipped; traced ones are marked.
pub(crate) fn trace_items<P: Proj, O: Optics, const LAZY: bool>(
    ctx: &TileCtx<'_>,
    scratch: &[Mutex<Scratch>],
    plan: &Plan,
    bits: &TileBits,
    optics: O,
    out: &SharedOut,
) -> Traced {
    let ntiles = ctx.tiles.count();
    let total = plan.passes() * ntiles;
    let deadline = plan.deadline();
    let next = AtomicUsize::new(0);
    let cut = AtomicBool::new(false);
    let last_stop = AtomicU64::new(0);
    use rayon::prelude::*;
    let counters = (0..scratch.len()).into_par_iter().map(|_| {
        let mut counters = Counters::default();
        let idx = rayon::current_thread_index().unwrap_or(0) % scratch.len();
        let mut guard = match scratch[idx].lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        // In a run, a worker traces one item before it looks at the
        // deadline, so the run ends.
        let mut owed = matches!(deadline, Some((_, Floor::OneItemPerWorker)));
        loop {
            let item = next.fetch_add(1, Ordering::Relaxed);
            if item >= total {
                break;
            }
            let (li, tile) = (item / ntiles, item % ntiles);
            let bit = plan.tile_bit(li);
            // Items traced by an earlier frame of the refinement or of the
            // resumed run (the bits are clear otherwise).
            if bit.is_some_and(|b| bits.has(tile, b)) {
                continue;
            }
            if let Some((d, floor)) = deadline {
                let may_stop = match floor {
                    Floor::FirstLevel => li > 0,
                    Floor::OneItemPerWorker => !owed,
                };
                if may_stop && Instant::now() >= d {
                    cut.store(true, Ordering::Relaxed);
                    break;
                }
            }
            owed = false;
            let (tx, ty) = ctx.tiles.coords(tile);
            let pixels = plan.pixels(li);
            ctx.tile::<P, O, LAZY>((tx, ty), pixels, optics, &mut guard, out, &mut counters);
            if let Some(b) = bit {
                bits.mark(tile, b);
            }
        }
        if let Some((d, _)) = deadline {
            let over = Instant::now().saturating_duration_since(d).as_nanos() as u64;
            last_stop.fetch_max(over, Ordering::Relaxed);
        }
        counters
    });
    let counters = counters.reduce(Counters::default, |mut a, b| {
        a.add(&b);
        a
    });
    Traced {
        cut: cut.load(Ordering::Relaxed),
        overrun: last_stop.load(Ordering::Relaxed) as f64 * 1e-9,
        counters,
    }
}
