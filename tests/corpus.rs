//! The IPC corpus in `../shared/pddl`: everything in `ipc/` parses and type-checks, everything
//! in `ipc-unsupported/` is rejected naming its feature.

mod common;

use common::{corpus_dirs, load};
use gasp_compiler::ErrorKind;

#[test]
fn every_supported_domain_and_problem_parses_and_checks() {
    let mut problems = 0;
    let mut failures = Vec::new();
    for dir in corpus_dirs("ipc") {
        let domain = match load::domain(&dir.domain) {
            Ok(d) => d,
            Err(e) => {
                failures.push(common::render(&e));
                continue;
            }
        };
        for p in &dir.problems {
            problems += 1;
            if let Err(e) = load::problem(&domain, p) {
                failures.push(common::render(&e));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(problems, 94, "the corpus README lists 94 problems in ipc/");
}

#[test]
fn every_unsupported_domain_is_rejected_naming_its_feature() {
    let expected = [
        ("assembly", "`forall` in a condition", 32, 27),
        ("caldera-opt18-adl", "`forall` in an effect", 100, 6),
        ("elevators-opt11-strips", "`:functions`", 20, 1),
        ("floortile-opt11-strips", "`:functions`", 21, 1),
        ("miconic-simpleadl", "`forall` in an effect", 36, 17),
        ("psr-middle", "`:derived`", 16, 3),
        ("trucks", "`forall` in a condition", 24, 10),
        ("zenotravel-numeric-ipc02", "`:functions`", 6, 1),
    ];
    let dirs = corpus_dirs("ipc-unsupported");
    assert_eq!(dirs.len(), expected.len());
    for (dir, (name, feature, line, col)) in dirs.iter().zip(expected) {
        assert!(
            dir.domain.ends_with(format!("{name}/domain.pddl")),
            "{:?}",
            dir.domain
        );
        let err = load::domain(&dir.domain).expect_err(name);
        match &err.kind {
            ErrorKind::Unsupported { feature: f } => {
                assert!(f.contains(feature), "{name}: `{f}` should name {feature}")
            }
            other => panic!("{name}: expected an unsupported-feature error, got {other:?}"),
        }
        let loc = err.location();
        assert_eq!((loc.line, loc.col), (line, col), "{name}");
    }
}

/// Every problem of the corpus gives the same syntax tree (or error) on the fast path as with
/// the precise grammar alone.
#[test]
fn the_fast_path_reads_every_corpus_problem_as_the_precise_grammar_does() {
    use gasp_compiler::syntax::{parse_problem_with, Path};
    let mut parsed = 0;
    let mut problems = 0;
    for part in ["ipc", "ipc-unsupported"] {
        for dir in corpus_dirs(part) {
            for p in &dir.problems {
                let source = load::source(p);
                let precise = parse_problem_with(&source, Path::Precise);
                match (&precise, &parse_problem_with(&source, Path::Fast)) {
                    (Ok(a), Ok(b)) => assert_eq!(a, b, "{p:?}"),
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{p:?}"),
                    (a, b) => panic!("{p:?}: precise {:?}, fast {:?}", a.is_ok(), b.is_ok()),
                }
                problems += 1;
                parsed += usize::from(part == "ipc" && precise.is_ok());
            }
        }
    }
    assert!(
        problems > 94 && parsed == 94,
        "{problems} problems, {parsed} of ipc/ parsed"
    );
}

/// Problems of the unsupported domains that use numeric fluents or quantified goals are
/// rejected on their own, naming the feature; the STRIPS-only ones parse.
#[test]
fn unsupported_problem_features_are_named() {
    for dir in corpus_dirs("ipc-unsupported") {
        for p in &dir.problems {
            let name = p.parent().unwrap().file_name().unwrap().to_str().unwrap();
            let result = gasp_compiler::syntax::parse_problem(&load::source(p));
            let expected = match name {
                "elevators-opt11-strips"
                | "floortile-opt11-strips"
                | "zenotravel-numeric-ipc02" => Some("numeric fluents"),
                "psr-middle" => Some("`forall` in a condition"),
                _ => None,
            };
            match (expected, result) {
                (None, Ok(_)) => {}
                (Some(feature), Err(e)) => match &e.kind {
                    ErrorKind::Unsupported { feature: f } => {
                        assert!(f.contains(feature), "{p:?}: {f}")
                    }
                    other => panic!("{p:?}: {other:?}"),
                },
                (expected, result) => {
                    panic!("{p:?}: expected {expected:?}, got {:?}", result.err())
                }
            }
        }
    }
}
