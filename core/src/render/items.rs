//! The items of a frame: for each pass of its plan, the tiles its grid
//! lines cross (every tile holding a pixel of the pass, and a few that
//! hold none), level-major and row by row.
//!
//! ## Why it looks like this
//! A grid coarser than a tile misses most tiles: at block 9 and 1080p,
//! the 36 grid is in one tile of five, so four of five items of that pass
//! held nothing, and each still cost a slot of the shared counter, a tile
//! bit, a call and a [`Region`](super::region) before it ended. A pass's
//! items are therefore the tiles of the columns and rows a grid line
//! crosses, found without a table: for a grid of step `s > TILE`, line `m`
//! (pixel `m s`) lies in tile `m s / TILE`, a different tile for each `m`;
//! for `s <= TILE`, every tile is an item. An item can still be empty (a
//! `skip` grid's one line crossing in it is on the coarser grid, or a
//! partial last tile lies between two lines), which the item finds out on
//! its own, as before.
//!
//! The tiles left out have nothing to trace, so a frame keeping tile bits
//! sets theirs before the workers start ([`Items::mark_left_out`]): every
//! reader of the bits (a resumed run, the fill of a cut frame, the
//! refinement's next level) sees, for every tile holding a pixel of a
//! pass, what it saw when every tile was an item; the bits of the tiles
//! left out say done, which for them is true from the start.
//!
//! A worker takes consecutive items, so [`Cursor`] steps through them with
//! no division; [`Items::at`] divides once for the first item of a grab.

use super::mode::{Pixels, Plan, MAX_PASSES};
use super::store::{TileBits, Tiles, TILE};
use super::types::MAX_SIDE;

/// The tile columns (or rows) of one pass: `n` of them, the `k`-th being
/// tile `k * step / TILE` (`step` is `TILE` when every tile is one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Axis {
    n: u32,
    step: u32,
}

impl Axis {
    /// The tiles along an edge of `px` pixels in `tiles` tiles that a grid
    /// line of spacing `step` crosses.
    fn new(px: u32, tiles: u32, step: u32) -> Axis {
        if step > TILE {
            Axis {
                n: px.div_ceil(step),
                step,
            }
        } else {
            Axis {
                n: tiles,
                step: TILE,
            }
        }
    }

    /// The `k`-th tile (`k < n`; `k * step < px <= MAX_SIDE`).
    #[inline(always)]
    fn tile(self, k: u32) -> u32 {
        k * self.step / TILE
    }
}

/// Samples a worker takes from the shared counter at once, at least: a
/// grab of one item of a coarse pass (three or four samples a tile at
/// block 9) would make the counter's cache line, bounced between the
/// workers, cost as much as the item.
const GRAB_SAMPLES: u32 = 32;

/// How many consecutive items a worker takes at once in a pass of grid
/// spacing `step` (1 for every pixel, or a mask): one for the passes of
/// [`GRAB_SAMPLES`] samples a tile or more, up to 16 for the coarsest
/// grids.
fn grab(step: u32) -> usize {
    let per_side = TILE.div_ceil(step.max(1));
    GRAB_SAMPLES.div_ceil(per_side * per_side).clamp(1, 16) as usize
}

/// One pass's items: the tiles of `cols x rows`, numbered from `first`,
/// handed out `grab` at a time.
#[derive(Clone, Copy, Debug, Default)]
struct Pass {
    first: usize,
    cols: Axis,
    rows: Axis,
    grab: usize,
}

impl Pass {
    fn count(&self) -> usize {
        self.cols.n as usize * self.rows.n as usize
    }
}

/// The items of one frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Items {
    pass: [Pass; MAX_PASSES],
    passes: usize,
    total: usize,
}

/// Where a worker is in the items: pass `pass`, its `row`-th row and
/// `col`-th column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Cursor {
    pub(crate) pass: usize,
    col: u32,
    row: u32,
}

impl Cursor {
    /// The first item of a frame.
    pub(crate) const START: Cursor = Cursor {
        pass: 0,
        col: 0,
        row: 0,
    };
}

impl Items {
    /// The items of `plan` over a `w x h` frame of tiles `tiles`
    /// (`Tiles::of(w, h)`, the frame's one tile grid).
    pub(crate) fn of(plan: &Plan, (w, h): (u32, u32), tiles: Tiles) -> Items {
        debug_assert_eq!((tiles.x, tiles.y), (w.div_ceil(TILE), h.div_ceil(TILE)));
        let mut items = Items {
            pass: [Pass::default(); MAX_PASSES],
            passes: plan.passes().min(MAX_PASSES),
            total: 0,
        };
        for li in 0..items.passes {
            let step = match plan.pixels(li) {
                Pixels::Grid(l) => l.step.max(1),
                Pixels::Masked => 1,
            };
            let pass = Pass {
                first: items.total,
                cols: Axis::new(w, tiles.x, step),
                rows: Axis::new(h, tiles.y, step),
                grab: grab(step),
            };
            items.total += pass.count();
            items.pass[li] = pass;
        }
        items
    }

