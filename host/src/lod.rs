//! `tetcast lod build|info`: build a pyramid (into `--out FILE`, or the
//! cache folder of [`crate::pyramid`]) and print its levels.

use crate::cli::{LodArgs, LodBuildArgs, LodCommand, LodInfoArgs};
use crate::load::load;
use crate::pyramid::{build_or_load_summary, default_path};
use anyhow::{bail, Context};
use tetcast_core::lod::{self, cache, LodOptions, Summary};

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
    if v.windows(2).any(|w| w[0] >= w[1]) {
        bail!("--levels {s:?}: the levels must increase strictly, each simplifying more than the last");
    }
    Ok(v)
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
        // Through a symbolic link to its target (the link stays a link).
        Some(p) => crate::output::resolve(p).with_context(|| format!("--out {}", p.display()))?,
        None => default_path(&loaded.mesh, &loaded.name, &opts)?,
    };
    let s = build_or_load_summary(&loaded.mesh, &loaded.name, &opts, &path)?;
    print_table(&s);
    println!("file: {}", a.out.as_ref().unwrap_or(&path).display());
    Ok(())
}

fn info(a: &LodInfoArgs) -> anyhow::Result<()> {
    let bytes = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let p = cache::decode(&bytes).with_context(|| format!("{}", a.file.display()))?;
    println!(
        "{}: key {:016x}, field {:?}, {} boundary",
        a.file.display(),
        p.key(),
        p.field(),
        if p.options().simplify_boundary {
            "simplified"
        } else {
            "kept"
        }
    );
    print_table(&p.summary());
    Ok(())
}

fn print_table(p: &Summary) {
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
