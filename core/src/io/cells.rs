//! VTK cells as tetrahedra: the cell type ids the readers know, and the
//! conforming split of hexahedra, voxels, wedges and pyramids that both VTK
//! readers ([`super::vtk`] and [`super::vtu`]) apply through
//! [`tetrahedralize`].
//!
//! Every quadrilateral face is cut along the diagonal through its corner with
//! the smallest global point id, so neighbouring cells agree on it without
//! seeing each other, and the split of a whole file is conforming.

use super::error::Problem;
use crate::ids::VertId;
use std::collections::BTreeMap;

/// VTK cell type ids used by the readers.
pub mod cell_type {
    /// `VTK_EMPTY_CELL`.
    pub const EMPTY: i64 = 0;
    /// `VTK_TETRA`.
    pub const TETRA: i64 = 10;
    /// `VTK_VOXEL`.
    pub const VOXEL: i64 = 11;
    /// `VTK_HEXAHEDRON`.
    pub const HEXAHEDRON: i64 = 12;
    /// `VTK_WEDGE`.
    pub const WEDGE: i64 = 13;
    /// `VTK_PYRAMID`.
    pub const PYRAMID: i64 = 14;
}

/// A readable name for a VTK cell type id, for messages.
pub fn cell_type_name(t: i64) -> &'static str {
    match t {
        0 => "empty cell",
        1 => "vertex",
        2 => "poly-vertex",
        3 => "line",
        4 => "poly-line",
        5 => "triangle",
        6 => "triangle strip",
        7 => "polygon",
        8 => "pixel",
        9 => "quad",
        10 => "tetra",
        11 => "voxel",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        15 => "pentagonal prism",
        16 => "hexagonal prism",
        21 => "quadratic edge",
        22 => "quadratic triangle",
        23 => "quadratic quad",
        24 => "quadratic tetra",
        25 => "quadratic hexahedron",
        26 => "quadratic wedge",
        27 => "quadratic pyramid",
        28 => "biquadratic quad",
        29 => "triquadratic hexahedron",
        30 => "quadratic linear quad",
        31 => "quadratic linear wedge",
        32 => "biquadratic quadratic wedge",
        33 => "biquadratic quadratic hexahedron",
        34 => "biquadratic triangle",
        35 => "cubic line",
        36 => "quadratic polygon",
        37 => "triquadratic pyramid",
        41 => "convex point set",
        42 => "polyhedron",
        51..=56 => "parametric cell",
        60..=67 => "higher-order cell",
        68..=74 => "Lagrange cell",
        75..=82 => "Bezier cell",
        _ => "unknown cell type",
    }
}

/// The result of [`tetrahedralize`].
#[derive(Clone, Debug, Default)]
pub struct CellSplit {
    /// The tetrahedra, oriented as the VTK cell ordering implies (so a
    /// correctly ordered cell gives positive tetrahedra).
    pub tets: Vec<[VertId; 4]>,
    /// Warnings (skipped lower-dimensional cells).
    pub warnings: Vec<String>,
}

