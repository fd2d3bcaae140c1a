//! `gasp`: the command line of the Goal-Aware Sparse Planner.
//!
//! Exit codes: 0 solved / valid, 1 no plan found / plan invalid, 2 bad input or usage.

mod cli;
mod commands;
mod error;
mod files;
mod generators;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match commands::run(args) {
        Ok(outcome) => ExitCode::from(outcome as u8),
        Err(err) => {
            error::report(err);
            ExitCode::from(2)
        }
    }
}
