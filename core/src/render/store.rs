//! Where samples live between frames: the tile grid, the row-major sample
//! store, the per-tile record of the levels traced, and what those hold.
//!
//! The store is row-major over the pixels of the frame's *cell grid*
//! (every pixel for most frames; for a block `p` frame, the pixels on the
//! grid of `p`'s odd part, [`cell_of`]), its rows starting on a cache
//! line. Each sample has one writer, so the image is bit-identical
//! whatever the thread count; with cell 1 a tile's row is 256 bytes, four
//! whole lines, so workers on different tiles never share a line (with a
//! larger cell neighbouring tiles' samples may: a cost, never a race).
//!
//! ## Why it looks like this
//! For the coarse grids. A block 9 frame at 1920x1080 writes three or four
//! samples a tile: tile-major (a 4 KiB page a tile) put each on a page of
//! its own, and a row-major store of every pixel still puts each on a
//! cache line of its own, 33 MB of store for 26k samples, read back by the
//! reconstruction. On the 9 grid the same samples are 0.4 MB, dense, and
//! stay in the cache from frame to frame. The cell is `p`'s odd part, not
//! `p`, so that a run of `p` built on a finished run of `2p` or `4p`
//! (`Renderer::begin`) finds its first levels where that run wrote them.
//! The tile bits and the face bins are indexed on the *frame's* tile grid
//! ([`Tiles::of`] its size): [`Tiles::index`] and [`Tiles::coords`] are the
//! one mapping between a tile's number and its position.

use super::camera::View;
use super::types::{OpticsKind, Quantity, Scene, MAX_SIDE};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};

/// Tile edge in pixels.
pub const TILE: u32 = 16;
/// Pixels in a tile.
pub(crate) const TILE_PX: usize = (TILE * TILE) as usize;

/// A grid of tiles: `x` per row, `y` rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Tiles {
    pub(crate) x: u32,
    pub(crate) y: u32,
}

impl Tiles {
    /// The tiles covering a `width x height` image.
    pub(crate) fn of(width: u32, height: u32) -> Tiles {
        Tiles {
            x: width.div_ceil(TILE),
            y: height.div_ceil(TILE),
        }
    }

    /// Number of tiles.
    pub(crate) fn count(self) -> usize {
        (self.x * self.y) as usize
    }

    /// The number of tile `(tx, ty)`, row by row.
    #[inline(always)]
    pub(crate) fn index(self, tx: u32, ty: u32) -> usize {
        (ty * self.x + tx) as usize
    }

    /// The position of tile number `tile`.
    #[inline(always)]
    pub(crate) fn coords(self, tile: usize) -> (u32, u32) {
        (tile as u32 % self.x, tile as u32 / self.x)
    }
}

/// The traced samples, row-major on the capacity grid (module doc).
pub(crate) struct SampleStore {
    data: Vec<[f32; 4]>,
    layout: Layout,
    capacity: Tiles,
}

// Pixel coordinates are in `CellDiv`'s exact range.
const _: () = assert!(MAX_SIDE < 1 << 16);

/// The cell grid of a block `p` frame (module doc): `p`'s odd part.
pub(crate) fn cell_of(p: u32) -> u32 {
    let p = p.max(1);
    p >> p.trailing_zeros()
}

/// Division by a cell size `d` in `1..2^16`, exact for numerators below
/// `2^16`, as a multiply and a shift: with `m = ceil(2^32 / d) = (2^32 + e)
/// / d`, `e < d`, `x * m / 2^32 = x / d + x * e / (d * 2^32)`, and the
/// added term is below `2^-16 <= 1 / d`, too little to carry `x / d` past
/// the next integer (`floor(x / d)` has a fraction of at most `1 - 1 / d`).
#[derive(Clone, Copy, Debug)]
struct CellDiv {
    d: u32,
    m: u64,
}

impl CellDiv {
    fn new(d: u32) -> CellDiv {
        debug_assert!((1..1 << 16).contains(&d));
        CellDiv {
            d,
            m: (1u64 << 32).div_ceil(u64::from(d)),
        }
    }

