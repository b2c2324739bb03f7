//! Projection of the boundary faces: transform, cull, clip at the eye
//! plane, pixel boxes, and binning into the frame's tiles.
//!
//! Binning is a count, a prefix sum and a scatter into one flat array
//! ([`Bins`]), so a tile's candidate faces are one contiguous slice and the
//! frame allocates nothing once the array has grown to the view's needs
//! (growth happens between frames and is counted). The pixel boxes are
//! generous (one pixel of margin); the exact per-pixel test in the tiles
//! decides.

use super::camera::View;
use super::cells::BFace;
use super::plucker::{FVert, Proj};
use super::stats::Counters;
use super::store::{Tiles, TILE};
use super::vcache::{FrameK, VertexCache};
use glam::DVec3;

/// Depth of the eye-plane clip of boundary faces, as a fraction of the
/// bounding-box diagonal.
pub(crate) const ZMIN: f64 = 1e-9;

/// The empty pixel box.
const EMPTY: [u16; 4] = [1, 1, 0, 0];

/// Per boundary face its pixel box, and per tile of the frame the faces
/// whose box meets it.
pub(crate) struct Bins {
    face_box: Vec<[u16; 4]>,
    tile_count: Vec<u32>,
    tile_start: Vec<u32>,
    tile_faces: Vec<u32>,
}

impl Bins {
    /// Bins for `faces` boundary faces and up to `tiles` tiles.
    pub(crate) fn new(faces: usize, tiles: usize) -> Bins {
        Bins {
            face_box: vec![[0; 4]; faces],
            tile_count: vec![0; tiles + 1],
            tile_start: vec![0; tiles + 1],
            tile_faces: Vec::with_capacity(faces * 4),
        }
    }

    /// The faces binned to tile number `tile`.
    #[inline]
    pub(crate) fn faces(&self, tile: usize) -> &[u32] {
        &self.tile_faces[self.tile_start[tile] as usize..self.tile_start[tile + 1] as usize]
    }

    /// The inclusive pixel box `[i0, j0, i1, j1]` of face `fi` (empty when
    /// `i0 > i1`).
    #[inline]
    pub(crate) fn face_box(&self, fi: u32) -> [u16; 4] {
        self.face_box[fi as usize]
    }

    /// Transform, cull, clip and bin the boundary faces for frame `k` (call
    /// inside the renderer's pool). `diag` is the mesh's bounding-box
    /// diagonal; a growth of the bins is counted in `grows`.
    pub(crate) fn project<P: Proj, const LAZY: bool>(
        &mut self,
        bfaces: &[BFace],
        vc: &VertexCache,
        k: &FrameK,
        diag: f64,
        c: &mut Counters,
        grows: &mut u64,
    ) {
        let view = k.view;
        let (w, h) = (view.width, view.height);
        let zmin = ZMIN * diag.max(1e-30);
        use rayon::prelude::*;
        let transformed: u64 = self
            .face_box
            .par_chunks_mut(1024)
            .enumerate()
            .map(|(chunk, out)| {
                let mut n = 0u64;
                for (o, bx) in out.iter_mut().enumerate() {
                    let f = &bfaces[chunk * 1024 + o];
                    let p = f.v.map(|v| vc.fetch::<LAZY>(v, k, &mut n));
                    *bx = face_box::<P>(&view, &p, zmin, w, h);
                }
                n
            })
            .sum();
        c.verts += transformed;
        self.bin(Tiles::of(w, h), grows);
    }

    /// Bin the face boxes into `tiles`: count, prefix sum, scatter.
    fn bin(&mut self, tiles: Tiles, grows: &mut u64) {
        let ntiles = tiles.count();
        let counts = &mut self.tile_count[..ntiles + 1];
        counts.iter_mut().for_each(|x| *x = 0);
        for b in &self.face_box {
            if b[0] > b[2] {
                continue;
            }
            for ty in b[1] as u32 / TILE..=b[3] as u32 / TILE {
                for tx in b[0] as u32 / TILE..=b[2] as u32 / TILE {
                    counts[tiles.index(tx, ty) + 1] += 1;
                }
            }
        }
        for i in 0..ntiles {
            counts[i + 1] += counts[i];
        }
        let total = counts[ntiles] as usize;
        self.tile_start[..ntiles + 1].copy_from_slice(counts);
        if total > self.tile_faces.capacity() {
            *grows += 1;
            self.tile_faces.reserve(total - self.tile_faces.len());
        }
        self.tile_faces.clear();
        self.tile_faces.resize(total, 0);
        let cursor = &mut self.tile_count[..ntiles + 1];
        for (fi, b) in self.face_box.iter().enumerate() {
            if b[0] > b[2] {
                continue;
            }
            for ty in b[1] as u32 / TILE..=b[3] as u32 / TILE {
                for tx in b[0] as u32 / TILE..=b[2] as u32 / TILE {
                    let t = tiles.index(tx, ty);
                    self.tile_faces[cursor[t] as usize] = fi as u32;
                    cursor[t] += 1;
                }
            }
        }
    }
}

