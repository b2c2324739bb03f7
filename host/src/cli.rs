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
}

#[derive(Args, Debug)]
pub struct InfoArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    #[command(flatten)]
    pub mesh: MeshArgs,
    /// Output file: .vtu or .off.
    #[arg(long)]
    pub out: PathBuf,
}