    /// `x / d`, for `x < 2^16`.
    #[inline(always)]
    fn of(self, x: u32) -> usize {
        debug_assert!(x < 1 << 16);
        ((u64::from(x) * self.m) >> 32) as usize
    }
}

/// Where a pixel's sample lives in a [`SampleStore`]: row-major over the
/// cell grid with rows of `stride` samples (a whole number of cache
/// lines), from element `start` of the store's buffer (the first on a
/// line).
#[derive(Clone, Copy, Debug)]
struct Layout {
    start: usize,
    stride: usize,
    cell: CellDiv,
}

impl Layout {
    /// Where pixel `(i, j)`'s sample lives (a pixel on the cell grid).
    #[inline(always)]
    fn index(self, i: u32, j: u32) -> usize {
        debug_assert!(i.is_multiple_of(self.cell.d) && j.is_multiple_of(self.cell.d));
        self.start + self.cell.of(j) * self.stride + self.cell.of(i)
    }
}

/// Samples in a cache line: the store's rows start on one.
const LINE_SAMPLES: usize = 64 / std::mem::size_of::<[f32; 4]>();

impl SampleStore {
    /// A store for images up to `capacity` tiles.
    pub(crate) fn new(capacity: Tiles) -> SampleStore {
        let data = vec![[0.0; 4]; capacity.count() * TILE_PX + LINE_SAMPLES - 1];
        // The first element on a line (the allocator promises 16 bytes).
        let start = data.as_ptr().align_offset(64).min(LINE_SAMPLES - 1);
        SampleStore {
            data,
            layout: Layout {
                start,
                stride: (capacity.x * TILE) as usize,
                cell: CellDiv::new(1),
            },
            capacity,
        }
    }

    /// Lay the store out over the grid of `cell` (from [`cell_of`], or 1
    /// for every pixel); the samples held under another cell are lost.
    pub(crate) fn set_cell(&mut self, cell: u32) {
        if cell == self.layout.cell.d {
            return;
        }
        let cell = CellDiv::new(cell);
        // A row is a whole number of lines (16 samples a tile with cell
        // 1), and the rows fit in the pixels' room.
        let w = self.capacity.x * TILE;
        let stride = (cell.of(w - 1) + 1).next_multiple_of(LINE_SAMPLES);
        self.layout = Layout {
            stride,
            cell,
            ..self.layout
        };
    }

    /// Where pixel `(i, j)`'s sample lives.
    #[inline]
    pub(crate) fn index(&self, i: u32, j: u32) -> usize {
        self.layout.index(i, j)
    }

    /// The samples of row `r` (in `0..TILE`) of tile `(tx, ty)`, with the
    /// store laid out for every pixel (cell 1).
    #[inline]
    pub(crate) fn tile_row(&self, tx: u32, ty: u32, r: u32) -> &[[f32; 4]] {
        debug_assert_eq!(self.layout.cell.d, 1);
        let b = self.index(tx * TILE, ty * TILE + r);
        &self.data[b..b + TILE as usize]
    }

    /// The sample at pixel `(i, j)`, or `None` off the cell grid (no
    /// sample is kept there).
    pub(crate) fn get_any(&self, i: u32, j: u32) -> Option<[f32; 4]> {
        let d = self.layout.cell.d;
        (i.is_multiple_of(d) && j.is_multiple_of(d)).then(|| self.get(i, j))
    }

    /// The sample at pixel `(i, j)` (on the cell grid).
    #[inline]
    pub(crate) fn get(&self, i: u32, j: u32) -> [f32; 4] {
        self.data[self.index(i, j)]
    }

    /// Set the sample at pixel `(i, j)`.
    #[cfg(test)]
    pub(crate) fn set(&mut self, i: u32, j: u32, v: [f32; 4]) {
        let slot = self.index(i, j);
        if let Some(s) = self.data.get_mut(slot) {
            *s = v;
        }
    }

    /// A writer the tile workers share.
    pub(crate) fn writer(&mut self) -> SharedOut<'_> {
        SharedOut {
            ptr: self.data.as_mut_ptr(),
            len: self.data.len(),
            layout: self.layout,
            _store: PhantomData,
        }
    }
}

