//! The boundary's errors: every host error becomes a Python exception with
//! the command line's message (`{e:#}`, as `tetcast: error: ...` prints it),
//! and every panic is caught before it can cross into Python.
//!
//! The exception classes are defined in Python (`tetcast/errors.py`), where
//! one class may derive from both `tetcast.Error` and a built-in: errors
//! whose cause is the file system (a file missing, unreadable or not
//! writable) are `FileError`, an `OSError`; everything else the user gave
//! wrongly is `InputError`, a `ValueError`. A caught panic is a bug and is
//! `InternalError`, a `RuntimeError`.

use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use tetcast_core::io::{Problem, ReadError};

pyo3::import_exception!(tetcast.errors, InputError);
pyo3::import_exception!(tetcast.errors, FileError);
pyo3::import_exception!(tetcast.errors, InternalError);

/// Whether `e` comes from the file system rather than from what a file or
/// argument says.
fn is_io(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>().is_some()
            || matches!(
                c.downcast_ref::<ReadError>(),
                Some(ReadError {
                    problem: Problem::Io(_),
                    ..
                })
            )
    })
}

/// `e` as the Python exception the user sees.
pub fn to_py(e: anyhow::Error) -> PyErr {
    let msg = format!("{e:#}");
    if is_io(&e) {
        FileError::new_err(msg)
    } else {
        InputError::new_err(msg)
    }
}

/// Run `f`, turning its error into a Python exception and a panic into
/// `InternalError`.
pub fn guard<T>(f: impl FnOnce() -> anyhow::Result<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(to_py),
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            Err(InternalError::new_err(format!(
                "tetcast: internal error (a bug; please report it): {what}"
            )))
        }
    }
}
