//! `tetcast._tetcast`: the native half of the `tetcast` Python package.
//!
//! A thin layer over the host library (`tetcast`, `host/src/lib.rs`) and
//! `tetcast-core`: every check, message and computation is theirs, so an
//! image, a report or an error from Python is the command line's. What is
//! here is only the crossing of the boundary:
//!
//! - values arrive as plain Python objects (strings, tuples, contiguous
//!   numpy arrays of one dtype); the pure-Python package (`tetcast/`) makes
//!   them so, and gives the pythonic API, its documentation and its types;
//! - work runs with the GIL released (`Python::allow_threads`), inside
//!   [`errors::guard`], so a panic is caught and raised as an exception
//!   instead of crossing into Python;
//! - errors leave as `tetcast.InputError` (a `ValueError`) or
//!   `tetcast.FileError` (an `OSError`), with the command line's message
//!   ([`errors`]).
//!
//! One concept per file: [`errors`] (the boundary's error handling),
//! [`mesh`] (a loaded mesh and its arrays), [`frame`] (one frame's
//! arguments, and the `Renderer` that keeps its buffers), [`replay`]
//! (camera paths and replays).

mod errors;
mod frame;
mod mesh;
mod replay;

use pyo3::prelude::*;

#[pymodule]
fn _tetcast(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<mesh::Mesh>()?;
    m.add_class::<frame::Renderer>()?;
    m.add_function(wrap_pyfunction!(frame::render, m)?)?;
    m.add_function(wrap_pyfunction!(replay::camera_path, m)?)?;
    m.add_function(wrap_pyfunction!(replay::replay, m)?)?;
    Ok(())
}