/// The sample store, shared by the workers. Each (level, tile) item writes
/// only its own tile's pixels of its own level, and items are handed out
/// once each, so no two workers write the same element; and what is read
/// through it ([`SharedOut::read`]) is written by none of them.
pub(crate) struct SharedOut<'a> {
    ptr: *mut [f32; 4],
    len: usize,
    layout: Layout,
    _store: PhantomData<&'a mut SampleStore>,
}

// SAFETY: see the type's doc: writes are to disjoint elements, reads of
// elements nobody writes, and the store is borrowed mutably for as long as
// the writer lives.
unsafe impl Sync for SharedOut<'_> {}
unsafe impl Send for SharedOut<'_> {}

impl SharedOut<'_> {
    /// Where pixel `(i, j)`'s sample lives ([`SampleStore::index`]).
    #[inline]
    pub(crate) fn index(&self, i: u32, j: u32) -> usize {
        self.layout.index(i, j)
    }

    /// Read sample `idx` (a [`SampleStore`] index), one that no worker
    /// writes while the writer is shared: the fill of unfinished tiles
    /// reads only the complete coarser grid and writes only the samples
    /// off it (`reconstruct::fill_unfinished_tiles`).
    #[inline(always)]
    pub(crate) fn read(&self, idx: usize) -> [f32; 4] {
        if idx < self.len {
            // SAFETY: in bounds (checked); the element is not written
            // while the writer is shared (above), so this read races with
            // no write.
            unsafe { *self.ptr.add(idx) }
        } else {
            [0.0; 4]
        }
    }

    /// Write sample `idx` (a [`SampleStore`] index).
    #[inline(always)]
    pub(crate) fn write(&self, idx: usize, v: [f32; 4]) {
        if idx < self.len {
            // SAFETY: in bounds (checked), and disjoint across workers (type doc).
            unsafe { *self.ptr.add(idx) = v };
        }
    }
}

/// Per tile of the frame's grid, the levels of the frame's plan traced: a
/// bitset over the tiles for each level.
///
/// One bitset a level, not a byte a tile, because of the coarse grids: the
/// two workers take neighbouring tiles, and a byte a tile marked with one
/// atomic operation an item made them fight over the same cache line for
/// every three samples of a block 9 frame. A worker now gathers its marks
/// in [`Marks`] and sets them a word (64 tiles) at a time.
pub(crate) struct TileBits {
    words: Vec<AtomicU64>,
    /// Words in one level's bitset.
    per_level: usize,
}

/// Levels a [`TileBits`] records (the plans' levels are fewer).
const BIT_LEVELS: usize = 8;

impl TileBits {
    /// Bits for up to `n` tiles.
    pub(crate) fn new(n: usize) -> TileBits {
        let per_level = n.div_ceil(64);
        TileBits {
            words: (0..per_level * BIT_LEVELS)
                .map(|_| AtomicU64::new(0))
                .collect(),
            per_level,
        }
    }

    /// The word holding tile `tile`'s bit of `level`, and the bit.
    #[inline(always)]
    fn slot(&self, tile: usize, level: usize) -> (usize, u64) {
        (level * self.per_level + tile / 64, 1u64 << (tile % 64))
    }

    /// The words of `level`'s bitset over the `n` tiles of a grid, each
    /// with the mask of the grid's tiles it holds.
    fn grid_words(&self, level: usize, n: usize) -> impl Iterator<Item = (&AtomicU64, u64)> {
        let words = &self.words[level * self.per_level..][..n.div_ceil(64)];
        words.iter().enumerate().map(move |(k, w)| {
            let valid = n - k * 64;
            (
                w,
                if valid >= 64 {
                    u64::MAX
                } else {
                    (1u64 << valid) - 1
                },
            )
        })
    }

    /// Set the bits of every tile of `tiles` to `levels` (a mask).
    pub(crate) fn reset(&self, tiles: Tiles, levels: u8) {
        for level in 0..BIT_LEVELS {
            let set = levels & (1u8 << level) != 0;
            for (w, all) in self.grid_words(level, tiles.count()) {
                w.store(if set { all } else { 0 }, Ordering::Relaxed);
            }
        }
    }