/// Reference coordinates of the VTK hexahedron corners.
const HEX_REF: [[i32; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];
/// Faces of the VTK hexahedron, each a cycle.
const HEX_FACES: [&[usize]; 6] = [
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
    &[0, 1, 5, 4],
    &[1, 2, 6, 5],
    &[2, 3, 7, 6],
    &[3, 0, 4, 7],
];
/// Hexahedron corner `k` is voxel corner `VOXEL_ORDER[k]` (the voxel orders
/// its corners x fastest, then y, then z; the map is its own inverse).
const VOXEL_ORDER: [usize; 8] = [0, 1, 3, 2, 4, 5, 7, 6];
/// Reference coordinates of the VTK wedge: (0, 1, 2) is the bottom triangle.
const WEDGE_REF: [[i32; 3]; 6] = [
    [0, 0, 0],
    [0, 1, 0],
    [1, 0, 0],
    [0, 0, 1],
    [0, 1, 1],
    [1, 0, 1],
];
const WEDGE_FACES: [&[usize]; 5] = [
    &[0, 1, 2],
    &[3, 5, 4],
    &[0, 3, 4, 1],
    &[1, 4, 5, 2],
    &[2, 5, 3, 0],
];
/// Reference coordinates of the VTK pyramid (doubled to stay integral).
const PYRAMID_REF: [[i32; 3]; 5] = [[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [1, 1, 2]];
const PYRAMID_FACES: [&[usize]; 5] = [
    &[0, 3, 2, 1],
    &[0, 1, 4],
    &[1, 2, 4],
    &[2, 3, 4],
    &[3, 0, 4],
];

/// Local index of the smallest global id (the first one on ties).
fn argmin(ids: &[u32]) -> usize {
    let mut best = 0;
    for (i, &v) in ids.iter().enumerate() {
        if ids.get(best).is_some_and(|&b| v < b) {
            best = i;
        }
    }
    best
}

/// The diagonal a quad face `[a, b, c, d]` is cut along: the one through its
/// vertex with the smallest global id.
fn quad_diagonal(f: [usize; 4], ids: &[u32]) -> (usize, usize) {
    let g = |l: usize| ids.get(l).copied().unwrap_or(u32::MAX);
    let m = f.iter().copied().min_by_key(|&l| (g(l), l)).unwrap_or(f[0]);
    if m == f[0] || m == f[2] {
        (f[0], f[2])
    } else {
        (f[1], f[3])
    }
}

/// Push the tetrahedron of local corners `l`, oriented positively in the
/// cell's reference coordinates.
fn push_local(l: [usize; 4], ids: &[u32], refc: &[[i32; 3]], out: &mut Vec<[VertId; 4]>) {
    let p = |i: usize| refc.get(l[i]).copied().unwrap_or([0; 3]);
    let (a, b, c, d) = (p(0), p(1), p(2), p(3));
    let sub = |u: [i32; 3], v: [i32; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let (u, v, w) = (sub(b, a), sub(c, a), sub(d, a));
    let det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]);
    let mut t = l.map(|i| VertId(ids.get(i).copied().unwrap_or(u32::MAX)));
    if det < 0 {
        t.swap(2, 3);
    }
    out.push(t);
}

/// Cone from the cell's smallest-id corner over every face not containing
/// it; quads are cut along the diagonal through their smallest-id corner.
fn cone(ids: &[u32], faces: &[&[usize]], refc: &[[i32; 3]], out: &mut Vec<[VertId; 4]>) {
    let apex = argmin(ids);
    for f in faces {
        if f.contains(&apex) {
            continue;
        }
        match *f {
            [a, b, c] => push_local([*a, *b, *c, apex], ids, refc, out),
            [a, b, c, d] => {
                let q = [*a, *b, *c, *d];
                if quad_diagonal(q, ids) == (q[0], q[2]) {
                    push_local([q[0], q[1], q[2], apex], ids, refc, out);
                    push_local([q[0], q[2], q[3], apex], ids, refc, out);
                } else {
                    push_local([q[0], q[1], q[3], apex], ids, refc, out);
                    push_local([q[1], q[2], q[3], apex], ids, refc, out);
                }
            }
            _ => {}
        }
    }
}

/// Split a hexahedron (VTK order). Every quad face is cut along the
/// diagonal through its smallest-id corner. When none of the three faces
/// opposite the smallest corner `v` is cut through the corner opposite `v`,
/// the five-tetrahedron split fits those diagonals; otherwise the cone from
/// `v` over the three far faces (six tetrahedra) does. Both always exist, so
/// no Steiner point is ever needed.
fn split_hex(ids: &[u32], out: &mut Vec<[VertId; 4]>) {
    let apex = argmin(ids);
    let dist = |i: usize, j: usize| -> i32 {
        match (HEX_REF.get(i), HEX_REF.get(j)) {
            (Some(a), Some(b)) => (0..3).map(|k| (a[k] - b[k]).abs()).sum(),
            _ => -1,
        }
    };
    let far = (0..8).find(|&j| dist(apex, j) == 3).unwrap_or(6);
    let mut through_far = false;
    for f in HEX_FACES {
        if f.contains(&apex) {
            continue;
        }
        if let [a, b, c, d] = *f {
            let (p, q) = quad_diagonal([a, b, c, d], ids);
            if p == far || q == far {
                through_far = true;
            }
        }
    }
    if through_far {
        cone(ids, &HEX_FACES, &HEX_REF, out);
        return;
    }
    let at =
        |from: usize, d: i32| -> Vec<usize> { (0..8).filter(|&j| dist(from, j) == d).collect() };
    if let [a, b, c] = at(apex, 2)[..] {
        push_local([apex, a, b, c], ids, &HEX_REF, out);
    }
    let mut corners = at(apex, 1);
    corners.push(far);
    for corner in corners {
        if let [a, b, c] = at(corner, 1)[..] {
            push_local([corner, a, b, c], ids, &HEX_REF, out);
        }
    }
}

/// Turn VTK cells into tetrahedra.
///
/// Cell `i` has type `types[i]` and the point ids
/// `conn[offsets[i]..offsets[i + 1]]` (so `offsets` has one more entry than
/// `types`).
///
/// - Tetrahedra (10) are kept as they are.
/// - Hexahedra (12), voxels (11), wedges (13) and pyramids (14) are split
///   into 5 or 6, 5 or 6, 3 and 2 tetrahedra. Every quadrilateral face is cut
///   along the diagonal through its corner with the smallest global point id
///   (Dompierre et al. 1999), so two cells sharing a quad cut it the same way
///   and the result is conforming across cells of any of these types. Inside
///   a cell the tetrahedra are the cone from its smallest-id corner over the
///   faces not containing it (a hexahedron uses the 5-split when its
///   diagonals allow it); that is valid for every diagonal pattern this rule
///   produces, so no Steiner points are needed. Cells are assumed convex;
///   cells with repeated point ids give tetrahedra that
///   [`Mesh::new`](crate::mesh::Mesh::new) drops.
/// - Empty cells and vertices, lines, triangles, quads and other
///   lower-dimensional cells (types 0–9) are skipped with one warning.
/// - Anything else is [`Problem::Unsupported`], naming each type and count.
///
/// Point ids must be in `0..npoints` and each cell must have the number of
/// points its type requires; otherwise [`Problem::Value`].
pub fn tetrahedralize(
    npoints: usize,
    types: &[i64],
    offsets: &[usize],
    conn: &[i64],
) -> Result<CellSplit, Problem> {
    split_cells(npoints, types, offsets, conn)
}

/// A column of integers as a reader holds it (see [`Column`]).
pub(crate) trait Ints {
    /// Entries.
    fn count(&self) -> usize;
    /// Entry `i` (`i < count()`).
    fn at(&self, i: usize) -> i64;
}

impl Ints for [i64] {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> i64 {
        self.get(i).copied().unwrap_or(-1)
    }
}

/// Cell offsets: entry `i` is where cell `i` starts in the connectivity
/// (one entry more than there are cells).
pub(crate) trait Offsets {
    /// Entries.
    fn count(&self) -> usize;
    /// Entry `i` (`i < count()`).
    fn at(&self, i: usize) -> usize;
}

impl Offsets for [usize] {
    fn count(&self) -> usize {
        self.len()
    }
    fn at(&self, i: usize) -> usize {
        self.get(i).copied().unwrap_or(usize::MAX)
    }
}

/// Offsets held narrow (the streamed legacy reader), leading 0 included.
impl Offsets for [u32] {
    fn count(&self) -> usize {
        self.len()
    }
    #[inline]
    fn at(&self, i: usize) -> usize {
        self.get(i).map_or(usize::MAX, |&o| o as usize)
    }
}

/// An integer array decoded as narrow as its values allow: the streamed
/// readers keep connectivity and offsets as `u32` and cell types as `u8`
/// when every value fits (the usual case), `i64` otherwise, so no
/// full-size `i64` copy of a big array is held.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Column {
    /// Values in `0..=255`.
    U8(Vec<u8>),
    /// Values in `0..=u32::MAX`.
    U32(Vec<u32>),
    /// Any values.
    I64(Vec<i64>),
}

