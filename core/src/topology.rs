//! The face adjacency of a tetrahedral mesh: the compact resident form the
//! walk reads ([`Adjacency`]: four packed [`Neighbor`]s per cell and the
//! boundary as `(cell, slot)` pairs), and the full face table built on
//! demand from it ([`Topology`]: unique faces, their cells, each cell's
//! faces), for the few callers that number faces.
//!
//! # Why it is built this way
//! Both are built from one bucketing of the `4n` face slots (`4 t + i`, face
//! `i` of cell `t`) by each face's smallest vertex id into one flat `u32`
//! array (4 bytes per slot; each bin's scratch adds about 36 bytes per slot
//! of that bin while it is matched), then each short
//! bucket sorted by the face's other two vertex ids and its slot, read from
//! the tetrahedra (nothing per slot is stored beside its id). No stage is a
//! serial pass over the slots, which on two threads was most of a load's
//! critical path: fixed chunks of cells count their slots per *bin* of
//! vertices and then scatter them to their own positions in each bin (a
//! bin then holds its slots in slot order, whatever the thread count), and
//! each bin, in parallel, counting-sorts its slots by smallest vertex in a
//! scratch of its own, sorts and matches each vertex's bucket, and writes
//! the neighbours of the slots it holds straight into the mesh's shared
//! array. Each slot is written by the one bucket that holds it, so the
//! result is the same whatever the thread count, and a non-manifold face
//! is reported as the first in bucket order, as a sequential scan finds
//! it. Face ids follow the bucket order, as the boundary list does, so the
//! face table and the boundary order are those of the sequential build
//! before the adjacency became compact.

use crate::ids::{FaceId, Neighbor, TetId, VertId};
use crate::mesh::{MeshError, LOCAL_FACES};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;

/// A boundary face, as the one cell behind it and the slot of the face in
/// that cell; its outward-oriented vertices are the cell's
/// [`LOCAL_FACES`]`[slot]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundarySlot {
    /// The cell behind the face.
    pub cell: TetId,
    /// The face's slot in the cell (the vertex opposite it).
    pub slot: u8,
}

impl BoundarySlot {
    /// The face's vertices, ordered so that `(v1 - v0) x (v2 - v0)` points
    /// out of the mesh.
    #[inline]
    pub fn vertices(self, tets: &[[VertId; 4]]) -> [VertId; 3] {
        let tv = tets[self.cell.idx()];
        LOCAL_FACES[self.slot as usize & 3].map(|k| tv[k])
    }
}

/// What the mesh keeps of its topology: per cell the neighbour across each
/// face (with its back-slot), and the boundary faces in face-id order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Adjacency {
    /// Per cell, the neighbour across the face opposite each vertex
    /// (shared: the renderer reads the mesh's own copy).
    pub neighbors: Arc<[[Neighbor; 4]]>,
    /// The boundary faces, in the order of their face ids.
    pub boundary: Vec<BoundarySlot>,
}

/// The full face table of a tetrahedral mesh, built on demand
/// ([`crate::Mesh::face_table`]); the mesh does not keep it.
///
/// All arrays are flat and indexed by the `u32` ids. Raw `u32::MAX` entries
/// mean "none" (a boundary side); use [`TetId::get`] to turn them into
/// `Option`s.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Topology {
    /// Unique faces. A boundary face is ordered so that its normal
    /// `(v1 - v0) x (v2 - v0)` points out of the mesh; an interior face is
    /// ordered outward from `face_cells[f][0]`.
    pub faces: Vec<[VertId; 3]>,
    /// The one or two tetrahedra of each face; the second is `TetId::NONE` on
    /// the boundary.
    pub face_cells: Vec<[TetId; 2]>,
    /// Per tetrahedron, the face opposite each of its four vertices.
    pub tet_faces: Vec<[FaceId; 4]>,
    /// The boundary faces, in face-id order.
    pub boundary_faces: Vec<FaceId>,
    /// Per vertex: does it lie on a boundary face?
    pub boundary_vertex: Vec<bool>,
}

impl Topology {
    /// Number of unique faces.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Whether face `f` is on the boundary.
    #[inline]
    pub fn is_boundary(&self, f: FaceId) -> bool {
        self.face_cells[f.idx()][1].is_none()
    }