    /// Whether tile `tile` has traced level `level`.
    #[inline]
    pub(crate) fn has(&self, tile: usize, level: usize) -> bool {
        let (w, bit) = self.slot(tile, level);
        self.words[w].load(Ordering::Relaxed) & bit != 0
    }

    /// Whether any tile of `tiles` has traced level `level`.
    pub(crate) fn any(&self, tiles: Tiles, level: usize) -> bool {
        self.grid_words(level, tiles.count())
            .any(|(w, all)| w.load(Ordering::Relaxed) & all != 0)
    }

    /// Set level `level`'s bits of tiles `at..at + n` where bit `k` of
    /// `src` (`k < n`, `n <= 64 * src.len()`) is set, a word at a time.
    pub(crate) fn set_run(&self, level: usize, at: usize, src: &[u64], n: usize) {
        let base = level * self.per_level;
        let mut k = 0;
        while k < n {
            let (w, b) = ((at + k) / 64, (at + k) % 64);
            let take = (64 - b).min(n - k);
            // `take` bits of `src` from bit `k`.
            let (sw, sb) = (k / 64, k % 64);
            let mut v = src[sw] >> sb;
            if sb > 0 {
                v |= src.get(sw + 1).map_or(0, |x| x << (64 - sb));
            }
            if take < 64 {
                v &= (1u64 << take) - 1;
            }
            if v != 0 {
                self.words[base + w].fetch_or(v << b, Ordering::Relaxed);
            }
            k += take;
        }
    }

    /// Whether every tile of `tiles` has traced level `level`, a word of
    /// 64 tiles at a time.
    pub(crate) fn all_have(&self, tiles: Tiles, level: usize) -> bool {
        self.grid_words(level, tiles.count())
            .all(|(w, all)| w.load(Ordering::Relaxed) & all == all)
    }
}

/// One worker's marks not yet set in the [`TileBits`]: the bits of one
/// word, set when a mark falls in another word and by [`Marks::flush`],
/// which the worker calls before it ends.
#[derive(Default)]
pub(crate) struct Marks {
    word: usize,
    bits: u64,
}

impl Marks {
    /// Record that tile `tile` has traced level `level`.
    #[inline]
    pub(crate) fn mark(&mut self, to: &TileBits, tile: usize, level: usize) {
        let (w, bit) = to.slot(tile, level);
        if w != self.word {
            self.flush(to);
            self.word = w;
        }
        self.bits |= bit;
    }

    /// Set the marks gathered.
    pub(crate) fn flush(&mut self, to: &TileBits) {
        if self.bits != 0 {
            to.words[self.word].fetch_or(self.bits, Ordering::Relaxed);
            self.bits = 0;
        }
    }
}

/// The view a frame projected: the eye possibly nudged off the mesh
/// skeleton, and whether it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Projected {
    pub(crate) view: View,
    pub(crate) nudged: bool,
}

/// What the sample store and the tile bits hold between frames: the one
/// state a frame may build on.
// The renderer holds one of these; boxing the run would allocate on every
// block anytime frame, which the warm frame must not.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Samples {
    /// Nothing to build on: before the first frame, and after exact, block
    /// and masked frames.
    Stale,
    /// A progressive refinement (of the last frame's size, which the frame
    /// checks against its own before it builds on it) shaded as
    /// [`Shading::generation`] said: the bits record the levels of
    /// [`LEVELS`](super::LEVELS) traced.
    Progressive {
        /// The shading of its samples.
        shading: u64,
    },
    /// The last frame was a block anytime frame: the bits record the levels
    /// of its run traced.
    BlockRun(Run),
}

/// A run of block anytime frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Run {
    /// Block size.
    pub(crate) p: u32,
    /// The camera's view (before any nudge).
    pub(crate) view: View,
    /// The shading of its samples ([`Shading::generation`]).
    pub(crate) shading: u64,
    /// Rays still to trace (0: the run is finished).
    pub(crate) rays_left: u64,
    /// What the run's last frame projected, which a frame continuing the
    /// run reuses.
    pub(crate) projected: Projected,
}

