//! What comes in (issue 15): every bad input is a clean error that names
//! the file and what is wrong, and nothing is misread in silence. One test
//! per class of the issue that concerns inputs, then a property test that
//! mutates camera and transfer-function JSON and renders what parses.
//!
//! - class 1: a non-finite value in the rendered field is refused by every
//!   reader's mesh, naming the point; `info` counts them in every field;
//! - class 6: text inputs and meshes are read with a bound, and `/dev/zero`
//!   and `/dev/urandom` fail on their first block;
//! - class 7: unknown fields in cameras, transfer functions (and path
//!   keyframes, in the host's path tests) are named;
//! - class 8: a repeated tetrahedron is dropped with a count;
//! - class 9: frames whose arithmetic cannot resolve the mesh say so;
//! - class 11: each misleading message of the probe now says what is wrong;
//! - class 13: the thickness tolerance is the image model's wording.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use tetcast_core::io::{self, LoadOptions};
use tetcast_core::render::camera::{Camera, CameraError};
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::{Field, Mesh, MeshParts, VertId};
use tetcast_tests::mutate::{apply, config, damage, edits};

/// A folder of its own for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tetcast-inputs-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run the binary; (success, stdout, stderr).
fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(crate::tetcast()).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Two tetrahedra sharing a face, scaled by `s`, as OFF text with a scalar
/// column whose second value is `v1`.
fn two_tets_off(s: &str, v1: &str) -> String {
    format!("5 2\n0 0 0 0\n{s} 0 0 {v1}\n0 {s} 0 2\n0 0 {s} 3\n{s} {s} {s} 4\n0 1 2 3\n4 1 3 2\n")
}

fn two_tets() -> Mesh {
    let v = |i| VertId(i);
    Mesh::new(MeshParts {
        positions: vec![
            glam::Vec3::ZERO,
            glam::Vec3::X,
            glam::Vec3::Y,
            glam::Vec3::Z,
            glam::Vec3::ONE,
        ],
        tets: vec![[v(0), v(1), v(2), v(3)], [v(4), v(1), v(3), v(2)]],
        fields: vec![Field::new("s", vec![0.0, 1.0, 2.0, 3.0, 4.0])],
        warnings: vec![],
    })
    .unwrap()
}

fn load(p: &Path) -> Result<Mesh, io::ReadError> {
    io::load(p, &LoadOptions::default())
}

