//! The `tetcast` binary for tests that run the host as a user would.
//!
//! Those tests are a test target of the host package (`host/Cargo.toml`
//! names `tests/integration/main.rs`), so `cargo test` builds the binary
//! before it runs them, with their profile, and names it to them at compile
//! time as `CARGO_BIN_EXE_tetcast`. This library is compiled before, without
//! that variable, so it finds the same file where Cargo puts it: in the
//! profile folder above the test executable's `deps/`. (The integration
//! tests check that the two agree.) Nothing is built here.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Path of the `tetcast` binary Cargo built for this test run.
///
/// Panics (failing the test) if it is not there: tests are the one place
/// where that is the right answer.
pub fn tetcast() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("test binary path");
        // <target>/<profile dir>/deps/<test>-<hash>
        let profile_dir = exe.parent().and_then(Path::parent).expect("profile folder");
        let bin = profile_dir.join(format!("tetcast{}", std::env::consts::EXE_SUFFIX));
        assert!(
            bin.is_file(),
            "{} is missing: the tests that run it are a test target of the host \
             package, run them with `cargo test -p tetcast`",
            bin.display()
        );
        bin
    })
}
