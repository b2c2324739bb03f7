//! The pixels one item traces in its tile, one bit a pixel: for each of
//! the tile's 16 rows, the set of its columns traced.
//!
//! ## Why it looks like this
//! An item visits its pixels five times: once per face of the tile's bin
//! for the entry fragments, three times for the lists, once for the
//! walks. Tested as coordinates against the `step` and `skip` grids, they
//! cost two divisions a pixel and two a face; at block 9, where a tile
//! has three or four samples and its bin a few dozen faces, those
//! divisions cost as much as the rays. As bits, the traced pixels are
//! found once an item, a face's box cuts them with two masks, and they
//! are visited in increasing order with `trailing_zeros`.

use super::mode::Pixels;
use super::store::TILE;

// A row of a tile is one `Cols`.
const _: () = assert!(TILE == 16);

/// For each step below [`TILE`], the offsets in `0..16` that are its
/// multiples.
const STEP_MULTIPLES: [u16; TILE as usize] = {
    let mut t = [0u16; TILE as usize];
    let mut s = 1;
    while s < TILE as usize {
        let mut k = 0;
        while k < TILE as usize {
            t[s] |= 1 << k;
            k += s;
        }
        s += 1;
    }
    t
};

/// A set of offsets in `0..16` along a tile's edge, one bit each.
#[derive(Clone, Copy, Default, Debug, PartialEq, Eq)]
pub(crate) struct Cols(u16);

impl Cols {
    /// No offset.
    const NONE: Cols = Cols(0);

    /// Offsets `lo..=hi` (`lo <= hi < 16`).
    #[inline(always)]
    fn span(lo: u32, hi: u32) -> Cols {
        debug_assert!(lo <= hi && hi < TILE);
        Cols(((1u32 << (hi + 1)) - (1u32 << lo)) as u16)
    }

    /// The offsets `k` in `0..len` (`len <= 16`) whose coordinate
    /// `origin + k` is a multiple of `step` (at least 1): the multiples of
    /// `step` from offset 0, shifted to the first one in the tile, with
    /// one remainder and no loop (an item asks for four of these).
    #[inline(always)]
    fn multiples(origin: u32, len: u32, step: u32) -> Cols {
        debug_assert!(step >= 1 && len <= TILE);
        let r = origin % step;
        let first = if r == 0 { 0 } else { step - r };
        if first >= len {
            return Cols::NONE;
        }
        let from_zero = if step < TILE {
            STEP_MULTIPLES[step as usize]
        } else {
            1
        };
        let inside = (1u32 << len) - 1;
        Cols(((u32::from(from_zero) << first) & inside) as u16)
    }

    /// Whether offset `k` is in the set.
    #[inline(always)]
    fn has(self, k: u32) -> bool {
        self.0 & (1 << k) != 0
    }

    /// Whether the set is empty.
    #[inline(always)]
    pub(crate) fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The offsets in both sets.
    #[inline(always)]
    pub(crate) fn and(self, o: Cols) -> Cols {
        Cols(self.0 & o.0)
    }

    /// The offsets in this set and not in `o`.
    #[inline(always)]
    fn minus(self, o: Cols) -> Cols {
        Cols(self.0 & !o.0)
    }

    /// The number of offsets.
    #[inline(always)]
    fn len(self) -> u32 {
        self.0.count_ones()
    }

    /// The offsets, in increasing order.
    #[inline(always)]
    pub(crate) fn iter(self) -> impl Iterator<Item = u32> {
        let mut m = self.0;
        std::iter::from_fn(move || {
            (m != 0).then(|| {
                let k = m.trailing_zeros();
                m &= m - 1;
                k
            })
        })
    }
}

/// The part of a face's pixel box inside a tile: its rows that hold a
/// traced pixel, and its columns.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cut {
    pub(crate) rows: Cols,
    pub(crate) cols: Cols,
}

/// The traced pixels of one item: its tile's first pixel and, per row of
/// the tile, the columns traced.
pub(crate) struct Region {
    pub(crate) x0: u32,
    pub(crate) y0: u32,
    /// The rows with a traced pixel.
    rows_any: Cols,
    rows: [Cols; TILE as usize],
}

impl Region {
    /// The pixels `pixels` selects in the tile of `size` pixels (clipped
    /// to the image) from `(x0, y0)`; `mask` is the frame's sample mask,
    /// row-major at width `width`, read for [`Pixels::Masked`] only.
    pub(crate) fn new(
        (x0, y0): (u32, u32),
        (w, h): (u32, u32),
        pixels: Pixels,
        mask: &[u8],
        width: u32,
    ) -> Region {
        let mut reg = Region {
            x0,
            y0,
            rows_any: Cols::NONE,
            rows: [Cols::NONE; TILE as usize],
        };
        match pixels {
            Pixels::Grid(l) => {
                let step = l.step.max(1);
                let (gx, gy) = (Cols::multiples(x0, w, step), Cols::multiples(y0, h, step));
                // The pixels on the coarser `skip` grid were traced already.
                let (sx, sy) = match l.skip {
                    0 => (Cols::NONE, Cols::NONE),
                    s => (Cols::multiples(x0, w, s), Cols::multiples(y0, h, s)),
                };
                for r in gy.iter() {
                    let cols = if sy.has(r) { gx.minus(sx) } else { gx };
                    reg.set_row(r, cols);
                }
            }
            Pixels::Masked => {
                for r in 0..h {
                    let at = ((y0 + r) * width + x0) as usize;
                    let mut cols = Cols::NONE;
                    for (c, &m) in mask[at..at + w as usize].iter().enumerate() {
                        if m != 0 {
                            cols.0 |= 1 << c;
                        }
                    }
                    reg.set_row(r, cols);
                }
            }
        }
        reg
    }

