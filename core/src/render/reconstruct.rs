//! Rebuilding the full image from a grid of samples, and filling the tiles
//! a cut block anytime frame left unfinished.
//!
//! Nearest gives each pixel the closest sample (the paper's duplication,
//! centred on the samples); bilinear blends the four samples around the
//! pixel on premultiplied values. Beyond the last sample row or column the
//! nearest edge sample holds. With `step = 1` both are the identity, so a
//! block 1 frame is the exact frame bit for bit.
//!
//! ## Why it looks like this
//! This is the one pass over every pixel of a frame, so its cost per pixel
//! is the frame's `c`:
//! - It writes straight into what is asked for ([`Target`]): the raw
//!   `(C, A)` image, the 8-bit display image over the background, or both,
//!   each pixel's display value made from the same `f32` value the raw
//!   image holds, so the two agree bit for bit with
//!   [`display8`](super::metrics::display8) of the raw image. The kind of
//!   target and of reconstruction is decided once per frame; each row then
//!   runs straight (generic over the row's [`Row`] writer).
//! - Rows are independent and rebuilt in parallel, each walking the store's
//!   tiles left to right; `step = 1` copies the tile's row. Bilinear rows
//!   go a *band* at a time: the `q` rows between two sample rows share
//!   their four samples per interval and, per pixel, the top and bottom
//!   blends, so a band computes those once per tile column (in registers,
//!   16 pixels) and each of its rows adds its `fy` share: two operations
//!   a pixel for the blend instead of seven, the same operations on the
//!   same values, so the same bits.
//! - Each pixel stays in a register ([`Px`]) from the sample loads through
//!   the blend to the 8-bit (or raw) store: on x86-64 the blend and the
//!   display value are SSE2 operations on the four channels at once,
//!   operation for operation the scalar `f32` arithmetic of `blend` and
//!   [`display_rgba8`] (no fused multiply-add, the same roundings), so the
//!   image is the same bit for bit. A sample interval's pixels are written
//!   as one span (one bounds check, a slice walk), their fractions read
//!   from a per-row table of splatted weights. The band's display rows go
//!   four pixels at a time, channel-major ([`Quad`], `px.rs`): its top and
//!   bottom blends are transposed once per tile column, and every row
//!   blends and converts four pixels per channel register.
//! - A *blank* tile ([`blank_tiles`]), one whose every pixel reads only
//!   samples of tiles no ray could enter, is filled with the empty ray's
//!   value, a run of them along a row in one fill (of 32-bit words for
//!   the display image): a frame of empty screen costs a memory fill. The
//!   blank tiles themselves are two sliding-window passes over the tile
//!   grid, a few steps per tile whatever the reach.
//! - A blank tile that the images already hold blank ([`Rebuild::held`]:
//!   the last rebuild left it blank, for the same size, output and empty
//!   value, and nothing has written the images since) is not written at
//!   all: a frame of empty screen that stays empty costs no memory
//!   traffic, which at 1920x1080 (an 8 MB display image) is most of it.
//! - The bilinear weights of a row are computed once per row, not per
//!   tile.

#[cfg(target_arch = "x86_64")]
use super::cpu::Avx2;
use super::cpu::Isa;
use super::metrics::display_rgba8;
#[cfg(target_arch = "x86_64")]
use super::px::Oct;
use super::px::{Px, Quad};
use super::store::{SampleStore, TileBits, Tiles, TILE};
use super::types::Reconstruct;

/// The bilinear blend of the samples `[a, b, c, d]` (`a`, `b` the top row,
/// left to right) at fractions `fx`, `fy`, on premultiplied values.
#[inline]
fn blend([a, b, c, d]: [[f32; 4]; 4], fx: f32, fy: f32) -> [f32; 4] {
    let mut o = [0.0f32; 4];
    for ch in 0..4 {
        let top = a[ch] + (b[ch] - a[ch]) * fx;
        let bot = c[ch] + (d[ch] - c[ch]) * fx;
        o[ch] = top + (bot - top) * fy;
    }
    o
}

