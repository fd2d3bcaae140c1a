//! `gasp`: the command line of the Goal-Aware Sparse Planner.
//!
//! Exit codes: 0 solved / valid, 1 no plan found / plan invalid, 2 bad input or usage (see
//! [`limits`] for the codes of a limit reached).

mod builtin;
mod cli;
mod commands;
mod error;
mod files;
mod generators;
mod limits;

use std::process::ExitCode;

use clap::Parser;

/// Counts the heap for `--max-memory` (see [`gasp_runtime::budget`]).
#[global_allocator]
static ALLOCATOR: gasp_runtime::budget::CountingAllocator = gasp_runtime::budget::CountingAllocator;

fn main() -> ExitCode {
    restore_sigpipe();
    let args = cli::Cli::parse();
    match commands::run(args) {
        Ok(outcome) => ExitCode::from(outcome as u8),
        Err(err) => {
            error::report(err);
            ExitCode::from(2)
        }
    }
}

/// Rust ignores SIGPIPE, so printing into a closed pipe (`gasp ... | head`) would panic;
/// like other command-line tools, end quietly instead.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: resetting a signal to its default disposition before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
