//! The readers' error type: which file, where in it ([`At`]), and what is
//! wrong ([`Problem`]).
//!
//! Parsers work on bytes without knowing the file's name, so they fail with
//! a [`Fail`] (position and problem) and attach the path once, at their
//! public entry point.

use crate::mesh::MeshError;
use std::fmt;
use std::path::PathBuf;

/// Where in a file a problem was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum At {
    /// A byte offset from the start of the file.
    Byte(u64),
    /// A 1-based line number (text formats).
    Line(usize),
    /// The file as a whole (size, missing section, validation).
    File,
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            At::Byte(b) => write!(f, "byte {b}"),
            At::Line(l) => write!(f, "line {l}"),
            At::File => write!(f, "file"),
        }
    }
}

/// What is wrong with a file.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// The file could not be read.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// The file ends before the data it declares.
    #[error("truncated: needs {needed} bytes, has {len}")]
    Truncated {
        /// Bytes the header implies.
        needed: u64,
        /// Bytes present.
        len: u64,
    },
    /// The input is larger than tetcast reads from it.
    #[error("too large: more than {limit} bytes (the most tetcast reads from such an input)")]
    TooLarge {
        /// The limit in bytes.
        limit: u64,
    },
    /// A header or count that cannot be right (absurd dimensions, counts the
    /// file cannot hold, unknown keywords).
    #[error("bad header: {0}")]
    Header(String),
    /// Malformed text or structure.
    #[error("syntax: {0}")]
    Syntax(String),
    /// A valid file using something tetcast does not support (quadratic
    /// cells, compression, ...).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A value out of range (index, NaN, ...).
    #[error("bad value: {0}")]
    Value(String),
    /// The mesh a header declares needs more memory than this machine has
    /// (see `io::limit`); refused before anything is allocated for it.
    #[error("too large for this machine: needs about {needed} bytes, more than the {limit} available ({detail})")]
    Memory {
        /// Bytes the loaded mesh would hold.
        needed: u64,
        /// Bytes the limit allows.
        limit: u64,
        /// The counts, the per-element figures and where the limit comes from.
        detail: String,
    },
    /// A setting that governs reading (an environment variable) is malformed.
    #[error("bad setting: {0}")]
    Setting(String),
    /// The arrays parsed but do not form a valid mesh.
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
}

/// A reader's error: the file, where, and what.
#[derive(Debug, thiserror::Error)]
#[error("{}: {at}: {problem}", path.display())]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// Where in it.
    pub at: At,
    /// What is wrong.
    pub problem: Problem,
}

impl ReadError {
    /// Build an error.
    pub fn new(path: impl Into<PathBuf>, at: At, problem: Problem) -> Self {
        ReadError {
            path: path.into(),
            at,
            problem,
        }
    }
}

/// An error before the path is attached.
pub(crate) type Fail = (At, Problem);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_names_file_and_position() {
        let e = ReadError::new(
            "a/b.vtk",
            At::Line(7),
            Problem::Syntax("expected a number".into()),
        );
        assert_eq!(e.to_string(), "a/b.vtk: line 7: syntax: expected a number");
    }
}
