//! Command-line definitions.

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
    Lod(crate::lod::LodArgs),
    /// Write a camera path (orbit, zoom or stop-and-go) as JSON.
    Path(crate::path::PathArgs),
    /// Replay a camera path at a target frame rate under a frame controller.
    Replay(Box<crate::replay::ReplayArgs>),
    /// Render a replay's JSON report as one self-contained HTML page (and
    /// its charts as SVG).
    Report(crate::report::ReportArgs),
    /// Measure every configuration's time and error: table, Pareto chart,
    /// montage and the scheduler's error table.
    Tradeoff(Box<crate::tradeoff::TradeoffArgs>),
    /// An interactive window: orbit, zoom, fields and transfer functions,
    /// under the frame scheduler.
    View(Box<crate::view::ViewArgs>),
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

#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Transfer function JSON, or `auto` (from the field's range).
    #[arg(long)]
    pub tf: Option<String>,
    /// Camera JSON, or `auto` (a three-quarter view).
    #[arg(long)]
    pub camera: Option<String>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// PNG output (8-bit, over the background).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// OpenEXR output (raw float C and A, or the quantity in R).
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// color, thickness or crossings.
    #[arg(long, default_value = "color")]
    pub quantity: String,
    /// emission-absorption, absorption, emission or mip.
    #[arg(long, default_value = "emission-absorption")]
    pub optics: String,
    /// Background r,g,b in [0, 1] (default black; white for absorption).
    #[arg(long)]
    pub background: Option<String>,
    /// Early ray termination at opacity 1 - eps (default: none).
    #[arg(long)]
    pub eps: Option<f64>,
    /// Transform vertices lazily, only when a ray reaches them, and count
    /// the vertices and cells reached (the paper's Table 3). The default,
    /// transforming every vertex up front, is faster here.
    #[arg(long)]
    pub lazy: bool,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Trace one ray per PxP block (1..=9) and reconstruct the full image.
    #[arg(long)]
    pub block: Option<u32>,
    /// Reconstruction of block and anytime frames: nearest or bilinear.
    #[arg(long, default_value = "nearest")]
    pub reconstruct: String,
    /// Anytime frame: trace the progressive hierarchy until T milliseconds
    /// after the frame starts, then reconstruct.
    #[arg(long)]
    pub deadline_ms: Option<f64>,
    /// Also render the exact image and report the error against it.
    #[arg(long)]
    pub compare_exact: bool,
}
