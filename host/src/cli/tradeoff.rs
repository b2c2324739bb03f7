//! `tetcast tradeoff`: arguments.

use std::path::PathBuf;

/// `tetcast tradeoff`: arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct TradeoffArgs {
    /// A mesh file (.vtk, .vtu, .off, PLOT3D XYZ) or `demo`.
    pub mesh: String,
    /// The field to make active.
    #[arg(long)]
    pub field: Option<String>,
    /// PLOT3D: the Q file (default: found beside the XYZ file).
    #[arg(long)]
    pub q: Option<PathBuf>,
    /// The level-of-detail pyramid file (default: the cache, built there
    /// when missing or stale).
    #[arg(long)]
    pub lod_file: Option<PathBuf>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Number of views (cameras around the mesh).
    #[arg(long, default_value_t = 3)]
    pub views: u32,
    /// Levels of detail: all, or a list like 0,1,2 or 0..2 (level 0 is
    /// always measured: it is the reference).
    #[arg(long, default_value = "all")]
    pub levels: String,
    /// Block sizes in 1..=9: a list like 1,3,9 or a range like 1..9
    /// (block 1 is always measured: it is the exact image).
    #[arg(long, default_value = "1..9")]
    pub blocks: String,
    /// Timed frames per configuration and view (after one warm-up).
    #[arg(long, default_value_t = 5)]
    pub repeats: u32,
    /// Transfer function JSON, or `auto`.
    #[arg(long)]
    pub tf: Option<String>,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}
