//! The integration tests: one test binary of the host package (its
//! `[[test]]` names this file), so that Cargo builds the `tetcast` binary
//! for the tests that run it; the files stay here, beside the support
//! library (`tetcast-tests`) they use.

mod lod;
mod readers;
mod render;
mod report;
mod tradeoff;
// The viewer is the host's `view` feature (on by default).
#[cfg(feature = "view")]
mod view;

/// The support library finds the binary Cargo built for these tests.
#[test]
fn support_runs_the_binary_cargo_built() {
    let cargo = std::path::Path::new(env!("CARGO_BIN_EXE_tetcast"));
    assert_eq!(tetcast_tests::bin::tetcast(), cargo);
}
