//! The per-vertex cache of frame coordinates, and the per-cell tags of the
//! lazy mode.
//!
//! ## Why it looks like this
//! A walk step reads one new vertex: its camera coordinates and scalar,
//! four `f64`s in a 32-byte record aligned to 32 (one half cache line,
//! where an unaligned 32-byte record straddles two lines every other
//! vertex). How the records are held depends on the renderer's mode, fixed
//! when it is made, so each mode pays only for what it needs:
//! - **Eager** (the default): every vertex is transformed up front, in
//!   parallel, into plain records ([`Rec`]), and [`VertexCache::fetch`] is
//!   a plain copy the compiler keeps in vector registers. An earlier
//!   layout, shared with the lazy mode, read the eager records as four
//!   atomic words: the compiler moved them through general registers and
//!   the stack, and each step's copy of the vertex into the walk's triple
//!   then read them back as 16-byte loads of 8-byte stores, which the
//!   store buffer cannot forward (about 15% of an exact Blunt Fin frame).
//! - **Lazy**: the first ray to reach a vertex transforms it. The record
//!   is four `f64`s stored as atomic bits and published by a tag
//!   (`2 * epoch + 1`) in an array of its own, so a frame never clears the
//!   array (a stale tag is a miss) and the rare race (two threads at once)
//!   is taken off the hot path in a cold function. Its per-cell tags count
//!   the cells the rays reach (Table 3).

use super::camera::View;
use super::plucker::FVert;
use glam::Vec3;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;

/// The constants of one frame, shared by all workers.
#[derive(Clone, Copy)]
pub(crate) struct FrameK {
    /// The projected view.
    pub(crate) view: View,
    /// The Plücker error bound of the frame.
    pub(crate) tol: f64,
    /// The frame's epoch: the tag of vertices and cells valid this frame.
    pub(crate) epoch: u32,
    /// Walk steps allowed per ray.
    pub(crate) step_limit: u32,
    /// The mesh's bounding-box diagonal.
    pub(crate) diag: f64,
}

/// Cached frame coordinates of one vertex in lazy mode (published by its
/// epoch tag in [`Lazy::tags`]): one aligned half cache line.
#[repr(align(32))]
struct VSlot {
    rec: [AtomicU64; 4],
}

/// Frame coordinates of one vertex in eager mode: one aligned half cache
/// line.
#[derive(Clone, Copy, Default)]
#[repr(align(32))]
struct Rec(FVert);

/// The lazy mode's records and tags.
struct Lazy {
    slots: Vec<VSlot>,
    /// Per vertex, the epoch tag of its slot.
    tags: Vec<AtomicU32>,
    /// Per cell, the last epoch a ray reached it (lazy mode's counts).
    cell_tag: Vec<AtomicU32>,
}

/// The mesh's vertices and scalars, and their frame coordinates.
pub(crate) struct VertexCache {
    /// World positions: the mesh's own array, shared (widened to `f64`
    /// exactly when transformed).
    pub(crate) pos: Arc<[Vec3]>,
    /// The rendered scalar per vertex (widened exactly when transformed).
    pub(crate) scalar: Vec<f32>,
    /// Eager mode's records (empty in lazy mode).
    eager: Vec<Rec>,
    /// Lazy mode's records and tags (all empty in eager mode).
    lazy: Lazy,
}

impl VertexCache {
    /// A cache for `pos` and `scalar` (one per vertex) and `cells` cells,
    /// for a renderer in lazy mode or not.
    pub(crate) fn new(pos: Arc<[Vec3]>, scalar: Vec<f32>, cells: usize, lazy: bool) -> VertexCache {
        let (nv, nc) = if lazy { (pos.len(), cells) } else { (0, 0) };
        VertexCache {
            eager: if lazy {
                Vec::new()
            } else {
                vec![Rec::default(); pos.len()]
            },
            lazy: Lazy {
                slots: (0..nv)
                    .map(|_| VSlot {
                        rec: [
                            AtomicU64::new(0),
                            AtomicU64::new(0),
                            AtomicU64::new(0),
                            AtomicU64::new(0),
                        ],
                    })
                    .collect(),
                tags: (0..nv).map(|_| AtomicU32::new(0)).collect(),
                cell_tag: (0..nc).map(|_| AtomicU32::new(0)).collect(),
            },
            pos,
            scalar,
        }
    }

