//! A pyramid from its cache file, or built and written atomically: the
//! file is trusted only when it decodes (magic, version, checksum, contents)
//! and its key is the source's under the options; otherwise the caller is
//! told why it was built ([`Origin`]). A caller that needs only the
//! figures gets the pyramid built straight into its file's bytes, so it
//! never holds a finished level's mesh.

use super::build::{build_file, build_pyramid, check_options};
use super::{cache, content_key, LodError, LodOptions, Pyramid, Summary};
use crate::mesh::Mesh;
use crate::progress::Progress;

/// Where a pyramid came from in [`load_or_build`].
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Read from a valid cache file with the right key.
    Cached,
    /// Built: there was no file.
    BuiltMissing,
    /// Built: the file was for another source or options.
    BuiltStale,
    /// Built: the file was corrupt, truncated or of another version (the
    /// reason is given); it was not trusted.
    BuiltRejected(String),
}

/// Errors from [`load_or_build`].
#[derive(Debug, thiserror::Error)]
pub enum CacheFileError {
    /// Building failed.
    #[error(transparent)]
    Build(#[from] LodError),
    /// Writing the cache failed.
    #[error("writing {}: {error}", path.display())]
    Write {
        /// The cache file.
        path: std::path::PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
}

/// Load the pyramid of `mesh` under `opts` from the cache file `path`, or
/// build it and write the file atomically when the file is missing, stale
/// (another key), or rejected (bad magic, version, checksum, contents).
pub fn load_or_build(
    mesh: &Mesh,
    opts: &LodOptions,
    path: &std::path::Path,
    progress: &dyn Progress,
) -> Result<(Pyramid, Origin), CacheFileError> {
    check_options(opts)?;
    let origin = match cached(mesh, opts, path) {
        Ok(p) => return Ok((p, Origin::Cached)),
        Err(o) => o,
    };
    let p = build_pyramid(mesh, opts, progress)?;
    write_cache(path, &cache::encode(&p))?;
    Ok((p, origin))
}

/// [`load_or_build`] for a caller that needs only the figures (`lod
/// build`): the pyramid is built straight into its file ([`build_file`]),
/// and a valid cached file is decoded only to check it.
pub fn load_or_build_summary(
    mesh: &Mesh,
    opts: &LodOptions,
    path: &std::path::Path,
    progress: &dyn Progress,
) -> Result<(Summary, Origin), CacheFileError> {
    check_options(opts)?;
    let origin = match cached(mesh, opts, path) {
        Ok(p) => return Ok((p.summary(), Origin::Cached)),
        Err(o) => o,
    };
    let (summary, bytes) = build_file(mesh, opts, progress)?;
    write_cache(path, &bytes)?;
    Ok((summary, origin))
}

/// The pyramid in the cache file `path` when it is valid and was built from
/// `mesh` under `opts`; otherwise why it must be built.
fn cached(mesh: &Mesh, opts: &LodOptions, path: &std::path::Path) -> Result<Pyramid, Origin> {
    let key = content_key(mesh, opts);
    Err(match std::fs::read(path) {
        Err(_) => Origin::BuiltMissing,
        Ok(bytes) => match cache::peek_key(&bytes) {
            Ok(k) if k != key => Origin::BuiltStale,
            _ => match cache::decode(&bytes) {
                Ok(p) if p.key == key => return Ok(p),
                Ok(_) => Origin::BuiltStale,
                Err(e) => Origin::BuiltRejected(e.to_string()),
            },
        },
    })
}

/// Write a pyramid's file atomically.
fn write_cache(path: &std::path::Path, bytes: &[u8]) -> Result<(), CacheFileError> {
    crate::io::write_atomic(path, bytes).map_err(|error| CacheFileError::Write {
        path: path.to_path_buf(),
        error,
    })
}
