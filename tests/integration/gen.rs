//! `tetcast gen`: the generated grid loads back with the count asked for
//! (the split's `5 (ni-1)(nj-1)(nk-1)`, an analytic value), every cell
//! positive, the same bytes on every run, in both formats alike; sizes past
//! the limit are refused before anything is written; and a level-of-detail
//! build of a generated grid reports its progress as plain lines when
//! stderr is not a terminal.

use crate::tetcast;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tetcast-gen-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn run(args: &[&str], cache: &Path) -> Output {
    Command::new(tetcast())
        .args(args)
        .env("TETCAST_CACHE", cache)
        .output()
        .expect("run tetcast")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of `key` in `tetcast info`'s output.
fn info_value(info: &str, key: &str) -> String {
    info.lines()
        .find_map(|l| l.strip_prefix(key))
        .map(|v| v.trim().to_string())
        .unwrap_or_else(|| panic!("no {key} in {info}"))
}

#[test]
fn generated_grids_load_with_the_count_asked_for() {
    let d = dir("load");
    let xyz = d.join("gridxyz.bin");
    let x = xyz.to_str().expect("utf-8 path");
    ok(&run(&["gen", "--dims", "7x5x4", "--out", x], &d));
    let first = std::fs::read(&xyz).expect("xyz written");
    assert!(d.join("gridq.bin").is_file(), "the Q file beside it");
    let info = ok(&run(&["info", x], &d));
    assert_eq!(info_value(&info, "tetrahedra"), (5 * 6 * 4 * 3).to_string());
    assert_eq!(info_value(&info, "vertices"), (7 * 5 * 4).to_string());
    assert!(info_value(&info, "inverted").starts_with('0'), "{info}");
    assert_eq!(info_value(&info, "reoriented"), "0", "{info}");
    assert_eq!(info_value(&info, "zero-volume"), "0", "{info}");
    // Deterministic: a second run writes the same bytes.
    ok(&run(&["gen", "--dims", "7x5x4", "--out", x], &d));
    assert_eq!(std::fs::read(&xyz).expect("xyz"), first);
    // --cells: the smallest cube with at least that many cells (5 * 3^3).
    let c = d.join("cube.xyz");
    ok(&run(
        &["gen", "--cells", "100", "--out", c.to_str().expect("path")],
        &d,
    ));
    let info = ok(&run(&["info", c.to_str().expect("path")], &d));
    assert_eq!(info_value(&info, "tetrahedra"), "135");
    // The .vtu holds the same mesh: the same counts and bounds.
    let v = d.join("grid.vtu");
    let vs = v.to_str().expect("path");
    ok(&run(
        &["gen", "--dims", "7x5x4", "--format", "vtu", "--out", vs],
        &d,
    ));
    let from_vtu = ok(&run(&["info", vs], &d));
    let from_xyz = ok(&run(&["info", x], &d));
    for key in ["tetrahedra", "vertices", "bounds"] {
        assert_eq!(
            info_value(&from_vtu, key),
            info_value(&from_xyz, key),
            "{key}"
        );
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn sizes_past_the_limit_and_bad_names_are_refused() {
    let d = dir("limits");
    let xyz = d.join("bigxyz.bin");
    let x = xyz.to_str().expect("path");
    let out = run(&["gen", "--cells", "1000M", "--out", x], &d);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("limit"), "{err}");
    assert!(!xyz.exists(), "nothing written");
    let out = run(&["gen", "--dims", "2000x2000x2000", "--out", x], &d);
    assert!(!out.status.success());
    let out = run(&["gen", "--dims", "1x4x4", "--out", x], &d);
    assert!(!out.status.success());
    // A PLOT3D name the loader cannot find a Q file for.
    let bad = d.join("grid.bin");
    let out = run(
        &[
            "gen",
            "--cells",
            "100",
            "--out",
            bad.to_str().expect("path"),
        ],
        &d,
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("Q file"));
    // VTU is built in memory and capped lower.
    let v = d.join("big.vtu");
    let out = run(
        &[
            "gen",
            "--cells",
            "30M",
            "--format",
            "vtu",
            "--out",
            v.to_str().expect("path"),
        ],
        &d,
    );
    assert!(!out.status.success());
    assert!(!v.exists());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn lod_build_reports_progress_as_plain_lines() {
    let d = dir("progress");
    let xyz = d.join("gridxyz.bin");
    let x = xyz.to_str().expect("path");
    ok(&run(&["gen", "--dims", "9x8x7", "--out", x], &d));
    let lod = d.join("grid.lod");
    let out = run(
        &[
            "lod",
            "build",
            x,
            "--levels",
            "50,75",
            "--out",
            lod.to_str().expect("path"),
        ],
        &d,
    );
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("levels of detail"))
        .collect();
    // At least the first line and the last, each whole: no bar redraws.
    assert!(lines.len() >= 2, "{err}");
    assert!(!err.contains('\r') && !err.contains('\u{1b}'), "{err:?}");
    // 1 indexing step + 5 per level.
    assert!(lines[0].contains(" 0/11"), "{err}");
    let last = lines.last().expect("a last line");
    assert!(last.contains(" 11/11 done"), "{err}");
    assert!(lod.is_file());
    std::fs::remove_dir_all(&d).ok();
}
