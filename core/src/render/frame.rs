//! The item loop of one frame: (level, tile) items handed out to the
//! workers by one atomic counter.
//!
//! ## Why it looks like this
//! Items go out in level-major order, so every tile gets its coarse
//! samples before any tile gets finer ones; a pass's items are the tiles
//! its grid lines cross ([`Items`]). A deadline is checked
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
//! at once ([`Items::grab`]): one counter access per about 32 samples, not per
//! item, whose cache line would otherwise bounce between the workers once
//! per item. A grab's size comes from the pass the worker's last grab
//! ended in: reading the counter for it too was a second trip of the line
//! (with the tile-bit reads below and the counter's own update, about 6%
//! of a block 9 frame in a profile). The tile bits are read only in the
//! passes where some were set when this frame began (by earlier frames,
//! or the tiles left out of earlier frames' items); this frame hands out
//! each of its own items once. The deadline is looked at before the first
//! item of each grab that may stop (a clock read an item was 3% of a block
//! 9 frame), and again after as many items as a grab of the current pass
//! holds, since a grab sized for a coarser pass may run on into a finer
//! one: a worker overruns it by about 32 samples at most, or by one item
//! where an item holds more; items stay in level-major order but for the
//! grab a worker holds. The tile bits of the items a worker traced are set
//! a word at a time ([`Marks`]), for the same cache line.

use super::items::{Cursor, Items};
use super::mode::{Floor, Plan, MAX_PASSES};
use super::optics::Optics;
use super::plucker::Proj;
use super::stats::Counters;
use super::store::{Marks, SharedOut, TileBits};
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

/// The frame's item counter, on a cache line of its own (two, for the
/// adjacent-line prefetcher): the workers' frequent updates of it must not
/// take from them the line of anything they read.
#[repr(align(128))]
struct Counter(AtomicUsize);

/// Trace the items of `plan` over the frame's tiles (call inside the
/// renderer's pool; one task per scratch). Items whose tile bit is set were
/// traced by an earlier frame and are skipped; traced ones are marked, and
/// so are the tiles a pass has nothing in ([`Items::mark_left_out`]).
pub(crate) fn trace_items<P: Proj, O: Optics, const LAZY: bool>(
    ctx: &TileCtx<'_>,
    scratch: &[Mutex<Scratch>],
    plan: &Plan,
    bits: &TileBits,
    optics: O,
    out: &SharedOut,
) -> Traced {
    let tiles = ctx.tiles;
    let view = &ctx.walker.k.view;
    let items = Items::of(plan, (view.width, view.height), tiles);
    // The passes with tile bits set before this frame (a resumed run, the
    // next level of a refinement): only theirs are looked at, since this
    // frame hands out each of its own items once. Found before the tiles
    // left out of this frame's items are marked.
    let mut held = [false; MAX_PASSES];
    for (li, h) in held.iter_mut().enumerate().take(plan.passes()) {
        *h = plan.tile_bit(li).is_some_and(|b| bits.any(tiles, b));
    }
    items.mark_left_out(plan, tiles, bits);
    let total = items.total();
    let deadline = plan.deadline();
    let next = Counter(AtomicUsize::new(0));
    let cut = AtomicBool::new(false);
    let last_stop = AtomicU64::new(0);
    use rayon::prelude::*;
    let counters = (0..scratch.len()).into_par_iter().map(|_| {
        // The frame's constants, copied into the worker: captured, they are
        // read through the spawning stack, whose cache lines the shared
        // counter's updates take from under them.
        let (items, tiles, held, deadline, plan) = (items, tiles, held, deadline, *plan);
        let plan = &plan;
        let mut counters = Counters::default();
        let idx = rayon::current_thread_index().unwrap_or(0) % scratch.len();
        let mut guard = match scratch[idx].lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        // In a run, a worker traces one item before it looks at the
        // deadline, so the run ends.
        let mut owed = matches!(deadline, Some((_, Floor::OneItemPerWorker)));
        // The worker's current grab of consecutive items, `[at, end)`, and
        // the position of item `at`.
        let (mut at, mut end) = (0, 0);
        let mut cur = Cursor::START;
        // Whether the deadline is to be looked at before the next item
        // traced: the first of each grab, and the first after as many
        // items as a grab of the item's own pass holds (a grab sized for a
        // coarser pass may run on into a finer one, whose items hold more
        // samples), counted in `since`.
        let mut look = false;
        let mut since = 0;
        let mut marks = Marks::default();
        loop {
            if at == end {
                // The grab's size from the pass this worker's last grab
                // ended in (not from the shared counter: reading it is one
                // more trip of its cache line between the workers).
                let n = items.grab(items.pass_of(end.min(total.saturating_sub(1))));
                at = next.0.fetch_add(n, Ordering::Relaxed);
                end = (at + n).min(total);
                look = true;
                if at >= total {
                    break;
                }
                cur = items.at(at);
            }
            at += 1;
            let li = cur.pass;
            let (tx, ty) = items.tile(&cur);
            items.advance(&mut cur);
            let tile = tiles.index(tx, ty);
            let bit = plan.tile_bit(li);
            // Items traced by an earlier frame of the refinement or of the
            // resumed run.
            if let (Some(b), true) = (bit, held[li]) {
                if bits.has(tile, b) {
                    continue;
                }
            }
            if since >= items.grab(li) {
                look = true;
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
                    since = 0;
                }
            }
            owed = false;
            since += 1;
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