    /// Number of boundary vertices.
    pub fn boundary_vertex_count(&self) -> usize {
        self.boundary_vertex.iter().filter(|&&b| b).count()
    }
}

/// The vertex ids of face slot `s`, sorted.
#[inline]
fn sorted_face(tets: &[[VertId; 4]], s: u32) -> [u32; 3] {
    let tv = &tets[(s / 4) as usize];
    let lf = LOCAL_FACES[(s % 4) as usize];
    let mut k = [tv[lf[0]].0, tv[lf[1]].0, tv[lf[2]].0];
    if k[0] > k[1] {
        k.swap(0, 1);
    }
    if k[1] > k[2] {
        k.swap(1, 2);
    }
    if k[0] > k[1] {
        k.swap(0, 1);
    }
    k
}

/// The smallest vertex id of each of a cell's four faces (face `i` is
/// opposite vertex `i`), from the minima of the two vertex pairs: six
/// branch-free minima, the same as `sorted_face(..)[0]` for each slot at a
/// fraction of its cost (the counting passes take it twice per cell).
#[inline]
fn face_mins(t: &[VertId; 4]) -> [u32; 4] {
    let [a, b, c, d] = t.map(|x| x.0);
    let (ab, cd) = (a.min(b), c.min(d));
    [b.min(cd), a.min(cd), ab.min(d), ab.min(c)]
}

/// The bucketing of the face slots: which vertices share a bin, and how
/// the cells are cut into chunks for the two counting passes.
#[derive(Clone, Copy, Debug)]
struct Bins {
    /// A vertex `v` is in bin `v >> shift`.
    shift: u32,
    /// Number of bins.
    count: usize,
    /// Cells per chunk of the counting and scattering passes.
    chunk: usize,
}

/// Vertices per bin at least (a bin's local counts fit the L1 cache).
const MIN_BIN_SHIFT: u32 = 10;
/// At most this many bins, and this many chunks of cells, so the per-chunk
/// counts stay small (at most 16 MiB) whatever the mesh's size.
const MAX_BINS: usize = 1 << 14;
const MAX_CHUNKS: usize = 256;
/// Cells per chunk at least: a task's worth of work.
const MIN_CHUNK: usize = 1 << 14;

impl Bins {
    fn new(nv: usize, nt: usize) -> Bins {
        let mut shift = MIN_BIN_SHIFT;
        while (nv >> shift) + 1 > MAX_BINS {
            shift += 1;
        }
        Bins {
            shift,
            count: (nv >> shift) + 1,
            chunk: nt.div_ceil(MAX_CHUNKS).max(MIN_CHUNK),
        }
    }

    #[inline]
    fn of(&self, v: u32) -> usize {
        (v >> self.shift) as usize
    }
}

/// A thread's scratch for matching the slots of one bin.
#[derive(Default)]
struct BinScratch {
    /// Per slot of the bin: (other two vertices, slot), in slot order.
    keyed: Vec<(u64, u32)>,
    /// Per slot of the bin: its smallest vertex, less the bin's first.
    local: Vec<u32>,
    /// The same, counting-sorted by smallest vertex.
    sorted: Vec<(u64, u32)>,
    /// Bucket starts in `sorted`, per vertex of the bin.
    start: Vec<u32>,
    /// The next free position of each bucket while scattering.
    fill: Vec<u32>,
}

