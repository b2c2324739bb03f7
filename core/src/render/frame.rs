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
//!
//! On a coarse grid an item is a few samples (three or four a tile at
//! block 9), so a worker takes several consecutive items from the counter
//! at once ([`grab`]): one counter access per about 32 samples, not per
//! item, whose cache line would otherwise bounce between the workers once
//! per item. The deadline is looked at before the first item of each
//! grab that may stop (a clock read an item was 3% of a block 9 frame), so
//! a worker overruns it by at most one grab, about 32 samples; items stay
//! in level-major order but for the grab a worker holds. The tile bits of
//! the items a worker traced are set a word at a time ([`Marks`]), for the
//! same cache line.

use super::mode::{Floor, Pixels, Plan};
use super::optics::Optics;
use super::plucker::Proj;
use super::stats::Counters;
use super::store::{Marks, SharedOut, TileBits, TILE};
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

/// Samples a worker takes from the shared counter at once, at least: a
/// grab of one item of a coarse pass (three or four samples a tile at
/// block 9) would make the counter's cache line, bounced between the
/// workers, cost as much as the item.
const GRAB_SAMPLES: u32 = 32;

/// How many consecutive items a worker takes at once in pass `li`: one
/// for the passes of [`GRAB_SAMPLES`] samples a tile or more, up to 16 for
/// the coarsest grids.
fn grab(plan: &Plan, li: usize) -> usize {
    match plan.pixels(li) {
        Pixels::Grid(l) => {
            let per_side = TILE.div_ceil(l.step.max(1));
            GRAB_SAMPLES.div_ceil(per_side * per_side).clamp(1, 16) as usize
        }
        Pixels::Masked => 1,
    }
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
        // The worker's current grab of consecutive items, `[at, end)`.
        let (mut at, mut end) = (0, 0);
        // Whether the deadline is to be looked at before the next item
        // traced: the first of each grab.
        let mut look = false;
        let mut marks = Marks::default();
        loop {
            if at == end {
                // The grab's size from the pass the counter is in now.
                let pass = next.load(Ordering::Relaxed) / ntiles.max(1);
                let n = grab(plan, pass.min(plan.passes().saturating_sub(1)));
                at = next.fetch_add(n, Ordering::Relaxed);
                end = (at + n).min(total);
                look = true;
            }
            if at >= total {
                break;
            }
            let item = at;
            at += 1;
            let (li, tile) = (item / ntiles, item % ntiles);
            let bit = plan.tile_bit(li);
            // Items traced by an earlier frame of the refinement or of the
            // resumed run (the bits are clear otherwise).
            if bit.is_some_and(|b| bits.has(tile, b)) {
                continue;
            }
            if let (Some((d, floor)), true) = (deadline, look) {
                let may_stop = match floor {
                    Floor::FirstLevel => li > 0,
                    Floor::OneItemPerWorker => !owed,
                };
                if may_stop {
                    if Instant::now() >= d {
                        cut.store(true, Ordering::Relaxed);
                        break;
                    }
                    look = false;
                }
            }
            owed = false;
            let (tx, ty) = ctx.tiles.coords(tile);
            let pixels = plan.pixels(li);
            ctx.tile::<P, O, LAZY>((tx, ty), pixels, optics, &mut guard, out, &mut counters);
            if let Some(b) = bit {
                marks.mark(bits, tile, b);
            }
        }
        marks.flush(bits);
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
