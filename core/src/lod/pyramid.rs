//! What a build gives: a [`Pyramid`] (every level's mesh and figures) or its
//! [`Summary`] (the figures alone, what a pyramid built straight into its
//! file leaves in memory). Both are one type, [`Levels`], over what a level
//! keeps, so the key, options, field and level numbering are written once.
//! Level 0 is the source and is not stored: both number levels from 0 and
//! answer for level 0 with the source's figures.
//!
//! The fields are the `lod` module's own (the build and the cache file fill
//! them); callers read them through accessors, so the key, options and
//! field always travel with the levels they describe.

use super::{Level, LevelStats, LodOptions};
use crate::mesh::Mesh;

/// The levels of one source mesh under one set of options, each kept as
/// `L`. Level 0 is the source itself and is not stored; levels `1..` are
/// [`Levels::levels`].
#[derive(Clone, Debug, PartialEq)]
pub struct Levels<L> {
    /// The content key of the source and options ([`super::content_key`]).
    pub(super) key: u64,
    /// The options it was built with.
    pub(super) options: LodOptions,
    /// The active field's name.
    pub(super) field: String,
    /// Level 0's figures.
    pub(super) base: LevelStats,
    /// Levels 1.. .
    pub(super) levels: Vec<L>,
}

/// A pyramid of levels over one source mesh: every level's mesh and
/// figures.
pub type Pyramid = Levels<Level>;

/// What a pyramid is without its meshes: what `lod build` reports, and
/// what a pyramid built straight into its file leaves in memory.
pub type Summary = Levels<LevelStats>;

impl AsRef<LevelStats> for Level {
    fn as_ref(&self) -> &LevelStats {
        &self.stats
    }
}

impl AsRef<LevelStats> for LevelStats {
    fn as_ref(&self) -> &LevelStats {
        self
    }
}

impl<L: AsRef<LevelStats>> Levels<L> {
    /// The content key of the source and options ([`super::content_key`]).
    pub fn key(&self) -> u64 {
        self.key
    }

    /// The options it was built with.
    pub fn options(&self) -> &LodOptions {
        &self.options
    }

    /// The active field's name.
    pub fn field(&self) -> &str {
        &self.field
    }

    /// Levels 1.. (level 0, the source, is not stored).
    pub fn levels(&self) -> &[L] {
        &self.levels
    }

    /// Number of levels including level 0.
    pub fn len(&self) -> usize {
        self.levels.len() + 1
    }

    /// Always false: level 0 exists.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The stats of level `n` (0 = original).
    pub fn stats(&self, n: usize) -> Option<&LevelStats> {
        if n == 0 {
            Some(&self.base)
        } else {
            self.levels.get(n - 1).map(AsRef::as_ref)
        }
    }
}

impl Pyramid {
    /// The meshes of levels 1.., in order, without their figures.
    pub fn into_meshes(self) -> Vec<Mesh> {
        self.levels.into_iter().map(|l| l.mesh).collect()
    }

    /// The pyramid without its meshes.
    pub fn summary(&self) -> Summary {
        Summary {
            key: self.key,
            options: self.options.clone(),
            field: self.field.clone(),
            base: self.base.clone(),
            levels: self.levels.iter().map(|l| l.stats.clone()).collect(),
        }
    }
}
