//! `tetcast view`: arguments.

use super::{ErrorsArg, MeshArgs};
use std::path::PathBuf;

/// `tetcast view`: arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Transfer function JSON, or `auto`: the first preset; `t` cycles it
    /// with the built-in ones.
    #[arg(long)]
    pub tf: Option<String>,
    /// Initial camera JSON, or `auto`; the view orbits about its target.
    #[arg(long)]
    pub camera: Option<String>,
    /// Window (and image) size WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Target frame rate; the scheduler's budget per frame is 1 / hz.
    #[arg(long, default_value_t = 30.0)]
    pub hz: f64,
    /// Save the session as a camera path for `tetcast replay --path`.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Drive the view from a script file (or `builtin`) instead of the
    /// mouse and keyboard.
    #[arg(long)]
    pub script: Option<String>,
    /// Stop after N frames.
    #[arg(long)]
    pub frames: Option<u64>,
    /// At the end, save the window's contents as PNG (or binary PPM, for a
    /// name ending in .ppm), read back from the X server.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// At the end, save the camera as JSON (for `tetcast render --camera`).
    #[arg(long)]
    pub camera_out: Option<PathBuf>,
    /// At the end, save the transfer function as JSON (for `--tf`).
    #[arg(long)]
    pub tf_out: Option<PathBuf>,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Leave the levels of detail out of the loop: view the mesh as loaded
    /// (or its --lod N level) only. By default every level of the mesh's
    /// pyramid (from --lod-file, else the cache folder, built there when
    /// missing) is in the loop, as under `tetcast replay`.
    #[arg(long)]
    pub no_levels: bool,
    /// The error model the scheduler chooses by, as for `tetcast replay`:
    /// calibrated, default or a table file.
    #[arg(long, default_value = "calibrated", value_parser = ErrorsArg::parse)]
    pub errors: ErrorsArg,
    /// Start without the overlay (frame rate, target, p, level, misses);
    /// `o` toggles it.
    #[arg(long)]
    pub no_overlay: bool,
}
