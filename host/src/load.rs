//! Loading the mesh a command names, with the user's context on errors.
//!
//! A load reports its progress (bytes read, then the mesh's construction)
//! through a [`Reporter`] that shows nothing for the first second, so
//! small meshes load as quietly as before and a big one shows a bar (or
//! plain lines when stderr is not a terminal).

use crate::cli::MeshArgs;
use crate::progress::Reporter;
use anyhow::{bail, Context};
use std::path::Path;
use std::time::{Duration, Instant};
use tetcast_core::{io, Mesh};

/// A load shows its progress once it has taken this long.
pub const SHOW_AFTER: Duration = Duration::from_secs(1);

/// A loaded mesh with what the user called it and how long it took.
pub struct Loaded {
    pub mesh: Mesh,
    pub name: String,
    pub load_time: Duration,
}

/// Load `args.mesh` (a file or `demo`) to render: [`load_any`], and the
/// active field (the one rendered) must be finite everywhere.
pub fn load(args: &MeshArgs) -> anyhow::Result<Loaded> {
    let loaded = load_any(args)?;
    if let Some(f) = loaded.mesh.active_field() {
        f.check_finite()
            .with_context(|| format!("{}: cannot render", loaded.name))?;
    }
    Ok(loaded)
}

/// Load `args.mesh` (a file or `demo`) and select `args.field`, whatever
/// its values (for `info` and `convert`, which render nothing).
pub fn load_any(args: &MeshArgs) -> anyhow::Result<Loaded> {
    let start = Instant::now();
    let mut mesh = if args.mesh == "demo" {
        tetcast_core::demo::demo_mesh().context("building the embedded demo mesh")?
    } else {
        let path = Path::new(&args.mesh);
        let opts = io::LoadOptions { q: args.q.clone() };
        let progress = Reporter::new("load", SHOW_AFTER);
        io::load_with(path, &opts, &progress)?
    };
    if let Some(name) = &args.field {
        select_field(&mut mesh, &args.mesh, name)?;
    }
    if args.lod_file.is_some() && args.lod == 0 {
        bail!("--lod-file names a pyramid: give the level too, --lod N with N >= 1");
    }
    if args.lod > 0 {
        // Levels keep the active field of the mesh they were built from.
        mesh = crate::pyramid::load_level(&mesh, &args.mesh, args.lod, args.lod_file.as_deref())?;
    }
    // With --lod this includes building or loading the pyramid.
    let load_time = start.elapsed();
    for w in &mesh.report().warnings {
        eprintln!("tetcast: warning: {}: {w}", args.mesh);
    }
    Ok(Loaded {
        mesh,
        name: args.mesh.clone(),
        load_time,
    })
}

/// Make `field` the active field of `mesh` (called `name`), or say which
/// fields it has.
pub fn select_field(mesh: &mut Mesh, name: &str, field: &str) -> anyhow::Result<()> {
    if !mesh.select_field(field) {
        let have = mesh.field_names().join(", ");
        bail!(
            "{name}: no field named {field:?} (it has: {})",
            if have.is_empty() { "none" } else { &have }
        );
    }
    Ok(())
}
