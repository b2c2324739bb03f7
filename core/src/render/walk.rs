//! The walk: one ray from its entries through the mesh, cell to cell.
//!
//! ## Why the loop looks like this
//! - A step reads the cell's four vertex ids (a 16-byte record of the
//!   mesh's shared array), its new vertex's id and the neighbour it leaves
//!   to straight from the arrays at computed addresses (indexing a copied
//!   record sent both through the stack, a store-to-load hop on the
//!   step's critical path), and one new vertex, takes that vertex's offset from the ray
//!   ([`plucker::rel`]: two products) and evaluates three Plücker sides as
//!   2D crosses of offsets (two products each); the entry face's three
//!   sides, vertex ids, offsets, depths and scalars are carried from the
//!   previous step, and the vertex replaced in place keeps the triple a
//!   positive cycle, so only two sides change.
//! - The triple's frame coordinates are not carried: a side needs only the
//!   offsets, a crossing only depths and scalars ([`Zs`]), and the rare
//!   side the filter cannot decide fetches its vertex again by id
//!   ([`Walker::side_to`]). Carrying all four coordinates of each vertex
//!   as well kept more state than the registers hold, and every exit
//!   branch copied it through the stack; the smaller state takes 4% fewer
//!   instructions a step. The slots are masked to `0..4` where they are
//!   read, which spares two bounds checks a step.
//! - A step whose entry and exit faces are crossed at one point of their
//!   shared edge (the shared edge's side was too close for the filter,
//!   [`plucker::near_edge`]: the ray runs through that edge or a vertex of
//!   it, or within rounding of one, lying in neither face's plane) has
//!   length zero: its exit is its entry, so such steps add nothing and
//!   crossings count only segments of positive length. Where the ray only
//!   passes within rounding of the edge, the length dropped is of the order
//!   of the rounding of the frame's coordinates, far below the image
//!   model's tolerances.
//! - A ray from a perspective eye on (nudged off) a cell's vertex or edge
//!   that leaves the mesh within [`SKELETON_NEAR`] of its origin only
//!   touches the mesh there: it is not a hit.
//! - The exit face is the other face the line passes through, decided by the
//!   signs alone; the exact, antisymmetric predicate ([`plucker`]) makes the
//!   walk unable to stall, skip or loop.
//! - Generic over the projection, the optics and lazy or eager vertices, so
//!   each combination is compiled straight, and each compiled twice: for
//!   the baseline and, where the CPU has it, for AVX2 ([`Isa`], found once
//!   per renderer; the same IEEE operations, so the same bits), whose
//!   three-operand instructions spare the two-operand forms' register
//!   copies; segments are counted in a local
//!   and added once per walk.
//! - Entry depths are computed canonically (vertex-id order), so the two
//!   cells of a face, and a boundary entry and a near-cell start, agree bit
//!   for bit.

use super::cells::{BFace, CellSlices};
use super::cpu::Isa;
use super::near::{Near, SKELETON_NEAR};
use super::optics::Optics;
use super::plucker::{self, near_edge, rel, side, FVert, Proj, Ray, Rel, Side, Zs};
use super::project::ZMIN;
use super::stats::Counters;
use super::tf::TransferFunction;
use super::vcache::{FrameK, VertexCache};
use crate::mesh::LOCAL_FACES;

/// Below this, a face's three sides are all untrusted (each carries only
/// `f64::MIN_POSITIVE`): the ray lies in the face's plane.
const DEGENERATE: f64 = 1e-290;

/// An entry of a ray into the mesh: the depth along the ray, the boundary
/// face, and the pixel in its tile.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Frag {
    pub(crate) t: f64,
    pub(crate) face: u32,
    pub(crate) pix: u16,
}

/// The walk state: the current cell, the slot of the vertex opposite the
/// entry face, and the entry face as a ray-oriented triple.
#[derive(Clone, Copy)]
struct Walk {
    cell: u32,
    slot: usize,
    id: [u32; 3],
    /// The triple's depths and scalars: all a step needs of its vertices
    /// besides their offsets (the rare exact side fetches the vertex again
    /// by id), so the state a step carries stays small.
    zs: [Zs; 3],
    /// The triple's offsets from the ray.
    r: [Rel; 3],
    /// Sides `s(a,b)`, `s(b,c)`, `s(c,a)`, all positive.
    s: [Side; 3],
    t_in: f64,
    s_in: f64,
}