#[test]
fn class1_non_finite_rendered_field_is_refused_and_counted() {
    let d = tmp("nan");
    let vtk = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n\
        POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n\
        POINT_DATA 4\nSCALARS s float 1\nLOOKUP_TABLE default\n0 nan 2 3\n";
    let vtu = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="1">
<PointData><DataArray type="Float32" Name="s" format="ascii">0 nan 2 3</DataArray></PointData>
<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>
<Cells><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">10</DataArray></Cells>
</Piece></UnstructuredGrid></VTKFile>
"#;
    let files = [
        ("m.vtk", vtk.to_string()),
        ("m.vtu", vtu.to_string()),
        ("m.off", two_tets_off("1", "nan")),
    ];
    for (name, text) in &files {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        // Every reader keeps the value (info counts it) ...
        let m = load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        let f = m.active_field().unwrap();
        assert_eq!(f.non_finite(), 1, "{name}");
        // ... and the rendered field is refused, naming the point.
        let e = f.check_finite().unwrap_err().to_string();
        assert!(e.contains("point 1") && e.contains("NaN"), "{name}: {e}");
    }
    let off = d.join("m.off");
    let off = off.to_str().unwrap();
    let (ok, _, err) = run(&["render", off, "--size", "8x8"]);
    assert!(
        !ok && err.contains("m.off") && err.contains("point 1"),
        "{err}"
    );
    let (ok, out, err) = run(&["info", off]);
    assert!(ok, "{err}");
    assert!(out.contains("(1 non-finite)"), "{out}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn class6_reads_are_bounded_and_binary_fails_at_once() {
    for dev in ["/dev/zero", "/dev/urandom"] {
        if !Path::new(dev).exists() {
            continue;
        }
        let e = io::read_text(Path::new(dev)).unwrap_err().to_string();
        assert!(e.starts_with(dev) && e.contains("NUL"), "{e}");
        // As a mesh of any kind: its header is judged on the first block.
        for name in ["", ".vtk", ".vtu", ".off"] {
            let link = tmp("dev").join(format!("m{name}"));
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink(dev, &link).unwrap();
            let e = load(&link).unwrap_err().to_string();
            assert!(e.contains(link.to_str().unwrap()), "{e}");
        }
        let e = load(Path::new(dev)).unwrap_err().to_string();
        assert!(e.starts_with(dev) && e.contains("bad header"), "{e}");
    }
    // A regular file beyond the limit is refused by its size, unread.
    let p = tmp("big").join("big.json");
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(io::TEXT_LIMIT + 1).unwrap();
    let e = io::read_text(&p).unwrap_err().to_string();
    assert!(e.contains("big.json") && e.contains("too large"), "{e}");
    std::fs::remove_file(&p).unwrap();
    // Through the binary, naming the file.
    let (ok, _, err) = run(&["render", "demo", "--size", "8x8", "--camera", "/dev/zero"]);
    assert!(!ok && err.contains("/dev/zero"), "{err}");
}

/// Run the binary with one environment variable set.
fn run_env(key: &str, value: &str, args: &[&str]) -> (bool, String) {
    let out = Command::new(crate::tetcast())
        .env(key, value)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Issue 14's limits: a mesh beyond the memory limit is refused from its
/// header's counts, naming the file and the numbers, before anything is
/// allocated for it. The grid is a sparse file that really holds its
/// 8.7 GB of coordinates (729 M points, 3.6 G tetrahedra: 218 GB at 60
/// bytes per tetrahedron), so only the limit can refuse it; the limit is
/// set explicitly, so the test is the same on any machine.
#[test]
fn limits_refuse_a_mesh_beyond_memory_before_allocating() {
    use io::limit::{BYTES_PER_TET, MEMORY_ENV};
    let dir = tmp("limit");
    let p = dir.join("hugexyz.bin");
    let f = std::fs::File::create(&p).unwrap();
    let mut head = Vec::new();
    for d in [900i32, 900, 900] {
        head.extend(d.to_le_bytes());
    }
    std::io::Write::write_all(&mut &f, &head).unwrap();
    let n = 900u64 * 900 * 900;
    f.set_len(12 + 12 * n).unwrap();
    drop(f);
    let tets = 5 * 899u64 * 899 * 899;
    let (ok, err) = run_env(MEMORY_ENV, "16G", &["info", p.to_str().unwrap()]);
    assert!(!ok, "{err}");
    // About the file as a whole, as the other limit errors are: no byte offset.
    assert!(
        err.contains("hugexyz.bin: file: too large for this machine") && !err.contains("byte 0"),
        "{err}"
    );
    assert!(
        err.contains(&format!("{tets} tetrahedra")) && err.contains(&format!("{n} points")),
        "{err}"
    );
    assert!(
        err.contains(&(tets * BYTES_PER_TET + n * 12).to_string()),
        "{err}"
    );
    assert!(
        err.contains("16.00 GiB") && err.contains(MEMORY_ENV),
        "{err}"
    );
    std::fs::remove_file(&p).unwrap();
    // A header claiming 10^10 cells in a small file: refused at once.
    let vtk = dir.join("claims.vtk");
    std::fs::write(
        &vtk,
        "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n\
         POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 10000000000 50000000000\n4 0 1 2 3\n",
    )
    .unwrap();
    let (ok, err) = run_env(MEMORY_ENV, "16G", &["info", vtk.to_str().unwrap()]);
    assert!(
        !ok && err.contains("claims.vtk") && err.contains("50000000000"),
        "{err}"
    );
    // A small mesh under a smaller limit is refused the same way, whatever
    // its format, and a malformed limit is named.
    let off = dir.join("two.off");
    std::fs::write(&off, two_tets_off("1", "1")).unwrap();
    let (ok, err) = run_env(MEMORY_ENV, "100", &["info", off.to_str().unwrap()]);
    assert!(
        !ok && err.contains("two.off") && err.contains("too large for this machine"),
        "{err}"
    );
    let (ok, err) = run_env(MEMORY_ENV, "lots", &["info", off.to_str().unwrap()]);
    assert!(
        !ok && err.contains("bad setting") && err.contains("lots"),
        "{err}"
    );
    let (ok, err) = run_env(MEMORY_ENV, "1M", &["info", off.to_str().unwrap()]);
    assert!(ok, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn class7_unknown_fields_are_named() {
    let cam = r#"{"eye": [3, 2, 1], "target": [0, 0, 0], "up": [0, 0, 1],
        "projection": "perspective", "fov_y_deg": 30, "fovy": 40}"#;
    let e = Camera::from_json(cam).unwrap_err().to_string();
    assert!(e.contains("unknown field `fovy`"), "{e}");
    let tf = r#"{"points": [[0, 1, 1, 1, 0.5]], "opacity_unit_distanse": 2}"#;
    let e = TransferFunction::from_json(tf).unwrap_err().to_string();
    assert!(e.contains("unknown field `opacity_unit_distanse`"), "{e}");
    // A field of the other projection is not silently ignored either.
    let cam = r#"{"eye": [3, 2, 1], "target": [0, 0, 0], "up": [0, 0, 1],
        "projection": "perspective", "fov_y_deg": 30, "height": 2}"#;
    let e = Camera::from_json(cam).unwrap_err().to_string();
    assert!(e.contains("height is for orthographic"), "{e}");
    // Inside a path's keyframe too, through the binary.
    let d = tmp("unknown");
    let p = d.join("p.json");
    std::fs::write(
        &p,
        r#"{"size": [8, 8], "keyframes": [{"t": 0, "camera": {"eye": [3, 2, 1],
            "target": [0, 0, 0], "up": [0, 0, 1], "projection": "perspective",
            "fov_y_deg": 30, "fovy": 40}}]}"#,
    )
    .unwrap();
    let (ok, _, err) = run(&["replay", "demo", "--path", p.to_str().unwrap()]);
    assert!(
        !ok && err.contains("p.json") && err.contains("`fovy`"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
    // The camera still writes the JSON it reads.
    let c = Camera::auto([0.0; 3], [1.0; 3]);
    let back: Camera = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn class8_repeated_tetrahedron_is_dropped_with_a_count() {
    let d = tmp("dup");
    let p = d.join("m.off");
    // Tetrahedron 0 again, its vertices in another order.
    let text = two_tets_off("1", "1").replace("5 2\n", "5 3\n") + "3 1 0 2\n";
    std::fs::write(&p, text).unwrap();
    let m = load(&p).unwrap();
    assert_eq!(m.tet_count(), 2);
    assert_eq!(m.report().dropped_duplicate, 1);
    // Not every face interior: the two cells' six outer faces.
    assert_eq!(m.boundary().len(), 6);
    let (ok, out, err) = run(&["info", p.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(
        err.contains("dropped 1 tetrahedra that repeat an earlier one"),
        "{err}"
    );
    assert!(out.contains("boundary faces  6"), "{out}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn class9_unresolvable_frames_say_so() {
    let d = tmp("prec");
    // Coordinates near 3e38: the box overflows single precision.
    let p = d.join("big.off");
    std::fs::write(&p, two_tets_off("3e38", "1")).unwrap();
    let e = load(&p).unwrap_err().to_string();
    assert!(
        e.contains("big.off") && e.contains("beyond single precision"),
        "{e}"
    );
    // A mesh 1e-30 across, with the auto camera.
    let p = d.join("tiny.off");
    std::fs::write(&p, two_tets_off("1e-30", "1")).unwrap();
    let m = load(&p).unwrap();
    let (lo, hi) = m.bounds();
    let (lo, hi) = (lo.as_dvec3().to_array(), hi.as_dvec3().to_array());
    assert!(matches!(
        Camera::framing(&m).check_resolves(lo, hi),
        Err(CameraError::TooSmall(_))
    ));
    let (ok, _, err) = run(&["render", p.to_str().unwrap(), "--size", "8x8"]);
    assert!(
        !ok && err.contains("tiny.off") && err.contains("cannot resolve"),
        "{err}"
    );
    // An orthographic eye 1e30 away from a unit mesh; 10 away is fine.
    let m = two_tets();
    let ortho = |k: f64| {
        Camera::from_json(&format!(
            r#"{{"eye": [{}, {}, {}], "target": [0.5, 0.5, 0.5], "up": [0, 0, 1],
                "projection": "orthographic", "height": 3}}"#,
            k,
            0.8 * k,
            0.6 * k
        ))
        .unwrap()
    };
    let (lo, hi) = m.bounds();
    let (lo, hi) = (lo.as_dvec3().to_array(), hi.as_dvec3().to_array());
    let e = ortho(1e30).check_resolves(lo, hi).unwrap_err();
    assert!(matches!(e, CameraError::Unresolvable { .. }), "{e}");
    assert!(ortho(10.0).check_resolves(lo, hi).is_ok());
    // The auto camera of an ordinary mesh resolves it.
    assert!(Camera::framing(&m).check_resolves(lo, hi).is_ok());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn class11_messages_say_what_is_wrong() {
    let cam = |eye: &str, up: &str| {
        format!(
            r#"{{"eye": {eye}, "target": [0, 0, 0], "up": {up}, "projection": "perspective", "fov_y_deg": 30}}"#
        )
    };
    let e = Camera::from_json(&cam("[1, 2, 3, 4]", "[0, 0, 1]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("eye must be three numbers") && e.contains("got 4"),
        "{e}"
    );
    assert!(!e.contains("trailing"), "{e}");
    let e = Camera::from_json(&cam("[1, 2, 3]", "[0, 0, 0]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("up is [0, 0, 0]") && !e.contains("parallel"),
        "{e}"
    );
    let e = TransferFunction::from_json(r#"{"points": [[0, 1, 1, 1, 0.5, 9]]}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("point 0") && e.contains("has 6 numbers"), "{e}");
    let d = tmp("msg");
    // A byte-order mark is accepted.
    let p = d.join("bom.json");
    let mut bytes = b"\xEF\xBB\xBF".to_vec();
    bytes.extend_from_slice(cam("[3, 2, 1]", "[0, 0, 1]").as_bytes());
    std::fs::write(&p, bytes).unwrap();
    assert!(Camera::from_json(&io::read_text(&p).unwrap()).is_ok());
    // VTK content without a known extension is read as VTK.
    let vtk = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n\
        POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n";
    let p = d.join("mesh.dat");
    std::fs::write(&p, vtk).unwrap();
    assert_eq!(load(&p).unwrap().tet_count(), 1);
    // A truncated POINTS block says the file ends too soon.
    let p = d.join("short.vtk");
    std::fs::write(&p, &vtk[..vtk.find("0 1 0 0").unwrap()]).unwrap();
    let e = load(&p).unwrap_err().to_string();
    assert!(e.contains("POINTS") && e.contains("ends too soon"), "{e}");
    // Only cells that repeat a vertex: said so, not "no tetrahedra".
    let p = d.join("rep.off");
    std::fs::write(&p, "4 1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0 0 1 2\n").unwrap();
    let e = load(&p).unwrap_err().to_string();
    assert!(e.contains("repeat a vertex"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn class13_thickness_tolerance_follows_the_image_model() {
    use tetcast_tests::compare::thickness_ok;
    // 1e-5 relative on a long ray ...
    assert!(thickness_ok(1.0 + 0.9e-5, 1.0, 1.0));
    assert!(!thickness_ok(1.0 + 1.1e-5, 1.0, 1.0));
    // ... or 1e-7 of the diagonal where that is larger (grazing rays).
    assert!(thickness_ok(1e-3 + 0.9e-7, 1e-3, 1.0));
    assert!(!thickness_ok(1e-3 + 1.1e-7, 1e-3, 1.0));
    assert!(thickness_ok(0.9e-7 * 50.0, 0.0, 50.0));
}

// ------------------------------------------------------ mutated JSON

/// Render `scene` at 8x8 on `r` and check every pixel is finite.
fn frame_is_finite(r: &mut Renderer, scene: &Scene) -> Result<(), TestCaseError> {
    match r.render(scene, 8, 8) {
        Ok(_) => {
            let bad = r
                .image()
                .iter()
                .flatten()
                .filter(|v| !v.is_finite())
                .count();
            prop_assert_eq!(bad, 0, "non-finite pixels");
        }
        Err(e) => prop_assert!(!e.to_string().is_empty()),
    }
    Ok(())
}

fn renderer(m: &Mesh) -> Renderer {
    Renderer::new(
        m,
        RenderOptions {
            threads: 1,
            max_width: 8,
            max_height: 8,
            ..Default::default()
        },
    )
    .unwrap()
}

fn scene(camera: Camera, tf: TransferFunction) -> Scene {
    Scene {
        camera,
        tf,
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    }
}

proptest! {
    #![proptest_config(config())]

    /// A mutated camera is a clean error or a camera whose frame (when it
    /// resolves the mesh) has finite pixels.
    #[test]
    fn mutated_camera_json(base in 0usize..2, edits in edits(), damage in damage()) {
        let bases = [
            serde_json::json!({"eye": [3.0, 2.0, 1.5], "target": [0.5, 0.5, 0.5],
                "up": [0.0, 0.0, 1.0], "projection": "perspective", "fov_y_deg": 30.0}),
            serde_json::json!({"eye": [0.5, -4.0, 0.5], "target": [0.5, 0.5, 0.5],
                "up": [0.0, 0.0, 1.0], "projection": "orthographic", "height": 2.5}),
        ];
        let text = apply(&bases[base], &edits, damage);
        let m = two_tets();
        match Camera::from_json(&text) {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(c) => {
                let (lo, hi) = m.bounds();
                if c.check_resolves(lo.as_dvec3().to_array(), hi.as_dvec3().to_array()).is_ok() {
                    let tf = TransferFunction::from_points(&[[0.0, 1.0, 0.5, 0.2, 1.0]]).unwrap();
                    frame_is_finite(&mut renderer(&m), &scene(c, tf))?;
                }
            }
        }
    }

    /// A mutated transfer function is a clean error or one whose frame has
    /// finite pixels.
    #[test]
    fn mutated_tf_json(base in 0usize..2, edits in edits(), damage in damage()) {
        let bases = [
            serde_json::json!({"points": [[0.0, 0.2, 0.3, 1.0, 0.5], [4.0, 1.0, 0.5, 0.0, 2.0]]}),
            serde_json::json!({"points": [[0.0, 0.0, 0.0, 1.0, 0.1], [2.0, 1.0, 1.0, 0.0, 0.6]],
                "opacity_unit_distance": 0.5}),
        ];
        let text = apply(&bases[base], &edits, damage);
        let m = two_tets();
        match TransferFunction::from_json(&text) {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(tf) => {
                let c = Camera::framing(&m);
                frame_is_finite(&mut renderer(&m), &scene(c, tf))?;
            }
        }
    }
}
