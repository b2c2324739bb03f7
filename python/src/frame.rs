//! One frame, as `tetcast render` makes it: the same argument struct
//! (`RenderArgs`), the same checks and setup (`tetcast::render::setup`),
//! the same frame (`tetcast::render::frame`), so the float image is the
//! CLI's EXR and the 8-bit one its PNG, bit for bit.
//!
//! [`render`] builds a renderer per call; [`Renderer`]
//! keeps one (and with it every buffer a frame needs) across calls, behind
//! a mutex taken with the GIL released, so two Python threads may share it
//! safely (one waits) and renderers of their own run at once.

use crate::errors::guard;
use crate::mesh::Mesh;
use anyhow::Context;
use clap::ValueEnum;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};
use tetcast::args::{camera_arg, parse_size, tf_arg};
use tetcast::cli::{MeshArgs, OpticsArg, QuantityArg, ReconstructArg, RenderArgs};
use tetcast::load::Loaded;
use tetcast::render::{display_rgb, frame, setup, FrameSetup};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::Renderer as CoreRenderer;

/// A camera or transfer function: `("json", text)`, `("file", path)`, or
/// `None` for `auto`.
type Source = Option<(String, String)>;

/// The options of a frame beyond the camera, transfer function and size,
/// as the Python package passes them (a dict with every key).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct Knobs {
    quantity: String,
    optics: String,
    /// `r,g,b`, as `--background` takes it.
    background: Option<String>,
    eps: Option<f64>,
    block: Option<u32>,
    reconstruct: String,
    deadline_ms: Option<f64>,
}

/// The value of option `flag` spelt `s`, or which spellings there are.
fn value<T: ValueEnum>(flag: &str, s: &str) -> anyhow::Result<T> {
    T::from_str(s, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value())
            .map(|p| p.get_name().to_string())
            .collect();
        anyhow::anyhow!("{flag} {s:?}: use one of {}", names.join(", "))
    })
}

/// The `tetcast render` arguments of a frame of `size` (`WxH`).
fn render_args(size: String, k: &Knobs, threads: usize, lazy: bool) -> anyhow::Result<RenderArgs> {
    Ok(RenderArgs {
        // The mesh is given loaded; the name is only for messages.
        mesh: MeshArgs {
            mesh: String::new(),
            field: None,
            q: None,
            lod: 0,
            lod_file: None,
        },
        tf: None,
        camera: None,
        size,
        png: None,
        exr: None,
        quantity: value::<QuantityArg>("--quantity", &k.quantity)?,
        optics: value::<OpticsArg>("--optics", &k.optics)?,
        background: k.background.clone(),
        eps: k.eps,
        lazy,
        threads,
        block: k.block,
        reconstruct: value::<ReconstructArg>("--reconstruct", &k.reconstruct)?,
        deadline_ms: k.deadline_ms,
        compare_exact: false,
    })
}

fn camera_of(src: &Source, loaded: &Loaded) -> anyhow::Result<Camera> {
    match src {
        Some((kind, text)) if kind == "json" => Camera::from_json(text).context("camera"),
        Some((_, path)) => camera_arg(Some(path), loaded),
        None => camera_arg(None, loaded),
    }
}

fn tf_of(src: &Source, loaded: &Loaded) -> anyhow::Result<TransferFunction> {
    match src {
        Some((kind, text)) if kind == "json" => {
            TransferFunction::from_json(text).context("transfer function")
        }
        Some((_, path)) => tf_arg(Some(path), loaded),
        None => tf_arg(None, loaded),
    }
}

/// The arguments and setup of one frame, in the order `tetcast render`
/// checks them.
fn prepare(
    loaded: &Loaded,
    camera: &Source,
    tf: &Source,
    size: String,
    k: &Knobs,
    (threads, lazy): (usize, bool),
) -> anyhow::Result<(RenderArgs, FrameSetup)> {
    let args = render_args(size, k, threads, lazy)?;
    let size = parse_size(&args.size)?;
    let camera = camera_of(camera, loaded)?;
    let tf = tf_of(tf, loaded)?;
    let s = setup(&args, size, camera, tf)?;
    Ok((args, s))
}

/// Render with `r` and return the raw rows, (C, A) or the quantity in R.
fn raw(r: &mut CoreRenderer, args: &RenderArgs, s: &FrameSetup) -> anyhow::Result<Vec<[f32; 4]>> {
    frame(r, args, s)?;
    let (w, h) = s.size;
    let mut raw = vec![[0f32; 4]; (w as usize) * (h as usize)];
    r.copy_rows(&mut raw);
    Ok(raw)
}

