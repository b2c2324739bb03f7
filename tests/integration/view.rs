//! `tetcast view` under a virtual X server: a scripted session that drags,
//! zooms and changes the transfer function, checked against an independent
//! truth.
//!
//! The truth is the core renderer's exact image of the viewer's final camera
//! and transfer function (written by the viewer as JSON), rendered here in
//! the test process, outside the viewer's scheduler, frame loop, minifb and
//! X. The viewer's screenshot is read back from the X server's copy of the
//! window, so it must have travelled the whole way to the screen. It must
//! equal the truth (the scheduler has refined to the exact image by the
//! script's end) and differ from the initial view. The recorded camera path
//! must replay under `tetcast replay`.
//!
//! With the overlay on, the same holds outside the overlay's corner, and
//! the corner holds its white text; at 1920x1080 the session must show
//! images of more than one level of detail (coarse ones while the view
//! moves) with the overlay up.
//!
//! The tests need `Xvfb` on `PATH` (Debian's `xvfb` package; `.ci/run`
//! installs it). Where CI says so (`CI` set, as CI runs `.ci/run`) a
//! missing Xvfb fails the test; elsewhere the test prints that it skipped
//! and passes. Each test starts its own Xvfb on a free display
//! (`-displayfd`), so it never touches a display already in use, and runs
//! the `tetcast` binary cargo built for the tests ([`crate::tetcast`]),
//! with the levels of detail and the calibrated error model cached in a
//! temporary folder of the tests', never the user's.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::display8;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};

/// Kills the X server when the test ends, passed or not.
struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `prog` on `PATH`, if there.
fn on_path(prog: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(prog))
        .find(|p| p.is_file())
}

/// Xvfb on `PATH`, or `None` (the test then skips) where CI has not said
/// it must be there.
fn xvfb_or_skip(test: &str) -> Option<PathBuf> {
    let found = on_path("Xvfb");
    let ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0");
    match found {
        None if ci => panic!(
            "{test}: no Xvfb on PATH, and CI is set: CI must run the viewer's test (.ci/run installs Debian's xvfb package with apt-get)"
        ),
        None => println!("{test}: skipped (no Xvfb on PATH; install Debian's xvfb to run it)"),
        Some(_) => {}
    }
    found
}

/// The tests' cache folder for pyramids and calibrated error models,
/// shared with the other integration tests.
fn cache() -> PathBuf {
    std::env::temp_dir().join("tetcast-tests-cache")
}

/// Start Xvfb on a display it picks itself, with a screen of `screen`
/// (`WxH`); returns the guard and `:N`.
fn start_xvfb(xvfb: &Path, screen: &str) -> (Xvfb, String) {
    let mut child = Command::new(xvfb)
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            &format!("{screen}x24"),
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting Xvfb");
    let out = child.stdout.take().expect("Xvfb stdout");
    let guard = Xvfb(child);
    // Xvfb writes the display number once it accepts connections.
    let mut line = String::new();
    BufReader::new(out)
        .read_line(&mut line)
        .expect("reading Xvfb's display number");
    let n: u32 = line
        .trim()
        .parse()
        .unwrap_or_else(|_| panic!("Xvfb printed {line:?}, not a display number"));
    (guard, format!(":{n}"))
}

/// Read a binary PPM (P6, maxval 255) as (width, height, RGB8).
fn read_ppm(path: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // Header: "P6", width, height, maxval, separated by whitespace, then
    // one whitespace byte and the pixels.
    let mut fields = Vec::new();
    let mut i = 0;
    while fields.len() < 4 {
        while bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        let start = i;
        while !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        fields.push(std::str::from_utf8(&bytes[start..i]).unwrap().to_string());
    }
    assert_eq!(fields[0], "P6");
    assert_eq!(fields[3], "255");
    let (w, h): (u32, u32) = (fields[1].parse().unwrap(), fields[2].parse().unwrap());
    let px = bytes[i + 1..].to_vec();
    assert_eq!(px.len(), (w * h * 3) as usize, "{}", path.display());
    (w, h, px)
}