enum Outcome {
    Exit(f64),
    Done,
    Fail,
}

/// Everything a ray needs, shared by the workers of one frame.
pub(crate) struct Walker<'a> {
    pub(crate) cells: CellSlices<'a>,
    pub(crate) bfaces: &'a [BFace],
    pub(crate) vc: &'a VertexCache,
    pub(crate) near: &'a Near,
    pub(crate) k: FrameK,
    pub(crate) tf: &'a TransferFunction,
    /// What the walk is compiled for on this CPU.
    pub(crate) isa: Isa,
}

impl Walker<'_> {
    /// The ray of pixel `(i, j)`.
    #[inline(always)]
    pub(crate) fn ray<P: Proj>(&self, i: u32, j: u32) -> Ray {
        let (x, y) = self.k.view.pixel_xy(i, j);
        Ray {
            x,
            y,
            t_scale: if P::PERSPECTIVE {
                (x * x + y * y + 1.0).sqrt()
            } else {
                1.0
            },
        }
    }

    /// Does `ray` enter through boundary face `fi`? Returns the entry depth.
    #[inline(always)]
    pub(crate) fn covers<P: Proj>(&self, ray: &Ray, f: &BFace, p: &[FVert; 3]) -> Option<f64> {
        let tol = self.k.tol;
        let r = p.map(|q| rel::<P>(ray, &q));
        let s01 = side::<P>(ray, &p[0], r[0], &p[1], r[1], tol);
        if s01 <= 0.0 {
            return None;
        }
        let s12 = side::<P>(ray, &p[1], r[1], &p[2], r[2], tol);
        if s12 <= 0.0 {
            return None;
        }
        let s20 = side::<P>(ray, &p[2], r[2], &p[0], r[0], tol);
        if s20 <= 0.0 {
            return None;
        }
        // The same depth, bit for bit, as `near_start` computes for this face
        // from inside its cell, so a ray origin on the face is taken by
        // exactly one of the two.
        let (z, _) = hit_canonical(f.v, *p, [s01, s12, s20]);
        let t = z * ray.t_scale;
        (t > 0.0).then_some(t)
    }

    /// Integrate one ray through all its entries.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn trace<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        ray: &Ray,
        i: u32,
        j: u32,
        entries: &[Frag],
        optics: O,
        c: &mut Counters,
        counted: &mut u64,
    ) -> [f32; 4] {
        let mut acc = optics.start();
        let mut cur = if self.near.cells.is_empty() {
            None
        } else {
            self.near_start::<P, LAZY>(ray, i, j, counted)
        };
        let mut idx = 0usize;
        let mut t_last = f64::NEG_INFINITY;
        let mut entered = false;
        let delta = 1e-9 * self.k.diag;
        loop {
            let w = match cur.take() {
                Some(w) => w,
                None => {
                    while idx < entries.len() && entries[idx].t < t_last - delta {
                        idx += 1;
                    }
                    let Some(e) = entries.get(idx) else { break };
                    idx += 1;
                    let f = &self.bfaces[e.face as usize];
                    let p = f.v.map(|v| self.vc.fetch::<LAZY>(v, &self.k, counted));
                    let tol = self.k.tol;
                    let r = p.map(|q| rel::<P>(ray, &q));
                    let s = [
                        side::<P>(ray, &p[0], r[0], &p[1], r[1], tol),
                        side::<P>(ray, &p[1], r[1], &p[2], r[2], tol),
                        side::<P>(ray, &p[2], r[2], &p[0], r[0], tol),
                    ];
                    let (_, s_in) = plucker::hit(&p[0], &p[1], &p[2], s[0], s[1], s[2]);
                    Walk {
                        cell: f.cell,
                        slot: f.slot as usize,
                        id: f.v,
                        zs: p.map(|q| q.zs()),
                        r,
                        s,
                        t_in: e.t,
                        s_in,
                    }
                }
            };
            if entered {
                c.reentries += 1;
            }
            entered = true;
            match self.walk_on::<P, O, LAZY>(ray, w, &mut acc, optics, c, counted) {
                Outcome::Exit(t) => t_last = t,
                Outcome::Done => break,
                Outcome::Fail => {
                    c.failures += 1;
                    break;
                }
            }
        }
        if entered {
            c.rays_hit += 1;
        }
        optics.finish(&acc)
    }

    /// [`Self::walk`] compiled for the frame's instruction set ([`Isa`]):
    /// one branch per entry, the same on every ray of a frame.
    #[inline(always)]
    fn walk_on<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        ray: &Ray,
        w: Walk,
        acc: &mut O::Acc,
        optics: O,
        c: &mut Counters,
        counted: &mut u64,
    ) -> Outcome {
        #[inline(never)]
        fn baseline<P: Proj, O: Optics, const LAZY: bool>(
            wk: &Walker,
            (ray, w): (&Ray, Walk),
            acc: &mut O::Acc,
            optics: O,
            (c, counted): (&mut Counters, &mut u64),
        ) -> Outcome {
            wk.walk::<P, O, LAZY>(ray, w, acc, optics, c, counted)
        }
        #[cfg(target_arch = "x86_64")]
        #[inline(never)]
        #[target_feature(enable = "avx2")]
        fn avx2<P: Proj, O: Optics, const LAZY: bool>(
            wk: &Walker,
            (ray, w): (&Ray, Walk),
            acc: &mut O::Acc,
            optics: O,
            (c, counted): (&mut Counters, &mut u64),
        ) -> Outcome {
            wk.walk::<P, O, LAZY>(ray, w, acc, optics, c, counted)
        }
        match self.isa {
            // SAFETY: the token says the CPU runs AVX2.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(_) => unsafe {
                avx2::<P, O, LAZY>(self, (ray, w), acc, optics, (c, counted))
            },
            Isa::Baseline => baseline::<P, O, LAZY>(self, (ray, w), acc, optics, (c, counted)),
        }
    }

    /// Walk from `w` until the ray leaves the mesh (inlined into the
    /// compilations of [`Self::walk_on`]).
    #[inline(always)]
    fn walk<P: Proj, O: Optics, const LAZY: bool>(
        &self,
        ray: &Ray,
        mut w: Walk,
        acc: &mut O::Acc,
        optics: O,
        c: &mut Counters,
        counted: &mut u64,
    ) -> Outcome {
        let tol = self.k.tol;
        // Segments are counted here and added once on return.
        let mut steps = 0u32;
        // The cell, its slot opposite the entry face and the entry depth
        // and scalar, as locals the compiler keeps in registers (as fields
        // of the walk state they went through the stack each step).
        let (mut cur, mut slot, mut t_in, mut s_in) = (w.cell, w.slot, w.t_in, w.s_in);
        let out = loop {
            steps += 1;
            if steps > self.k.step_limit {
                steps -= 1;
                break Outcome::Fail;
            }
            let cv = self.cells.verts(cur);
            if LAZY && self.vc.first_reach(cur, self.k.epoch) {
                c.cells += 1;
            }
            // `& 3` says what the slot is (0..4), sparing a bounds check.
            let vid = self.cells.vert(cur, slot & 3);
            let v = self.vc.fetch::<LAZY>(vid, &self.k, counted);
            let rv = rel::<P>(ray, &v);
            // An entry face with all three sides too close to call holds
            // the ray in its plane: its crossing is anywhere along the
            // overlap, so a tie on the shared edge says nothing about the
            // step's length.
            let flat_in = w.s[0] + w.s[1] + w.s[2] < DEGENERATE;
            // Sides of the edges from the new vertex to the entry triple.
            let sv = [
                self.side_to::<P, LAZY>(ray, &v, rv, (w.id[0], w.r[0]), tol, counted),
                self.side_to::<P, LAZY>(ray, &v, rv, (w.id[1], w.r[1]), tol, counted),
                self.side_to::<P, LAZY>(ray, &v, rv, (w.id[2], w.r[2]), tol, counted),
            ];
            // The exit face is the other face the line passes through: the
            // one opposite triple vertex k, made of v and the other two.
            // Vertex k is replaced by v in place: the triple stays a
            // positive cycle, and only the two sides at slot k change; the
            // third is the side of the edge the entry and exit faces share.
            let (opp, shared);
            if sv[1] > 0.0 && sv[2] < 0.0 {
                opp = w.id[0];
                w.s[2] = -sv[2];
                w.s[0] = sv[1];
                shared = w.s[1];
                w.id[0] = vid;
                w.zs[0] = v.zs();
                w.r[0] = rv;
            } else if sv[2] > 0.0 && sv[0] < 0.0 {
                opp = w.id[1];
                w.s[0] = -sv[0];
                w.s[1] = sv[2];
                shared = w.s[2];
                w.id[1] = vid;
                w.zs[1] = v.zs();
                w.r[1] = rv;
            } else if sv[0] > 0.0 && sv[1] < 0.0 {
                opp = w.id[2];
                w.s[1] = -sv[1];
                w.s[2] = sv[0];
                shared = w.s[0];
                w.id[2] = vid;
                w.zs[2] = v.zs();
                w.r[2] = rv;
            } else {
                steps -= 1;
                break Outcome::Fail;
            }
            let sum = w.s[0] + w.s[1] + w.s[2];
            let (t_out, s_out) = if sum < DEGENERATE || (near_edge(shared) && !flat_in) {
                // All three sides too close to call: the ray lies in the
                // exit face's plane, where any depth along the overlap is the
                // crossing. Taking the entry depth keeps the ray's total length
                // (the next cell gets it) and never runs past the true exit.
                // Or the ray meets the shared edge's line (within rounding)
                // and lies in neither face's plane: both faces are crossed
                // at that one point, so the exit is the entry.
                (t_in, s_in)
            } else {
                let (z, s_out) =
                    plucker::hit_sum(w.zs[0], w.zs[1], w.zs[2], w.s[0], w.s[1], w.s[2], sum);
                (z * ray.t_scale, s_out)
            };
            // Clip to the part in front of the ray origin.
            if t_out > 0.0 {
                let (t0, s0) = if t_in < 0.0 {
                    let u = -t_in / (t_out - t_in);
                    (0.0, s_in + (s_out - s_in) * u)
                } else {
                    (t_in, s_in)
                };
                optics.segment(acc, self.tf, s0, s_out, (t_out - t0).max(0.0));
            }
            if optics.done(acc) {
                break Outcome::Done;
            }
            // The cell slot of the vertex opposite the exit face.
            // Opp is one of the four (a vertex of the entry face), so at
            // most one term is set; `& 3` spares the bounds check.
            let jslot = ((cv[1] == opp) as usize
                + 2 * (cv[2] == opp) as usize
                + 3 * (cv[3] == opp) as usize)
                & 3;
            let nb = self.cells.neighbor(cur, jslot);
            let t_next = t_out.max(t_in);
            let Some((next, back)) = nb.get() else {
                break Outcome::Exit(t_next);
            };
            cur = next.0;
            slot = back;
            t_in = t_next;
            s_in = s_out;
        };
        c.segments += steps as u64;
        out
    }

    /// [`side`] of the edge from the new vertex `v` (offset `rv`) to the
    /// triple vertex `id` (offset `r`): the fast product inline, and for
    /// the rare product the filter cannot decide, the vertex fetched again
    /// by id (the same frame coordinates, bit for bit) for the exact sign.
    #[inline(always)]
    fn side_to<P: Proj, const LAZY: bool>(
        &self,
        ray: &Ray,
        v: &FVert,
        rv: Rel,
        (id, r): (u32, Rel),
        tol: f64,
        counted: &mut u64,
    ) -> Side {
        match plucker::fast_side(rv, r, tol) {
            Some(x) => x,
            None => self.side_exact::<P, LAZY>(ray, (v.x, v.y, v.z), id, counted),
        }
    }

    /// The cold half of [`Self::side_to`]; the new vertex comes as scalars,
    /// so the walk need not give it an address.
    #[cold]
    #[inline(never)]
    fn side_exact<P: Proj, const LAZY: bool>(
        &self,
        ray: &Ray,
        (x, y, z): (f64, f64, f64),
        id: u32,
        counted: &mut u64,
    ) -> Side {
        let v = FVert { x, y, z, s: 0.0 };
        let b = self.vc.fetch::<LAZY>(id, &self.k, counted);
        plucker::exact_side_of::<P>(ray, &v, &b)
    }

    /// The walk state of a ray whose origin lies inside the mesh, or `None`.
    ///
    /// A cell holds the origin when the ray's line enters it at `t <= 0`
    /// (or within the eye-plane clip depth after it) and leaves it at `t > 0`. Face depths are computed canonically (vertices
    /// in id order), so neighbouring cells agree on a shared face and exactly
    /// one cell takes a ray whose origin lies on it.
    fn near_start<P: Proj, const LAZY: bool>(
        &self,
        ray: &Ray,
        i: u32,
        j: u32,
        counted: &mut u64,
    ) -> Option<Walk> {
        let tol = self.k.tol;
        for (n, &ci) in self.near.cells.iter().enumerate() {
            let b = self.near.boxes[n];
            if i < b[0] as u32 || i > b[2] as u32 || j < b[1] as u32 || j > b[3] as u32 {
                continue;
            }
            let cell = self.cells.get(ci);
            let p = cell.v.map(|v| self.vc.fetch::<LAZY>(v, &self.k, counted));
            let pr = p.map(|q| rel::<P>(ray, &q));
            let mut enter: Option<(usize, [Side; 3], f64, f64)> = None;
            let mut exit: Option<(usize, f64)> = None;
            for (k, lf) in LOCAL_FACES.iter().enumerate() {
                let id = lf.map(|x| cell.v[x]);
                let q = lf.map(|x| p[x]);
                let r = lf.map(|x| pr[x]);
                let s = [
                    side::<P>(ray, &q[0], r[0], &q[1], r[1], tol),
                    side::<P>(ray, &q[1], r[1], &q[2], r[2], tol),
                    side::<P>(ray, &q[2], r[2], &q[0], r[0], tol),
                ];
                if s.iter().all(|x| *x > 0.0) {
                    let (z, sv) = hit_canonical(id, q, [s[0], s[1], s[2]]);
                    enter = Some((k, s, z * ray.t_scale, sv));
                } else if s.iter().all(|x| *x < 0.0) {
                    // Reverse to a positive triple for the canonical depth.
                    let rid = [id[0], id[2], id[1]];
                    let rq = [q[0], q[2], q[1]];
                    let (z, _) = hit_canonical(rid, rq, [-s[2], -s[1], -s[0]]);
                    exit = Some((k, z * ray.t_scale));
                }
            }
            if let (Some((k, s, t_in, s_in)), Some((k_out, t_out))) = (enter, exit) {
                if self.near.on_skeleton[n]
                    && cell.n[k_out].get().is_none()
                    && t_out <= SKELETON_NEAR * self.k.diag
                {
                    // The ray leaves the mesh right at its origin: it only
                    // touches the mesh there, which is not a hit.
                    continue;
                }
                // A cell also takes a ray whose entry lies in front of the
                // origin by less than twice the eye-plane clip depth (in
                // camera z): an eye on (or just off) a boundary face sees
                // that face edge-on, and the projection bins only the part
                // beyond the clip depth, so the entry lists cannot be relied
                // on to hold it. If the entry
                // list has the same face too, the walk skips it (it lies
                // behind the exit depth).
                if t_in <= 2.0 * ZMIN * self.k.diag * ray.t_scale && t_out > 0.0 {
                    let lf = LOCAL_FACES[k];
                    return Some(Walk {
                        cell: ci,
                        slot: k,
                        id: lf.map(|x| cell.v[x]),
                        zs: lf.map(|x| p[x].zs()),
                        r: lf.map(|x| pr[x]),
                        s,
                        t_in,
                        s_in,
                    });
                }
            }
        }
        None
    }
}

