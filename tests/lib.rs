//! Test support for tetcast: independent truths to check the renderer
//! against.
//!
//! - [`reference`]: a brute-force f64 ray caster of the image model (every
//!   tetrahedron clipped against the ray, the integral by quadrature).
//! - [`silhouette`]: the boundary and the image model's rule for which
//!   pixels are too close to a silhouette edge to compare.
//! - [`camera`]: the spec's camera and pixel rays, re-derived.
//! - [`grid`]: synthetic structured grids whose chords are analytic.
//! - [`compare`]: tolerances, the reference per pixel, and a tally.
//! - [`mutate`]: mutations of JSON inputs for the property tests.
//! - [`corpus_dir`]: files kept in the repository (`tests/corpus`).
//!
//! Nothing here calls the renderer's geometry or optics; the only shared
//! inputs are the mesh's arrays, the transfer function's points and the
//! camera's parameters.

#![warn(missing_docs)]

/// The folder of the test files kept in the repository (`tests/corpus`).
pub fn corpus_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus")
}

/// The real-data folder named by `TETCAST_DATA` (an empty value counts as
/// unset). Tests skip, saying so, when it is `None`; when it is set, a
/// missing file is a failure.
pub fn data_dir() -> Option<std::path::PathBuf> {
    std::env::var_os("TETCAST_DATA")
        .filter(|v| !v.is_empty())
        .map(std::path::PathBuf::from)
}

#[path = "support/camera.rs"]
pub mod camera;
#[path = "support/compare.rs"]
pub mod compare;
#[path = "support/grid.rs"]
pub mod grid;
#[path = "support/mutate.rs"]
pub mod mutate;
#[path = "support/reference.rs"]
pub mod reference;
#[path = "support/silhouette.rs"]
pub mod silhouette;
#[path = "support/vec.rs"]
pub mod vec;

pub use compare::{
    Excluded, Reference, Tally, COLOR_TOL, SILHOUETTE_REL, THICKNESS_DIAG, THICKNESS_REL,
};
pub use reference::{integrate, RefMesh, RefOptics, RefTf, Seg};
pub use vec::{Rng, V3};