/// The value after `key` on a line of the viewer's output.
fn report_value<'a>(out: &'a str, key: &str) -> &'a str {
    out.lines()
        .find_map(|l| l.strip_prefix(key))
        .map(str::trim)
        .unwrap_or_else(|| panic!("no {key:?} line in:\n{out}"))
}

/// The exact image of the demo at `w x h`, as RGB8 over black.
fn truth(
    mesh: &tetcast_core::Mesh,
    camera: Camera,
    tf: &TransferFunction,
    w: u32,
    h: u32,
) -> Vec<u8> {
    let opts = RenderOptions {
        threads: 2,
        max_width: w,
        max_height: h,
        ..RenderOptions::default()
    };
    let mut r = Renderer::new(mesh, opts).expect("renderer");
    let scene = Scene {
        camera,
        tf: tf.clone(),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    let st = r.render(&scene, w, h).expect("exact frame");
    assert_eq!(st.walk_failures, 0);
    r.image()
        .iter()
        .flat_map(|&p| display8(p, [0.0; 3]))
        .collect()
}

/// Largest and mean absolute difference of two RGB8 images.
fn diff(a: &[u8], b: &[u8]) -> (u8, f64) {
    assert_eq!(a.len(), b.len());
    let max = a
        .iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0);
    let sum: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    (max, sum as f64 / a.len().max(1) as f64)
}

/// What a scripted session of `tetcast view demo` left behind.
struct Session {
    dir: PathBuf,
    stdout: String,
}

impl Session {
    fn path(&self, name: &str) -> String {
        self.dir.join(name).to_string_lossy().into_owned()
    }
}

/// Run `tetcast view demo` at `w x h` under its own Xvfb with `script` and
/// `extra` arguments, saving the screenshot, final camera, transfer
/// function and recording into a fresh folder `tag`.
fn view_session(
    xvfb: &Path,
    tag: &str,
    (w, h): (u32, u32),
    script: &str,
    extra: &[&str],
) -> Session {
    let (_x, display) = start_xvfb(xvfb, &format!("{}x{}", w.max(320), h.max(240)));
    let dir = std::env::temp_dir().join(format!("tetcast-view-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let s = Session {
        dir,
        stdout: String::new(),
    };
    let file = s.dir.join("s.txt");
    std::fs::write(&file, script).unwrap();
    let out = Command::new(crate::tetcast())
        .args([
            "view",
            "demo",
            "--size",
            &format!("{w}x{h}"),
            "--hz",
            "30",
            "--script",
        ])
        .arg(&file)
        .args(["--screenshot", &s.path("shot.ppm")])
        .args(["--camera-out", &s.path("cam.json")])
        .args(["--tf-out", &s.path("tf.json")])
        .args(["--record", &s.path("rec.json")])
        .args(extra)
        .env("DISPLAY", &display)
        .env("TETCAST_CACHE", cache())
        .output()
        .expect("running tetcast view");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "tetcast view failed:\n{stdout}\n{stderr}"
    );
    println!("{stdout}");
    assert_eq!(
        report_value(&stdout, "screenshot"),
        format!("{} (from the X server)", s.path("shot.ppm"))
    );
    Session { stdout, ..s }
}

/// The final camera and transfer function a session wrote, and the demo
/// mesh with its final field selected.
fn final_state(s: &Session) -> (tetcast_core::Mesh, Camera, TransferFunction) {
    let mut mesh = tetcast_core::demo::demo_mesh().expect("demo mesh");
    let field = report_value(&s.stdout, "final field").to_string();
    assert!(mesh.select_field(&field), "{field}");
    let cam_text = std::fs::read_to_string(s.dir.join("cam.json")).unwrap();
    let camera = Camera::from_json(&cam_text).expect("final camera JSON");
    let tf = TransferFunction::from_json(&std::fs::read_to_string(s.dir.join("tf.json")).unwrap())
        .expect("final transfer function JSON");
    (mesh, camera, tf)
}