/// After a cut block anytime frame of a `w x h` image: in every tile whose
/// level `level` was not traced, set the `p`-grid samples off the `2p` grid
/// by bilinear interpolation of the `2p` grid, which must be complete. Past
/// the last `2p` row or column the nearest one holds.
///
/// Tiles are filled in parallel (call inside the renderer's pool): the fill
/// reads only `2p`-grid samples and writes only samples off that grid, so
/// no sample is both read and written, and each is computed as the serial
/// fill would, bit for bit, whatever the thread count. It is the work that
/// follows a frame's deadline, so it must be short.
pub(crate) fn fill_unfinished_tiles(
    store: &mut SampleStore,
    bits: &TileBits,
    (w, h): (u32, u32),
    p: u32,
    level: usize,
) {
    use rayon::prelude::*;
    let q = 2 * p;
    let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
    // The tile bits are numbered on the frame's tile grid, like the items
    // that set them (not on the store's capacity grid).
    let tiles = Tiles::of(w, h);
    let out = store.writer();
    let get = |i: u32, j: u32| out.read(out.index(i, j));
    (0..tiles.count()).into_par_iter().for_each(|tile| {
        if bits.has(tile, level) {
            return;
        }
        let (tx, ty) = tiles.coords(tile);
        let (x0, y0) = (tx * TILE, ty * TILE);
        let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
        for j in (y0.div_ceil(p) * p..y1).step_by(p as usize) {
            let j0 = (j / q * q).min(last_j);
            let j1 = (j0 + q).min(last_j);
            let fy = if j1 > j0 && j > j0 { 0.5 } else { 0.0 };
            for i in (x0.div_ceil(p) * p..x1).step_by(p as usize) {
                if i % q == 0 && j % q == 0 {
                    continue;
                }
                let i0 = (i / q * q).min(last_i);
                let i1 = (i0 + q).min(last_i);
                let fx = if i1 > i0 && i > i0 { 0.5 } else { 0.0 };
                let corners = [get(i0, j0), get(i1, j0), get(i0, j1), get(i1, j1)];
                out.write(out.index(i, j), blend(corners, fx, fy));
            }
        }
    });
}

/// Where a frame's reconstruction writes: row-major images of the frame's
/// size.
pub(crate) enum Target<'a> {
    /// The raw `(C, A)` image.
    Raw(&'a mut [[f32; 4]]),
    /// The 8-bit display image over the background.
    Display(&'a mut [[u8; 4]], [f32; 3]),
    /// Both.
    Both(&'a mut [[f32; 4]], &'a mut [[u8; 4]], [f32; 3]),
}

/// One row of a [`Target`].
trait Row {
    /// Pixel `i` is `v`.
    fn put(&mut self, i: usize, v: Px);
    /// Pixels from `lo` on are `vals`, in order (as far as the row goes).
    fn span(&mut self, lo: usize, vals: impl Iterator<Item = Px>);
    /// Pixels `lo..hi` are the empty ray's value.
    fn blank(&mut self, lo: usize, hi: usize);
    /// A band's top and bottom blends of one tile column, packed as
    /// [`Row::band_span`] reads them (made once per column and band).
    type Cols: Copy;
    /// Pack the column's blends (its first pixels, up to [`TILE`]).
    fn pack(&self, top: &[Px; TILE as usize], diff: &[Px; TILE as usize]) -> Self::Cols;
    /// A band's row from `lo` on: pixel `l` is `top[l] + diff[l] fy`;
    /// `cols` holds the same `(top, diff)`, packed by [`Row::pack`].
    #[inline(always)]
    fn band_span(&mut self, lo: usize, top: &[Px], diff: &[Px], _cols: &Self::Cols, fy: Px) {
        self.span(lo, top.iter().zip(diff).map(|(&t, &d)| t.lerp(d, fy)));
    }
}

struct RawRow<'r> {
    px: &'r mut [[f32; 4]],
    empty: [f32; 4],
}

impl Row for RawRow<'_> {
    type Cols = ();
    #[inline(always)]
    fn pack(&self, _: &[Px; TILE as usize], _: &[Px; TILE as usize]) {}
    #[inline(always)]
    fn put(&mut self, i: usize, v: Px) {
        if let Some(p) = self.px.get_mut(i) {
            v.store(p);
        }
    }
    #[inline(always)]
    fn span(&mut self, lo: usize, vals: impl Iterator<Item = Px>) {
        let px = self.px.get_mut(lo..).unwrap_or_default();
        for (p, v) in px.iter_mut().zip(vals) {
            v.store(p);
        }
    }
    #[inline(always)]
    fn blank(&mut self, lo: usize, hi: usize) {
        self.px[lo..hi].fill(self.empty);
    }
}

struct DisplayRow<'r> {
    px: &'r mut [[u8; 4]],
    /// The background, 0 in the alpha lane.
    bg: Px,
    /// Four of it.
    bg4: Quad,
    empty: [u8; 4],
}

