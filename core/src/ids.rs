//! `u32` newtype ids for vertices, tetrahedra and faces.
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
}