/// Pure white pixels of an RGB8 image in the rectangle `x0..x1, y0..y1`.
fn white_in(rgb: &[u8], w: u32, (x0, x1): (u32, u32), (y0, y1): (u32, u32)) -> usize {
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| 3 * (y * w + x) as usize))
        .filter(|&i| rgb[i..i + 3] == [255, 255, 255])
        .count()
}

#[test]
fn scripted_session_matches_an_exact_render_of_its_final_view() {
    let Some(xvfb) = xvfb_or_skip("view") else {
        return;
    };
    let (w, h) = (96u32, 72u32);
    // The built-in script drags a third of the window, zooms one notch and
    // changes the transfer function at frame 18; press `f` too, so the
    // final field is not the initial one. Then 40 still frames.
    let script =
        "0 move 0.3 0.5\n2 drag 0.30 0.50 0.62 0.42 10\n16 wheel 1\n18 key t\n19 key f\n60 quit\n";
    let s = view_session(&xvfb, "exact", (w, h), script, &["--no-overlay"]);
    let stdout = &s.stdout;
    assert_eq!(report_value(stdout, "final image"), "exact (p = 1)");
    assert!(
        report_value(stdout, "frames").starts_with("60 "),
        "{stdout}"
    );

    // The truth: the core's exact frame of the final state.
    let (mesh, camera, tf) = final_state(&s);
    let initial_field = tetcast_core::demo::demo_mesh()
        .unwrap()
        .active_field()
        .unwrap()
        .name
        .clone();
    assert_ne!(
        mesh.active_field().unwrap().name,
        initial_field,
        "`f` changes the field"
    );
    let initial = Camera::framing(&mesh);
    assert_ne!(camera, initial, "the drag moved the camera");
    // The drag turned about the centre: the target stayed, the distance
    // shrank by the one wheel notch (10%).
    assert_eq!(camera.target, initial.target);
    let dist = |c: &Camera| {
        let d: f64 = (0..3).map(|k| (c.eye[k] - c.target[k]).powi(2)).sum();
        d.sqrt()
    };
    assert!((dist(&camera) / dist(&initial) - 0.9).abs() < 1e-9);

    let (sw, sh, shot) = read_ppm(&s.dir.join("shot.ppm"));
    assert_eq!((sw, sh), (w, h));
    let want = truth(&mesh, camera, &tf, w, h);
    let (max, mean) = diff(&shot, &want);
    assert!(
        max <= 1 && mean < 0.01,
        "screenshot against the exact frame: max {max}, mean {mean}"
    );
    // And it is not the initial view (of the initial field and
    // transfer function).
    let mut first = tetcast_core::demo::demo_mesh().unwrap();
    first.select_field(&initial_field);
    let auto_tf = TransferFunction::auto_from_values(
        &first.active_field().unwrap().values,
        first.diagonal() as f64,
    );
    let before = truth(&first, initial, &auto_tf, w, h);
    let (_, mean_before) = diff(&shot, &before);
    assert!(
        mean_before > 2.0,
        "screenshot too close to the initial view: mean {mean_before}"
    );

    // The recorded path replays: 60 frames at 30 Hz (1.97 s).
    let rep = Command::new(crate::tetcast())
        .args([
            "replay",
            "demo",
            "--no-levels",
            "--path",
            &s.path("rec.json"),
        ])
        .args(["--size", &format!("{w}x{h}")])
        .env("TETCAST_CACHE", cache())
        .output()
        .expect("running tetcast replay");
    let rout = String::from_utf8_lossy(&rep.stdout).into_owned();
    assert!(
        rep.status.success(),
        "replay of the recording failed:\n{rout}\n{}",
        String::from_utf8_lossy(&rep.stderr)
    );
    assert_eq!(report_value(&rout, "frames"), "60", "{rout}");
    std::fs::remove_dir_all(&s.dir).ok();
}

