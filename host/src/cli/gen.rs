//! `tetcast gen`: arguments.

use clap::ValueEnum;
use std::path::PathBuf;

/// `--format`: what `tetcast gen` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GenFormat {
    // PLOT3D: the XYZ file at --out and its Q file beside it
    // (`gridxyz.bin` -> `gridq.bin`, `grid.xyz` -> `grid.q`).
    Plot3d,
    // One VTK XML .vtu file with every field (built in memory: at most
    // 20 M tetrahedra).
    Vtu,
}

/// `tetcast gen`: write a deterministic warped structured grid.
#[derive(clap::Args, Debug, Clone)]
pub struct GenArgs {
    /// At least this many tetrahedra: the smallest cube of points that has
    /// them (8640000 gives 121^3 points). Accepts suffixes k and M.
    #[arg(long, conflicts_with = "dims", required_unless_present = "dims")]
    pub cells: Option<String>,
    /// Grid points NIxNJxNK instead of --cells.
    #[arg(long)]
    pub dims: Option<String>,
    /// The file to write (the XYZ file for PLOT3D).
    #[arg(long)]
    pub out: PathBuf,
    /// The file format.
    #[arg(long, value_enum, default_value_t = GenFormat::Plot3d)]
    pub format: GenFormat,
}