    fn set_row(&mut self, r: u32, cols: Cols) {
        self.rows[r as usize] = cols;
        if !cols.is_empty() {
            self.rows_any.0 |= 1 << r;
        }
    }

    /// The columns traced in row `r` of the tile.
    #[inline(always)]
    pub(crate) fn row(&self, r: u32) -> Cols {
        self.rows[r as usize]
    }

    /// Whether no pixel is traced.
    #[inline(always)]
    pub(crate) fn is_empty(&self) -> bool {
        self.rows_any.is_empty()
    }

    /// The number of pixels traced.
    pub(crate) fn count(&self) -> u64 {
        self.rows_any
            .iter()
            .map(|r| u64::from(self.rows[r as usize].len()))
            .sum()
    }

    /// Call `f(r, c)` for every traced pixel (row and column in the tile),
    /// in increasing order of `r * 16 + c`.
    #[inline(always)]
    pub(crate) fn each(&self, mut f: impl FnMut(u32, u32)) {
        for r in self.rows_any.iter() {
            for c in self.rows[r as usize].iter() {
                f(r, c);
            }
        }
    }

    /// The part of pixel box `[b0, b2] x [b1, b3]` (inclusive) that holds
    /// traced pixels of this item, or `None` when it holds none.
    #[inline(always)]
    pub(crate) fn cut(&self, [b0, b1, b2, b3]: [u16; 4]) -> Option<Cut> {
        let span = |lo: u16, hi: u16, origin: u32| {
            let (lo, hi) = (
                u32::from(lo).max(origin),
                u32::from(hi).min(origin + TILE - 1),
            );
            (lo <= hi).then(|| Cols::span(lo - origin, hi - origin))
        };
        let rows = span(b1, b3, self.y0)?.and(self.rows_any);
        let cols = span(b0, b2, self.x0)?;
        rows.iter()
            .any(|r| !self.row(r).and(cols).is_empty())
            .then_some(Cut { rows, cols })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Level;
    use proptest::prelude::*;

    /// The pixels of the item by their definition: on the `step` grid, not
    /// on the `skip` grid, inside the image.
    fn brute(x0: u32, y0: u32, (w, h): (u32, u32), l: Level) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let (i, j) = (x0 + c, y0 + r);
                let on = |s: u32| i % s == 0 && j % s == 0;
                if on(l.step) && (l.skip == 0 || !on(l.skip)) {
                    v.push((r, c));
                }
            }
        }
        v
    }

    proptest! {
        #[test]
        fn the_bits_are_the_grid_pixels_in_order_and_a_box_cuts_them_exactly(
            tx in 0u32..200, ty in 0u32..200, w in 1u32..=16, h in 1u32..=16,
            step in 1u32..=12, k in 0u32..4,
            b in (0u16..3300, 0u16..3300, 0u16..40, 0u16..40),
        ) {
            let l = Level { step, skip: if k == 0 { 0 } else { step * (k + 1) } };
            let (x0, y0) = (tx * TILE, ty * TILE);
            let reg = Region::new((x0, y0), (w, h), Pixels::Grid(l), &[], 0);
            let mut got = Vec::new();
            reg.each(|r, c| got.push((r, c)));
            let want = brute(x0, y0, (w, h), l);
            prop_assert_eq!(&got, &want);
            prop_assert_eq!(reg.count(), want.len() as u64);
            prop_assert_eq!(reg.is_empty(), want.is_empty());
            // A box near the tile: its cut holds exactly the pixels inside.
            let bx = [b.0 % 40 + x0.saturating_sub(12) as u16, b.1 % 40 + y0.saturating_sub(12) as u16];
            let bb = [bx[0], bx[1], bx[0] + b.2, bx[1] + b.3];
            let inside: Vec<_> = want.iter().copied().filter(|&(r, c)| {
                let (i, j) = (x0 + c, y0 + r);
                (u32::from(bb[0])..=u32::from(bb[2])).contains(&i)
                    && (u32::from(bb[1])..=u32::from(bb[3])).contains(&j)
            }).collect();
            let mut cut = Vec::new();
            if let Some(ct) = reg.cut(bb) {
                for r in ct.rows.iter() {
                    for c in reg.row(r).and(ct.cols).iter() {
                        cut.push((r, c));
                    }
                }
                prop_assert!(!cut.is_empty());
            }
            prop_assert_eq!(cut, inside);
        }
    }

    /// Every origin, length and step of a tile's edge against the
    /// multiples counted one by one.
    #[test]
    fn multiples_are_the_offsets_on_the_grid() {
        for step in 1..=40u32 {
            for origin in 0..400u32 {
                for len in 1..=TILE {
                    let want = (0..len)
                        .filter(|k| (origin + k) % step == 0)
                        .fold(0u16, |m, k| m | 1 << k);
                    let got = Cols::multiples(origin, len, step);
                    assert_eq!(got, Cols(want), "origin {origin} len {len} step {step}");
                }
            }
        }
    }

    #[test]
    fn a_masked_item_traces_the_marked_pixels() {
        let width = 40;
        let mask: Vec<u8> = (0..width * 20).map(|k| u8::from(k % 7 == 3)).collect();
        let (x0, y0, w, h) = (16, 16, 16, 4);
        let reg = Region::new((x0, y0), (w, h), Pixels::Masked, &mask, width);
        let mut got = Vec::new();
        reg.each(|r, c| got.push((r, c)));
        let want: Vec<_> = (0..h)
            .flat_map(|r| (0..w).map(move |c| (r, c)))
            .filter(|&(r, c)| mask[((y0 + r) * width + x0 + c) as usize] != 0)
            .collect();
        assert!(!want.is_empty());
        assert_eq!(got, want);
    }
}