/// Inclusive pixel ranges `[i0, j0, i1, j1]` whose centres may lie in the
/// continuous pixel box `b` (one pixel of margin), or an empty box.
pub(crate) fn pixel_range(b: [f64; 4], w: u32, h: u32) -> [u16; 4] {
    if !(b[0] <= b[2] && b[1] <= b[3]) {
        return EMPTY;
    }
    let lo_i = (b[0] - 0.5).floor() - 1.0;
    let lo_j = (b[1] - 0.5).floor() - 1.0;
    let hi_i = (b[2] - 0.5).ceil() + 1.0;
    let hi_j = (b[3] - 0.5).ceil() + 1.0;
    if hi_i < 0.0 || hi_j < 0.0 || lo_i > (w - 1) as f64 || lo_j > (h - 1) as f64 {
        return EMPTY;
    }
    let cl = |v: f64, m: u32| v.clamp(0.0, (m - 1) as f64) as u16;
    [cl(lo_i, w), cl(lo_j, h), cl(hi_i, w), cl(hi_j, h)]
}

/// The pixel box of a boundary face, or an empty box when it faces away or
/// lies behind the eye. Faces crossing the eye plane are clipped to it.
fn face_box<P: Proj>(view: &View, p: &[FVert; 3], zmin: f64, w: u32, h: u32) -> [u16; 4] {
    let a = DVec3::new(p[0].x, p[0].y, p[0].z);
    let b = DVec3::new(p[1].x, p[1].y, p[1].z);
    let c = DVec3::new(p[2].x, p[2].y, p[2].z);
    let n = (b - a).cross(c - a);
    // Entering an outward face means its camera-space normal points along
    // the ray (the camera basis is left-handed). Cull only clear back faces;
    // the per-pixel exact test decides the rest.
    let facing = if P::PERSPECTIVE { n.dot(a) } else { n.z };
    let scale = n.length() * if P::PERSPECTIVE { a.length() } else { 1.0 };
    if facing < -1e-12 * scale {
        return EMPTY;
    }
    let mut bb = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |x: f64, y: f64| {
        let (pi, pj) = view.xy_to_pixel(x, y);
        bb = [bb[0].min(pi), bb[1].min(pj), bb[2].max(pi), bb[3].max(pj)];
    };
    if P::PERSPECTIVE {
        let pts = [a, b, c];
        if pts.iter().all(|q| q.z <= 0.0) {
            return EMPTY;
        }
        if pts.iter().all(|q| q.z <= zmin) {
            // In front of the eye but within `zmin` of its plane: its
            // projection is unbounded, so every pixel is a candidate; the
            // exact per-pixel test decides.
            return [0, 0, (w - 1) as u16, (h - 1) as u16];
        }
        // Clip the polygon to z >= zmin (Sutherland-Hodgman, one plane).
        for i in 0..3 {
            let (u, v) = (pts[i], pts[(i + 1) % 3]);
            if u.z > zmin {
                add(u.x / u.z, u.y / u.z);
            }
            if (u.z > zmin) != (v.z > zmin) {
                let t = (zmin - u.z) / (v.z - u.z);
                let q = u + (v - u) * t;
                add(q.x / zmin, q.y / zmin);
            }
        }
    } else {
        if a.z < 0.0 && b.z < 0.0 && c.z < 0.0 {
            return EMPTY;
        }
        add(a.x, a.y);
        add(b.x, b.y);
        add(c.x, c.y);
    }
    pixel_range(bb, w, h)
}