impl Ints for Column {
    fn count(&self) -> usize {
        match self {
            Column::U8(v) => v.len(),
            Column::U32(v) => v.len(),
            Column::I64(v) => v.len(),
        }
    }
    #[inline]
    fn at(&self, i: usize) -> i64 {
        let v = match self {
            Column::U8(v) => v.get(i).map(|&x| i64::from(x)),
            Column::U32(v) => v.get(i).map(|&x| i64::from(x)),
            Column::I64(v) => v.get(i).copied(),
        };
        v.unwrap_or(-1)
    }
}

/// Offsets read as the end of each cell (`offsets` of a `.vtu`, `OFFSETS`
/// without its leading 0): a 0 is put in front. Entries must not be
/// negative (checked before).
pub(crate) struct Ends<'a>(pub(crate) &'a Column);

impl Offsets for Ends<'_> {
    fn count(&self) -> usize {
        self.0.count().saturating_add(1)
    }
    #[inline]
    fn at(&self, i: usize) -> usize {
        match i.checked_sub(1) {
            None => 0,
            Some(j) => usize::try_from(self.0.at(j)).unwrap_or(usize::MAX),
        }
    }
}

/// [`tetrahedralize`] over columns as the readers hold them; the same
/// tetrahedra, warnings and errors.
pub(crate) fn split_cells<T: Ints + ?Sized, O: Offsets + ?Sized, C: Ints + ?Sized>(
    npoints: usize,
    types: &T,
    offsets: &O,
    conn: &C,
) -> Result<CellSplit, Problem> {
    if offsets.count() != types.count().saturating_add(1) {
        return Err(Problem::Value(format!(
            "{} cell offsets for {} cell types",
            offsets.count(),
            types.count()
        )));
    }
    let mut out = CellSplit {
        tets: Vec::with_capacity(types.count()),
        warnings: Vec::new(),
    };
    let mut skipped: BTreeMap<i64, usize> = BTreeMap::new();
    let mut unsupported: BTreeMap<i64, usize> = BTreeMap::new();
    let mut ids = [0u32; 8];
    for i in 0..types.count() {
        let ty = types.at(i);
        let (s, e) = (offsets.at(i), offsets.at(i + 1));
        if s > e || e > conn.count() {
            return Err(Problem::Value(format!(
                "cell {i}: points {s}..{e} are outside the {} connectivity entries",
                conn.count()
            )));
        }
        let len = e - s;
        let need = match ty {
            cell_type::TETRA => 4,
            cell_type::VOXEL | cell_type::HEXAHEDRON => 8,
            cell_type::WEDGE => 6,
            cell_type::PYRAMID => 5,
            0..=9 => {
                *skipped.entry(ty).or_insert(0) += 1;
                continue;
            }
            _ => {
                *unsupported.entry(ty).or_insert(0) += 1;
                continue;
            }
        };
        if len != need {
            return Err(Problem::Value(format!(
                "cell {i}: a {} needs {need} points, this one has {len}",
                cell_type_name(ty),
            )));
        }
        for (k, slot) in ids.iter_mut().take(need).enumerate() {
            let v = conn.at(s + k);
            match u32::try_from(v) {
                Ok(u) if (u as usize) < npoints => *slot = u,
                _ => {
                    return Err(Problem::Value(format!(
                        "cell {i} names point {v}, but there are {npoints} points"
                    )))
                }
            }
        }
        let ids = &ids[..need];
        match ty {
            cell_type::TETRA => out.tets.push([
                VertId(ids[0]),
                VertId(ids[1]),
                VertId(ids[2]),
                VertId(ids[3]),
            ]),
            cell_type::VOXEL => {
                let hex = VOXEL_ORDER.map(|k| ids[k]);
                split_hex(&hex, &mut out.tets);
            }
            cell_type::HEXAHEDRON => split_hex(ids, &mut out.tets),
            cell_type::WEDGE => cone(ids, &WEDGE_FACES, &WEDGE_REF, &mut out.tets),
            _ => cone(ids, &PYRAMID_FACES, &PYRAMID_REF, &mut out.tets),
        }
    }
    let list = |m: &BTreeMap<i64, usize>| -> String {
        m.iter()
            .map(|(t, n)| format!("{n} of type {t} ({})", cell_type_name(*t)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if !unsupported.is_empty() {
        let total: usize = unsupported.values().sum();
        return Err(Problem::Unsupported(format!(
            "{total} cells of unsupported types: {}; only linear tetrahedra, hexahedra, \
             voxels, wedges and pyramids are read",
            list(&unsupported)
        )));
    }
    if !skipped.is_empty() {
        let total: usize = skipped.values().sum();
        out.warnings.push(format!(
            "skipped {total} cells that are not volumes: {}",
            list(&skipped)
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Mesh, MeshParts};
    use glam::Vec3;

    /// Signed volume of a tetrahedron over positions `p`.
    fn volume(p: &[[f64; 3]], t: [VertId; 4]) -> f64 {
        let [a, b, c, d] = t.map(|v| p[v.idx()]);
        let s = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
        let (u, v, w) = (s(b, a), s(c, a), s(d, a));
        (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
            + u[2] * (v[0] * w[1] - v[1] * w[0]))
            / 6.0
    }

    /// Every permutation of global ids on a single cell: positive tets, the
    /// right total volume, and every quad face cut through its smallest id.
    fn check_all_orders(refc: &[[i32; 3]], faces: &[&[usize]], ty: i64, vol: f64, max_tets: usize) {
        let n = refc.len();
        let mut perm: Vec<usize> = (0..n).collect();
        let pos: Vec<[f64; 3]> = refc.iter().map(|r| r.map(|x| x as f64)).collect();
        let mut count = 0;
        loop {
            // Global ids: corner l has id perm[l]; positions indexed by id.
            let mut by_id = vec![[0.0; 3]; n];
            for (&g, &p) in perm.iter().zip(&pos) {
                by_id[g] = p;
            }
            let conn: Vec<i64> = perm.iter().map(|&g| g as i64).collect();
            let s = tetrahedralize(n, &[ty], &[0, n], &conn).unwrap();
            assert!(s.tets.len() <= max_tets);
            let mut total = 0.0;
            for &t in &s.tets {
                let v = volume(&by_id, t);
                assert!(v > 0.0, "{ty} {perm:?} {t:?}");
                total += v;
            }
            assert!((total - vol).abs() < 1e-12, "{ty} {perm:?}");
            // The boundary triangles of quads use the min-id diagonal.
            for f in faces.iter().filter(|f| f.len() == 4) {
                let g: Vec<u32> = f.iter().map(|&l| perm[l] as u32).collect();
                let m = (0..4).min_by_key(|&k| g[k]).unwrap();
                let (a, c) = (g[m], g[(m + 2) % 4]);
                let has_edge = s.tets.iter().any(|t| {
                    let ids: Vec<u32> = t.iter().map(|v| v.0).collect();
                    ids.contains(&a) && ids.contains(&c)
                });
                assert!(has_edge);
                let other = (g[(m + 1) % 4], g[(m + 3) % 4]);
                let crossing = s.tets.iter().any(|t| {
                    let ids: Vec<u32> = t.iter().map(|v| v.0).collect();
                    ids.contains(&other.0) && ids.contains(&other.1)
                });
                assert!(!crossing, "{ty} {perm:?}: both diagonals of a face");
            }
            count += 1;
            if !next_perm(&mut perm) {
                break;
            }
        }
        assert!(count > 1);
    }

    fn next_perm(p: &mut [usize]) -> bool {
        let Some(i) = (1..p.len()).rev().find(|&i| p[i - 1] < p[i]) else {
            return false;
        };
        let j = (i..p.len()).rev().find(|&j| p[j] > p[i - 1]).unwrap();
        p.swap(i - 1, j);
        p[i..].reverse();
        true
    }

    #[test]
    fn splits_are_valid_for_every_id_order() {
        check_all_orders(&HEX_REF, &HEX_FACES, cell_type::HEXAHEDRON, 1.0, 6);
        check_all_orders(&WEDGE_REF, &WEDGE_FACES, cell_type::WEDGE, 0.5, 3);
        let pyr: Vec<[i32; 3]> = PYRAMID_REF.to_vec();
        check_all_orders(&pyr, &PYRAMID_FACES, cell_type::PYRAMID, 8.0 / 3.0, 2);
    }

    #[test]
    fn voxel_matches_hexahedron() {
        let hex: [i64; 8] = [3, 9, 4, 0, 7, 2, 6, 1];
        // Voxel corner VOXEL_ORDER[k] is hexahedron corner k (an involution).
        let vox = VOXEL_ORDER.map(|k| hex[k]);
        let a = tetrahedralize(10, &[12], &[0, 8], &hex).unwrap();
        let b = tetrahedralize(10, &[11], &[0, 8], &vox).unwrap();
        assert_eq!(a.tets, b.tets);
    }

    /// A structured block of hexahedra with shuffled global ids, plus a layer
    /// of wedges and pyramids, is conforming after splitting.
    #[test]
    fn mixed_cells_are_conforming() {
        let (ni, nj, nk) = (4usize, 3usize, 3usize);
        let n = ni * nj * nk;
        // A fixed scramble of ids.
        let id = |i: usize, j: usize, k: usize| ((i + ni * (j + nj * k)) * 17 + 5) % n;
        let mut pos = vec![Vec3::ZERO; n];
        for k in 0..nk {
            for j in 0..nj {
                for i in 0..ni {
                    pos[id(i, j, k)] = Vec3::new(i as f32, j as f32, k as f32);
                }
            }
        }
        let mut types = Vec::new();
        let mut offsets = vec![0usize];
        let mut conn: Vec<i64> = Vec::new();
        for k in 0..nk - 1 {
            for j in 0..nj - 1 {
                for i in 0..ni - 1 {
                    let c = |a: usize, b: usize, d: usize| id(i + a, j + b, k + d) as i64;
                    let hex = [
                        c(0, 0, 0),
                        c(1, 0, 0),
                        c(1, 1, 0),
                        c(0, 1, 0),
                        c(0, 0, 1),
                        c(1, 0, 1),
                        c(1, 1, 1),
                        c(0, 1, 1),
                    ];
                    if i == 0 {
                        // Two wedges cut along a diagonal plane, each with its
                        // bottom triangle facing away from its top one.
                        for w in [[0, 2, 1, 4, 6, 5], [0, 3, 2, 4, 7, 6]] {
                            conn.extend(w.iter().map(|&l| hex[l]));
                            types.push(13);
                            offsets.push(conn.len());
                        }
                    } else {
                        conn.extend_from_slice(&hex);
                        types.push(12);
                        offsets.push(conn.len());
                    }
                }
            }
        }
        // A pyramid on top of one hexahedron's top face, apex added.
        pos.push(Vec3::new(2.5, 0.5, nk as f32));
        let apex = (pos.len() - 1) as i64;
        let top = |a: usize, b: usize| id(2 + a, b, nk - 1) as i64;
        conn.extend_from_slice(&[top(0, 0), top(1, 0), top(1, 1), top(0, 1), apex]);
        types.push(14);
        offsets.push(conn.len());
        let s = tetrahedralize(pos.len(), &types, &offsets, &conn).unwrap();
        let m = Mesh::new(MeshParts {
            positions: pos,
            tets: s.tets,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(m.report().inverted, 0);
        assert_eq!(m.report().zero_volume, 0);
        let t = m.tet_count();
        let b = m.boundary().len();
        assert_eq!(m.face_count(), (4 * t + b) / 2);
        // Boundary: the block's quads (2 triangles each), minus the quad the
        // pyramid sits on, plus its 4 side triangles.
        let quads = 2 * ((ni - 1) * (nj - 1) + (ni - 1) * (nk - 1) + (nj - 1) * (nk - 1));
        assert_eq!(b, 2 * quads - 2 + 4);
        let vol = ((ni - 1) * (nj - 1) * (nk - 1)) as f64 + 1.0 / 3.0;
        assert!((m.volume() - vol).abs() < 1e-6);
    }

    #[test]
    fn wrong_point_count_for_type() {
        let e = tetrahedralize(8, &[12], &[0, 7], &[0, 1, 2, 3, 4, 5, 6]).unwrap_err();
        assert!(e.to_string().contains("needs 8 points"));
    }
}
