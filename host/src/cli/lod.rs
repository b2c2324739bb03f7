//! `tetcast lod build|info`: arguments.

use super::MeshArgs;
use std::path::PathBuf;

/// `tetcast lod`: build or inspect a level-of-detail pyramid.
#[derive(clap::Args, Debug)]
pub struct LodArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: LodCommand,
}

/// The `lod` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum LodCommand {
    /// Build (or load from the cache) the pyramid of a mesh.
    Build(LodBuildArgs),
    /// Print a pyramid file's levels.
    Info(LodInfoArgs),
}

/// `tetcast lod build`.
#[derive(clap::Args, Debug)]
pub struct LodBuildArgs {
    /// The mesh.
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Simplification percentages of the levels after level 0.
    #[arg(long, default_value = "25,50,75,90")]
    pub levels: String,
    /// Also simplify the boundary surface (default: interior only).
    #[arg(long)]
    pub simplify_boundary: bool,
    /// Ghost-vertex offset as a fraction of the bounding-box diagonal.
    #[arg(long, default_value_t = 0.03)]
    pub ghost_offset: f64,
    /// The pyramid file (default: in the cache folder, named by content key).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `tetcast lod info`.
#[derive(clap::Args, Debug)]
pub struct LodInfoArgs {
    /// A pyramid file written by `tetcast lod build`.
    pub file: PathBuf,
}
