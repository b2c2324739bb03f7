//! The `tetcast` binary for tests that run the host as a user would.
//!
//! Cargo gives integration tests the path of their own package's binaries
//! only (`CARGO_BIN_EXE_*`), and `cargo test` does not build other
//! packages' binaries. So the first test that needs it builds it, once per
//! test run, with this test binary's profile into the same target folder
//! (after `cargo test` has released the folder's lock, so no deadlock;
//! the dependencies are already built, so it costs one link of the host).
//! `TETCAST_BIN` names a prebuilt binary instead.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Path of the `tetcast` binary, built on first use.
///
/// Panics (failing the test) if it cannot be built: tests are the one
/// place where that is the right answer.
pub fn tetcast() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(p) = std::env::var_os("TETCAST_BIN").filter(|v| !v.is_empty()) {
            return PathBuf::from(p);
        }
        let exe = std::env::current_exe().expect("test binary path");
        // <target>/<profile dir>/deps/<test>-<hash>
        let profile_dir = exe.parent().and_then(Path::parent).expect("profile folder");
        let target = profile_dir.parent().expect("target folder");
        let profile = match profile_dir.file_name().and_then(|s| s.to_str()) {
            Some("release") => "release",
            // `cargo test` builds into debug/ with the test profile.
            _ => "test",
        };
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .expect("workspace root");
        let st = Command::new(cargo)
            .current_dir(root)
            .args(["build", "--quiet", "-p", "tetcast", "--bin", "tetcast"])
            .args(["--profile", profile, "--target-dir"])
            .arg(target)
            .status()
            .expect("running cargo build -p tetcast");
        assert!(st.success(), "cargo build -p tetcast failed");
        let bin = profile_dir.join(format!("tetcast{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.is_file(), "{} was not built", bin.display());
        bin
    })
}
