//! Where samples live between frames: the tile grid, the tile-major sample
//! store, the per-tile record of the levels traced, and what those hold.
//!
//! The store is tile-major on the renderer's capacity grid, so a tile's 256
//! samples are one contiguous chunk and workers on different tiles never
//! share a cache line; the image is bit-identical whatever the thread count.
//! The tile bits and the face bins are indexed on the *frame's* tile grid
//! ([`Tiles::of`] its size): [`Tiles::index`] and [`Tiles::coords`] are the
//! one mapping between a tile's number and its position.

use super::camera::View;
use super::types::{OpticsKind, Quantity, Scene};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU8, Ordering};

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

    /// Where the samples of tile `(tx, ty)` start in a tile-major store of
    /// this grid.
    #[inline(always)]
    pub(crate) fn sample_base(self, tx: u32, ty: u32) -> usize {
        self.index(tx, ty) * TILE_PX
    }

    /// Where pixel `(i, j)`'s sample lives in a tile-major store of this
    /// grid.
    #[inline(always)]
    pub(crate) fn sample_index(self, i: u32, j: u32) -> usize {
        self.sample_base(i / TILE, j / TILE) + ((j % TILE) * TILE + (i % TILE)) as usize
    }

    /// The position of tile number `tile`.
    #[inline(always)]
    pub(crate) fn coords(self, tile: usize) -> (u32, u32) {
        (tile as u32 % self.x, tile as u32 / self.x)
    }
}

/// The traced samples, tile-major on the capacity grid.
pub(crate) struct SampleStore {
    data: Vec<[f32; 4]>,
    tiles: Tiles,
}

impl SampleStore {
    /// A store for images up to `capacity` tiles.
    pub(crate) fn new(capacity: Tiles) -> SampleStore {
        SampleStore {
            data: vec![[0.0; 4]; capacity.count() * TILE_PX],
            tiles: capacity,
        }
    }

    /// Where the samples of tile `(tx, ty)` start.
    #[inline(always)]
    pub(crate) fn tile_base(&self, tx: u32, ty: u32) -> usize {
        self.tiles.sample_base(tx, ty)
    }

    /// Where pixel `(i, j)`'s sample lives.
    #[inline]
    pub(crate) fn index(&self, i: u32, j: u32) -> usize {
        self.tiles.sample_index(i, j)
    }

    /// The samples of row `r` (in `0..TILE`) of tile `(tx, ty)`.
    #[inline]
    pub(crate) fn tile_row(&self, tx: u32, ty: u32, r: u32) -> &[[f32; 4]] {
        let b = self.tile_base(tx, ty) + (r * TILE) as usize;
        &self.data[b..b + TILE as usize]
    }

    /// The sample at pixel `(i, j)`.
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
            tiles: self.tiles,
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
    tiles: Tiles,
    _store: PhantomData<&'a mut SampleStore>,
}

// SAFETY: see the type's doc: writes are to disjoint elements, reads of
// elements nobody writes, and the store is borrowed mutably for as long as
// the writer lives.
unsafe impl Sync for SharedOut<'_> {}
unsafe impl Send for SharedOut<'_> {}

impl SharedOut<'_> {
    /// Where the samples of tile `(tx, ty)` start ([`SampleStore::tile_base`]).
    #[inline(always)]
    pub(crate) fn tile_base(&self, tx: u32, ty: u32) -> usize {
        self.tiles.sample_base(tx, ty)
    }

    /// Where pixel `(i, j)`'s sample lives ([`SampleStore::index`]).
    #[inline]
    pub(crate) fn index(&self, i: u32, j: u32) -> usize {
        self.tiles.sample_index(i, j)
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

/// Per tile of the frame's grid, the levels of the frame's plan traced, one
/// bit per level.
pub(crate) struct TileBits(Vec<AtomicU8>);

impl TileBits {
    /// Bits for up to `n` tiles.
    pub(crate) fn new(n: usize) -> TileBits {
        TileBits((0..n).map(|_| AtomicU8::new(0)).collect())
    }

    /// Set the bits of every tile of `tiles` to `levels` (a mask).
    pub(crate) fn reset(&self, tiles: Tiles, levels: u8) {
        for t in &self.0[..tiles.count()] {
            t.store(levels, Ordering::Relaxed);
        }
    }

    /// Whether tile `tile` has traced level `level`.
    #[inline]
    pub(crate) fn has(&self, tile: usize, level: usize) -> bool {
        self.0[tile].load(Ordering::Relaxed) & (1u8 << level) != 0
    }

    /// Record that tile `tile` has traced level `level`.
    #[inline]
    pub(crate) fn mark(&self, tile: usize, level: usize) {
        self.0[tile].fetch_or(1u8 << level, Ordering::Relaxed);
    }

    /// Whether every tile of `tiles` has traced level `level`.
    pub(crate) fn all_have(&self, tiles: Tiles, level: usize) -> bool {
        (0..tiles.count()).all(|t| self.has(t, level))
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
