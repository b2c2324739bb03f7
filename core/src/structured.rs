//! Structured (curvilinear) grids to tetrahedra, five per hexahedron.
//!
//! The split is pinned by the image model (`image-model.md`): point
//! `(i, j, k)` has id `i + ni (j + nj k)`; a cell with `i + j + k` even has
//! the central tetrahedron `{000, 110, 101, 011}` and corner tetrahedra at
//! `100, 010, 001, 111`; an odd cell has the central tetrahedron
//! `{100, 010, 001, 111}` and corners at `000, 110, 101, 011`. Neighbouring
//! cells have opposite parity, so a shared quad face is cut along the same
//! diagonal from both sides and the result is conforming.
//!
//! The vertex order inside each table entry is chosen so that every
//! tetrahedron of a right-handed unit grid has positive volume; a grid whose
//! `(i, j, k)` axes are left-handed is then uniformly negative, and
//! [`crate::Mesh::new`] reorients it without calling its cells inverted.

use crate::ids::VertId;
use rayon::prelude::*;

/// Corner offsets `abc` of a cell, as bit triples `(a, b, c)`.
type Corner = (usize, usize, usize);

const EVEN: [[Corner; 4]; 5] = [
    [(0, 0, 0), (1, 1, 0), (0, 1, 1), (1, 0, 1)],
    [(1, 0, 0), (0, 0, 0), (1, 0, 1), (1, 1, 0)],
    [(0, 1, 0), (0, 0, 0), (1, 1, 0), (0, 1, 1)],
    [(0, 0, 1), (0, 0, 0), (0, 1, 1), (1, 0, 1)],
    [(1, 1, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1)],
];

const ODD: [[Corner; 4]; 5] = [
    [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)],
    [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)],
    [(1, 1, 0), (1, 0, 0), (1, 1, 1), (0, 1, 0)],
    [(1, 0, 1), (1, 0, 0), (0, 0, 1), (1, 1, 1)],
    [(0, 1, 1), (0, 1, 0), (1, 1, 1), (0, 0, 1)],
];

/// The id of grid point `(i, j, k)` in a grid of `dims = [ni, nj, nk]` points.
#[inline]
pub fn point_id(dims: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    i + dims[0] * (j + dims[1] * k)
}

/// Number of tetrahedra the split makes: `5 (ni-1)(nj-1)(nk-1)`, or 0 when a
/// dimension is below 2.
pub fn tet_count(dims: [usize; 3]) -> usize {
    if dims.iter().any(|&d| d < 2) {
        return 0;
    }
    5 * (dims[0] - 1) * (dims[1] - 1) * (dims[2] - 1)
}

/// The five tetrahedra of cell `(i, j, k)`, central one first.
pub fn cell_tets(dims: [usize; 3], i: usize, j: usize, k: usize) -> [[VertId; 4]; 5] {
    Offsets::new(dims).cell(dims, i, j, k)
}

/// Each table entry's corners as id offsets from the cell's first point
/// (corner `(a, b, c)` is `a + ni b + ni nj c` past it), for one grid:
/// taken once per split, so a cell is twenty additions.
struct Offsets {
    even: [[u32; 4]; 5],
    odd: [[u32; 4]; 5],
}

impl Offsets {
    fn new(dims: [usize; 3]) -> Offsets {
        let (di, dj) = (dims[0], dims[0] * dims[1]);
        let off = |table: &[[Corner; 4]; 5]| {
            table.map(|tet| tet.map(|(a, b, c)| (a + di * b + dj * c) as u32))
        };
        Offsets {
            even: off(&EVEN),
            odd: off(&ODD),
        }
    }

    #[inline]
    fn cell(&self, dims: [usize; 3], i: usize, j: usize, k: usize) -> [[VertId; 4]; 5] {
        let table = if (i + j + k).is_multiple_of(2) {
            &self.even
        } else {
            &self.odd
        };
        let base = point_id(dims, i, j, k) as u32;
        table.map(|tet| tet.map(|o| VertId(base + o)))
    }
}

/// Split a whole grid of `dims` points, cells in `i`-fastest order.
///
/// Cells are split in parallel, each collected straight into its place in
/// the output (no array filled first and then overwritten), so the result
/// is the same whatever the thread count. The caller is responsible for
/// `ni * nj * nk` fitting a `u32`.
pub fn split(dims: [usize; 3]) -> Vec<[VertId; 4]> {
    let n = tet_count(dims) / 5;
    if n == 0 {
        return Vec::new();
    }
    let (ci, cj) = (dims[0] - 1, dims[1] - 1);
    let offsets = Offsets::new(dims);
    let cells: Vec<[[VertId; 4]; 5]> = (0..n)
        .into_par_iter()
        .map(|c| offsets.cell(dims, c % ci, (c / ci) % cj, c / (ci * cj)))
        .collect();
    cells.into_flattened()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mesh, MeshParts};
    use glam::Vec3;

    fn unit_grid(dims: [usize; 3]) -> MeshParts {
        let mut positions = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    positions.push(Vec3::new(i as f32, j as f32, k as f32));
                }
            }
        }
        MeshParts {
            positions,
            tets: split(dims),
            ..Default::default()
        }
    }

    #[test]
    fn parallel_split_is_the_tables_cell_by_cell() {
        let dims = [5, 4, 3];
        let mut want = Vec::new();
        for k in 0..dims[2] - 1 {
            for j in 0..dims[1] - 1 {
                for i in 0..dims[0] - 1 {
                    let table = if (i + j + k) % 2 == 0 { &EVEN } else { &ODD };
                    for tet in table {
                        want.push(
                            tet.map(|(a, b, c)| VertId(point_id(dims, i + a, j + b, k + c) as u32)),
                        );
                    }
                }
            }
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        assert_eq!(pool.install(|| split(dims)), want);
        assert_eq!(split(dims), want);
        assert!(split([1, 4, 4]).is_empty());
    }

    #[test]
    fn single_cell_volumes() {
        let m = Mesh::new(unit_grid([2, 2, 2])).unwrap();
        assert_eq!(m.tet_count(), 5);
        assert!((m.volume() - 1.0).abs() < 1e-12);
        // Central tetrahedron has volume 1/3, corners 1/6.
        assert!((m.tet_volume(crate::TetId(0)) - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn grid_is_conforming() {
        let dims = [4, 3, 5];
        let m = Mesh::new(unit_grid(dims)).unwrap();
        let cells = 3 * 2 * 4;
        assert_eq!(m.tet_count(), 5 * cells);
        // Each hex contributes 2 triangles per quad face on the boundary.
        let quads = 2 * (3 * 2 + 2 * 4 + 3 * 4);
        assert_eq!(m.boundary().len(), 2 * quads);
        // Euler-type count: faces = (4 T + B) / 2.
        let t = m.tet_count();
        let b = m.boundary().len();
        assert_eq!(m.face_count(), (4 * t + b) / 2);
        assert_eq!(m.report().inverted, 0);
        assert_eq!(m.report().zero_volume, 0);
        // Every table entry is positive on a unit grid, before any reorientation.
        let parts = unit_grid(dims);
        for t in &parts.tets {
            let p = t.map(|v| parts.positions[v.idx()]);
            assert!(crate::orient(p[0], p[1], p[2], p[3]) > 0.0);
        }
        assert!((m.volume() - cells as f64).abs() < 1e-9);
    }
}