/// The overlay is drawn in its corner and nowhere else (the rest of the
/// window is the exact image of the final view), and the levels of detail
/// are in the loop: with an error table that prefers coarse levels to
/// coarse blocks of level 0, the moving view at 90 Hz shows coarse levels
/// (level 0 at p = 1 is far from fitting in 11 ms), and at 10 Hz the still
/// view refines to the exact image of level 0.
#[test]
fn the_overlay_covers_its_corner_and_the_view_moves_through_levels() {
    let Some(xvfb) = xvfb_or_skip("view overlay") else {
        return;
    };
    let (w, h) = (240u32, 160u32);
    let dir = std::env::temp_dir().join(format!("tetcast-view-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("errors.txt");
    // Levels 0..=5 (the demo's pyramid has 5; a table holds at most 64
    // entries).
    let mut text = String::from("# level block error\n");
    for l in 0..6u8 {
        for p in 1..=9u8 {
            let e = match (l, p) {
                (0, 1) => 0.0,
                (0, p) => 50.0 + f64::from(p),
                (l, p) => f64::from(l) + f64::from(p) / 10.0,
            };
            text.push_str(&format!("{l} {p} {e}\n"));
        }
    }
    std::fs::write(&table, text).unwrap();
    let script = "0 key 9\n0 move 0.3 0.5\n2 drag 0.30 0.50 0.62 0.42 20\n24 key 1\n60 quit\n";
    let tf = table.to_string_lossy().into_owned();
    let s = view_session(&xvfb, "overlay", (w, h), script, &["--errors", &tf]);
    let levels = report_value(&s.stdout, "levels shown");
    let coarse = levels
        .split(" (")
        .next()
        .unwrap_or("")
        .split(", ")
        .any(|l| l.starts_with('L') && !l.starts_with("L0 "));
    assert!(coarse, "no coarse level shown while moving: {levels}");
    assert_eq!(report_value(&s.stdout, "final image"), "exact (p = 1)");
    let (mesh, camera, tf) = final_state(&s);
    let (_, _, shot) = read_ppm(&s.dir.join("shot.ppm"));
    let want = truth(&mesh, camera, &tf, w, h);
    // Three lines of 7-pixel glyphs with 3-pixel gaps and a 3-pixel
    // margin: 36 rows at the font's size on a window this narrow.
    let rows = 36;
    let split = 3 * (rows * w) as usize;
    let (max, _) = diff(&shot[split..], &want[split..]);
    assert!(max <= 1, "below the overlay: max difference {max}");
    let white = white_in(&shot, w, (0, w), (0, rows));
    let white_truth = white_in(&want, w, (0, w), (0, rows));
    assert!(
        white > 150 && white_truth == 0,
        "{white} white pixels in the overlay's corner (the image has {white_truth})"
    );
    std::fs::remove_dir_all(&s.dir).ok();
    std::fs::remove_dir_all(&dir).ok();
}

/// `tetcast view demo --size 1920x1080`, with the calibrated error model:
/// the overlay is up in its corner, at twice the font's size, and the
/// session shows images of the levels the scheduler chose.
#[test]
fn full_hd_view_shows_the_overlay() {
    let Some(xvfb) = xvfb_or_skip("view 1080p") else {
        return;
    };
    let (w, h) = (1920u32, 1080u32);
    let script = "0 move 0.3 0.5\n2 drag 0.30 0.50 0.62 0.42 20\n45 quit\n";
    let s = view_session(&xvfb, "1080p", (w, h), script, &[]);
    assert!(
        report_value(&s.stdout, "error model").starts_with("calibrated"),
        "{}",
        s.stdout
    );
    let levels = report_value(&s.stdout, "levels shown");
    assert!(levels.starts_with('L'), "no image shown: {levels}");
    let (sw, sh, shot) = read_ppm(&s.dir.join("shot.ppm"));
    assert_eq!((sw, sh), (w, h));
    // At twice the font's size from 1024 pixels wide: 72 rows.
    let white = white_in(&shot, w, (0, 480), (0, 72));
    let elsewhere = white_in(&shot, w, (0, w), (72, h));
    assert!(
        white > 600 && elsewhere < white / 10,
        "{white} white pixels in the overlay's corner, {elsewhere} elsewhere"
    );
    std::fs::remove_dir_all(&s.dir).ok();
}