impl Row for DisplayRow<'_> {
    #[inline(always)]
    fn put(&mut self, i: usize, v: Px) {
        if let Some(p) = self.px.get_mut(i) {
            *p = v.display(self.bg);
        }
    }
    #[inline(always)]
    fn span(&mut self, lo: usize, vals: impl Iterator<Item = Px>) {
        let px = self.px.get_mut(lo..).unwrap_or_default();
        for (p, v) in px.iter_mut().zip(vals) {
            *p = v.display(self.bg);
        }
    }
    type Cols = [(Quad, Quad); TILE as usize / 4];
    #[inline(always)]
    fn pack(&self, top: &[Px; TILE as usize], diff: &[Px; TILE as usize]) -> Self::Cols {
        quads(top, diff)
    }
    #[inline(always)]
    fn band_span(&mut self, lo: usize, top: &[Px], diff: &[Px], cols: &Self::Cols, fy: Px) {
        let n = top.len().min(diff.len());
        let Some(px) = self.px.get_mut(lo..lo + n) else {
            return;
        };
        // Four pixels at a time, channel-major (`px.rs`), then the rest
        // one by one: the same operations on the same values either way.
        let mut chunks = px.chunks_exact_mut(4);
        for (o, &(t, d)) in (&mut chunks).zip(cols) {
            if let Ok(o) = <&mut [[u8; 4]; 4]>::try_from(o) {
                t.lerp(d, fy).display(&self.bg4, o);
            }
        }
        let done = n - chunks.into_remainder().len();
        display_each(&mut px[done..], &top[done..], &diff[done..], fy, self.bg);
    }
    #[inline(always)]
    fn blank(&mut self, lo: usize, hi: usize) {
        // As 32-bit words, which the compiler fills with vector stores.
        // SAFETY: a `[u8; 4]` and a `u32` have the same size and every bit
        // pattern is a valid `u32`; `align_to_mut` gives the aligned middle
        // and the (whole-pixel) unaligned ends.
        let (head, mid, tail) = unsafe { self.px[lo..hi].align_to_mut::<u32>() };
        mid.fill(u32::from_ne_bytes(self.empty));
        head.fill(self.empty);
        tail.fill(self.empty);
    }
}

/// A band column's blends as four quads (`top`, `diff` transposed four
/// pixels at a time).
#[inline(always)]
fn quads(
    top: &[Px; TILE as usize],
    diff: &[Px; TILE as usize],
) -> [(Quad, Quad); TILE as usize / 4] {
    let four = |a: &[Px; TILE as usize], k: usize| {
        Quad::from_pixels(&[a[k], a[k + 1], a[k + 2], a[k + 3]])
    };
    // Written out, not an array `map`, which stayed a call a tile column.
    let q = |k: usize| (four(top, 4 * k), four(diff, 4 * k));
    [q(0), q(1), q(2), q(3)]
}

/// The band row's pixels `px` one by one (`top[l] + diff[l] fy` over
/// `bg`), where no whole quad or oct is left.
#[inline(always)]
fn display_each(px: &mut [[u8; 4]], top: &[Px], diff: &[Px], fy: Px, bg: Px) {
    for ((o, &t), &d) in px.iter_mut().zip(top).zip(diff) {
        *o = t.lerp(d, fy).display(bg);
    }
}

/// A display row whose band rows go eight pixels at a time ([`Oct`]); the
/// rest as [`DisplayRow`]. Made only with the [`Avx2`] token.
#[cfg(target_arch = "x86_64")]
struct OctRow<'r> {
    row: DisplayRow<'r>,
    /// Eight of the background.
    bg8: Oct,
    /// The proof that the CPU runs AVX2.
    _cpu: Avx2,
}

