//! What a command writes, run through the `tetcast` binary
//! ([`crate::tetcast`]) on the embedded demo mesh at tiny sizes:
//!
//! * an output never replaces an input of the same command, and two
//!   outputs never share a file, also through symbolic and hard links and
//!   for files that do not exist yet; the input is left byte for byte;
//! * an output that is a symbolic link is written through it (the link
//!   stays), a character device or a fifo is written in place (it stays
//!   what it was), a folder is refused;
//! * SIGINT and SIGTERM leave no temporary file and the old output intact,
//!   also of a file the core writes itself (`write_atomic`);
//!   the temporary of a `kill -9` is removed by the next run writing there;
//! * counts derived from user numbers are bounded, with the limit named;
//! * options that would be silently ignored are refused.
//!
//! The signal tests need a command that is certainly still writing when
//! the signal comes, whatever the machine's speed: `render --png P --exr
//! FIFO` stages the PNG's temporary, then waits to open the fifo (which no
//! one reads). The test waits for the temporary to appear, then signals.

use crate::tetcast;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    crate::fresh_dir(&format!("outputs-{name}"))
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A tetcast command whose cache is `dir/cache`.
fn cmd(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(tetcast());
    c.env("TETCAST_CACHE", dir.join("cache")).args(args);
    c
}