/// Everything besides the view that a sample's value depends on: the
/// transfer function, the optics, the quantity, the termination threshold
/// and the mesh's scalars. Samples are built on only when their shading is
/// the frame's; a caller that changes the scene with the camera still (a
/// viewer's transfer-function or field key, a frame loop over several
/// renderers whose last run on a view is older than the change) starts
/// over rather than showing samples of the old scene.
///
/// The generation counts the changes: [`Shading::observe`] compares the
/// scene with the last one seen (the transfer function point by point,
/// bit for bit, in a buffer reused across frames) and
/// [`Shading::scalars_changed`] is called when the scalars are replaced.
pub(crate) struct Shading {
    /// The last transfer function seen: `[s, r, g, b, tau]` bits per point.
    tf: Vec<[u64; 5]>,
    optics: OpticsKind,
    quantity: Quantity,
    eps: Option<u64>,
    generation: u64,
}

/// Transfer-function points kept without growing the buffer.
const TF_POINTS: usize = 64;

impl Shading {
    pub(crate) fn new() -> Shading {
        Shading {
            tf: Vec::with_capacity(TF_POINTS),
            optics: OpticsKind::default(),
            quantity: Quantity::default(),
            eps: None,
            generation: 0,
        }
    }

    /// The generation of `scene`'s shading: the last one's, unless the
    /// scene differs from it.
    pub(crate) fn observe(&mut self, scene: &Scene) -> u64 {
        let tf = &scene.tf;
        let point = |k: usize| {
            let c = tf.rgb[k];
            [tf.s[k], c[0], c[1], c[2], tf.tau[k]].map(f64::to_bits)
        };
        let eps = scene.eps.map(f64::to_bits);
        let same = self.optics == scene.optics
            && self.quantity == scene.quantity
            && self.eps == eps
            && self.tf.len() == tf.len()
            && (0..tf.len()).all(|k| self.tf[k] == point(k));
        if !same {
            self.tf.clear();
            self.tf.extend((0..tf.len()).map(point));
            (self.optics, self.quantity, self.eps) = (scene.optics, scene.quantity, eps);
            self.generation += 1;
        }
        self.generation
    }

