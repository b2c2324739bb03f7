//! The packed cell table the walk reads, and the boundary faces it starts
//! from.
//!
//! One walk step reads one [`CellRec`]: four vertex ids and four packed
//! neighbours, 32 bytes, so a step is two 16-byte loads. A [`Neighbor`]
//! carries the neighbour's id and, in its top two bits, the slot of the
//! shared face as the neighbour sees it (the *back-slot*): the walk enters
//! the next cell knowing which vertex is opposite its entry face, with no
//! search.

use crate::ids::TetId;
use crate::mesh::Mesh;

/// Bits of a [`Neighbor`] below the back-slot.
const BACK_SHIFT: u32 = 30;
/// The neighbour id bits of a [`Neighbor`].
const ID_MASK: u32 = (1 << BACK_SHIFT) - 1;
/// Meshes must have fewer cells than this for their ids to fit a
/// [`Neighbor`].
pub(crate) const MAX_CELLS: u32 = ID_MASK;

/// A cell's neighbour across one face: its id in the low 30 bits and its
/// back-slot (the slot of the same face in the neighbour) in the top 2, or
/// [`Neighbor::NONE`] across a boundary face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub(crate) struct Neighbor(u32);

impl Neighbor {
    /// No neighbour: a boundary face.
    pub(crate) const NONE: Neighbor = Neighbor(u32::MAX);

    /// Cell `cell` (below [`MAX_CELLS`]) entered through its slot `back`
    /// (0..4).
    pub(crate) fn new(cell: u32, back: u32) -> Neighbor {
        Neighbor(cell | (back << BACK_SHIFT))
    }

    /// The neighbour's id and back-slot, or `None` across the boundary.
    #[inline(always)]
    pub(crate) fn get(self) -> Option<(u32, usize)> {
        if self == Neighbor::NONE {
            None
        } else {
            Some((self.0 & ID_MASK, (self.0 >> BACK_SHIFT) as usize))
        }
    }
}

/// One cell as the walk reads it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CellRec {
    /// Vertex ids; slot `i` is opposite face `i`.
    pub(crate) v: [u32; 4],
    /// The neighbour across face `i`.
    pub(crate) n: [Neighbor; 4],
}

/// A boundary face: its outward-oriented vertices, the cell behind it and
/// its slot in that cell.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BFace {
    pub(crate) v: [u32; 3],
    pub(crate) cell: u32,
    pub(crate) slot: u8,
}

/// The packed cell table of `mesh` (whose cell count is below
/// [`MAX_CELLS`]).
pub(crate) fn pack_cells(mesh: &Mesh) -> Vec<CellRec> {
    let topo = mesh.topology();
    mesh.tets()
        .iter()
        .zip(&topo.tet_neighbors)
        .enumerate()
        .map(|(t, (v, n))| {
            let mut packed = [Neighbor::NONE; 4];
            for j in 0..4 {
                if let Some(nb) = n[j].get() {
                    let back = topo.tet_neighbors[nb.idx()]
                        .iter()
                        .position(|&x| x == TetId(t as u32))
                        .unwrap_or(0) as u32;
                    packed[j] = Neighbor::new(nb.0, back);
                }
            }
            CellRec {
                v: v.map(|x| x.0),
                n: packed,
            }
        })
        .collect()
}

/// The boundary faces of `mesh`, each with its cell and slot.
pub(crate) fn boundary_faces(mesh: &Mesh) -> Vec<BFace> {
    let topo = mesh.topology();
    topo.boundary_faces
        .iter()
        .map(|&f| {
            let cell = topo.face_cells[f.idx()][0];
            let slot = topo.tet_faces[cell.idx()]
                .iter()
                .position(|&x| x == f)
                .unwrap_or(0) as u8;
            BFace {
                v: topo.faces[f.idx()].map(|x| x.0),
                cell: cell.0,
                slot,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_pack_id_and_back_slot() {
        for (cell, back) in [(0, 0), (7, 3), (MAX_CELLS - 1, 3), (12345, 1)] {
            let n = Neighbor::new(cell, back);
            assert_ne!(n, Neighbor::NONE);
            assert_eq!(n.get(), Some((cell, back as usize)));
        }
        assert_eq!(Neighbor::NONE.get(), None);
    }
}
