//! Level-of-detail pyramids for the commands that take a mesh: loading a
//! level for `--lod N`, and the whole pyramid for replay and tradeoff.
//!
//! The pyramid is built by `tetcast_core::lod` and cached in a checksummed
//! file: the file the user names when given, otherwise in the cache folder
//! (`$TETCAST_CACHE`, else `$XDG_CACHE_HOME/tetcast`, else
//! `~/.cache/tetcast`) under a name that carries the content key, so a
//! changed mesh, field or option never picks up a stale file. The build
//! reports its progress to a [`Reporter`] (a bar, or plain lines).

use crate::progress::Reporter;
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tetcast_core::lod::{self, cache, LodOptions, Origin, Pyramid, Summary};
use tetcast_core::Mesh;

/// The cache folder, created if missing.
pub fn cache_dir() -> anyhow::Result<PathBuf> {
    let dir = if let Some(d) = std::env::var_os("TETCAST_CACHE") {
        if d.is_empty() {
            // Not the current folder, which an empty path would mean.
            bail!("TETCAST_CACHE is set but empty: name the cache folder, or unset it for the default");
        }
        PathBuf::from(d)
    } else if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        PathBuf::from(d).join("tetcast")
    } else if let Some(h) = std::env::var_os("HOME") {
        PathBuf::from(h).join(".cache").join("tetcast")
    } else {
        PathBuf::from(".tetcast-cache")
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    // Pyramids are written there by the core's atomic write; a killed
    // build's temporary goes on the next run.
    crate::output::sweep_stale(&dir);
    Ok(dir)
}

/// The default pyramid file of `mesh` (called `name`) under `opts`.
pub fn default_path(mesh: &Mesh, name: &str, opts: &LodOptions) -> anyhow::Result<PathBuf> {
    let stem = Path::new(name)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let key = lod::content_key(mesh, opts);
    Ok(cache_dir()?.join(format!("{stem}-{key:016x}.lod")))
}

/// The pyramid of `mesh` (called `name`) under `opts`: loaded from the
/// cache file `path`, or built and written there, with its progress shown.
pub fn build_or_load(
    mesh: &Mesh,
    name: &str,
    opts: &LodOptions,
    path: &Path,
) -> anyhow::Result<Pyramid> {
    let progress = Reporter::new(format!("lod {name}"), Duration::ZERO);
    let (p, origin) = lod::load_or_build(mesh, opts, path, &progress)
        .with_context(|| format!("building the levels of {name}"))?;
    say_origin(path, origin);
    Ok(p)
}

/// [`build_or_load`] for a caller that needs only the levels' figures
/// (`lod build`): a build goes straight into the file, each level dropped
/// once encoded, so its peak memory is bounded by the source, its index,
/// the levels in the making (one per thread) and the file's bytes.
pub fn build_or_load_summary(
    mesh: &Mesh,
    name: &str,
    opts: &LodOptions,
    path: &Path,
) -> anyhow::Result<Summary> {
    let progress = Reporter::new(format!("lod {name}"), Duration::ZERO);
    let (s, origin) = lod::load_or_build_summary(mesh, opts, path, &progress)
        .with_context(|| format!("building the levels of {name}"))?;
    say_origin(path, origin);
    Ok(s)
}

/// Say on stderr where a pyramid came from.
fn say_origin(path: &Path, origin: Origin) {
    match origin {
        Origin::Cached => eprintln!("tetcast: levels loaded from {}", path.display()),
        Origin::BuiltMissing => eprintln!("tetcast: levels built, written to {}", path.display()),
        Origin::BuiltStale => eprintln!(
            "tetcast: {} was for another mesh or options; rebuilt",
            path.display()
        ),
        Origin::BuiltRejected(why) => eprintln!(
            "tetcast: warning: {} was rejected ({why}); rebuilt",
            path.display()
        ),
    }
}

/// The pyramid of `mesh` (already loaded as `name`, its field selected).
/// With `file`, it is read from that file (which must have been built from
/// this mesh and field); otherwise the default options are used and the
/// pyramid is loaded from, or built into, the cache folder.
pub fn load_pyramid(mesh: &Mesh, name: &str, file: Option<&Path>) -> anyhow::Result<Pyramid> {
    match file {
        Some(f) => {
            let bytes = std::fs::read(f).with_context(|| format!("reading {}", f.display()))?;
            let p = cache::decode(&bytes).with_context(|| format!("{}", f.display()))?;
            if lod::content_key(mesh, p.options()) != p.key() {
                bail!(
                    "{} was built from another mesh or field than {name}",
                    f.display()
                );
            }
            Ok(p)
        }
        None => {
            let opts = LodOptions::default();
            let path = default_path(mesh, name, &opts)?;
            build_or_load(mesh, name, &opts, &path)
        }
    }
}

/// Level `level` of `mesh` (already loaded as `name`, its field selected):
/// level 0 is `mesh` itself; other levels come from `file`, or from the
/// cached default pyramid, or else are built on demand, that level alone.
pub fn load_level(
    mesh: &Mesh,
    name: &str,
    level: usize,
    file: Option<&Path>,
) -> anyhow::Result<Mesh> {
    if level == 0 {
        return Ok(mesh.clone());
    }
    // Check the level against the default pyramid before building anything.
    let defaults = LodOptions::default().levels.len();
    if file.is_none() && level > defaults {
        bail!("--lod {level}: the default pyramid has levels 0..={defaults}");
    }
    if file.is_none() {
        // On demand: the default pyramid when it is cached, otherwise only
        // this level, built alone (the same level, bit for bit) into a file
        // of its own, so the cache holds what was built.
        let opts = LodOptions::default();
        if !default_path(mesh, name, &opts)?.is_file() {
            let one = LodOptions {
                levels: vec![opts.levels[level - 1]],
                ..opts
            };
            let path = default_path(mesh, name, &one)?;
            let p = build_or_load(mesh, name, &one, &path)?;
            return p
                .into_meshes()
                .pop()
                .with_context(|| format!("{}: no level in the file", path.display()));
        }
    }
    let p = load_pyramid(mesh, name, file)?;
    if level >= p.len() {
        bail!(
            "--lod {level}: the pyramid has levels 0..={} ({}% ...)",
            p.len() - 1,
            p.options()
                .levels
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join("%, ")
        );
    }
    Ok(p.levels()[level - 1].mesh.clone())
}
