//! `tetcast render`: arguments.

use super::{MeshArgs, OpticsArg, QuantityArg, ReconstructArg};
use clap::Args;
use std::path::PathBuf;

/// `tetcast render`: arguments.
#[derive(Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("sampling").args(["block", "deadline_ms"])))]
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
    #[arg(long, value_enum, default_value_t = QuantityArg::Color)]
    pub quantity: QuantityArg,
    /// emission-absorption, absorption, emission or mip.
    #[arg(long, value_enum, default_value_t = OpticsArg::EmissionAbsorption)]
    pub optics: OpticsArg,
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
    /// Reconstruction of block and anytime frames: nearest or bilinear
    /// (so it needs --block or --deadline-ms).
    #[arg(long, value_enum, default_value_t = ReconstructArg::Nearest, requires = "sampling")]
    pub reconstruct: ReconstructArg,
    /// Anytime frame: trace the progressive hierarchy until T milliseconds
    /// after the frame starts, then reconstruct.
    #[arg(long)]
    pub deadline_ms: Option<f64>,
    /// Also render the exact image and report the error against it.
    #[arg(long)]
    pub compare_exact: bool,
}
