//! `tetcast` as a library: the command-line host's parts, for the
//! `tetcast` binary (`main.rs`, a few lines) and for the Python extension
//! (`python/`), so that both load, render, replay and report with the same
//! code and the same messages.
//!
//! The host is the only layer that talks to users, so it is the only one
//! that uses `anyhow`: every library error arrives here typed, gets the
//! context of what the user asked for, and leaves as one clear message.
//! Nothing here runs per frame; the frame loop lives in `tetcast-core` and
//! is driven from the subcommands.
//!
//! The public surface is small: [`run`] (one command line's work), the
//! argument types ([`cli`]), and what the Python extension calls: loading
//! with the CLI's messages ([`load`]), the camera and transfer-function
//! arguments ([`args`]), one frame as `tetcast render` makes it
//! ([`render`]), the `tetcast info` counts and `tetcast convert`
//! ([`info`]), camera paths ([`path`]) and a replay to its report
//! ([`replay`], [`schema`]), and levels of detail ([`pyramid`]); the
//! binary also installs the temporary files' signal handler ([`signal`],
//! which a Python process does not want). Every other module is private.

pub mod args;
mod calibrate;
mod chart;
pub mod cli;
mod font;
mod frame;
mod gen;
pub mod info;
mod levels;
pub mod load;
mod lod;
pub mod output;
pub mod path;
mod preflight;
mod progress;
pub mod pyramid;
pub mod render;
pub mod replay;
mod report;
pub mod schema;
pub mod signal;
mod summary;
mod tradeoff;
#[cfg(feature = "view")]
mod view;

/// Do what one command line asks.
pub fn run(args: cli::Cli) -> anyhow::Result<()> {
    preflight::check(&args.command)?;
    match args.command {
        cli::Command::Info(a) => info::info(&a),
        cli::Command::Convert(a) => info::convert(&a),
        cli::Command::Render(a) => render::render(&a),
        cli::Command::Demo(a) => demo(&a),
        cli::Command::Lod(a) => lod::run(&a),
        cli::Command::Gen(a) => gen::run(&a),
        cli::Command::Path(a) => path::run(&a),
        cli::Command::Replay(a) => replay::run(&a),
        cli::Command::Report(a) => report::run(&a),
        cli::Command::Tradeoff(a) => tradeoff::run(&a),
        #[cfg(feature = "view")]
        cli::Command::View(a) => view::run(&a),
        #[cfg(not(feature = "view"))]
        cli::Command::View(_) => anyhow::bail!(
            "tetcast view: this build leaves the viewer out (its `view` feature, on by default, is off)"
        ),
    }
}

/// `tetcast demo`: info, convert and an exact render of the embedded scene.
fn demo(a: &cli::DemoArgs) -> anyhow::Result<()> {
    use anyhow::Context;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mesh = cli::MeshArgs {
        mesh: "demo".into(),
        field: None,
        q: None,
        lod: 0,
        lod_file: None,
    };
    println!("== tetcast info demo");
    info::info(&cli::InfoArgs { mesh: mesh.clone() })?;
    println!("\n== tetcast convert demo");
    info::convert(&cli::ConvertArgs {
        mesh: mesh.clone(),
        out: a.out.join("demo.vtu"),
    })?;
    println!("\n== tetcast render demo");
    render::render(&cli::RenderArgs {
        mesh,
        tf: None,
        camera: None,
        size: a.size.clone(),
        png: Some(a.out.join("demo.png")),
        exr: None,
        quantity: cli::QuantityArg::Color,
        optics: cli::OpticsArg::EmissionAbsorption,
        background: None,
        eps: None,
        lazy: false,
        threads: 0,
        block: None,
        reconstruct: cli::ReconstructArg::Nearest,
        deadline_ms: None,
        compare_exact: false,
    })
}
