//! Fuzzes the PDDL front end: no input may panic, overflow the stack or hang.
#![no_main]

use libfuzzer_sys::fuzz_target;

use gasp_compiler::{syntax, Error};

/// Exercises the error's accessors the binary uses when rendering a diagnostic.
fn touch(err: &Error) {
    let location = err.location();
    let snippet = err.snippet();
    let text = format!("{}", err.kind);
    let mut rendered = String::new();
    let handler = miette::GraphicalReportHandler::new_themed(miette::GraphicalTheme::unicode_nocolor());
    handler.render_report(&mut rendered, err).expect("rendering into a String cannot fail");
    std::hint::black_box((location, snippet, text, err.kind.code(), rendered));
}

fuzz_target!(|data: &[u8]| {
    let source = match gasp_compiler::Source::from_bytes("fuzz.pddl", data.to_vec()) {
        Ok(source) => source,
        Err(err) => {
            touch(&err);
            return;
        }
    };
    match gasp_compiler::load_domain(&source) {
        Ok(domain) => {
            if let Err(err) = gasp_compiler::load_problem(&domain, &source) {
                touch(&err);
            }
        }
        Err(err) => touch(&err),
    }
    // The fast path reads every input as the precise grammar alone does.
    let fast = syntax::parse_problem_with(&source, syntax::Path::Fast);
    match (&fast, &syntax::parse_problem_with(&source, syntax::Path::Precise)) {
        (Ok(a), Ok(b)) => assert_eq!(a, b),
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("fast {a:?}, precise {b:?}"),
    }
    if let Err(err) = fast {
        touch(&err);
    }
    if let Err(err) = syntax::parse_plan(&source) {
        touch(&err);
    }
});
