//! The calibrated error model `tetcast replay` chooses by when no
//! `--errors` table is named: measured on first use with a progress line,
//! cached beside the levels of detail and read back on the next run, a
//! damaged cache measured again, and its numbers in the units of
//! `render --compare-exact`: the expected error it prints for a fixed
//! block is, within a factor of two, the real error `--check-exact`
//! measures on frames of views the calibration never saw.
//!
//! Each test keeps its cache in a folder of its own, so the first run
//! really calibrates.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::tetcast;

/// A fresh cache folder for `name`.
fn cache(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tetcast-calibrate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp folder");
    d
}

/// `tetcast replay demo` of a half-second orbit at 64x48 on level 0 with
/// `extra` arguments and the cache in `cache`: (stdout, stderr).
fn replay(cache: &Path, extra: &[&str]) -> (String, String) {
    let out = Command::new(tetcast())
        .args(["replay", "demo", "--no-levels", "--size", "64x48"])
        .args(["--seconds", "0.5", "--threads", "2"])
        .args(extra)
        .env("TETCAST_CACHE", cache)
        .output()
        .expect("running tetcast replay");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(out.status.success(), "replay failed:\n{stdout}\n{stderr}");
    (stdout, stderr)
}

/// The calibrated tables in `cache`.
fn tables(cache: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(cache)
        .expect("cache folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().contains(".errors-"))
        .collect();
    v.sort();
    v
}

/// The number before `%` after `key` on a line of `out`.
fn percent_after(out: &str, key: &str) -> f64 {
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix(key))
        .unwrap_or_else(|| panic!("no {key:?} line in:\n{out}"));
    let num = line.trim().split('%').next().unwrap_or("");
    num.trim()
        .parse()
        .unwrap_or_else(|_| panic!("{key:?}: {line:?} has no percentage"))
}

#[test]
fn first_use_calibrates_and_caches_and_the_next_run_reads_it() {
    let dir = cache("reuse");
    let (out, err) = replay(&dir, &["--controller", "fixed:3"]);
    assert!(err.contains("calibrating the error model of demo"), "{err}");
    assert!(out.contains("error model: calibrated now"), "{out}");
    let files = tables(&dir);
    // The table at the calibration size and at half of it.
    assert_eq!(files.len(), 2, "{files:?}");
    let first: Vec<String> = files
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    // Each is a table `--errors` reads: replaying with the full-size one
    // gives the same expected error (the loop is the calibration's own
    // size here).
    let full = files
        .iter()
        .find(|f| !f.to_string_lossy().ends_with("-half.txt"))
        .expect("the full-size table");
    let (with_file, _) = replay(
        &dir,
        &[
            "--controller",
            "fixed:3",
            "--errors",
            full.to_str().unwrap(),
        ],
    );
    assert_eq!(
        percent_after(&with_file, "expected error"),
        percent_after(&out, "expected error")
    );

    let (out2, err2) = replay(&dir, &["--controller", "fixed:3"]);
    assert!(!err2.contains("calibrating"), "{err2}");
    assert!(err2.contains("error model loaded from"), "{err2}");
    assert!(out2.contains("error model: calibrated at 64x48"), "{out2}");
    assert_eq!(
        percent_after(&out2, "expected error"),
        percent_after(&out, "expected error")
    );

    // A damaged table is said so and measured again, to the same numbers.
    std::fs::write(full, "0 1 nonsense\n").unwrap();
    let (_, err3) = replay(&dir, &["--controller", "fixed:3"]);
    assert!(err3.contains("was rejected"), "{err3}");
    assert!(err3.contains("calibrating the error model"), "{err3}");
    let again: Vec<String> = files
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    assert_eq!(again, first);

    // The old ranking is still there on request, and says it has no unit.
    let (def, _) = replay(&dir, &["--controller", "fixed:3", "--errors", "default"]);
    assert!(def.contains("(default ordering, no unit)"), "{def}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_expected_error_is_the_real_error_in_the_units_of_compare_exact() {
    let dir = cache("units");
    for p in ["fixed:3", "fixed:9"] {
        let (out, _) = replay(&dir, &["--controller", p, "--check-exact"]);
        let expected = percent_after(&out, "expected error");
        let real = percent_after(&out, "real error      mean abs RGB");
        assert!(
            real > 0.0 && expected > real / 2.0 && expected < real * 2.0,
            "{p}: expected {expected}%, real {real}%\n{out}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
