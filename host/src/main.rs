//! `tetcast`: the command-line host.
//!
//! The host is the only crate that talks to users, so it is the only one that
//! uses `anyhow`: every library error arrives here typed, gets the context of
//! what the user asked for, and leaves as one clear line on stderr with a
//! non-zero exit. Nothing here runs per frame; the frame loop lives in
//! `tetcast-core` and is driven from the subcommands.

mod args;
mod calibrate;
mod chart;
mod cli;
mod font;
mod frame;
mod gen;
mod info;
mod levels;
mod load;
mod lod;
mod output;
mod path;
mod preflight;
mod progress;
mod pyramid;
mod render;
mod replay;
mod report;
mod schema;
mod signal;
mod summary;
mod tradeoff;
#[cfg(feature = "view")]
mod view;

use clap::Parser;

fn main() -> std::process::ExitCode {
    reset_sigpipe();
    signal::install();
    let args = cli::Cli::parse();
    match run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tetcast: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(args: cli::Cli) -> anyhow::Result<()> {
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

/// Let a closed pipe (`tetcast info x | head`) end the process quietly, as
/// Unix tools do, instead of making `println!` panic.
fn reset_sigpipe() {
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread
    // starts; no handler is installed.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