#[cfg(target_arch = "x86_64")]
impl Row for OctRow<'_> {
    #[inline(always)]
    fn put(&mut self, i: usize, v: Px) {
        self.row.put(i, v);
    }
    #[inline(always)]
    fn span(&mut self, lo: usize, vals: impl Iterator<Item = Px>) {
        self.row.span(lo, vals);
    }
    #[inline(always)]
    fn blank(&mut self, lo: usize, hi: usize) {
        self.row.blank(lo, hi);
    }
    type Cols = [(Oct, Oct); TILE as usize / 8];
    #[inline(always)]
    fn pack(&self, top: &[Px; TILE as usize], diff: &[Px; TILE as usize]) -> Self::Cols {
        let q = quads(top, diff);
        // SAFETY: the row holds the token, so the CPU runs AVX2. Written out,
        // not an array `map`: its closure, a function of its own without
        // AVX, kept `from_quads` a call and the pairs copies through memory
        // (3% of a block 9 frame's instructions).
        unsafe {
            [
                (
                    Oct::from_quads(&q[0].0, &q[1].0),
                    Oct::from_quads(&q[0].1, &q[1].1),
                ),
                (
                    Oct::from_quads(&q[2].0, &q[3].0),
                    Oct::from_quads(&q[2].1, &q[3].1),
                ),
            ]
        }
    }
    #[inline(always)]
    fn band_span(&mut self, lo: usize, top: &[Px], diff: &[Px], cols: &Self::Cols, fy: Px) {
        let n = top.len().min(diff.len());
        let Some(px) = self.row.px.get_mut(lo..lo + n) else {
            return;
        };
        let mut chunks = px.chunks_exact_mut(8);
        for (o, &(t, d)) in (&mut chunks).zip(cols) {
            if let Ok(o) = <&mut [[u8; 4]; 8]>::try_from(o) {
                // SAFETY: the row holds the token, so the CPU runs AVX2.
                unsafe { t.lerp(d, fy).display(&self.bg8, o) };
            }
        }
        let done = n - chunks.into_remainder().len();
        display_each(
            &mut px[done..],
            &top[done..],
            &diff[done..],
            fy,
            self.row.bg,
        );
    }
}

struct BothRow<'r>(RawRow<'r>, DisplayRow<'r>);

impl Row for BothRow<'_> {
    type Cols = ();
    #[inline(always)]
    fn pack(&self, _: &[Px; TILE as usize], _: &[Px; TILE as usize]) {}
    #[inline(always)]
    fn put(&mut self, i: usize, v: Px) {
        self.0.put(i, v);
        self.1.put(i, v);
    }
    #[inline(always)]
    fn span(&mut self, lo: usize, vals: impl Iterator<Item = Px>) {
        let raw = self.0.px.get_mut(lo..).unwrap_or_default();
        let disp = self.1.px.get_mut(lo..).unwrap_or_default();
        for ((r, d), v) in raw.iter_mut().zip(disp.iter_mut()).zip(vals) {
            v.store(r);
            *d = v.display(self.1.bg);
        }
    }
    #[inline(always)]
    fn blank(&mut self, lo: usize, hi: usize) {
        self.0.blank(lo, hi);
        self.1.blank(lo, hi);
    }
}

/// The tiles of the frame's grid whose pixels are all the empty ray's
/// value: `blank[t]` when no tile within `reach` pixels of tile `t` (in
/// either direction, on either axis) can be entered by a ray, `empty(t)`
/// saying which cannot. `reach` is how far a pixel's value may come from:
/// the reconstruction's spacing, or for a cut frame whose unfinished tiles
/// were filled from the coarser grids, the sum of the three spacings. `tmp`
/// is scratch of the same length.
pub(crate) fn blank_tiles(
    tiles: Tiles,
    reach: u32,
    empty: impl Fn(usize) -> bool,
    tmp: &mut [bool],
    blank: &mut [bool],
) {
    let r = reach.div_ceil(TILE) as usize;
    let (nx, ny) = (tiles.x as usize, tiles.y as usize);
    for (t, b) in blank[..nx * ny].iter_mut().enumerate() {
        *b = empty(t);
    }
    // Along the rows, then down the columns of that: a tile is blank when
    // its window holds no tile that is not.
    for y in 0..ny {
        dilate(nx, r, |x| blank[y * nx + x], |x, v| tmp[y * nx + x] = v);
    }
    for x in 0..nx {
        dilate(ny, r, |y| tmp[y * nx + x], |y, v| blank[y * nx + x] = v);
    }
}

/// Over `n` cells, `set(i, true)` exactly when every cell within `r` of
/// `i` is `clear`: a sliding count of the cells that are not, one step per
/// cell whatever `r`.
#[inline]
fn dilate(n: usize, r: usize, clear: impl Fn(usize) -> bool, mut set: impl FnMut(usize, bool)) {
    let full = |i: usize| usize::from(!clear(i));
    let mut count: usize = (0..=r.min(n - 1)).map(full).sum();
    for i in 0..n {
        set(i, count == 0);
        if i + r + 1 < n {
            count += full(i + r + 1);
        }
        if i >= r {
            count -= full(i - r);
        }
    }
}

/// How a frame is rebuilt: from the samples on the `step` grid, by
/// `recon`, with the tiles `blank` says are blank ([`blank_tiles`], on
/// the frame's tile grid) given the empty ray's value `empty`.
#[derive(Clone, Copy)]
pub(crate) struct Rebuild<'b> {
    pub(crate) step: u32,
    pub(crate) recon: Reconstruct,
    pub(crate) blank: &'b [bool],
    pub(crate) empty: [f32; 4],
    /// Per tile, whether the target images already hold it blank with
    /// `empty` (so a blank tile there is left as it is); `None`: nothing
    /// is known, every blank tile is filled.
    pub(crate) held: Option<&'b [bool]>,
    /// What the display image's bands are rebuilt with.
    pub(crate) isa: Isa,
}

