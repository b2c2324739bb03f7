//! `u32` newtype ids for vertices, tetrahedra and faces, and the packed
//! [`Neighbor`] (an id and a back-slot) the walk and the mesh share.
//!
//! The hot path indexes flat arrays; a 4-byte id instead of a pointer or a
//! `usize` halves the footprint of connectivity tables and keeps a
//! tetrahedron's four neighbours in one 16-byte load. The newtypes stop a
//! face id from being used as a cell id by accident.

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, Default)]
        #[repr(transparent)]
        pub struct $name(pub u32);

        impl $name {
            /// The sentinel meaning "none" in raw tables (`u32::MAX`).
            pub const NONE: $name = $name(u32::MAX);

            /// The id as an array index.
            #[inline(always)]
            pub fn idx(self) -> usize {
                self.0 as usize
            }

            /// Whether this is the [`Self::NONE`] sentinel.
            #[inline(always)]
            pub fn is_none(self) -> bool {
                self.0 == u32::MAX
            }

            /// `None` for the sentinel, `Some(self)` otherwise.
            #[inline(always)]
            pub fn get(self) -> Option<$name> {
                if self.is_none() { None } else { Some(self) }
            }
        }

        impl From<$name> for usize {
            #[inline(always)]
            fn from(v: $name) -> usize {
                v.0 as usize
            }
        }
    };
}

id_type!(
    /// A vertex index into [`crate::Mesh::positions`].
    VertId
);
id_type!(
    /// A tetrahedron index into [`crate::Mesh::tets`].
    TetId
);
id_type!(
    /// A unique triangular face index into [`crate::Topology::faces`].
    FaceId
);

/// Bits of a [`Neighbor`] below the back-slot.
const BACK_SHIFT: u32 = 30;
/// The neighbour id bits of a [`Neighbor`].
const ID_MASK: u32 = (1 << BACK_SHIFT) - 1;

/// A cell's neighbour across one face: its id in the low 30 bits and its
/// *back-slot* (the slot of the same face in the neighbour) in the top 2, or
/// [`Neighbor::NONE`] across a boundary face.
///
/// This is the mesh's whole resident adjacency (four per tetrahedron,
/// [`crate::Mesh::neighbors`]) and what the walk reads: entering the next
/// cell it knows which vertex is opposite its entry face, with no search.
/// Ids fit because a mesh has fewer than [`crate::mesh::MAX_TETS`] (`2^30`)
/// cells, so no id reaches [`ID_MASK`] and no neighbour equals `NONE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(transparent)]
pub struct Neighbor(u32);

impl Neighbor {
    /// No neighbour: a boundary face.
    pub const NONE: Neighbor = Neighbor(u32::MAX);

    /// Cell `cell` (below `2^30 - 1`) entered through its slot `back`
    /// (0..4).
    #[inline(always)]
    pub fn new(cell: TetId, back: usize) -> Neighbor {
        Neighbor((cell.0 & ID_MASK) | ((back as u32 & 3) << BACK_SHIFT))
    }

    /// The neighbour's id and back-slot, or `None` across the boundary.
    #[inline(always)]
    pub fn get(self) -> Option<(TetId, usize)> {
        if self == Neighbor::NONE {
            None
        } else {
            Some((TetId(self.0 & ID_MASK), (self.0 >> BACK_SHIFT) as usize))
        }
    }

    /// The neighbour's id, or `None` across the boundary.
    #[inline(always)]
    pub fn cell(self) -> Option<TetId> {
        self.get().map(|(c, _)| c)
    }

    /// The packed bits (for [`Neighbor::from_bits`] only).
    #[inline(always)]
    pub(crate) fn bits(self) -> u32 {
        self.0
    }

    /// A neighbour from its packed bits.
    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn from_bits(bits: u32) -> Neighbor {
        Neighbor(bits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sentinel_round_trip() {
        assert_eq!(TetId::NONE.get(), None);
        assert_eq!(TetId(3).get(), Some(TetId(3)));
        assert_eq!(usize::from(FaceId(7)), 7);
        assert!(VertId::NONE.is_none());
    }

    #[test]
    fn neighbours_pack_id_and_back_slot() {
        for (cell, back) in [(0, 0), (7, 3), (ID_MASK - 1, 3), (12345, 1)] {
            let n = Neighbor::new(TetId(cell), back);
            assert_ne!(n, Neighbor::NONE);
            assert_eq!(n.get(), Some((TetId(cell), back)));
            assert_eq!(Neighbor::from_bits(n.bits()), n);
        }
        assert_eq!(Neighbor::NONE.get(), None);
    }
}
