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
//! The test needs `Xvfb` on `PATH`; without it (as on CI) it prints that it
//! skipped and passes. It builds the `tetcast` binary with the profile the
//! test binary was built with (cargo does not hand other packages' binaries
//! to integration tests), then starts its own Xvfb on a free display
//! (`-displayfd`), so it never touches a display already in use.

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

/// Start Xvfb on a display it picks itself; returns the guard and
/// `:N`.
fn start_xvfb(xvfb: &Path) -> (Xvfb, String) {
    let mut child = Command::new(xvfb)
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "320x240x24",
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

#[test]
fn scripted_session_matches_an_exact_render_of_its_final_view() {
    let Some(xvfb) = on_path("Xvfb") else {
        println!("view: skipped (no Xvfb on PATH)");
        return;
    };
    let bin = crate::tetcast().to_path_buf();
    let (_x, display) = start_xvfb(&xvfb);
    let dir = std::env::temp_dir().join(format!("tetcast-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (96u32, 72u32);
    let size = format!("{w}x{h}");
    // The built-in script drags a third of the window, zooms one notch and
    // changes the transfer function at frame 18; press `f` too, so the
    // final field is not the initial one. Then 40 still frames.
    let script = dir.join("s.txt");
    std::fs::write(
        &script,
        "0 move 0.3 0.5\n2 drag 0.30 0.50 0.62 0.42 10\n16 wheel 1\n18 key t\n19 key f\n60 quit\n",
    )
    .unwrap();
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let out = Command::new(&bin)
        .args(["view", "demo", "--size", &size, "--hz", "30", "--script"])
        .arg(&script)
        .args(["--screenshot", &p("shot.ppm")])
        .args(["--camera-out", &p("cam.json")])
        .args(["--tf-out", &p("tf.json")])
        .args(["--record", &p("rec.json")])
        .env("DISPLAY", &display)
        .output()
        .expect("running tetcast view");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "tetcast view failed:\n{stdout}\n{stderr}"
    );
    println!("{stdout}");
    assert_eq!(report_value(&stdout, "final image"), "exact (p = 1)");
    assert_eq!(
        report_value(&stdout, "screenshot"),
        format!("{} (from the X server)", p("shot.ppm"))
    );
    assert!(
        report_value(&stdout, "frames").starts_with("60 "),
        "{stdout}"
    );

    // The truth: the core's exact frame of the final state.
    let mut mesh = tetcast_core::demo::demo_mesh().expect("demo mesh");
    let initial_field = mesh.active_field().unwrap().name.clone();
    let field = report_value(&stdout, "final field").to_string();
    assert_ne!(field, initial_field, "`f` changes the field");
    assert!(mesh.select_field(&field), "{field}");
    let cam_text = std::fs::read_to_string(dir.join("cam.json")).unwrap();
    let camera = Camera::from_json(&cam_text).expect("final camera JSON");
    let tf = TransferFunction::from_json(&std::fs::read_to_string(dir.join("tf.json")).unwrap())
        .expect("final transfer function JSON");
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

    let (sw, sh, shot) = read_ppm(&dir.join("shot.ppm"));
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
    let rep = Command::new(&bin)
        .args([
            "replay",
            "demo",
            "--no-levels",
            "--path",
            &p("rec.json"),
            "--size",
            &size,
        ])
        .output()
        .expect("running tetcast replay");
    let rout = String::from_utf8_lossy(&rep.stdout).into_owned();
    assert!(
        rep.status.success(),
        "replay of the recording failed:\n{rout}\n{}",
        String::from_utf8_lossy(&rep.stderr)
    );
    assert_eq!(report_value(&rout, "frames"), "60", "{rout}");
    std::fs::remove_dir_all(&dir).ok();
}