/// The face slots bucketed by smallest vertex, each bucket sorted by
/// (other two vertices, slot), with `matched(group)` called on every group
/// of one or two slots (one face), in parallel. Returns the slot array and
/// the boundary slots (groups of one) in bucket order.
///
/// Two counting sorts, both parallel and deterministic: the cells are cut
/// into fixed chunks, each chunk counts its slots per bin of vertices and
/// then scatters them to its own positions in each bin (so a bin holds its
/// slots in slot order whatever the thread count); then each bin, on its
/// own, counting-sorts its slots by smallest vertex and sorts each
/// vertex's bucket. No stage has a serial pass over the slots.
fn match_faces(
    nv: usize,
    tets: &[[VertId; 4]],
    matched: impl Fn(&[u32]) + Sync,
) -> Result<(Vec<AtomicU32>, Vec<u32>), MeshError> {
    let slots_n = tets.len() * 4;
    let bins = Bins::new(nv, tets.len());
    // Per chunk of cells, its slots per bin.
    let mut place: Vec<Vec<u32>> = tets
        .par_chunks(bins.chunk)
        .map(|chunk| {
            let mut count = vec![0u32; bins.count];
            for t in chunk {
                for m in face_mins(t) {
                    count[bins.of(m)] += 1;
                }
            }
            count
        })
        .collect();
    // Bin starts, and each chunk's first position in each bin (chunks in
    // order within a bin).
    let mut bin_start = vec![0u32; bins.count + 1];
    let mut at = 0u32;
    for (b, start) in bin_start.iter_mut().take(bins.count).enumerate() {
        *start = at;
        for chunk in place.iter_mut() {
            let n = chunk[b];
            chunk[b] = at;
            at += n;
        }
    }
    bin_start[bins.count] = at;
    let slots: Vec<AtomicU32> = (0..slots_n)
        .into_par_iter()
        .map(|_| AtomicU32::new(0))
        .collect();
    tets.par_chunks(bins.chunk)
        .zip(place.par_iter_mut())
        .enumerate()
        .for_each(|(c, (chunk, pos))| {
            let first = (c * bins.chunk * 4) as u32;
            for (k, t) in chunk.iter().enumerate() {
                for (i, m) in face_mins(t).into_iter().enumerate() {
                    let p = &mut pos[bins.of(m)];
                    slots[*p as usize].store(first + (4 * k + i) as u32, Ordering::Relaxed);
                    *p += 1;
                }
            }
        });
    drop(place);
    let results: Vec<Result<Vec<u32>, MeshError>> = (0..bins.count)
        .into_par_iter()
        .map_init(BinScratch::default, |s, b| {
            let region = &slots[bin_start[b] as usize..bin_start[b + 1] as usize];
            let first_v = (b as u32) << bins.shift;
            let width = (1usize << bins.shift).min(nv.saturating_sub(first_v as usize));
            s.keyed.clear();
            s.local.clear();
            s.start.clear();
            s.start.resize(width + 1, 0);
            for slot in region {
                let id = slot.load(Ordering::Relaxed);
                let k = sorted_face(tets, id);
                let v = k[0] - first_v;
                s.keyed.push((((k[1] as u64) << 32) | k[2] as u64, id));
                s.local.push(v);
                s.start[v as usize + 1] += 1;
            }
            for v in 0..width {
                s.start[v + 1] += s.start[v];
            }
            s.sorted.clear();
            s.sorted.resize(s.keyed.len(), (0, 0));
            s.fill.clear();
            s.fill.extend_from_slice(&s.start);
            for (e, &v) in s.keyed.iter().zip(&s.local) {
                let p = &mut s.fill[v as usize];
                s.sorted[*p as usize] = *e;
                *p += 1;
            }
            let mut boundary = Vec::new();
            let mut group = [0u32; 2];
            for v in 0..width {
                let bucket = &mut s.sorted[s.start[v] as usize..s.start[v + 1] as usize];
                bucket.sort_unstable();
                let mut i = 0;
                while i < bucket.len() {
                    let key = bucket[i].0;
                    let mut j = i + 1;
                    while j < bucket.len() && bucket[j].0 == key {
                        j += 1;
                    }
                    if j - i > 2 {
                        return Err(MeshError::NonManifold {
                            face: [first_v + v as u32, (key >> 32) as u32, key as u32],
                            count: j - i,
                            first: bucket[i..j]
                                .iter()
                                .take(3)
                                .map(|e| (e.1 / 4) as usize)
                                .collect(),
                        });
                    }
                    for (g, e) in group.iter_mut().zip(&bucket[i..j]) {
                        *g = e.1;
                    }
                    if j - i == 1 {
                        boundary.push(group[0]);
                    }
                    matched(&group[..j - i]);
                    i = j;
                }
            }
            for (slot, e) in region.iter().zip(s.sorted.iter()) {
                slot.store(e.1, Ordering::Relaxed);
            }
            Ok(boundary)
        })
        .collect();
    let mut boundary = Vec::new();
    for r in results {
        boundary.extend(r?);
    }
    Ok((slots, boundary))
}

