//! `tetcast replay`: arguments.

use super::controller::{ControllerKind, ControllerParser};
use super::{MeshArgs, MotionArgs};
use std::path::PathBuf;

/// `tetcast replay`: arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// A camera path file (from `tetcast path`), or orbit, zoom or
    /// stop-and-go to generate one (a file with one of those names: give
    /// it as ./orbit).
    #[arg(long, default_value = "orbit")]
    pub path: String,
    /// Target frame rate; the budget per frame is 1 / hz.
    #[arg(long, default_value_t = 30.0)]
    pub hz: f64,
    /// Image size WxH (default: the path file's size, or 512x512).
    #[arg(long)]
    pub size: Option<String>,
    /// tetcast (the scheduler), vtk-rule (VTK's image sample distance rule)
    /// or fixed:P (always block P in 1..=9).
    #[arg(long, default_value = "tetcast", value_parser = ControllerParser)]
    pub controller: ControllerKind,
    /// Write each frame shown as DIR/frame_NNNNN.png.
    #[arg(long)]
    pub frames_out: Option<PathBuf>,
    /// Write the summary and per-frame records as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the per-frame records as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the report as one HTML page (frame-time chart, configuration
    /// timeline, thumbnails from --frames-out), and its charts as an SVG
    /// beside it.
    #[arg(long)]
    pub html: Option<PathBuf>,
    /// Also render each frame exactly (outside the timed loop) and report
    /// the real error of the frame shown.
    #[arg(long)]
    pub check_exact: bool,
    /// Transfer function JSON, or `auto`.
    #[arg(long)]
    pub tf: Option<String>,
    #[command(flatten)]
    pub motion: MotionArgs,
    /// Transform vertices lazily, only when a ray reaches them (the
    /// default, every vertex up front, is faster here).
    #[arg(long)]
    pub lazy: bool,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Leave the levels of detail out of the loop: replay the mesh as
    /// loaded (or its --lod N level) only. By default every level of the
    /// mesh's pyramid (from --lod-file, else the cache folder, built there
    /// when missing) is in the loop, with block sizes 1..=9 on each.
    #[arg(long)]
    pub no_levels: bool,
    /// The error model: `calibrated` (measured on first use of the mesh
    /// and transfer function at a reduced size, cached beside the levels of
    /// detail), a `level block error` table file (from `tetcast tradeoff`;
    /// entries for levels or blocks not replayed are ignored), or `default`
    /// (the monotone default ordering, a ranking without unit). A file
    /// named `calibrated` or `default`: give it as ./calibrated.
    #[arg(long, default_value = "calibrated", value_parser = ErrorsArg::parse)]
    pub errors: ErrorsArg,
}

/// Where the error model the controller chooses by comes from
/// (`--errors`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ErrorsArg {
    /// Measured on first use and cached.
    Calibrated,
    /// The monotone default ordering.
    Default,
    /// A table file.
    File(PathBuf),
}

impl ErrorsArg {
    /// Parse `calibrated`, `default` or a file name.
    pub fn parse(s: &str) -> Result<ErrorsArg, String> {
        Ok(match s {
            "" => return Err("give calibrated, default or a table file".into()),
            "calibrated" => ErrorsArg::Calibrated,
            "default" => ErrorsArg::Default,
            f => ErrorsArg::File(PathBuf::from(f)),
        })
    }
}
