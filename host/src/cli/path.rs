//! `tetcast path`: arguments.

use super::MeshArgs;
use std::path::PathBuf;

/// `tetcast path`: write a generated camera path.
#[derive(clap::Args, Debug, Clone)]
pub struct PathArgs {
    /// orbit, zoom or stop-and-go.
    pub kind: String,
    #[command(flatten)]
    pub mesh: MeshArgs,
    #[command(flatten)]
    pub motion: MotionArgs,
    /// Image size WxH stored in the path.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Output path file (JSON).
    #[arg(long)]
    pub out: PathBuf,
}

/// How a generated camera path moves (`tetcast path`, and `tetcast replay`
/// with a generated path).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct MotionArgs {
    /// Generated paths: rotation speed in degrees per second (orbit,
    /// stop-and-go).
    #[arg(long, default_value_t = 45.0)]
    pub deg_per_s: f64,
    /// Generated paths: eye elevation in degrees.
    #[arg(long, default_value_t = 25.0)]
    pub elevation: f64,
    /// Generated paths: length in seconds (default 4; stop-and-go 3:
    /// rotate, hold, rotate).
    #[arg(long)]
    pub seconds: Option<f64>,
}