/// Build the compact adjacency of positively oriented tetrahedra over `nv`
/// vertices, in parallel; the same whatever the thread count.
///
/// The cells must be validated as [`crate::Mesh::new`] validates them:
/// every vertex id below `nv`, fewer than 2^30 cells. This function does
/// not check again (it is on the load's critical path); an id of `nv` or
/// more panics on an index.
pub fn build_adjacency(nv: usize, tets: &[[VertId; 4]]) -> Result<Adjacency, MeshError> {
    // The shared array itself, set to "no neighbour" in parallel, then
    // written slot by slot by the matching: no second array, no copy.
    let mut raw = Arc::<[[Neighbor; 4]]>::new_uninit_slice(tets.len());
    Arc::make_mut(&mut raw).par_iter_mut().for_each(|c| {
        c.write([Neighbor::NONE; 4]);
    });
    // SAFETY: every element was written just above.
    let mut neighbors = unsafe { raw.assume_init() };
    let nb = atomic_view(Arc::make_mut(&mut neighbors));
    let link = |from: u32, to: u32| {
        let n = Neighbor::new(TetId(to / 4), (to % 4) as usize);
        nb[from as usize].store(n.bits(), Ordering::Relaxed);
    };
    let (slots, boundary) = match_faces(nv, tets, |g| {
        if let [a, b] = *g {
            link(a, b);
            link(b, a);
        }
    })?;
    drop(slots);
    Ok(Adjacency {
        neighbors,
        boundary: boundary
            .into_iter()
            .map(|s| BoundarySlot {
                cell: TetId(s / 4),
                slot: (s % 4) as u8,
            })
            .collect(),
    })
}

// A neighbour is one `u32`, laid out as an `AtomicU32`.
const _: () = assert!(
    std::mem::size_of::<Neighbor>() == std::mem::size_of::<AtomicU32>()
        && std::mem::align_of::<Neighbor>() == std::mem::align_of::<AtomicU32>()
);

/// The cells' neighbours as one atomic word per face slot (`4 t + i`), so
/// the matching's parallel buckets can each write the slots they hold
/// (relaxed stores: plain writes, each slot written by one bucket).
fn atomic_view(cells: &mut [[Neighbor; 4]]) -> &[AtomicU32] {
    let len = cells.len() * 4;
    // SAFETY: `Neighbor` is `repr(transparent)` over a `u32`, whose size,
    // alignment and bit validity are those of `AtomicU32` (asserted above),
    // and every `u32` is a valid `Neighbor`; the exclusive borrow of the
    // cells lasts as long as the view, so nothing else touches them.
    unsafe { std::slice::from_raw_parts(cells.as_mut_ptr().cast::<AtomicU32>(), len) }
}

