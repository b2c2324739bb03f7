//! Command-line definitions: every subcommand's arguments and the value
//! types they parse into.
//!
//! This module imports nothing else of the host, so every other module may
//! use it: the subcommands take their `*Args` from here, and the value
//! enums (`--optics`, `--quantity`, `--reconstruct`, `--controller`) are
//! clap value types, so `--help` lists their values.

mod controller;
mod gen;
mod lod;
mod path;
mod render;
mod replay;
mod report;
mod tradeoff;
mod values;
mod view;

pub use controller::ControllerKind;
pub use gen::{GenArgs, GenFormat};
pub use lod::{LodArgs, LodBuildArgs, LodCommand, LodInfoArgs};
pub use path::{MotionArgs, PathArgs};
pub use render::RenderArgs;
pub use replay::{ErrorsArg, ReplayArgs};
pub use report::ReportArgs;
pub use tradeoff::TradeoffArgs;
pub use values::{OpticsArg, QuantityArg, ReconstructArg};
pub use view::ViewArgs;

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// tetcast: time-critical volume rendering of unstructured tetrahedral meshes.
#[derive(Parser, Debug)]
#[command(name = "tetcast", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print a mesh's counts, fields and load time.
    Info(InfoArgs),
    /// Convert a mesh to .vtu (with all fields) or .off (active field).
    Convert(ConvertArgs),
    /// Render one exact frame.
    Render(Box<RenderArgs>),
    /// The whole system on the embedded demo scene, writing into a folder.
    Demo(DemoArgs),
    /// Build or inspect level-of-detail pyramids.
    Lod(LodArgs),
    /// Write a deterministic synthetic mesh (a warped structured grid) of
    /// a given size, for scale benchmarks.
    Gen(GenArgs),
    /// Write a camera path (orbit, zoom or stop-and-go) as JSON.
    Path(PathArgs),
    /// Replay a camera path at a target frame rate under a frame controller.
    Replay(Box<ReplayArgs>),
    /// Render a replay's JSON report as one self-contained HTML page (and
    /// its charts as SVG).
    Report(ReportArgs),
    /// Measure every configuration's time and error: table, Pareto chart,
    /// montage and the scheduler's error table.
    Tradeoff(Box<TradeoffArgs>),
    /// An interactive window: orbit, zoom, fields and transfer functions,
    /// under the frame scheduler.
    View(Box<ViewArgs>),
}

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Image size WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
}

/// Which mesh to load: a file, or `demo` for the embedded default scene.
#[derive(Args, Debug, Clone)]
pub struct MeshArgs {
    /// A mesh file (.vtk, .vtu, .off, PLOT3D XYZ) or `demo`.
    pub mesh: String,
    /// The field to make active.
    #[arg(long)]
    pub field: Option<String>,
    /// PLOT3D: the Q file (default: found beside the XYZ file).
    #[arg(long)]
    pub q: Option<PathBuf>,
    /// Use level N of the mesh's level-of-detail pyramid (0: the mesh
    /// itself). The pyramid is loaded from --lod-file, or from the cache
    /// folder, and built there when missing or stale.
    #[arg(long, default_value_t = 0)]
    pub lod: usize,
    /// The pyramid file for --lod (from `tetcast lod build --out`).
    #[arg(long)]
    pub lod_file: Option<PathBuf>,
}

#[derive(Args, Debug, Clone)]
pub struct InfoArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
}

#[derive(Args, Debug, Clone)]
pub struct ConvertArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Output file: .vtu or .off.
    #[arg(long)]
    pub out: PathBuf,
}
