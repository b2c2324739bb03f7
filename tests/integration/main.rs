//! The integration tests: one test binary of the host package (its
//! `[[test]]` names this file), so that Cargo builds the `tetcast` binary
//! for the tests that run it; the files stay here, beside the support
//! library (`tetcast-tests`) they use. The tests that run the binary take
//! it from [`tetcast`], with no nested `cargo build`.

mod calibrate;
mod gen;
mod inputs;
mod lod;
mod outputs;
mod readers;
mod render;
mod render_analytic;
mod render_determinism;
mod render_eye;
mod render_golden;
mod render_grids;
mod render_reference;
mod report;
mod tradeoff;
// The viewer is the host's `view` feature (on by default).
#[cfg(feature = "view")]
mod view;

/// The `tetcast` binary Cargo built for these tests (they are a test
/// target of the host package, so Cargo builds it first and names it here).
pub fn tetcast() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_BIN_EXE_tetcast"))
}

/// A fresh, empty temporary folder for the test called `name` (emptied if
/// an earlier run with the same process id left it).
pub fn fresh_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("tetcast-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp folder");
    d
}