    /// Number of vertices.
    pub(crate) fn len(&self) -> usize {
        self.pos.len()
    }

    /// Clear every tag (before the epoch wraps).
    pub(crate) fn clear_tags(&self) {
        for t in &self.lazy.tags {
            t.store(0, Ordering::Relaxed);
        }
        for t in &self.lazy.cell_tag {
            t.store(0, Ordering::Relaxed);
        }
    }

    /// Transform every vertex for frame `k`, in parallel (eager mode; call
    /// inside the renderer's pool).
    pub(crate) fn transform_all(&mut self, k: &FrameK) {
        use rayon::prelude::*;
        let (pos, scalar) = (&self.pos, &self.scalar);
        self.eager
            .par_iter_mut()
            .zip(pos.par_iter().zip(scalar.par_iter()))
            .for_each(|(r, (&p, &s))| *r = Rec(transform(&k.view, p, s)));
    }

    /// The frame coordinates of vertex `v`, transforming it on first use in
    /// lazy mode. Each vertex is stored (and counted) once per frame: the
    /// first thread to claim its tag writes it, and a thread that finds it
    /// claimed but not yet published computes the same value locally.
    #[inline(always)]
    pub(crate) fn fetch<const LAZY: bool>(&self, v: u32, k: &FrameK, counted: &mut u64) -> FVert {
        if !LAZY {
            return self.eager[v as usize].0;
        }
        let slot = &self.lazy.slots[v as usize];
        if self.lazy.tags[v as usize].load(Ordering::Acquire) == 2 * k.epoch + 1 {
            return load(slot);
        }
        self.fetch_slow(v, k, counted)
    }

    #[cold]
    #[inline(never)]
    fn fetch_slow(&self, v: u32, k: &FrameK, counted: &mut u64) -> FVert {
        let slot = &self.lazy.slots[v as usize];
        let tag = &self.lazy.tags[v as usize];
        let (claimed, done) = (2 * k.epoch, 2 * k.epoch + 1);
        let cur = tag.load(Ordering::Acquire);
        if cur == done {
            return load(slot);
        }
        let r = transform(&k.view, self.pos[v as usize], self.scalar[v as usize]);
        if cur != claimed
            && tag
                .compare_exchange(cur, claimed, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
        {
            store(slot, tag, &r, k.epoch);
            *counted += 1;
        }
        r
    }

    /// Whether this is the first time this frame (`epoch`) that a ray
    /// reaches `cell`; tags it.
    #[inline(always)]
    pub(crate) fn first_reach(&self, cell: u32, epoch: u32) -> bool {
        let tag = &self.lazy.cell_tag[cell as usize];
        tag.load(Ordering::Relaxed) != epoch && tag.swap(epoch, Ordering::Relaxed) != epoch
    }
}

#[inline(always)]
fn transform(view: &View, p: Vec3, s: f32) -> FVert {
    let c = view.to_camera(p.as_dvec3());
    FVert {
        x: c.x,
        y: c.y,
        z: c.z,
        s: s as f64,
    }
}

#[inline(always)]
fn store(slot: &VSlot, tag: &AtomicU32, r: &FVert, epoch: u32) {
    slot.rec[0].store(r.x.to_bits(), Ordering::Relaxed);
    slot.rec[1].store(r.y.to_bits(), Ordering::Relaxed);
    slot.rec[2].store(r.z.to_bits(), Ordering::Relaxed);
    slot.rec[3].store(r.s.to_bits(), Ordering::Relaxed);
    tag.store(2 * epoch + 1, Ordering::Release);
}

#[inline(always)]
fn load(slot: &VSlot) -> FVert {
    FVert {
        x: f64::from_bits(slot.rec[0].load(Ordering::Relaxed)),
        y: f64::from_bits(slot.rec[1].load(Ordering::Relaxed)),
        z: f64::from_bits(slot.rec[2].load(Ordering::Relaxed)),
        s: f64::from_bits(slot.rec[3].load(Ordering::Relaxed)),
    }
}
