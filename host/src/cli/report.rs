//! `tetcast report`: arguments.

use std::path::PathBuf;

/// `tetcast report`: arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    /// The JSON report of `tetcast replay --report`.
    pub report: PathBuf,
    /// The folder of `tetcast replay --frames-out`, for thumbnails.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// The HTML page to write; the charts also go to the same name with
    /// `.svg`.
    #[arg(long)]
    pub out: PathBuf,
}
