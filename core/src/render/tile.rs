//! One (level, tile) item: the tile's entry fragments, its per-pixel entry
//! lists, and the walk of each traced pixel; with the per-thread scratch it
//! works in.
//!
//! ## Why it looks like this
//! - Entries are found per tile, not per ray: every face binned to the tile
//!   is tested against the tile's traced pixels inside its box with the
//!   walk's own exact predicate, so a ray's entry list agrees with the walk
//!   (a ray never enters through a face the walk would not leave by).
//! - The lists are one flat buffer per worker (count, prefix sum, scatter),
//!   each short list sorted by depth with an insertion sort: no allocation,
//!   and the buffer is reused by every item the worker takes. They are
//!   built over the item's traced pixels only, so a block 9 tile's lists
//!   cost a few steps, not a pass over the tile's 256 pixels.
//! - A face of the bin whose pixel box holds no pixel of the item's grid
//!   (most of them at block 9, where a tile has 3 or 4 samples) is
//!   skipped on its box alone, before its vertices are fetched.
//! - A tile whose fragments overflow the buffer is scanned per pixel
//!   instead, counted in [`FrameStats::list_fallbacks`](super::FrameStats).
//! - An item with no pixel in its tile ends before its bin is looked at:
//!   its faces' boxes and lists would cost it as much as a tile with
//!   samples. The coarse passes hand out no tile their grid lines miss
//!   (`items.rs`), so these are the few whose one line crossing is on a
//!   coarser pass's grid (at block 9, an 18 grid tile whose one sample is
//!   on the 36 grid) or that a partial last tile leaves between two lines.
//! - A tile no face's box meets, with the eye outside the mesh, can be
//!   entered by no ray: its traced pixels get the empty ray's value
//!   (`finish` of `start`, what the walk returns for a ray with no entry)
//!   without lists, rays or walks, so an empty tile costs a store per
//!   sample. Its rays still count as traced: the frame's samples are
//!   what the scheduler's ray counts and a run's `rays_left` count.

use super::cells::BFace;
use super::mode::Pixels;
use super::optics::Optics;
use super::plucker::{Proj, Ray};
use super::project::Bins;
use super::region::Region;
use super::stats::Counters;
use super::store::{SharedOut, Tiles, TILE, TILE_PX};
use super::walk::{Frag, Walker};

/// Fragment capacity of one tile's entry buffer (entries per pixel on average).
const FRAGS_PER_PIXEL: usize = 48;

/// Per-thread scratch, allocated once.
pub(crate) struct Scratch {
    frags: Vec<Frag>,
    sorted: Vec<Frag>,
    count: Vec<u32>,
    /// Per pixel of the tile, its fragments' count, then its list's
    /// cursor while they are scattered.
    cursor: Vec<u32>,
    /// Per traced pixel of the item, its ray, set up once for the entry
    /// tests of every face over it and for its walk.
    rays: Vec<Ray>,
}

impl Scratch {
    pub(crate) fn new() -> Self {
        Scratch {
            frags: Vec::with_capacity(TILE_PX * FRAGS_PER_PIXEL),
            sorted: vec![Frag::default(); TILE_PX * FRAGS_PER_PIXEL],
            count: vec![0; TILE_PX + 1],
            cursor: vec![0; TILE_PX],
            rays: vec![
                Ray {
                    x: 0.0,
                    y: 0.0,
                    t_scale: 1.0
                };
                TILE_PX
            ],
        }
    }
}

/// What the tile workers of one frame share.
pub(crate) struct TileCtx<'a> {
    pub(crate) walker: Walker<'a>,
    pub(crate) bins: &'a Bins,
    /// The sample mask (row-major at the frame's width).
    pub(crate) mask: &'a [u8],
    /// The frame's tiles.
    pub(crate) tiles: Tiles,
    /// The empty ray's value (`optics.finish(&optics.start())`), found
    /// once a frame: made per tile, it cost about 50 instructions for
    /// each of the 8,160 tiles of a blank 1080p frame.
    pub(crate) empty: [f32; 4],
}