/// Rebuild the `w x h` image into `target` (call inside the renderer's
/// pool).
pub(crate) fn reconstruct(store: &SampleStore, target: Target, (w, h): (u32, u32), how: Rebuild) {
    use rayon::prelude::*;
    let n = (w * h) as usize;
    let dims = (w, h);
    let w = w as usize;
    let empty = how.empty;
    // Bilinear rows are rebuilt a band of `q` rows at a time (the rows
    // between two sample rows, which share their samples); the others a
    // row at a time.
    let band = if banded(how) { how.step as usize } else { 1 };
    let rows = band * w;
    let bg4 = |bg: [f32; 3]| Px::load(&[bg[0], bg[1], bg[2], 0.0]);
    match target {
        Target::Raw(raw) => raw[..n]
            .par_chunks_mut(rows)
            .enumerate()
            .for_each(|(b, px)| share(store, how, dims, b * band, RawRow { px, empty })),
        Target::Display(disp, bg) => {
            let empty = display_rgba8(empty, bg);
            let bg = bg4(bg);
            let display = |px| {
                let bg4 = Quad::from_pixels(&[bg; 4]);
                DisplayRow { px, bg, bg4, empty }
            };
            match how.isa {
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2(cpu) if band > 1 => {
                    disp[..n]
                        .par_chunks_mut(rows)
                        .enumerate()
                        .for_each(|(b, px)| {
                            let row = display(px);
                            // SAFETY: the token says the CPU runs AVX2.
                            let bg8 = unsafe { Oct::from_quads(&row.bg4, &row.bg4) };
                            let out = OctRow {
                                row,
                                bg8,
                                _cpu: cpu,
                            };
                            band_avx2(cpu, store, how, dims, b * band, out);
                        })
                }
                _ => disp[..n]
                    .par_chunks_mut(rows)
                    .enumerate()
                    .for_each(|(b, px)| share(store, how, dims, b * band, display(px))),
            }
        }
        Target::Both(raw, disp, bg) => {
            let empty8 = display_rgba8(empty, bg);
            let bg = bg4(bg);
            raw[..n]
                .par_chunks_mut(rows)
                .zip(disp[..n].par_chunks_mut(rows))
                .enumerate()
                .for_each(|(b, (a, d))| {
                    let out = BothRow(
                        RawRow { px: a, empty },
                        DisplayRow {
                            px: d,
                            bg,
                            bg4: Quad::from_pixels(&[bg; 4]),
                            empty: empty8,
                        },
                    );
                    share(store, how, dims, b * band, out);
                })
        }
    }
}

/// Whether `how` is rebuilt in bands ([`band`]).
fn banded(how: Rebuild) -> bool {
    how.recon == Reconstruct::Bilinear && how.step > 1 && how.step as usize <= FX_TABLE
}

/// One task's rows, from row `j` (`out` holds them, row after row): a
/// band, or a single row.
#[inline(always)]
fn share<R: Row>(store: &SampleStore, how: Rebuild, (w, h): (u32, u32), j: usize, mut out: R) {
    if banded(how) {
        band(store, how, (w, h), j as u32, &mut out);
    } else {
        row(store, how, (w, h), j as u32, &mut out);
    }
}

/// [`band`] compiled for AVX2, so that its [`Oct`] operations are inlined
/// (an [`OctRow`]'s band).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn band_avx2(
    cpu: Avx2,
    store: &SampleStore,
    how: Rebuild,
    dims: (u32, u32),
    j: usize,
    out: OctRow,
) {
    #[target_feature(enable = "avx2")]
    fn run(store: &SampleStore, how: Rebuild, dims: (u32, u32), j: usize, mut out: OctRow) {
        band(store, how, dims, j as u32, &mut out);
    }
    let Avx2 { .. } = cpu;
    // SAFETY: the token says the CPU runs AVX2.
    unsafe { run(store, how, dims, j, out) }
}

/// The pixels from `i` up to the next sample column (at most `x1`) between
/// sample rows `j0` and `j1`: they share four samples, loaded once, kept as
/// the left ones and their differences to the right ones (`i1 == i0` in the
/// last column). The band and the row rebuild read them alike.
#[derive(Clone, Copy)]
struct Interval {
    i0: u32,
    i1: u32,
    end: u32,
    a: Px,
    ab: Px,
    c: Px,
    cd: Px,
}