    /// The scalars the samples were shaded with were replaced.
    pub(crate) fn scalars_changed(&mut self) {
        self.generation += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_set_exactly_the_bits_marked_and_reset_sets_only_the_grid() {
        // 150 tiles: three words a level, the last one partial.
        let grid = Tiles { x: 15, y: 10 };
        let bits = TileBits::new(grid.count() + 7);
        let mut marks = Marks::default();
        let marked = |t: usize, l: usize| (t * 7 + l).is_multiple_of(5);
        // Out of order, across words and levels, flushed once at the end.
        for t in (0..grid.count()).rev().chain(0..grid.count()) {
            for l in 0..BIT_LEVELS {
                if marked(t, l) {
                    marks.mark(&bits, t, l);
                }
            }
        }
        marks.flush(&bits);
        for t in 0..grid.count() {
            for l in 0..BIT_LEVELS {
                assert_eq!(bits.has(t, l), marked(t, l), "tile {t} level {l}");
            }
        }
        bits.reset(grid, 0b101);
        for l in 0..BIT_LEVELS {
            assert_eq!(bits.all_have(grid, l), l == 0 || l == 2, "level {l}");
        }
        // The tiles past the grid keep no bit.
        assert!(!bits.has(grid.count(), 0));
        assert!(!bits.has(grid.count() + 6, 2));
    }

    #[test]
    fn a_run_sets_the_bits_of_its_source_at_any_offset_and_any_says_so() {
        let grid = Tiles { x: 70, y: 9 };
        let src: [u64; 3] = [0x8000_0000_0000_0001 | 0x0f0f_0000, u64::MAX, 0x5];
        for (at, n) in [
            (0, 70),
            (3, 70),
            (63, 2),
            (64, 130),
            (5, 129),
            (200, 1),
            (490, 140),
        ] {
            let bits = TileBits::new(grid.count() + 100);
            // Bits of other levels, and past the grid, are not `any`'s.
            bits.set_run(0, 0, &[u64::MAX; 10], 630);
            bits.set_run(2, 0, &[u64::MAX; 10], 630);
            bits.set_run(1, 630, &[u64::MAX], 64);
            assert!(!bits.any(grid, 1));
            bits.set_run(1, at, &src, n);
            for t in 0..grid.count() {
                let k = t.wrapping_sub(at);
                let want = t >= at && k < n && src[k / 64] >> (k % 64) & 1 == 1;
                assert_eq!(bits.has(t, 1), want, "run at {at} of {n}: tile {t}");
                assert!(bits.has(t, 0) && bits.has(t, 2), "another level");
            }
            assert!(bits.any(grid, 1));
        }
    }

    #[test]
    fn the_store_is_row_major_with_rows_on_cache_lines() {
        let cap = Tiles { x: 5, y: 3 };
        let mut store = SampleStore::new(cap);
        let (w, h) = (cap.x * TILE, cap.y * TILE);
        let base = store.data.as_ptr() as usize;
        let out = store.writer();
        for j in 0..h {
            // A tile row is 256 bytes, whole cache lines (the allocation
            // has the 16-byte alignment every allocator here gives).
            assert_eq!((base + out.index(0, j) * 16) % 64, 0, "row {j}");
            for i in 0..w {
                assert_eq!(out.index(i, j), out.index(0, j) + i as usize);
                out.write(out.index(i, j), [i as f32, j as f32, 0.0, 1.0]);
            }
        }
        for j in 0..h {
            for i in 0..w {
                assert_eq!(store.get(i, j), [i as f32, j as f32, 0.0, 1.0]);
            }
            assert_eq!(
                store.tile_row(1, j / TILE, j % TILE)[3],
                [19.0, j as f32, 0.0, 1.0]
            );
        }
    }

    #[test]
    fn the_cell_division_is_exact_over_every_pixel_coordinate() {
        for d in (1..=64).chain([81, 1000, 16383, 65535]) {
            let cell = CellDiv::new(d);
            for x in 0..1u32 << 16 {
                assert_eq!(cell.of(x), (x / d) as usize, "{x} / {d}");
            }
        }
    }

    #[test]
    fn a_block_frame_s_cell_is_the_odd_part_of_its_block() {
        let cells: Vec<u32> = (1..=9).map(cell_of).collect();
        assert_eq!(cells, [1, 1, 3, 1, 5, 3, 7, 1, 9]);
        // A run of p and the runs of 2p and 4p it builds on share it.
        for p in 1..=9 {
            assert_eq!(cell_of(2 * p), cell_of(p));
            assert_eq!(cell_of(4 * p), cell_of(p));
        }
    }

    #[test]
    fn on_a_cell_grid_every_grid_pixel_has_a_slot_of_its_own_on_line_aligned_rows() {
        let cap = Tiles { x: 7, y: 4 };
        let (w, h) = (cap.x * TILE, cap.y * TILE);
        for cell in [1, 3, 5, 7, 9] {
            let mut store = SampleStore::new(cap);
            store.set_cell(cell);
            let base = store.data.as_ptr() as usize;
            let len = store.data.len();
            let out = store.writer();
            let mut seen = std::collections::HashSet::new();
            for j in (0..h).step_by(cell as usize) {
                assert_eq!((base + out.index(0, j) * 16) % 64, 0, "cell {cell} row {j}");
                for i in (0..w).step_by(cell as usize) {
                    let k = out.index(i, j);
                    assert!(k < len && seen.insert(k), "cell {cell} pixel ({i}, {j})");
                    out.write(k, [i as f32, j as f32, cell as f32, 1.0]);
                }
            }
            for j in (0..h).step_by(cell as usize) {
                for i in (0..w).step_by(cell as usize) {
                    assert_eq!(store.get(i, j), [i as f32, j as f32, cell as f32, 1.0]);
                }
            }
        }
    }
}
