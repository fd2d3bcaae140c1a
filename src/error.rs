//! The binary's errors and how they are shown: front-end diagnostics rendered by miette
//! (file:line:col, the source line, a caret, what was expected), the rest as one line.

use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Front(#[from] Box<gasp_compiler::Error>),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Generate(#[from] crate::generators::droneworld::GenerateError),
    #[error(transparent)]
    Graph(#[from] gasp_runtime::graph::GraphError),
    #[error(transparent)]
    Nn(#[from] gasp_runtime::nn::NnError),
    #[error("{}: {source}", path.display())]
    Checkpoint {
        path: PathBuf,
        source: gasp_runtime::model::CheckpointError,
    },
    #[error(
        "{what} needs about {} GiB, more than the memory limit of {} GiB allows (--max-memory)",
        gib(*needed),
        gib(*budget)
    )]
    Budget {
        what: String,
        needed: u64,
        budget: u64,
    },
    #[error(transparent)]
    Ground(#[from] gasp_runtime::task::GroundError),
    /// A limit of the command was reached outside the search.
    #[error("{0}")]
    Limit(String),
    #[error("{0}")]
    Usage(String),
}

/// `bytes` in GiB, to three significant digits (or whole GiB when that is more).
fn gib(bytes: u64) -> String {
    let gib = bytes as f64 / crate::cli::GIB as f64;
    let digits = (2 - gib.log10().floor() as i32).clamp(0, 12) as usize;
    format!("{gib:.digits$}")
}

impl From<gasp_compiler::Error> for CliError {
    fn from(e: gasp_compiler::Error) -> CliError {
        CliError::Front(Box::new(e))
    }
}

/// Renders a diagnostic for standard error; colours only on a terminal.
pub fn render(diagnostic: &dyn miette::Diagnostic) -> String {
    let theme = if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        miette::GraphicalTheme::unicode()
    } else {
        miette::GraphicalTheme::unicode_nocolor()
    };
    let mut out = String::new();
    let handler = miette::GraphicalReportHandler::new_themed(theme).with_context_lines(1);
    match handler.render_report(&mut out, diagnostic) {
        Ok(()) => out,
        Err(_) => format!("error: {diagnostic}\n"),
    }
}

pub fn report(err: CliError) {
    match err {
        CliError::Front(e) => {
            let loc = e.location();
            let header = format!("error: {}:{}: {}", e.source.name(), loc, e.kind);
            eprintln!("{}", bounded(&header));
            eprint!("{}", render(&*e));
        }
        other => eprintln!("{}", bounded(&format!("error: {other}"))),
    }
}

/// Longest line of a message printed whole; longer ones (a huge path or argument quoted in
/// full) keep their start and say how long they were.
const MAX_LINE: usize = 400;

/// `text` with every line cut to [`MAX_LINE`] characters.
pub fn bounded(text: &str) -> String {
    text.split('\n')
        .map(|line| match line.char_indices().nth(MAX_LINE) {
            Some((cut, _)) => format!("{}… ({} bytes)", &line[..cut], line.len()),
            None => line.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}
