//! `tetcast`: the command-line host.
//!
//! The host is the only crate that talks to users, so it is the only one that
//! uses `anyhow`: every library error arrives here typed, gets the context of
//! what the user asked for, and leaves as one clear line on stderr with a
//! non-zero exit. Nothing here runs per frame; the frame loop lives in
//! `tetcast-core` and is driven from the subcommands.

mod cli;
mod info;
mod load;

use clap::Parser;

fn main() -> std::process::ExitCode {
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
    match args.command {
        cli::Command::Info(a) => info::info(&a),
        cli::Command::Convert(a) => info::convert(&a),
    }
}
