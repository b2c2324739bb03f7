//! Readers and writers for real data: PLOT3D, VTK legacy, VTK XML (`.vtu`)
//! and the OFF tetrahedral text format.
//!
//! Every reader works on the whole file in memory (`&[u8]`) and returns a
//! [`ReadError`] naming the file, the position (byte offset or line) and the
//! problem. None panics on any input, and none allocates more than the file can
//! justify: a declared count is checked against the bytes that remain before
//! anything is reserved for it.

use crate::mesh::{Mesh, MeshError};
use std::fmt;
use std::path::{Path, PathBuf};

pub mod off;
pub mod plot3d;
pub mod vtk;
pub mod vtu;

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

/// Options for [`load`].
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// For PLOT3D: the Q file. When `None`, it is looked for beside the XYZ
    /// file (`...xyz.bin` -> `...q.bin`, `.x` -> `.q`).
    pub q: Option<PathBuf>,
}

/// Load a mesh, choosing the reader by extension: `.vtk`, `.vtu`, `.off`,
/// otherwise PLOT3D XYZ.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Mesh, ReadError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "vtk" => vtk::load(path),
        "vtu" => vtu::load(path),
        "off" => off::load(path),
        _ => plot3d::load(path, opts.q.as_deref()),
    }
}

/// Read a whole file, mapping the I/O error to a [`ReadError`].
pub fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    std::fs::read(path).map_err(|e| ReadError::new(path, At::File, Problem::Io(e)))
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed and then renamed over the target, so a failed write never leaves a
/// half-written file where the user's output (or an older good one) was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("tetcast-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1);
        // A write into a missing folder fails and creates nothing.
        assert!(write_atomic(&dir.join("missing/y.txt"), b"z").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
