//! Placeholder: being written (helper task). Replace this whole file.
use crate::mesh::Mesh;
use super::{At, Problem, ReadError};
use std::path::Path;

/// Load a file of this format.
pub fn load(path: &Path) -> Result<Mesh, ReadError> {
    Err(ReadError::new(path, At::File, Problem::Unsupported("reader not written yet".into())))
}
