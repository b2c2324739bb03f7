//! `tetcast lod build|info`, and loading a level for `render --lod N` and
//! `convert --lod N`.
//!
//! The pyramid is built by `tetcast_core::lod` and cached in a checksummed
//! file: `--out FILE` when given, otherwise in the cache folder
//! (`$TETCAST_CACHE`, else `$XDG_CACHE_HOME/tetcast`, else
//! `~/.cache/tetcast`) under a name that carries the content key, so a
//! changed mesh, field or option never picks up a stale file. The progress
//! bar lives here so that the core stays free of terminal code.

use crate::cli::MeshArgs;
use crate::load::load;
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use tetcast_core::lod::{self, cache, LodOptions, Origin, Progress, Pyramid, Stage};
use tetcast_core::Mesh;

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

/// Run a `lod` subcommand.
pub fn run(args: &LodArgs) -> anyhow::Result<()> {
    match &args.command {
        LodCommand::Build(a) => build(a),
        LodCommand::Info(a) => info(a),
    }
}

fn parse_levels(s: &str) -> anyhow::Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--levels {s:?}: expected percentages like 25,50,75,90"))?;
    if v.is_empty() || v.iter().any(|&x| !(x > 0.0 && x < 100.0)) {
        bail!("--levels {s:?}: each level must be in (0, 100)");
    }
    Ok(v)
}

/// The cache folder, created if missing.
pub fn cache_dir() -> anyhow::Result<PathBuf> {
    let dir = if let Some(d) = std::env::var_os("TETCAST_CACHE") {
        PathBuf::from(d)
    } else if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        PathBuf::from(d).join("tetcast")
    } else if let Some(h) = std::env::var_os("HOME") {
        PathBuf::from(h).join(".cache").join("tetcast")
    } else {
        PathBuf::from(".tetcast-cache")
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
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

fn build_or_load(
    mesh: &Mesh,
    name: &str,
    opts: &LodOptions,
    path: &Path,
) -> anyhow::Result<Pyramid> {
    let stages = 6u64;
    let bar = ProgressBar::new(opts.levels.len() as u64 * stages);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("lod {name}"));
    let mut on = |p: Progress| {
        let step = match p.stage {
            Stage::Prepare => 0,
            Stage::Cluster => 0,
            Stage::Boundary => 1,
            Stage::Ghosts => 2,
            Stage::Delaunay => 3,
            Stage::Cleanup => 4,
            Stage::Done => 6,
        };
        if p.level > 0 {
            bar.set_position((p.level as u64 - 1) * stages + step);
            bar.set_message(format!("level {}/{}: {}", p.level, p.levels, p.stage));
        } else {
            bar.set_message(p.stage.to_string());
        }
    };
    let (p, origin) = lod::load_or_build(mesh, opts, path, &mut on)
        .with_context(|| format!("building the levels of {name}"))?;
    bar.finish_and_clear();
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
    Ok(p)
}

fn build(a: &LodBuildArgs) -> anyhow::Result<()> {
    let loaded = load(&a.mesh)?;
    let opts = LodOptions {
        levels: parse_levels(&a.levels)?,
        simplify_boundary: a.simplify_boundary,
        ghost_offset: a.ghost_offset,
    };
    lod::check_options(&opts)?;
    let path = match &a.out {
        Some(p) => p.clone(),
        None => default_path(&loaded.mesh, &loaded.name, &opts)?,
    };
    let p = build_or_load(&loaded.mesh, &loaded.name, &opts, &path)?;
    print_table(&p);
    println!("file: {}", path.display());
    Ok(())
}

fn info(a: &LodInfoArgs) -> anyhow::Result<()> {
    let bytes = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let p = cache::decode(&bytes).with_context(|| format!("{}", a.file.display()))?;
    println!(
        "{}: key {:016x}, field {:?}, {} boundary",
        a.file.display(),
        p.key,
        p.field,
        if p.options.simplify_boundary {
            "simplified"
        } else {
            "kept"
        }
    );
    print_table(&p);
    Ok(())
}

fn print_table(p: &Pyramid) {
    println!(
        "{:>5} {:>6} {:>10} {:>11} {:>11} {:>10} {:>9} {:>9} {:>8} {:>9}",
        "level",
        "simpl",
        "vertices",
        "tetrahedra",
        "faces",
        "interior",
        "ghosts",
        "removed",
        "build s",
        "coverage"
    );
    for n in 0..p.len() {
        let Some(s) = p.stats(n) else { continue };
        println!(
            "{:>5} {:>5}% {:>10} {:>11} {:>11} {:>10} {:>9} {:>9} {:>8.2} {:>8.4}%",
            n,
            s.percent,
            s.vertices,
            s.tets,
            s.faces,
            format!(
                "{}{}",
                s.interior_reached,
                if s.within_tolerance { "" } else { "*" }
            ),
            s.ghosts,
            s.removed_ghost_tets + s.removed_hole_tets,
            s.build_seconds,
            100.0 * s.coverage
        );
    }
    if (1..p.len()).any(|n| p.stats(n).is_some_and(|s| !s.within_tolerance)) {
        println!(
            "* interior count not within 1% of the target: the closest the clustering reached"
        );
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
            if lod::content_key(mesh, &p.options) != p.key {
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
/// level 0 is `mesh` itself; other levels come from [`load_pyramid`].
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
    let p = load_pyramid(mesh, name, file)?;
    if level >= p.len() {
        bail!(
            "--lod {level}: the pyramid has levels 0..={} ({}% ...)",
            p.len() - 1,
            p.options
                .levels
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join("%, ")
        );
    }
    Ok(p.levels[level - 1].mesh.clone())
}
