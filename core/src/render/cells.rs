//! The cell table the walk reads, and the boundary faces it starts from.
//!
//! One walk step reads a cell's four vertex ids (a 16-byte record), one
//! of them again by its slot, and the one packed [`Neighbor`] (id and
//! back-slot) it leaves by, each straight from the mesh's arrays at a
//! computed address ([`CellSlices::vert`], [`CellSlices::neighbor`]); the
//! near cells' setup reads whole [`CellRec`]s. They are not copied into a
//! renderer-owned table: [`Cells`] holds the mesh's own arrays (`Arc`s),
//! because a packed 32-byte copy beside the mesh's cells and adjacency
//! doubled the resident bytes per cell of a big mesh, and the walk reads
//! the same loads from either.

use crate::ids::{Neighbor, VertId};
use crate::mesh::Mesh;
use std::sync::Arc;

/// Meshes must have fewer cells than this for their ids to fit a
/// [`Neighbor`].
pub(crate) const MAX_CELLS: u32 = (1 << 30) - 1;

/// One cell as the walk reads it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CellRec {
    /// Vertex ids; slot `i` is opposite face `i`.
    pub(crate) v: [u32; 4],
    /// The neighbour across face `i`.
    pub(crate) n: [Neighbor; 4],
}

/// The mesh's cells and neighbours, shared with it.
pub(crate) struct Cells {
    v: Arc<[[VertId; 4]]>,
    n: Arc<[[Neighbor; 4]]>,
}

impl Cells {
    /// The cells of `mesh`, sharing its arrays.
    pub(crate) fn of(mesh: &Mesh) -> Cells {
        let s = mesh.shared();
        Cells {
            v: s.tets,
            n: s.neighbors,
        }
    }

    /// Number of cells.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.v.len()
    }

    /// The two arrays as plain slices, for the walk: held by value, so a
    /// step indexes them without going through the `Arc`s.
    #[inline]
    pub(crate) fn slices(&self) -> CellSlices<'_> {
        CellSlices {
            v: &self.v,
            n: &self.n,
        }
    }

    /// Every cell, in id order.
    pub(crate) fn iter(&self) -> impl Iterator<Item = CellRec> + '_ {
        let s = self.slices();
        (0..self.len() as u32).map(move |c| s.get(c))
    }
}

/// The cells and neighbours as the walk holds them.
#[derive(Clone, Copy)]
pub(crate) struct CellSlices<'a> {
    v: &'a [[VertId; 4]],
    n: &'a [[Neighbor; 4]],
}

impl CellSlices<'_> {
    /// The vertex ids of cell `c`.
    #[inline(always)]
    pub(crate) fn verts(&self, c: u32) -> [u32; 4] {
        self.v[c as usize].map(|x| x.0)
    }

    /// The id of cell `c`'s vertex in slot `slot`, read straight from the
    /// mesh's array (a load at a computed address: indexing a copy of the
    /// record would go through the stack, a store-to-load hop on the
    /// walk's critical path).
    #[inline(always)]
    pub(crate) fn vert(&self, c: u32, slot: usize) -> u32 {
        self.v[c as usize][slot].0
    }

    /// The neighbour of cell `c` across face `slot`, read straight from
    /// the mesh's array ([`Self::vert`]).
    #[inline(always)]
    pub(crate) fn neighbor(&self, c: u32, slot: usize) -> Neighbor {
        self.n[c as usize][slot]
    }

    /// Cell `c`.
    #[inline(always)]
    pub(crate) fn get(&self, c: u32) -> CellRec {
        CellRec {
            v: self.v[c as usize].map(|x| x.0),
            n: self.n[c as usize],
        }
    }
}

/// A boundary face: its outward-oriented vertices, the cell behind it and
/// its slot in that cell.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BFace {
    pub(crate) v: [u32; 3],
    pub(crate) cell: u32,
    pub(crate) slot: u8,
}

/// The boundary faces of `mesh`, each with its cell and slot, in face-id
/// order.
pub(crate) fn boundary_faces(mesh: &Mesh) -> Vec<BFace> {
    let tets = mesh.tets();
    mesh.boundary()
        .iter()
        .map(|b| BFace {
            v: b.vertices(tets).map(|x| x.0),
            cell: b.cell.0,
            slot: b.slot,
        })
        .collect()
}