impl Interval {
    #[inline(always)]
    fn at(store: &SampleStore, i: u32, q: u32, x1: u32, last_i: u32, j0: u32, j1: u32) -> Self {
        let i0 = i / q * q;
        let i1 = (i0 + q).min(last_i);
        let a = Px::load(&store.get(i0, j0));
        let c = Px::load(&store.get(i0, j1));
        Interval {
            i0,
            i1,
            end: (i0 + q).min(x1),
            a,
            ab: Px::load(&store.get(i1, j0)).sub(a),
            c,
            cd: Px::load(&store.get(i1, j1)).sub(c),
        }
    }

    /// The last sample column: no right samples, `fx = 0` throughout.
    #[inline(always)]
    fn last(&self) -> bool {
        self.i1 == self.i0
    }

    /// The blend along the top sample row at `fx`.
    #[inline(always)]
    fn top(&self, fx: Px) -> Px {
        self.a.lerp(self.ab, fx)
    }

    /// The blend along the bottom sample row at `fx`.
    #[inline(always)]
    fn bottom(&self, fx: Px) -> Px {
        self.c.lerp(self.cd, fx)
    }
}

/// The bilinear rows `j0..j0 + q` (`j0` on the sample grid, `q <=
/// FX_TABLE`) into `out`, which holds them row after row, tile column by
/// tile column: the rows share their samples
/// `j0` and `j1`, so per pixel the top and bottom blends and their
/// difference are computed once for the band, and each row adds its `fy`
/// share (operation for operation the per-row blend, so bit for bit
/// `blend`). A band spans at most two tile rows; a tile of a row that
/// is blank is filled (or left, when held) as in [`row`].
#[inline(always)]
fn band<R: Row>(store: &SampleStore, how: Rebuild, (w, h): (u32, u32), j0: u32, out: &mut R) {
    let q = how.step;
    let tiles = Tiles::of(w, h);
    let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
    let j1 = (j0 + q).min(last_j);
    let rows = q.min(h - j0);
    let mut fxs = [Px::splat(0.0); FX_TABLE];
    for (k, f) in fxs.iter_mut().enumerate().take(q as usize) {
        *f = Px::splat(k as f32 / q as f32);
    }
    // Each row's `fy`, as `row` computes it.
    let mut fys = [Px::splat(0.0); FX_TABLE];
    if j1 > j0 {
        for (r, f) in fys.iter_mut().enumerate().take(rows as usize) {
            *f = Px::splat(r as f32 / q as f32);
        }
    }
    // The band's rows lie in at most two tile rows (`q <= TILE`): `ta`,
    // and `tb` from row `split` on. Their blank and held bits, per column.
    let (ta, tb) = (j0 / TILE, (j0 + rows - 1) / TILE);
    let split = (ta + 1) * TILE;
    let trow = |t: u32| {
        let b = tiles.index(0, t);
        b..b + tiles.x as usize
    };
    let (blank_a, blank_b) = (&how.blank[trow(ta)], &how.blank[trow(tb)]);
    let held = how.held.map(|hd| (&hd[trow(ta)], &hd[trow(tb)]));
    let mut top = [Px::splat(0.0); TILE as usize];
    let mut diff = [Px::splat(0.0); TILE as usize];
    let mut cols = out.pack(&top, &diff);
    for tx in 0..tiles.x {
        let (x0, x1) = (tx * TILE, ((tx + 1) * TILE).min(w));
        let t = tx as usize;
        let (ba, bb) = (blank_a[t], blank_b[t]);
        let (ha, hb) = held.map_or((false, false), |(a, b)| (a[t], b[t]));
        if ba && bb && ha && hb {
            // Every row of the column blank, and held so: nothing to write.
            continue;
        }
        // Blank rows of the column: filled unless held, never blended.
        let traced = !ba || !bb;
        if traced {
            // The band's top and bottom blends, pixel by pixel.
            let mut i = x0;
            while i < x1 {
                let s = Interval::at(store, i, q, x1, last_i, j0, j1);
                for x in i..s.end {
                    let k = (x - s.i0) as usize;
                    let fx = if s.last() { Px::splat(0.0) } else { fxs[k] };
                    let t = s.top(fx);
                    let l = (x - x0) as usize;
                    top[l] = t;
                    diff[l] = s.bottom(fx).sub(t);
                }
                i = s.end;
            }
            cols = out.pack(&top, &diff);
        }
        let n = (x1 - x0) as usize;
        for r in 0..rows {
            let j = j0 + r;
            // Where the row's pixel `x0` is in `out`.
            let at = (r * w + x0) as usize;
            let (blank, held) = if j < split { (ba, ha) } else { (bb, hb) };
            if blank {
                if !held {
                    out.blank(at, at + n);
                }
                continue;
            }
            let fy = fys[r as usize];
            out.band_span(at, &top[..n], &diff[..n], &cols, fy);
        }
    }
}