impl TileCtx<'_> {
    /// Trace `pixels` in tile `(tx, ty)` into `out`, adding what it did to
    /// `counters`.
    pub(crate) fn tile<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        (tx, ty): (u32, u32),
        pixels: Pixels,
        optics: O,
        sc: &mut Scratch,
        out: &SharedOut,
        counters: &mut Counters,
    ) {
        let (w, h) = (self.walker.k.view.width, self.walker.k.view.height);
        let (x0, y0) = (tx * TILE, ty * TILE);
        let size = ((x0 + TILE).min(w) - x0, (y0 + TILE).min(h) - y0);
        let reg = Region::new((x0, y0), size, pixels, self.mask, w);
        if reg.is_empty() {
            // No pixel of the grid in the tile (module doc).
            return;
        }
        let bin = self.bins.faces(self.tiles.index(tx, ty));
        if bin.is_empty() && self.walker.near.cells.is_empty() {
            // No ray of this tile meets the mesh (module doc).
            reg.each(|r, c| out.write(out.index(x0 + c, y0 + r), self.empty));
            counters.rays_traced += reg.count();
            return;
        }
        let mut counted = 0u64;
        let rays = &mut sc.rays;
        reg.each(|r, c| rays[local(r, c)] = self.walker.ray::<P>(x0 + c, y0 + r));
        let overflow = self.fragments::<P, LAZY>(&reg, bin, sc, &mut counted);
        if overflow {
            sc.count.iter_mut().for_each(|c| *c = 0);
            counters.fallbacks += 1;
        } else {
            lists(sc, &reg);
        }
        let mut c = Counters::default();
        self.walk_pixels::<P, O, LAZY>(
            &reg,
            bin,
            overflow,
            optics,
            sc,
            &mut c,
            &mut counted,
            |i, j, v| out.write(out.index(i, j), v),
        );
        c.verts += counted;
        counters.add(&c);
    }

    /// Step 1: the entry fragments of every (face, traced pixel) pair in the
    /// tile, into `sc.frags`; true when they overflow it.
    fn fragments<P: Proj, const LAZY: bool>(
        &self,
        reg: &Region,
        bin: &[u32],
        sc: &mut Scratch,
        counted: &mut u64,
    ) -> bool {
        let wk = &self.walker;
        sc.frags.clear();
        let cap = sc.frags.capacity();
        for &fi in bin {
            let Some(cut) = reg.cut(self.bins.face_box(fi)) else {
                // No pixel of the item in the face's box (module doc).
                continue;
            };
            let f = &wk.bfaces[fi as usize];
            let p = f.v.map(|v| wk.vc.fetch::<LAZY>(v, &wk.k, counted));
            for r in cut.rows.iter() {
                for c in reg.row(r).and(cut.cols).iter() {
                    let lp = local(r, c);
                    if let Some(t) = wk.covers::<P>(&sc.rays[lp], f, &p) {
                        if sc.frags.len() == cap {
                            return true;
                        }
                        let pix = lp as u16;
                        sc.frags.push(Frag { t, face: fi, pix });
                    }
                }
            }
        }
        false
    }

    /// Step 3: walk every traced pixel, handing each value to `write` with its
    /// pixel's coordinates.
    #[allow(clippy::too_many_arguments)]
    fn walk_pixels<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        reg: &Region,
        bin: &[u32],
        overflow: bool,
        optics: O,
        sc: &mut Scratch,
        c: &mut Counters,
        counted: &mut u64,
        write: impl Fn(u32, u32, [f32; 4]),
    ) {
        let wk = &self.walker;
        reg.each(|r, col| {
            let (i, j) = (reg.x0 + col, reg.y0 + r);
            c.rays_traced += 1;
            let lp = local(r, col);
            let ray = sc.rays[lp];
            let (start, end) = if overflow {
                // Measured fallback: this pixel's entries alone.
                let n = self.pixel_entries::<P, LAZY>(&ray, (i, j), lp, bin, sc, c, counted);
                (0, n)
            } else {
                let counts = &sc.count;
                let s = if lp == 0 { 0 } else { counts[lp - 1] as usize };
                (s, counts[lp] as usize)
            };
            c.entries += (end - start) as u64;
            let v = wk.trace::<P, O, LAZY>(&ray, i, j, &sc.sorted[start..end], optics, c, counted);
            write(i, j, v);
        });
    }

    /// The entries of pixel `(i, j)` (tile index `lp`) alone, sorted into
    /// `sc.sorted`; returns their number.
    #[allow(clippy::too_many_arguments)]
    fn pixel_entries<P: Proj, const LAZY: bool>(
        &self,
        ray: &Ray,
        (i, j): (u32, u32),
        lp: usize,
        bin: &[u32],
        sc: &mut Scratch,
        c: &mut Counters,
        counted: &mut u64,
    ) -> usize {
        let wk = &self.walker;
        let mut n = 0usize;
        for &fi in bin {
            let f: &BFace = &wk.bfaces[fi as usize];
            let b = self.bins.face_box(fi);
            if i < b[0] as u32 || i > b[2] as u32 || j < b[1] as u32 || j > b[3] as u32 {
                continue;
            }
            let p = f.v.map(|v| wk.vc.fetch::<LAZY>(v, &wk.k, counted));
            if let Some(t) = wk.covers::<P>(ray, f, &p) {
                if n == sc.sorted.len() {
                    c.failures += 1;
                    break;
                }
                sc.sorted[n] = Frag {
                    t,
                    face: fi,
                    pix: lp as u16,
                };
                n += 1;
            }
        }
        insertion_sort(&mut sc.sorted[..n]);
        n
    }
}

