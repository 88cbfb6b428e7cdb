//! The terracover binary: parse, dispatch, print the error once.

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// Rust ignores SIGPIPE, so `println!` into a closed pipe
/// (`terracover plan | head`) panics. A command-line tool should end quietly
/// there, as cat and grep do: restore the default action.
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// A file-size limit (`ulimit -f`, RLIMIT_FSIZE) kills a process that passes
/// it with SIGXFSZ unless the signal is ignored; ignored, the write fails with
/// EFBIG ("File too large"), which the atomic writers report, leaving the old
/// file in place (tests/faults.rs).
fn ignore_sigxfsz() {
    #[cfg(unix)]
    // SAFETY: as above; SIG_IGN is a valid disposition for SIGXFSZ.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

fn main() -> ExitCode {
    default_sigpipe();
    ignore_sigxfsz();
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let _ = e.print();
            // clap: help and version are not errors.
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cli::error_text(&e));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
