//! Rebuilding the full image from a grid of samples, and filling the tiles
//! a cut block anytime frame left unfinished.
//!
//! Nearest gives each pixel the closest sample (the paper's duplication,
//! centred on the samples); bilinear blends the four samples around the
//! pixel on premultiplied values. Beyond the last sample row or column the
//! nearest edge sample holds. With `step = 1` both are the identity, so a
//! block 1 frame is the exact frame bit for bit. Rows are independent and
//! rebuilt in parallel.

use super::store::{SampleStore, TileBits, Tiles, TILE};
use super::types::Reconstruct;

/// Bilinear blend of the samples at `(i0, j0)`, `(i1, j0)`, `(i0, j1)` and
/// `(i1, j1)` at fractions `fx`, `fy`, on premultiplied values.
#[inline]
fn bilinear(
    store: &SampleStore,
    (i0, i1): (u32, u32),
    (j0, j1): (u32, u32),
    fx: f32,
    fy: f32,
) -> [f32; 4] {
    let (a, b) = (store.get(i0, j0), store.get(i1, j0));
    let (c, d) = (store.get(i0, j1), store.get(i1, j1));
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
pub(crate) fn fill_unfinished_tiles(
    store: &mut SampleStore,
    bits: &TileBits,
    (w, h): (u32, u32),
    p: u32,
    level: usize,
) {
    let q = 2 * p;
    let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
    // The tile bits are numbered on the frame's tile grid, like the items
    // that set them (not on the store's capacity grid).
    let tiles = Tiles::of(w, h);
    for tile in 0..tiles.count() {
        if bits.has(tile, level) {
            continue;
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
                let o = bilinear(store, (i0, i1), (j0, j1), fx, fy);
                store.set(i, j, o);
            }
        }
    }
}

/// Rebuild the `w x h` image `display` (row-major) from the samples on the
/// `step` grid (call inside the renderer's pool).
pub(crate) fn reconstruct(
    store: &SampleStore,
    display: &mut [[f32; 4]],
    (w, h): (u32, u32),
    step: u32,
    recon: Reconstruct,
) {
    let q = step;
    let (last_i, last_j) = ((w - 1) / q * q, (h - 1) / q * q);
    use rayon::prelude::*;
    display[..(w * h) as usize]
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(j, row)| {
            let j = j as u32;
            if q == 1 {
                for (i, px) in row.iter_mut().enumerate() {
                    *px = store.get(i as u32, j);
                }
                return;
            }
            match recon {
                Reconstruct::Nearest => {
                    let sj = ((j + q / 2) / q * q).min(last_j);
                    for (i, px) in row.iter_mut().enumerate() {
                        let si = ((i as u32 + q / 2) / q * q).min(last_i);
                        *px = store.get(si, sj);
                    }
                }
                Reconstruct::Bilinear => {
                    let j0 = (j / q * q).min(last_j);
                    let j1 = (j0 + q).min(last_j);
                    let fy = if j1 > j0 {
                        (j - j0) as f32 / q as f32
                    } else {
                        0.0
                    };
                    for (i, px) in row.iter_mut().enumerate() {
                        let i = i as u32;
                        let i0 = (i / q * q).min(last_i);
                        let i1 = (i0 + q).min(last_i);
                        let fx = if i1 > i0 {
                            (i - i0) as f32 / q as f32
                        } else {
                            0.0
                        };
                        *px = bilinear(store, (i0, i1), (j0, j1), fx, fy);
                    }
                }
            }
        });
}
