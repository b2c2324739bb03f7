//! The integration tests: one test binary of the host package (its
//! `[[test]]` names this file), so that Cargo builds the `tetcast` binary
//! for the tests that run it; the files stay here, beside the support
//! library (`tetcast-tests`) they use. The tests that run the binary take
//! it from [`tetcast`], with no nested `cargo build`.

mod gen;
mod lod;
mod readers;
mod render;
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