/// Spacings up to this have their bilinear fractions tabled per row (the
/// modes' spacings are at most 9).
const FX_TABLE: usize = 16;

/// Row `j` of the `w x h` image, tile by tile; a run of blank tiles is one
/// fill, and the row's bilinear weights are computed once.
#[inline(always)]
fn row<R: Row>(store: &SampleStore, how: Rebuild, (w, h): (u32, u32), j: u32, out: &mut R) {
    let q = how.step;
    let tiles = Tiles::of(w, h);
    let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
    let ty = j / TILE;
    let base = tiles.index(0, ty);
    let blank = &how.blank[base..base + tiles.x as usize];
    let held = |tx: u32| how.held.is_some_and(|h| h[base + tx as usize]);
    // The row's samples and weights (bilinear): `j <= h - 1`, so
    // `j / q * q <= last_j`: no clamp.
    let j0 = j / q * q;
    let j1 = (j0 + q).min(last_j);
    let fy = if j1 > j0 {
        (j - j0) as f32 / q as f32
    } else {
        0.0
    };
    // `fx` of the pixel `k` past its sample column, as `blend` computes
    // it (`k / q`), without a division per pixel.
    let mut fxs = [Px::splat(0.0); FX_TABLE];
    let tabled = q as usize <= FX_TABLE;
    if q > 1 && how.recon == Reconstruct::Bilinear && tabled {
        for (k, f) in fxs.iter_mut().enumerate().take(q as usize) {
            *f = Px::splat(k as f32 / q as f32);
        }
    }
    let fy = Px::splat(fy);
    let mut tx = 0;
    while tx < tiles.x {
        if blank[tx as usize] {
            // A run of blank tiles that the images hold blank already, or
            // a run to fill.
            let (first, kept) = (tx, held(tx));
            while tx < tiles.x && blank[tx as usize] && held(tx) == kept {
                tx += 1;
            }
            if !kept {
                out.blank((first * TILE) as usize, (tx * TILE).min(w) as usize);
            }
            continue;
        }
        let (x0, x1) = (tx * TILE, ((tx + 1) * TILE).min(w));
        tx += 1;
        if q == 1 {
            let src = store.tile_row(x0 / TILE, ty, j % TILE);
            let n = (x1 - x0) as usize;
            out.span(x0 as usize, src[..n].iter().map(Px::load));
            continue;
        }
        match how.recon {
            Reconstruct::Nearest => {
                let sj = ((j + q / 2) / q * q).min(last_j);
                for i in x0..x1 {
                    let si = ((i + q / 2) / q * q).min(last_i);
                    out.put(i as usize, Px::load(&store.get(si, sj)));
                }
            }
            Reconstruct::Bilinear => {
                let mut i = x0;
                while i < x1 {
                    // The pixels up to the next sample column share their
                    // four samples, loaded once; each pixel is then blended
                    // and converted in registers, as `blend` computes
                    // it operation for operation.
                    let s = Interval::at(store, i, q, x1, last_i, j0, j1);
                    let blend = |fx: Px| {
                        let top = s.top(fx);
                        top.lerp(s.bottom(fx).sub(top), fy)
                    };
                    let (k0, k1) = ((i - s.i0) as usize, (s.end - s.i0) as usize);
                    let at = s.i0 as usize;
                    if s.last() {
                        // The last column: `fx = 0` throughout.
                        let v = blend(Px::splat(0.0));
                        out.span(at + k0, std::iter::repeat_n(v, k1 - k0));
                    } else if tabled {
                        out.span(at + k0, fxs[k0..k1].iter().map(|&fx| blend(fx)));
                    } else {
                        let fx = |k: usize| Px::splat(k as f32 / q as f32);
                        out.span(at + k0, (k0..k1).map(|k| blend(fx(k))));
                    }
                    i = s.end;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The display image's bands rebuilt four pixels at a time and eight
    /// at a time are the same bit for bit, and both are `display_rgba8` of
    /// the raw image: on sizes whose last tile column is partial (so the
    /// one-by-one tail runs too), at every spacing the bands take, with
    /// samples spread over and beyond `[0, 1]`.
    #[test]
    fn display_bands_in_four_and_eight_lanes_agree_with_the_raw_image() {
        let eight = Isa::detect();
        if eight == Isa::Baseline {
            eprintln!("skipped the eight-lane half: this CPU has no AVX2");
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 1.5 - 0.25
        };
        for (w, h) in [(53u32, 37u32), (40, 40), (16, 9)] {
            let tiles = Tiles::of(w, h);
            let mut store = SampleStore::new(tiles);
            for j in 0..h {
                for i in 0..w {
                    let a = next().clamp(0.0, 1.0);
                    store.set(i, j, [next() * a, next() * a, next() * a, a]);
                }
            }
            let blank = vec![false; tiles.count()];
            let bg = [0.2f32, 0.6, 0.9];
            for q in 2..=9u32 {
                let how = |isa| Rebuild {
                    step: q,
                    recon: Reconstruct::Bilinear,
                    blank: &blank,
                    empty: [0.0; 4],
                    held: None,
                    isa,
                };
                let n = (w * h) as usize;
                let (mut raw, mut both) = (vec![[0.0f32; 4]; n], vec![[0u8; 4]; n]);
                reconstruct(
                    &store,
                    Target::Both(&mut raw, &mut both, bg),
                    (w, h),
                    how(Isa::Baseline),
                );
                let want: Vec<[u8; 4]> = raw.iter().map(|&p| display_rgba8(p, bg)).collect();
                assert_eq!(both, want, "{w}x{h}, q {q}: both");
                for isa in [Isa::Baseline, eight] {
                    let mut disp = vec![[7u8; 4]; n];
                    reconstruct(&store, Target::Display(&mut disp, bg), (w, h), how(isa));
                    assert_eq!(disp, want, "{w}x{h}, q {q}, {isa:?}");
                }
            }
        }
    }

    /// A band spans two tile rows whose blank tiles are held in one and
    /// not the other: the held rows keep what the images hold, the others
    /// are filled, and a traced tile next to them is blended. (Skipping a
    /// band's column on the first tile row's held bit alone leaves the
    /// second row's pixels stale.)
    #[test]
    fn a_band_over_held_and_unheld_blank_tile_rows_fills_only_the_unheld() {
        let (w, h) = (40u32, 40u32);
        let tiles = Tiles::of(w, h);
        let mut store = SampleStore::new(tiles);
        let empty = [0.0f32; 4];
        let lit = [0.25f32, 0.5, 0.75, 1.0];
        for j in 0..h {
            for i in 0..w {
                // Only tile (2, 2) holds anything but the empty value.
                let v = if i >= 32 && j >= 32 { lit } else { empty };
                store.set(i, j, v);
            }
        }
        // Every tile blank but the lit one and its neighbours in reach;
        // the first tile row held, the others not.
        let mut blank = vec![true; tiles.count()];
        for (t, b) in blank.iter_mut().enumerate() {
            let (tx, ty) = (t as u32 % tiles.x, t as u32 / tiles.x);
            *b = tx < 1 || ty < 1;
        }
        let held: Vec<bool> = (0..tiles.count()).map(|t| t < tiles.x as usize).collect();
        let bg = [0.1f32, 0.2, 0.3];
        let stale = [7u8, 7, 7, 7];
        for (q, isa) in [9u32, 5, 3]
            .into_iter()
            .flat_map(|q| [(q, Isa::Baseline), (q, Isa::detect())])
        {
            let mut disp = vec![stale; (w * h) as usize];
            let how = Rebuild {
                step: q,
                recon: Reconstruct::Bilinear,
                blank: &blank,
                empty,
                held: Some(&held),
                isa,
            };
            reconstruct(&store, Target::Display(&mut disp, bg), (w, h), how);
            let (mut raw, mut disp2) = (vec![[0.0f32; 4]; (w * h) as usize], disp.clone());
            let unheld = Rebuild { held: None, ..how };
            reconstruct(
                &store,
                Target::Both(&mut raw, &mut disp2, bg),
                (w, h),
                unheld,
            );
            for j in 0..h {
                for i in 0..w {
                    let t = tiles.index(i / TILE, j / TILE);
                    let px = (j * w + i) as usize;
                    let want = if blank[t] && held[t] {
                        stale
                    } else {
                        display_rgba8(raw[px], bg)
                    };
                    assert_eq!(disp[px], want, "q {q}, pixel ({i}, {j})");
                    assert_eq!(disp2[px], display_rgba8(raw[px], bg), "q {q}, ({i}, {j})");
                }
            }
        }
    }
}
