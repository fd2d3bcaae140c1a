//! `gasp`: the command line of the Goal-Aware Sparse Planner.
//!
//! Exit codes: 0 solved / valid, 1 no plan found / plan invalid, 2 bad input or usage (see
//! [`limits`] for the codes of a limit reached).

/// `eprintln!` and `eprint!` for the whole binary, ignoring a failed write instead of
/// panicking: standard error is where failures are reported, so its own failure (`2>/dev/full`)
/// has nowhere to go and must not turn the exit code into a panic's.
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

macro_rules! eprint {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

mod cli;
mod commands;
mod limits;
mod report;

use std::process::ExitCode;

use clap::Parser as _;

/// Counts the heap for `--max-memory` (see [`gasp_runtime::budget`]).
#[global_allocator]
static ALLOCATOR: gasp_runtime::budget::CountingAllocator = gasp_runtime::budget::CountingAllocator;

/// Stack of the thread that runs the command: code generation recurses over a schema's
/// parameters and literals (syn and prettyplease), so a schema of thousands of them needs
/// more than the main thread's 8 MiB. Only the pages used become resident.
const COMMAND_STACK: usize = 256 << 20;

fn main() -> ExitCode {
    restore_sigpipe();
    tune_malloc();
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(e) => return usage(e),
    };
    let command = std::thread::Builder::new()
        .name("gasp".into())
        .stack_size(COMMAND_STACK)
        .spawn(move || commands::run(args));
    let result = match command.map(std::thread::JoinHandle::join) {
        Ok(Ok(result)) => result,
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(e) => Err(gasp::Error::Usage(format!(
            "cannot start the command's thread: {e}"
        ))),
    };
    match result {
        Ok(outcome) => ExitCode::from(outcome as u8),
        Err(err) => {
            report::report(err);
            for stale in gasp::files::remove_stale_results() {
                eprintln!("{}", stale.note());
            }
            ExitCode::from(2)
        }
    }
}

/// Help and version text go to standard output through the checked writer (a failed write is
/// an error, exit 2); usage errors to standard error, exit 2.
fn usage(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            match report::print(&e.render().to_string()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(err) => {
                    report::report(err);
                    ExitCode::from(2)
                }
            }
        }
        _ => {
            eprint!("{}", report::bounded(&e.render().to_string()));
            ExitCode::from(2)
        }
    }
}

/// Starts glibc's malloc at the thresholds it raises itself to after the first free of a large
/// block (mmap threshold 32 MiB, trim threshold twice that), and grows its heap 16 MiB at a
/// time.
///
/// Rationale: below its mmap threshold (128 KiB at first) every large block is mapped on
/// allocation and unmapped on free, so each table that grows by doubling, and each one built
/// after it, touches fresh pages. Parsing and grounding droneworld_simple 100x100 in a fresh
/// process took 5,292 page faults and 76 ms of CPU time with glibc's defaults, 3,877 and 58-62
/// ms with these (`perf stat -r 30`, load 1.9 on 2 cores).
fn tune_malloc() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets malloc's parameters; called before any other thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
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
