//! Shared helpers for tetcast's benches: where the real data is, and how to
//! load it. Benches measure speed and memory; tests never do.

use std::path::PathBuf;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, Scene};
use tetcast_core::{io, Mesh};

/// The real-data folder from `TETCAST_DATA`, if set.
pub fn data_dir() -> Option<PathBuf> {
    std::env::var_os("TETCAST_DATA").map(PathBuf::from)
}

/// A real data set: display name, file, and the field to render.
pub const DATASETS: [(&str, &str, &str); 4] = [
    ("spx", "spx.vtk", "scalars"),
    ("bluntfin", "bluntfinxyz.bin", "density"),
    ("combustion", "combxyz.bin", "density"),
    ("post", "postxyz.bin", "velocity_magnitude"),
];

/// Load data set `name` from `TETCAST_DATA` with its field selected, or
/// `None` (with a line on stderr) when the variable is unset. A set variable
/// with a missing or bad file panics: a bench cannot report a figure for it.
pub fn load_dataset(name: &str) -> Option<Mesh> {
    let dir = match data_dir() {
        Some(d) => d,
        None => {
            eprintln!("skipped {name}: TETCAST_DATA not set");
            return None;
        }
    };
    let (_, file, field) = DATASETS.iter().find(|d| d.0 == name)?;
    let mut m = match io::load(&dir.join(file), &io::LoadOptions::default()) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    if !m.select_field(field) {
        panic!("{name}: no field {field}");
    }
    Some(m)
}

/// The scene every bench renders: `--camera auto` and `--tf auto` for the
/// mesh's active field, emission-absorption, no early termination.
pub fn scene_for(m: &Mesh) -> Scene {
    Scene {
        camera: Camera::framing(m),
        tf: TransferFunction::auto_from_values(m.scalars().unwrap_or(&[]), m.diagonal() as f64),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    }
}
