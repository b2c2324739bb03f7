//! Whole files in and out: reading a file into memory, building the mesh of
//! a parsed file, and writing outputs atomically.

use super::error::{At, Problem, ReadError};
use crate::mesh::{Mesh, MeshParts};
use std::path::{Path, PathBuf};

/// Read a whole file, mapping the I/O error to a [`ReadError`].
pub fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    std::fs::read(path).map_err(|e| ReadError::new(path, At::File, Problem::Io(e)))
}

/// Validate parsed arrays into a [`Mesh`]; a rejection is an error about the
/// file as a whole.
pub(crate) fn build_mesh(path: &Path, parts: MeshParts) -> Result<Mesh, ReadError> {
    Mesh::new(parts).map_err(|e| ReadError::new(path, At::File, Problem::Mesh(e)))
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
    // Named as the host names its temporaries (`.NAME.PID.tetcast-tmp`),
    // so that a later run removes one a killed process left.
    let tmp = dir.join(format!(".{name}.{}.tetcast-tmp", std::process::id()));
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
}