/// Step 2: per-pixel lists in one flat buffer: count, prefix sum, scatter, then
/// order each short list by depth, over the traced pixels of `reg` only
/// (at block 9, 3 or 4 of the tile's 256). Afterwards, for each traced
/// pixel `p`, `sc.count[p]` is the end of its list in `sc.sorted` and
/// `sc.count[p - 1]` its start (0 for `p = 0`): the lists are contiguous in
/// pixel order, so where `p - 1` is traced too its end is that start.
fn lists(sc: &mut Scratch, reg: &Region) {
    let Scratch {
        frags,
        sorted,
        count,
        cursor,
        ..
    } = sc;
    reg.each(|r, c| cursor[local(r, c)] = 0);
    for f in frags.iter() {
        cursor[f.pix as usize] += 1;
    }
    let mut end = 0u32;
    reg.each(|r, c| {
        let lp = local(r, c);
        if lp > 0 {
            count[lp - 1] = end;
        }
        let n = cursor[lp];
        cursor[lp] = end;
        end += n;
        count[lp] = end;
    });
    for f in frags.iter() {
        let slot = &mut cursor[f.pix as usize];
        sorted[*slot as usize] = *f;
        *slot += 1;
    }
    let mut start = 0usize;
    reg.each(|r, c| {
        let end = count[local(r, c)] as usize;
        // Most lists of a coarse grid's tile are empty, or one entry long.
        if end > start + 1 {
            insertion_sort(&mut sorted[start..end]);
        }
        start = end;
    });
}

/// The index in the tile of the pixel in row `r`, column `c`.
#[inline(always)]
fn local(r: u32, c: u32) -> usize {
    (r * TILE + c) as usize
}

/// Order entries by depth, ties by face id.
#[inline]
fn insertion_sort(v: &mut [Frag]) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && (v[j - 1].t > x.t || (v[j - 1].t == x.t && v[j - 1].face > x.face)) {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}