/// A frame of a fresh renderer: its setup and raw rows.
fn one_frame(
    py: Python<'_>,
    mesh: &Mesh,
    camera: Source,
    tf: Source,
    size: String,
    k: &Knobs,
    run: (usize, bool),
) -> PyResult<(FrameSetup, Vec<[f32; 4]>)> {
    let l = &mesh.loaded;
    py.allow_threads(|| {
        guard(|| {
            let (args, s) = prepare(l, &camera, &tf, size, k, run)?;
            let mut r = CoreRenderer::new(&l.mesh, s.opts)
                .with_context(|| format!("preparing {}", l.name))?;
            let rows = raw(&mut r, &args, &s)?;
            Ok((s, rows))
        })
    })
}

/// The frame as Python gets it: the raw rows as float32 (height, width,
/// 4), as the CLI's EXR holds them, or with `rgb8` the PNG's pixels as
/// uint8 (height, width, 3).
fn image(py: Python<'_>, s: &FrameSetup, raw: Vec<[f32; 4]>, rgb8: bool) -> PyResult<PyObject> {
    let (w, h) = (s.size.0 as usize, s.size.1 as usize);
    Ok(if rgb8 {
        let rgb = display_rgb(&raw, s.scene.quantity, s.background);
        PyArray1::from_vec(py, rgb)
            .reshape([h, w, 3])?
            .into_any()
            .unbind()
    } else {
        let flat = raw.into_flattened();
        PyArray1::from_vec(py, flat)
            .reshape([h, w, 4])?
            .into_any()
            .unbind()
    })
}

/// One frame of `mesh` (see [`image`]).
#[pyfunction]
#[pyo3(signature = (mesh, camera, tf, size, knobs, threads=0, lazy=false, rgb8=false))]
#[allow(clippy::too_many_arguments)]
pub fn render(
    py: Python<'_>,
    mesh: &Mesh,
    camera: Source,
    tf: Source,
    size: String,
    knobs: Knobs,
    threads: usize,
    lazy: bool,
    rgb8: bool,
) -> PyResult<PyObject> {
    let (s, rows) = one_frame(py, mesh, camera, tf, size, &knobs, (threads, lazy))?;
    image(py, &s, rows, rgb8)
}

/// A renderer of one mesh with a fixed capacity, kept across frames.
#[pyclass(module = "tetcast._tetcast", frozen)]
pub struct Renderer {
    mesh: Arc<Loaded>,
    /// `WxH`: the capacity, and the default size of a frame.
    size: String,
    threads: usize,
    lazy: bool,
    inner: Mutex<CoreRenderer>,
}

impl Renderer {
    /// A frame of the kept renderer: its setup and raw rows.
    fn frame(
        &self,
        py: Python<'_>,
        camera: Source,
        tf: Source,
        size: Option<String>,
        k: &Knobs,
    ) -> PyResult<(FrameSetup, Vec<[f32; 4]>)> {
        let size = size.unwrap_or_else(|| self.size.clone());
        py.allow_threads(|| {
            guard(|| {
                let run = (self.threads, self.lazy);
                let (args, s) = prepare(&self.mesh, &camera, &tf, size, k, run)?;
                // A poisoned lock only means a caught panic of another
                // frame; every frame sets the renderer up afresh.
                let mut r = self.inner.lock().unwrap_or_else(|p| p.into_inner());
                let rows = raw(&mut r, &args, &s)?;
                Ok((s, rows))
            })
        })
    }
}

#[pymethods]
impl Renderer {
    /// A renderer of `mesh` for frames of up to `size` (`WxH`).
    #[new]
    #[pyo3(signature = (mesh, size, threads=0, lazy=false))]
    fn new(
        py: Python<'_>,
        mesh: &Mesh,
        size: String,
        threads: usize,
        lazy: bool,
    ) -> PyResult<Self> {
        let l = mesh.loaded.clone();
        py.allow_threads(|| {
            guard(|| {
                let (w, h) = parse_size(&size)?;
                tetcast::args::check_threads(threads)?;
                let opts = tetcast_core::render::RenderOptions {
                    lazy,
                    threads,
                    max_width: w,
                    max_height: h,
                    ..Default::default()
                };
                let r = CoreRenderer::new(&l.mesh, opts)
                    .with_context(|| format!("preparing {}", l.name))?;
                Ok(Renderer {
                    mesh: l.clone(),
                    size,
                    threads,
                    lazy,
                    inner: Mutex::new(r),
                })
            })
        })
    }

    /// The capacity and default frame size, `WxH`.
    #[getter]
    fn size(&self) -> &str {
        &self.size
    }

    /// One frame (see [`image`]); `size` defaults to the capacity.
    #[pyo3(signature = (camera, tf, knobs, size=None, rgb8=false))]
    fn render(
        &self,
        py: Python<'_>,
        camera: Source,
        tf: Source,
        knobs: Knobs,
        size: Option<String>,
        rgb8: bool,
    ) -> PyResult<PyObject> {
        let (s, rows) = self.frame(py, camera, tf, size, &knobs)?;
        image(py, &s, rows, rgb8)
    }
}
