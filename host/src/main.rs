//! `tetcast`: the command-line host. Everything but the process's own
//! concerns (parsing the command line, the exit code, SIGPIPE) lives in the
//! library (`lib.rs`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    reset_sigpipe();
    tetcast::signal::install();
    let args = tetcast::cli::Cli::parse();
    match tetcast::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tetcast: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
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
