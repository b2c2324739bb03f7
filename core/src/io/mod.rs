//! Readers and writers for real data: PLOT3D, VTK legacy, VTK XML (`.vtu`)
//! and the OFF tetrahedral text format.
//!
//! The PLOT3D reader, the `.vtu` reader for raw appended data and the
//! legacy `.vtk` reader for `BINARY` data read a regular file's arrays in
//! parallel chunks straight into the mesh's arrays (`source`); the others
//! work on the whole file in memory (`&[u8]`). Every reader returns a
//! [`ReadError`] naming the file, the position (byte offset or line) and the
//! problem. None panics on any input, and none allocates more than the file can
//! justify: a declared count is checked against the bytes that remain before
//! anything is reserved for it. Nor is any file read without a bound: a
//! mesh's header is judged on its first block before the rest is read, and
//! text inputs stop at [`TEXT_LIMIT`] (see `file`). A mesh that would not
//! fit this machine's memory is refused from its header's counts before it
//! is read ([`limit`]).
//!
//! # Layout
//! Imports point down only:
//! - [`ReadError`] with [`At`] and [`Problem`] (`error`), and bounded
//!   reading and atomic writing (`file`), at the bottom;
//! - the shared parts of the VTK readers: number decoding (`num`) and the
//!   splitting of VTK cells into tetrahedra ([`cells`]);
//! - the readers, one per format: [`plot3d`], [`vtk`] (a folder: the
//!   whole-file parser and the streamed binary walk), [`vtu`] (a folder:
//!   markup walk, encoded-data decoding, writer) and [`off`];
//! - this facade, which re-exports the error and file helpers and picks a
//!   reader by extension or, for other names, by content ([`Format`],
//!   [`load`]).

use crate::mesh::Mesh;
use crate::progress::{Progress, Silent};
use std::path::{Path, PathBuf};

pub mod cells;
#[cfg(test)]
mod compare;
mod error;
mod file;
pub mod limit;
mod num;
pub mod off;
pub mod plot3d;
pub mod plot3d_write;
mod source;
pub mod vtk;
pub mod vtu;

pub use error::{At, Problem, ReadError};
pub use file::{
    create_new, read_text, set_temp_hooks, write_atomic, TempHooks, STREAM_LIMIT, TEXT_LIMIT,
};

/// Options for [`load`].
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// For PLOT3D: the Q file. When `None`, it is looked for beside the XYZ
    /// file (`...xyz.bin` -> `...q.bin`, `.x` -> `.q`).
    pub q: Option<PathBuf>,
}

/// The mesh formats [`load`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// VTK legacy (`.vtk`).
    Vtk,
    /// VTK XML unstructured grid (`.vtu`).
    Vtu,
    /// The OFF tetrahedral text format (`.off`).
    Off,
    /// PLOT3D XYZ (and Q), binary.
    Plot3d,
}

impl Format {
    /// The format an extension names, if it names one (PLOT3D files have no
    /// fixed extension).
    pub fn of_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "vtk" => Some(Format::Vtk),
            "vtu" => Some(Format::Vtu),
            "off" => Some(Format::Off),
            _ => None,
        }
    }

    /// The format the first bytes of a file look like: the VTK signature
    /// line, markup, text (OFF), or else binary (PLOT3D).
    pub fn sniff(head: &[u8]) -> Format {
        if vtk::signed(head) {
            Format::Vtk
        } else if vtu::signed(head) {
            Format::Vtu
        } else if !head.is_empty() && off::textual(head) {
            Format::Off
        } else {
            Format::Plot3d
        }
    }
}

/// Load a mesh, choosing the reader by extension (`.vtk`, `.vtu`, `.off`)
/// or, for any other name, by the file's first bytes ([`Format::sniff`]):
/// VTK content under another name is read as VTK, not as PLOT3D
/// dimensions.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Mesh, ReadError> {
    load_with(path, opts, &Silent)
}

/// [`load`], reporting the bytes read (and then the mesh's construction)
/// to `progress`: one report from start to finish, also on an error.
pub fn load_with(
    path: &Path,
    opts: &LoadOptions,
    progress: &dyn Progress,
) -> Result<Mesh, ReadError> {
    let format = match Format::of_extension(path) {
        Some(f) => f,
        None => Format::sniff(&file::read_head(path)?),
    };
    match format {
        Format::Vtk => vtk::load_with(path, progress),
        Format::Vtu => vtu::load_with(path, progress),
        Format::Off => off::load_with(path, progress),
        Format::Plot3d => plot3d::load_with(path, opts.q.as_deref(), progress),
    }
}