    /// Number of items.
    pub(crate) fn total(&self) -> usize {
        self.total
    }

    /// How many consecutive items of pass `li` a worker takes at once.
    #[inline(always)]
    pub(crate) fn grab(&self, li: usize) -> usize {
        self.pass[li].grab
    }

    /// The pass item `item` (`< total`) belongs to.
    pub(crate) fn pass_of(&self, item: usize) -> usize {
        (1..self.passes)
            .take_while(|&li| self.pass[li].first <= item)
            .last()
            .unwrap_or(0)
    }

    /// The position of item `item` (`< total`).
    pub(crate) fn at(&self, item: usize) -> Cursor {
        let pass = self.pass_of(item);
        let p = &self.pass[pass];
        let k = (item - p.first) as u32;
        if p.cols.n == 0 {
            return Cursor::START;
        }
        Cursor {
            pass,
            col: k % p.cols.n,
            row: k / p.cols.n,
        }
    }

    /// The item after the one at `c` (past the last item, a cursor of
    /// pass `passes`, which no caller reads: the counter ends first).
    #[inline(always)]
    pub(crate) fn advance(&self, c: &mut Cursor) {
        let p = &self.pass[c.pass.min(MAX_PASSES - 1)];
        c.col += 1;
        if c.col == p.cols.n {
            c.col = 0;
            c.row += 1;
            if c.row == p.rows.n {
                c.row = 0;
                c.pass += 1;
            }
        }
    }

    /// The tile of the item at `c`.
    #[inline(always)]
    pub(crate) fn tile(&self, c: &Cursor) -> (u32, u32) {
        let p = &self.pass[c.pass];
        (p.cols.tile(c.col), p.rows.tile(c.row))
    }

    /// Set, for each pass with a tile bit, the bit of every tile that is not
    /// one of its items (module doc). Call before the workers start.
    pub(crate) fn mark_left_out(&self, plan: &Plan, tiles: Tiles, bits: &TileBits) {
        for (li, p) in self.pass[..self.passes].iter().enumerate() {
            let Some(bit) = plan.tile_bit(li) else {
                continue;
            };
            if p.cols.n == tiles.x && p.rows.n == tiles.y {
                continue;
            }
            let (out_cols, in_rows) = (EdgeSet::outside(p.cols, tiles.x), EdgeSet::of(p.rows));
            let all = EdgeSet::all(tiles.x);
            for ty in 0..tiles.y {
                let row = if in_rows.has(ty) { &out_cols } else { &all };
                bits.set_run(bit, tiles.index(0, ty), &row.0, tiles.x as usize);
            }
        }
    }
}

/// Tiles along an edge, at most [`MAX_SIDE`] pixels.
const EDGE_WORDS: usize = (MAX_SIDE.div_ceil(TILE) as usize).div_ceil(64);

/// A set of tile columns or rows, a bit each.
struct EdgeSet([u64; EDGE_WORDS]);

impl EdgeSet {
    /// The tiles of `axis`.
    fn of(axis: Axis) -> EdgeSet {
        let mut s = EdgeSet([0; EDGE_WORDS]);
        for k in 0..axis.n {
            let t = axis.tile(k) as usize;
            s.0[t / 64] |= 1 << (t % 64);
        }
        s
    }

    /// Tiles `0..n`.
    fn all(n: u32) -> EdgeSet {
        let mut s = EdgeSet([0; EDGE_WORDS]);
        for t in 0..n as usize {
            s.0[t / 64] |= 1 << (t % 64);
        }
        s
    }

    /// Tiles `0..n` that are not in `axis`.
    fn outside(axis: Axis, n: u32) -> EdgeSet {
        let (mut s, inside) = (EdgeSet::all(n), EdgeSet::of(axis));
        for (w, i) in s.0.iter_mut().zip(inside.0) {
            *w &= !i;
        }
        s
    }

