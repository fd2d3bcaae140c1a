//! How the binary shows errors: front-end diagnostics rendered by miette (file:line:col, the
//! source line, a caret, what was expected), the rest as one line; and standard output
//! through a checked writer.

use std::io::{IsTerminal, Write as _};

use gasp::Error;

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

pub fn report(err: Error) {
    match err {
        Error::Front(e) => {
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

/// Writes `bytes` to standard output, reporting a failed write (a full disk, a closed
/// descriptor) as an error.
pub fn print(text: &str) -> Result<(), Error> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|source| Error::Io {
            path: "standard output".into(),
            source,
        })
}
