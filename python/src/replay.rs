//! Camera paths and replays: the host's generator (`tetcast::path`) and
//! replay loop (`tetcast::replay::report`), with the same arguments
//! (`MotionArgs`, `ReplayArgs`) and checks as `tetcast path` and `tetcast
//! replay`. Both hand JSON back (the path file's and the `--report` file's),
//! which the Python package parses into dicts.

use crate::errors::guard;
use crate::mesh::Mesh;
use anyhow::Context;
use pyo3::prelude::*;
use std::path::PathBuf;
use tetcast::cli::{ControllerKind, MotionArgs, ReplayArgs};
use tetcast::path::{generate, kind_arg, CameraPath, GenParams};
use tetcast::replay::WallClock;
use tetcast_core::render::camera::Camera;

/// The motion options of a generated path.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct Motion {
    deg_per_s: f64,
    elevation: f64,
    seconds: Option<f64>,
}

impl Motion {
    fn args(&self) -> MotionArgs {
        MotionArgs {
            deg_per_s: self.deg_per_s,
            elevation: self.elevation,
            seconds: self.seconds,
        }
    }
}

/// A generated camera path (`orbit`, `zoom`, `stop-and-go`) around `mesh`
/// for images of `size` (`WxH`), as the JSON `tetcast path` writes.
#[pyfunction]
pub fn camera_path(
    py: Python<'_>,
    kind: String,
    mesh: &Mesh,
    size: String,
    motion: Motion,
) -> PyResult<String> {
    let l = &mesh.loaded;
    py.allow_threads(|| {
        guard(|| {
            let k = kind_arg(&kind)?;
            let (w, h) = tetcast::args::parse_size(&size)?;
            let params = GenParams::of(&motion.args(), k, [w, h]);
            Ok(generate(k, &Camera::framing(&l.mesh), &params)?.to_json())
        })
    })
}

/// The options of a replay, as the Python package passes them.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct ReplayOptions {
    /// `orbit`, `zoom`, `stop-and-go`, or a path file.
    path: String,
    /// A path's JSON text, in place of `path`.
    path_json: Option<String>,
    hz: f64,
    size: Option<String>,
    controller: String,
    tf: Option<String>,
    motion: Motion,
    lazy: bool,
    threads: usize,
    levels: bool,
    lod_file: Option<PathBuf>,
    errors: Option<PathBuf>,
    check_exact: bool,
    frames_out: Option<PathBuf>,
}

/// Replay a camera path over `mesh` under a frame controller, timed on the
/// monotonic clock: the JSON report `tetcast replay --report` writes.
#[pyfunction]
pub fn replay(py: Python<'_>, mesh: &Mesh, options: ReplayOptions) -> PyResult<String> {
    let l = &mesh.loaded;
    let o = options;
    py.allow_threads(|| {
        guard(|| {
            let controller = ControllerKind::parse(&o.controller).map_err(anyhow::Error::msg)?;
            let a = ReplayArgs {
                mesh: tetcast::cli::MeshArgs {
                    mesh: l.name.clone(),
                    field: None,
                    q: None,
                    lod: 0,
                    lod_file: o.lod_file.clone(),
                },
                path: o.path.clone(),
                hz: o.hz,
                size: o.size.clone(),
                controller,
                frames_out: o.frames_out.clone(),
                report: None,
                csv: None,
                html: None,
                check_exact: o.check_exact,
                tf: o.tf.clone(),
                motion: o.motion.args(),
                lazy: o.lazy,
                threads: o.threads,
                no_levels: !o.levels,
                errors: match &o.errors {
                    Some(f) => tetcast::cli::ErrorsArg::File(f.clone()),
                    None => tetcast::cli::ErrorsArg::Calibrated,
                },
            };
            let given = match &o.path_json {
                Some(text) => Some((
                    CameraPath::from_json(text).context("camera path")?,
                    o.path.clone(),
                )),
                None => None,
            };
            let report = tetcast::replay::report(&a, l, given, WallClock::default())?;
            serde_json::to_string(&report).context("encoding the report")
        })
    })
}