/// The full face table of `tets` over `nv` vertices, whose neighbours are
/// `neighbors` (built by [`build_adjacency`] from the same cells).
pub fn face_table(nv: usize, tets: &[[VertId; 4]], neighbors: &[[Neighbor; 4]]) -> Topology {
    // The mesh was matched once, so this cannot fail; an error would mean
    // `adj` is not the adjacency of `tets`, and then the table is empty.
    let Ok((slots, _)) = match_faces(nv, tets, |_| {}) else {
        return Topology::default();
    };
    let nt = tets.len();
    let mut faces: Vec<[VertId; 3]> = Vec::with_capacity(2 * nt + nt / 8);
    let mut face_cells: Vec<[TetId; 2]> = Vec::with_capacity(faces.capacity());
    let mut tet_faces = vec![[FaceId::NONE; 4]; nt];
    let mut boundary_faces = Vec::new();
    let mut boundary_vertex = vec![false; nv];
    for s in slots.into_iter().map(AtomicU32::into_inner) {
        let (t, l) = ((s / 4) as usize, (s % 4) as usize);
        let other = neighbors[t][l].get();
        if let Some((n, back)) = other {
            // The second slot of an interior face was numbered with the first.
            if (n.0 * 4 + back as u32) < s {
                continue;
            }
        }
        let fid = FaceId(faces.len() as u32);
        let tv = &tets[t];
        let f = LOCAL_FACES[l].map(|k| tv[k]);
        faces.push(f);
        tet_faces[t][l] = fid;
        match other {
            Some((n, back)) => {
                tet_faces[n.idx()][back] = fid;
                face_cells.push([TetId(t as u32), n]);
            }
            None => {
                face_cells.push([TetId(t as u32), TetId::NONE]);
                boundary_faces.push(fid);
                for v in f {
                    boundary_vertex[v.idx()] = true;
                }
            }
        }
    }
    Topology {
        faces,
        face_cells,
        tet_faces,
        boundary_faces,
        boundary_vertex,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block of `(n - 1)^3` cubes split five ways (the structured grid's
    /// pinned split, whose faces conform) over the grid's vertex ids.
    fn block(n: usize) -> (usize, Vec<[VertId; 4]>) {
        (n * n * n, crate::structured::split([n, n, n]))
    }

    #[test]
    fn neighbours_are_mutual_and_the_table_agrees() {
        let (nv, tets) = block(3);
        let adj = build_adjacency(nv, &tets).unwrap();
        for (t, n) in adj.neighbors.iter().enumerate() {
            for (i, nb) in n.iter().enumerate() {
                if let Some((c, back)) = nb.get() {
                    assert_eq!(
                        adj.neighbors[c.idx()][back].get(),
                        Some((TetId(t as u32), i))
                    );
                    let mut a = LOCAL_FACES[i].map(|k| tets[t][k].0);
                    let mut b = LOCAL_FACES[back].map(|k| tets[c.idx()][k].0);
                    a.sort_unstable();
                    b.sort_unstable();
                    assert_eq!(a, b);
                }
            }
        }
        // 8 cubes, 2 x 2 squares on each of 6 sides, 2 triangles each.
        assert_eq!(adj.boundary.len(), 48);
        let topo = face_table(nv, &tets, &adj.neighbors);
        assert_eq!(topo.faces.len(), (4 * tets.len() + 48) / 2);
        assert_eq!(topo.boundary_faces.len(), 48);
        for (b, &f) in adj.boundary.iter().zip(&topo.boundary_faces) {
            assert_eq!(b.vertices(&tets), topo.faces[f.idx()]);
            assert_eq!(topo.face_cells[f.idx()], [b.cell, TetId::NONE]);
        }
        assert!(topo.tet_faces.iter().flatten().all(|f| !f.is_none()));
        // Every vertex of the 3^3 grid but the centre is on the boundary.
        assert_eq!(topo.boundary_vertex_count(), nv - 1);
    }

    #[test]
    fn face_ids_follow_the_sorted_order() {
        // Independent truth: every slot keyed by its sorted vertices, sorted
        // globally; a face is numbered at its first slot.
        let (nv, tets) = block(4);
        let mut all: Vec<([u32; 3], u32)> = (0..4 * tets.len() as u32)
            .map(|s| (sorted_face(&tets, s), s))
            .collect();
        all.sort_unstable();
        all.dedup_by(|b, a| a.0 == b.0);
        let topo = face_table(nv, &tets, &build_adjacency(nv, &tets).unwrap().neighbors);
        assert_eq!(topo.faces.len(), all.len());
        for (f, &(_, s)) in topo.faces.iter().zip(&all) {
            let tv = tets[(s / 4) as usize];
            assert_eq!(*f, LOCAL_FACES[(s % 4) as usize].map(|k| tv[k]));
        }
    }

    #[test]
    fn a_face_of_three_cells_is_the_first_in_order() {
        let (nv, mut tets) = block(3);
        let adj = build_adjacency(nv, &tets).unwrap();
        // A copy of cell 3: its interior faces are then shared three ways,
        // and the error names the least of them.
        let expected = (0..4)
            .filter(|&i| adj.neighbors[3][i].get().is_some())
            .map(|i| sorted_face(&tets, 12 + i as u32))
            .min();
        tets.push(tets[3]);
        match build_adjacency(nv, &tets) {
            Err(MeshError::NonManifold { face, count, first }) => {
                assert_eq!(Some(face), expected);
                assert_eq!(count, 3);
                assert!(first.contains(&3) && first.contains(&(tets.len() - 1)));
            }
            other => panic!("expected non-manifold, got {other:?}"),
        }
    }

    #[test]
    fn same_result_whatever_the_thread_count() {
        // 40,000 cells: three chunks of cells and ten bins of vertices.
        let (nv, tets) = block(21);
        let bins = Bins::new(nv, tets.len());
        assert!(bins.count > 2 && tets.len() > 2 * bins.chunk);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let adj = build_adjacency(nv, &tets).unwrap();
                    let topo = face_table(nv, &tets, &adj.neighbors);
                    (adj, topo)
                })
        };
        let one = run(1);
        for threads in [2, 3, 4] {
            assert_eq!(run(threads), one);
        }
    }
}