/// [`plucker::hit`] with the sum taken in vertex-id order, so that both cells
/// of a face get bit-identical depths.
fn hit_canonical(id: [u32; 3], v: [FVert; 3], s: [f64; 3]) -> (f64, f64) {
    // Weight of vertex k is the side of the edge opposite it.
    let mut wv = [
        (id[0], s[1], v[0]),
        (id[1], s[2], v[1]),
        (id[2], s[0], v[2]),
    ];
    // Three compare-exchanges, not a sort call (an entry test costs one of
    // these): a cell's vertex ids are distinct (the mesh drops cells that
    // repeat one), so the order is the one any sort gives.
    if wv[0].0 > wv[1].0 {
        wv.swap(0, 1);
    }
    if wv[1].0 > wv[2].0 {
        wv.swap(1, 2);
    }
    if wv[0].0 > wv[1].0 {
        wv.swap(0, 1);
    }
    let sum = wv[0].1 + wv[1].1 + wv[2].1;
    if sum > 0.0 {
        (
            (wv[0].1 * wv[0].2.z + wv[1].1 * wv[1].2.z + wv[2].1 * wv[2].2.z) / sum,
            (wv[0].1 * wv[0].2.s + wv[1].1 * wv[1].2.s + wv[2].1 * wv[2].2.s) / sum,
        )
    } else {
        (
            (wv[0].2.z + wv[1].2.z + wv[2].2.z) / 3.0,
            (wv[0].2.s + wv[1].2.s + wv[2].2.s) / 3.0,
        )
    }
}