fn run(dir: &Path, args: &[&str]) -> Output {
    cmd(dir, args).output().expect("running tetcast")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Run and expect a clean refusal (exit 1 or clap's 2, no panic) whose
/// message contains every one of `words`.
fn refused(dir: &Path, args: &[&str], words: &[&str]) {
    let o = run(dir, args);
    let err = stderr(&o);
    assert!(
        matches!(o.status.code(), Some(1 | 2)),
        "{args:?}: {:?}\n{err}",
        o.status
    );
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: no {w:?} in\n{err}");
    }
}

fn ok(dir: &Path, args: &[&str]) -> Output {
    let o = run(dir, args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    o
}

/// The temporaries in `dir`.
fn temps(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("listing")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tetcast-tmp"))
        .collect()
}

/// A tiny render of the demo mesh, to which tests add outputs.
const RENDER: [&str; 4] = ["render", "demo", "--size", "8x8"];

const CAMERA: &str = r#"{"eye": [4, 3, 2], "target": [0, 0, 0], "up": [0, 0, 1],
    "projection": "perspective", "fov_y_deg": 40}"#;

#[cfg(unix)]
fn is_png(p: &Path) -> bool {
    std::fs::read(p).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
#[cfg(unix)]
fn an_output_never_replaces_an_input() {
    let dir = tmp("inputs");
    let mesh = dir.join("m.vtu");
    ok(&dir, &["convert", "demo", "--out", s(&mesh)]);
    let cam = dir.join("cam.json");
    std::fs::write(&cam, CAMERA).unwrap();
    let report = dir.join("r.json");
    std::fs::write(&report, "{}").unwrap();
    let mesh_link = dir.join("m-link.png");
    std::os::unix::fs::symlink("m.vtu", &mesh_link).unwrap();
    let cam_hard = dir.join("cam-hard.png");
    std::fs::hard_link(&cam, &cam_hard).unwrap();
    let before = |p: &Path| std::fs::read(p).unwrap();
    let (m0, c0, r0) = (before(&mesh), before(&cam), before(&report));
    let r = ["render", s(&mesh), "--size", "8x8"];
    let same_mesh = dir.join("sub/../m.vtu");
    std::fs::create_dir(dir.join("sub")).unwrap();
    for (extra, words) in [
        (vec!["--png", s(&mesh)], ["--png", "m.vtu"]),
        (vec!["--exr", s(&same_mesh)], ["--exr", "the mesh"]),
        (vec!["--png", s(&mesh_link)], ["m-link.png", "the mesh"]),
        (
            vec!["--camera", s(&cam), "--png", s(&cam_hard)],
            ["cam-hard.png", "--camera"],
        ),
    ] {
        let args: Vec<&str> = r.iter().copied().chain(extra).collect();
        refused(&dir, &args, &words);
    }
    refused(
        &dir,
        &["report", s(&report), "--out", s(&report)],
        &["--out", "the report"],
    );
    refused(
        &dir,
        &["path", "orbit", s(&mesh), "--out", s(&mesh)],
        &["--out", "the mesh"],
    );
    refused(
        &dir,
        &["convert", s(&mesh), "--out", s(&mesh)],
        &["an output never replaces an input"],
    );
    assert_eq!(before(&mesh), m0);
    assert_eq!(before(&cam), c0);
    assert_eq!(before(&report), r0);
    assert!(std::fs::symlink_metadata(&mesh_link)
        .unwrap()
        .file_type()
        .is_symlink());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
#[cfg(unix)]
fn two_outputs_never_share_a_file() {
    let dir = tmp("pairs");
    let x = dir.join("x.png");
    // A dangling link to x.png: the two name one file that does not exist.
    let link = dir.join("link.exr");
    std::os::unix::fs::symlink("x.png", &link).unwrap();
    let r = RENDER;
    for extra in [
        ["--png", s(&x), "--exr", s(&x)],
        ["--png", s(&x), "--exr", s(&link)],
    ] {
        let args: Vec<&str> = r.iter().copied().chain(extra).collect();
        refused(&dir, &args, &["the same file"]);
    }
    let replay = ["replay", "demo", "--no-levels", "--size", "8x8"];
    // The page's charts go to r.svg: a report of that name clashes.
    let (html, svg) = (dir.join("r.html"), dir.join("r.svg"));
    refused(
        &dir,
        &[&replay[..], &["--html", s(&html), "--report", s(&svg)][..]].concat(),
        &["--report", "--html (its charts)", "the same file"],
    );
    // Frames go into --frames-out as frame_*.png.
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    let frame = frames.join("frame_00001.png");
    refused(
        &dir,
        &[
            &replay[..],
            &["--frames-out", s(&frames), "--csv", s(&frame)][..],
        ]
        .concat(),
        &["--csv", "--frames-out"],
    );
    assert!(!x.exists() && !html.exists() && !svg.exists());
    // Devices may take several outputs.
    ok(
        &dir,
        &[
            &RENDER[..],
            &["--png", "/dev/null", "--exr", "/dev/null"][..],
        ]
        .concat(),
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(s(p)).unwrap();
    // SAFETY: a valid C string; mkfifo only creates the node.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

#[test]
#[cfg(unix)]
fn links_are_written_through_and_devices_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tmp("kinds");
    let (link, real) = (dir.join("link.png"), dir.join("real.png"));
    std::os::unix::fs::symlink("real.png", &link).unwrap();
    let r = RENDER;
    ok(&dir, &[&r[..], &["--png", s(&link)][..]].concat());
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(is_png(&real));
    // A fifo gets the PNG's bytes, read here, and stays a fifo.
    let fifo = dir.join("pipe.png");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    ok(&dir, &[&r[..], &["--png", s(&fifo)][..]].concat());
    let bytes = reader.join().unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} bytes",
        bytes.len()
    );
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    ok(&dir, &[&r[..], &["--png", "/dev/null"][..]].concat());
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    refused(
        &dir,
        &[&r[..], &["--png", s(&dir)][..]].concat(),
        &["folder"],
    );
    // A pyramid is renamed into place by the core: never over a device.
    refused(
        &dir,
        &["lod", "build", "demo", "--out", "/dev/null"],
        &["--out", "not a regular file"],
    );
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    assert!(temps(&dir).is_empty(), "{:?}", temps(&dir));
    std::fs::remove_dir_all(&dir).ok();
}

/// Start `render --png dir/out.png --exr dir/pipe.exr` (a fifo no one
/// reads) over an old out.png, and wait until its PNG temporary exists.
#[cfg(unix)]
fn start_blocked_render(dir: &Path) -> (std::process::Child, PathBuf) {
    let out = dir.join("out.png");
    std::fs::write(&out, b"the old image").unwrap();
    let fifo = dir.join("pipe.exr");
    mkfifo(&fifo);
    let mut child = cmd(
        dir,
        &[
            "render",
            "demo",
            "--size",
            "8x8",
            "--png",
            s(&out),
            "--exr",
            s(&fifo),
        ],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .expect("spawning tetcast");
    // A guard against a hang, not a measurement: the temporary appears as
    // soon as the frame is rendered.
    let start = Instant::now();
    while temps(dir).is_empty() {
        if let Some(st) = child.try_wait().unwrap() {
            panic!("tetcast ended ({st:?}) before staging its output");
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("no temporary after 120 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    (child, out)
}

#[test]
#[cfg(unix)]
fn sigint_and_sigterm_leave_no_temporary() {
    use std::os::unix::process::ExitStatusExt;
    for (name, sig) in [("int", libc::SIGINT), ("term", libc::SIGTERM)] {
        let dir = tmp(&format!("sig{name}"));
        let (mut child, out) = start_blocked_render(&dir);
        let pid = libc::pid_t::try_from(child.id()).unwrap();
        // SAFETY: signalling our own child.
        assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
        let st = child.wait().unwrap();
        assert_eq!(st.signal(), Some(sig), "{name}: {st:?}");
        assert!(temps(&dir).is_empty(), "{name}: {:?}", temps(&dir));
        assert_eq!(std::fs::read(&out).unwrap(), b"the old image", "{name}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// The temporary of a file the core writes itself (`gen --format vtu`,
/// through `tetcast_core::io::write_atomic`) is removed by SIGINT and
/// SIGTERM too. `TETCAST_TEST_PAUSE_AFTER_TEMP` names a fifo with no
/// reader, which tetcast opens once the temporary is made and listed: the
/// write waits there, so the signal certainly meets a live temporary.
#[test]
#[cfg(unix)]
fn a_signal_removes_the_temporary_of_a_core_write() {
    use std::os::unix::process::ExitStatusExt;
    for (name, sig) in [("int", libc::SIGINT), ("term", libc::SIGTERM)] {
        let dir = tmp(&format!("coresig{name}"));
        let out = dir.join("g.vtu");
        std::fs::write(&out, b"the old mesh").unwrap();
        let pause = dir.join("pause");
        mkfifo(&pause);
        let mut child = cmd(
            &dir,
            &[
                "gen",
                "--dims",
                "5x5x5",
                "--format",
                "vtu",
                "--out",
                s(&out),
            ],
        )
        .env("TETCAST_TEST_PAUSE_AFTER_TEMP", &pause)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawning tetcast");
        let temp = dir.join(format!(".g.vtu.{}.tetcast-tmp", child.id()));
        // A guard against a hang, not a measurement.
        let start = Instant::now();
        while !temp.exists() {
            if let Some(st) = child.try_wait().unwrap() {
                panic!("{name}: tetcast ended ({st:?}) before its temporary");
            }
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "{name}: no temporary after 120 s"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        let pid = libc::pid_t::try_from(child.id()).unwrap();
        // SAFETY: signalling our own child.
        assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
        let st = child.wait().unwrap();
        assert_eq!(st.signal(), Some(sig), "{name}: {st:?}");
        assert!(
            std::fs::symlink_metadata(&temp).is_err(),
            "{name}: the temporary {} is left",
            temp.display()
        );
        assert_eq!(temps(&dir), Vec::<String>::new(), "{name}");
        assert_eq!(std::fs::read(&out).unwrap(), b"the old mesh", "{name}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
#[cfg(unix)]
fn a_killed_runs_temporary_is_removed_by_the_next() {
    let dir = tmp("kill9");
    let (mut child, out) = start_blocked_render(&dir);
    child.kill().unwrap();
    child.wait().unwrap();
    let left = temps(&dir);
    assert_eq!(left.len(), 1, "kill -9 cannot be caught: {left:?}");
    assert!(left[0].contains(&child.id().to_string()), "{left:?}");
    assert_eq!(std::fs::read(&out).unwrap(), b"the old image");
    let next = dir.join("next.png");
    ok(&dir, &[&RENDER[..], &["--png", s(&next)][..]].concat());
    assert!(temps(&dir).is_empty(), "{:?}", temps(&dir));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn counts_from_user_numbers_are_bounded() {
    let dir = tmp("bounds");
    refused(
        &dir,
        &["render", "demo", "--size", "8x8", "--deadline-ms", "1e22"],
        &["--deadline-ms", "3600000"],
    );
    // The viewer's frame count too (refused before any window opens; a
    // build without the viewer refuses `view` itself).
    if cfg!(feature = "view") {
        refused(
            &dir,
            &["view", "demo", "--size", "8x8", "--frames", "100001"],
            &["--frames 100001", "100000"],
        );
    }
    let p = dir.join("p.json");
    refused(
        &dir,
        &[
            "path",
            "orbit",
            "demo",
            "--seconds",
            "3600",
            "--deg-per-s",
            "36000",
            "--out",
            s(&p),
        ],
        &["keyframes", "100000"],
    );
    assert!(!p.exists());
    // Paths spanning 1e5, 1e15 and 1e300 s: refused before any frame.
    let cam = CAMERA.replace('\n', " ");
    for span in ["1e5", "1e15", "1e300"] {
        let text = format!(
            r#"{{"size": [8, 8], "keyframes": [{{"t": 0, "camera": {cam}}}, {{"t": {span}, "camera": {cam}}}]}}"#
        );
        std::fs::write(&p, text).unwrap();
        refused(
            &dir,
            &["replay", "demo", "--no-levels", "--path", s(&p)],
            &["frames", "100000"],
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn options_that_would_be_ignored_are_refused() {
    let dir = tmp("options");
    let mesh = dir.join("m.vtu");
    ok(&dir, &["convert", "demo", "--out", s(&mesh)]);
    refused(
        &dir,
        &[
            "render",
            "demo",
            "--size",
            "8x8",
            "--reconstruct",
            "bilinear",
        ],
        &["--block", "--deadline-ms"],
    );
    refused(
        &dir,
        &["info", s(&mesh), "--q", s(&mesh)],
        &["--q", "PLOT3D"],
    );
    for levels in ["50,25", "50,50"] {
        refused(
            &dir,
            &["lod", "build", "demo", "--levels", levels],
            &["--levels", "increase"],
        );
    }
    refused(
        &dir,
        &["replay", "demo", "--no-levels", "--hz", "1e-12"],
        &["--hz", "0.001"],
    );
    // An empty TETCAST_CACHE is refused, and nothing lands in the current
    // folder.
    let cwd = tmp("options-cwd");
    let o = Command::new(tetcast())
        .env("TETCAST_CACHE", "")
        .current_dir(&cwd)
        .args(["lod", "build", "demo"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("TETCAST_CACHE"), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&cwd).unwrap().count(), 0);
    std::fs::remove_dir_all(&cwd).ok();
    std::fs::remove_dir_all(&dir).ok();
}
