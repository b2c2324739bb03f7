//! Readers and writers for real data: PLOT3D, VTK legacy, VTK XML (`.vtu`)
//! and the OFF tetrahedral text format.
//!
//! Every reader works on the whole file in memory (`&[u8]`) and returns a
//! [`ReadError`] naming the file, the position (byte offset or line) and the
//! problem. None panics on any input, and none allocates more than the file can
//! justify: a declared count is checked against the bytes that remain before
//! anything is reserved for it.
//!
//! # Layout
//! Imports point down only:
//! - [`ReadError`] with [`At`] and [`Problem`] (`error`), and whole-file
//!   reading and atomic writing (`file`), at the bottom;
//! - the shared parts of the VTK readers: number decoding (`num`) and the
//!   splitting of VTK cells into tetrahedra ([`cells`]);
//! - the readers, one per format: [`plot3d`], [`vtk`], [`vtu`] (a folder:
//!   markup walk, encoded-data decoding, writer) and [`off`];
//! - this facade, which re-exports the error and file helpers and picks a
//!   reader by extension ([`load`]).

use crate::mesh::Mesh;
use std::path::{Path, PathBuf};

pub mod cells;
mod error;
mod file;
mod num;
pub mod off;
pub mod plot3d;
pub mod plot3d_write;
pub mod vtk;
pub mod vtu;

pub use error::{At, Problem, ReadError};
pub use file::{read_file, write_atomic};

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