    fn has(&self, t: u32) -> bool {
        self.0[t as usize / 64] & (1 << (t % 64)) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::super::mode::plan;
    use super::super::region::Region;
    use super::super::types::{Mode, Reconstruct};
    use super::*;
    use std::collections::BTreeSet;
    use std::time::Instant;

    fn block_anytime(p: u32) -> Plan {
        plan(
            Mode::BlockAnytime {
                p,
                deadline: Instant::now(),
                reconstruct: Reconstruct::Nearest,
                resume: false,
            },
            || unreachable!(),
        )
    }

    /// The tiles of pass `li` holding a pixel of its grid, by brute force
    /// over every pixel.
    fn holding(plan: &Plan, li: usize, (w, h): (u32, u32)) -> BTreeSet<(u32, u32)> {
        let Pixels::Grid(l) = plan.pixels(li) else {
            unreachable!()
        };
        let mut s = BTreeSet::new();
        for j in 0..h {
            for i in 0..w {
                let on = i % l.step == 0 && j % l.step == 0;
                let skipped = l.skip != 0 && i % l.skip == 0 && j % l.skip == 0;
                if on && !skipped {
                    s.insert((i / TILE, j / TILE));
                }
            }
        }
        s
    }

    #[test]
    fn items_are_every_tile_holding_a_pixel_of_the_pass_each_once_in_order() {
        let sizes = [(1920, 1080), (333, 217), (16, 16), (1, 1), (47, 300)];
        for (w, h) in sizes {
            let tiles = Tiles::of(w, h);
            for p in [1, 2, 3, 4, 5, 7, 9, 16, 17, 40] {
                let plan = block_anytime(p);
                let items = Items::of(&plan, (w, h), tiles);
                let mut c = items.at(0);
                let mut seen = vec![BTreeSet::new(); plan.passes()];
                let mut last: Option<(usize, usize)> = None;
                for item in 0..items.total() {
                    assert_eq!(items.at(item), c, "{w}x{h} p {p} item {item}");
                    let (tx, ty) = items.tile(&c);
                    assert!(tx < tiles.x && ty < tiles.y);
                    assert!(seen[c.pass].insert((tx, ty)), "a tile twice");
                    // Level-major, row-major within a pass.
                    let key = (c.pass, tiles.index(tx, ty));
                    assert!(last.is_none_or(|l| l < key), "out of order");
                    last = Some(key);
                    assert_eq!(items.pass_of(item), c.pass);
                    items.advance(&mut c);
                }
                assert_eq!(c.pass, plan.passes(), "the cursor ends past the last pass");
                for (li, s) in seen.iter().enumerate() {
                    let need = holding(&plan, li, (w, h));
                    assert!(
                        need.is_subset(s),
                        "{w}x{h} p {p} pass {li}: a tile left out"
                    );
                    // Coarse grids list only tiles a grid line crosses.
                    let Pixels::Grid(l) = plan.pixels(li) else {
                        unreachable!()
                    };
                    if l.step > TILE {
                        let lines = (w.div_ceil(l.step) * h.div_ceil(l.step)) as usize;
                        assert_eq!(s.len(), lines);
                    } else {
                        assert_eq!(s.len(), tiles.count());
                    }
                }
            }
        }
    }

    #[test]
    fn tiles_left_out_hold_no_pixel_and_get_their_bits() {
        for ((w, h), p) in [
            ((1920, 1080), 9),
            ((333, 217), 9),
            ((47, 300), 5),
            ((61, 47), 7),
        ] {
            left_out_at((w, h), p);
        }
    }

    fn left_out_at((w, h): (u32, u32), p: u32) {
        let tiles = Tiles::of(w, h);
        let plan = block_anytime(p);
        let items = Items::of(&plan, (w, h), tiles);
        let bits = TileBits::new(tiles.count());
        items.mark_left_out(&plan, tiles, &bits);
        let mut c = items.at(0);
        let mut listed = vec![BTreeSet::new(); plan.passes()];
        for _ in 0..items.total() {
            let (tx, ty) = items.tile(&c);
            listed[c.pass].insert(tiles.index(tx, ty));
            items.advance(&mut c);
        }
        let mask = [];
        for (li, listed) in listed.iter().enumerate() {
            let b = plan.tile_bit(li).expect("block anytime keeps bits");
            for tile in 0..tiles.count() {
                let (tx, ty) = tiles.coords(tile);
                assert_eq!(
                    bits.has(tile, b),
                    !listed.contains(&tile),
                    "pass {li} tile {tile}"
                );
                if !listed.contains(&tile) {
                    let (x0, y0) = (tx * TILE, ty * TILE);
                    let size = ((x0 + TILE).min(w) - x0, (y0 + TILE).min(h) - y0);
                    let reg = Region::new((x0, y0), size, plan.pixels(li), &mask, w);
                    assert!(
                        reg.is_empty(),
                        "tile {tile} left out of pass {li} has pixels"
                    );
                }
            }
        }
        // The 4p pass lists one tile a grid line crossing: at block 9 and
        // 1080p, 54 x 30 of the 120 x 68 tiles.
        let out = (0..tiles.count()).filter(|&t| bits.has(t, 0)).count();
        let lines = (w.div_ceil(4 * p) * h.div_ceil(4 * p)) as usize;
        assert_eq!(out, tiles.count() - lines, "{w}x{h} p {p}");
        assert!(out > 0, "{w}x{h} p {p}: no tile left out, nothing tested");
    }

    #[test]
    fn masked_and_exact_plans_list_every_tile() {
        for mode in [Mode::Masked, Mode::Exact] {
            let plan = plan(mode, || unreachable!());
            let items = Items::of(&plan, (100, 37), Tiles::of(100, 37));
            assert_eq!(items.total(), Tiles::of(100, 37).count());
        }
    }
}
