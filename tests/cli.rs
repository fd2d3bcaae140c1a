//! The `gasp` binary end to end: exit codes (0 solved / valid, 1 no plan / invalid plan,
//! 2 bad input or usage), diagnostics on standard error (`error: FILE:LINE:COL: MESSAGE`
//! then a miette rendering of the source line), plans on standard output, and the
//! generate -> plan -> validate round trip on the droneworld domains.
//!
//! Every test runs the real binary on small inputs written to temporary files.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::run::{domain_file, gasp, p, Run, GASP};
use tempfile::TempDir;

// ---------------------------------------------------------------------------------------------
// Inputs

fn write(dir: &TempDir, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn simple() -> PathBuf {
    domain_file("droneworld_simple.pddl")
}

fn scan() -> PathBuf {
    domain_file("droneworld_scan.pddl")
}

fn assert_no_panic(run: &Run) {
    assert!(!run.stderr.contains("panicked"), "{run:?}");
    assert!(!run.stderr.contains("RUST_BACKTRACE"), "{run:?}");
}

// ---------------------------------------------------------------------------------------------
// Bad input: the data-driven check

/// A small typed STRIPS domain; the bad-input cases below edit one of its lines.
const DOMAIN: [&str; 9] = [
    "(define (domain blocks)",
    "  (:requirements :strips :typing)",
    "  (:types block table)",
    "  (:constants t0 - table)",
    "  (:predicates (on ?b - block ?t - table) (clear ?b - block))",
    "  (:action put",
    "    :parameters (?b - block ?t - table)",
    "    :precondition (clear ?b)",
    "    :effect (on ?b ?t)))",
];

/// A problem for [`DOMAIN`], solved by `(put b1 t0)`.
const PROBLEM: [&str; 5] = [
    "(define (problem p1)",
    "  (:domain blocks)",
    "  (:objects b1 b2 - block)",
    "  (:init (clear b1))",
    "  (:goal (on b1 t0)))",
];

/// `base` with its (1-based) line `line` replaced by `replacement`, one line each, ending
/// with a newline.
fn edit(base: &[&str], line: usize, replacement: &[&str]) -> String {
    let mut lines: Vec<&str> = base.to_vec();
    lines.splice(line - 1..line, replacement.iter().copied());
    lines.join("\n") + "\n"
}

fn text(lines: &[&str]) -> String {
    lines.join("\n") + "\n"
}

fn domain() -> String {
    text(&DOMAIN)
}

fn problem() -> String {
    text(&PROBLEM)
}

/// Byte offset of a 1-based line and column (in characters).
fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let line_start: usize = text.split('\n').take(line - 1).map(|l| l.len() + 1).sum();
    let rest = text.get(line_start..).unwrap_or("");
    line_start
        + rest
            .chars()
            .take(col - 1)
            .map(char::len_utf8)
            .sum::<usize>()
}

/// Writes the files and runs `gasp plan`. With `problem` `None` the domain is the bad file
/// (the problem is [`PROBLEM`]); otherwise the domain is valid and the problem is the bad
/// file. Asserts exit code 2, nothing on standard output, no panic, a first line
/// `error: FILE:LINE:COL: ...MESSAGE...` and a miette rendering of that source line.
fn check_bad_bytes(domain: &[u8], problem: Option<&[u8]>, expected: (&str, usize, usize)) -> Run {
    let (message, line, col) = expected;
    let dir = TempDir::new().unwrap();
    let d = write(&dir, "domain.pddl", domain);
    let default_problem = self::problem();
    let pr = write(
        &dir,
        "problem.pddl",
        problem.unwrap_or(default_problem.as_bytes()),
    );
    let (bad, bad_bytes) = match problem {
        None => (&d, domain),
        Some(bytes) => (&pr, bytes),
    };
    let run = gasp(&["plan", p(&d), p(&pr)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert_no_panic(&run);
    assert!(run.stdout.is_empty(), "{run:?}");
    let at = format!("{}:{line}:{col}", p(bad));
    let first = run.first_stderr_line();
    assert!(
        first.starts_with(&format!("error: {at}: ")),
        "expected `error: {at}: ...` as the first line\n{run:?}"
    );
    assert!(
        first.contains(message),
        "expected `{message}` in the first line\n{run:?}"
    );
    // The miette rendering: a frame naming the same place, the source line, a label.
    assert!(run.stderr.contains(&format!("[{at}]")), "{run:?}");
    let source = String::from_utf8_lossy(bad_bytes);
    let source_line = source.split('\n').nth(line - 1).unwrap_or("");
    // Snippets show control characters as `?` (C0, DEL) and `¿` (C1).
    let source_line: String = source_line
        .chars()
        .map(|c| match c {
            '\t' | '\r' => c,
            '\u{0}'..='\u{1f}' | '\u{7f}' => '?',
            '\u{80}'..='\u{9f}' => '¿',
            _ => c,
        })
        .collect();
    assert!(
        run.stderr.len() < 4096,
        "{} bytes of diagnostics",
        run.stderr.len()
    );
    if !source_line.trim().is_empty() && source_line.len() <= 200 {
        assert!(
            run.stderr.contains(source_line.trim()),
            "the source line is not shown\n{run:?}"
        );
    }
    if offset_of(&source, line, col) < source.len() {
        assert!(
            run.stderr.contains("╰── "),
            "no label under the text\n{run:?}"
        );
    }
    run
}

fn check_bad(domain_text: &str, problem_text: Option<&str>, expected: (&str, usize, usize)) {
    check_bad_bytes(
        domain_text.as_bytes(),
        problem_text.map(str::as_bytes),
        expected,
    );
}

// --- syntax -----------------------------------------------------------------------------------

#[test]
fn truncated_domain_in_the_middle_of_an_action() {
    // Cut right after `(clear` on line 8: reported at that unclosed `(`, column 19.
    let mut lines = DOMAIN[..7].to_vec();
    lines.push("    :precondition (clear");
    check_bad(
        &lines.join("\n"),
        None,
        ("the file ends inside this list", 8, 19),
    );
}

#[test]
fn truncated_problem() {
    // Cut after `(on b1` on line 5: reported at that unclosed `(`, column 10.
    let mut lines = PROBLEM[..4].to_vec();
    lines.push("  (:goal (on b1");
    check_bad(
        &domain(),
        Some(&lines.join("\n")),
        ("the file ends inside this list", 5, 10),
    );
}

#[test]
fn one_closing_parenthesis_too_many() {
    let d = edit(&DOMAIN, 9, &["    :effect (on ?b ?t))))"]);
    check_bad(&d, None, ("expected the end of the file", 9, 25));
}

#[test]
fn one_closing_parenthesis_missing() {
    // The `(` of `define` is never closed: reported there.
    let d = edit(&DOMAIN, 9, &["    :effect (on ?b ?t))"]);
    check_bad(&d, None, ("the file ends inside this list", 1, 1));
}

#[test]
fn one_closing_parenthesis_missing_without_final_newline() {
    let d = DOMAIN[..8].join("\n") + "\n    :effect (on ?b ?t))";
    check_bad(&d, None, ("the file ends inside this list", 1, 1));
}

#[test]
fn empty_domain_file() {
    check_bad("", None, ("syntax error: expected a domain", 1, 1));
}

#[test]
fn empty_problem_file() {
    check_bad(
        &domain(),
        Some(""),
        ("syntax error: expected a problem", 1, 1),
    );
}

#[test]
fn file_of_only_whitespace_and_comments() {
    // Four blank or comment lines: the `(` is missing at the end of the file, line 5.
    check_bad(
        "  \n; just a comment\n\t\n   ; another\n",
        None,
        ("syntax error: expected a domain", 5, 1),
    );
    // Without a final newline the end is on the comment's line, after its 18 characters.
    check_bad(
        &domain(),
        Some("\n\n  ; only a comment"),
        ("syntax error: expected a problem", 3, 19),
    );
}

#[test]
fn binary_garbage_is_not_utf8() {
    let bytes = [0xff, 0xfe, 0x00, 0x01, 0x80, 0x9f, 0xc3, 0x28, 0xa0, 0xa1];
    check_bad_bytes(&bytes, None, ("not valid UTF-8", 1, 1));
}

#[test]
fn binary_garbage_after_valid_text_points_at_the_first_bad_byte() {
    let mut bytes = b"(define (domain blocks)\n  ".to_vec();
    bytes.extend([0xff, 0xfe, 0xfd, 0x00, 0x80]);
    bytes.extend(b"\n)\n");
    let run = check_bad_bytes(&bytes, None, ("not valid UTF-8", 2, 3));
    assert!(run.first_stderr_line().contains("offset 26"), "{run:?}");
}

#[test]
fn non_utf8_problem_file() {
    let mut bytes = problem().into_bytes();
    bytes.extend([0xc0, 0xaf]);
    check_bad_bytes(domain().as_bytes(), Some(&bytes), ("not valid UTF-8", 6, 1));
}

#[test]
fn a_problem_file_beyond_4_gib_is_refused_before_it_is_read() {
    let dir = TempDir::new().unwrap();
    let d = write(&dir, "domain.pddl", domain().as_bytes());
    let pr = dir.path().join("huge.pddl");
    // Sparse: 5 GiB long, no disk used; reading it would take minutes and 5 GiB of memory.
    std::fs::File::create(&pr)
        .unwrap()
        .set_len(5 << 30)
        .unwrap();
    let run = gasp(&["plan", p(&d), p(&pr)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert_no_panic(&run);
    assert!(
        run.first_stderr_line().contains(&format!(
            "{}:1:1: the file is 5368709120 bytes long: GASP reads files of at most 4294967295 bytes",
            p(&pr)
        )),
        "{run:?}"
    );
}

#[test]
fn utf8_garbage_with_nul_bytes() {
    check_bad(
        "\0\0h\u{e9}llo\0 w\u{f6}rld \u{1F600}\n",
        None,
        ("syntax error: expected a domain", 1, 1),
    );
}

#[test]
fn nul_bytes_inside_a_domain() {
    let d = edit(&DOMAIN, 6, &["  \0\0", DOMAIN[5]]);
    check_bad(&d, None, ("syntax error: expected", 6, 3));
}

#[test]
fn ten_megabytes_of_nested_parentheses() {
    let deep = "(".repeat(10 * 1024 * 1024);
    // The 257th `(` (column 257) opens the level past the limit of 256.
    check_bad_bytes(
        deep.as_bytes(),
        None,
        ("nest deeper than 256 levels", 1, 257),
    );
}

#[test]
fn ten_megabytes_of_nested_parentheses_in_a_problem() {
    let deep = format!("(define (problem p1)\n{}", "(".repeat(10 * 1024 * 1024));
    check_bad(&domain(), Some(&deep), ("nest deeper than 256", 2, 256));
}

#[test]
fn ten_megabytes_of_empty_lists() {
    let flat = "()".repeat(5 * 1024 * 1024);
    check_bad_bytes(
        flat.as_bytes(),
        None,
        ("syntax error: expected `define`", 1, 2),
    );
}

#[test]
fn ten_megabytes_of_empty_lists_inside_an_action() {
    // Five million empty effects `()` in one `and` are valid and must be read without a
    // stack overflow; the stray `(x` on the next line is the error.
    let body = "()".repeat(5 * 1024 * 1024);
    let d = edit(&DOMAIN, 9, &[&format!("    :effect (and {body})))"), "(x"]);
    check_bad_bytes(
        d.as_bytes(),
        None,
        ("syntax error: expected the end of the file", 10, 1),
    );
}

#[test]
fn diagnostic_on_a_huge_line_is_bounded() {
    let dir = TempDir::new().unwrap();
    let d = write(&dir, "domain.pddl", "(".repeat(10 * 1024 * 1024));
    let pr = write(&dir, "problem.pddl", problem());
    let run = gasp(&["plan", p(&d), p(&pr)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr.len() < 64 * 1024,
        "{} bytes of diagnostics for one error",
        run.stderr.len()
    );
}

// --- names and types --------------------------------------------------------------------------

#[test]
fn unknown_predicate_in_an_action() {
    let d = edit(&DOMAIN, 8, &["    :precondition (clearr ?b)"]);
    check_bad(&d, None, ("unknown predicate `clearr`", 8, 20));
}

#[test]
fn unknown_predicate_in_init() {
    let pr = edit(&PROBLEM, 4, &["  (:init (clear b1) (free b2))"]);
    check_bad(&domain(), Some(&pr), ("unknown predicate `free`", 4, 22));
}

#[test]
fn unknown_predicate_in_goal() {
    let pr = edit(&PROBLEM, 5, &["  (:goal (above b1 t0)))"]);
    check_bad(&domain(), Some(&pr), ("unknown predicate `above`", 5, 11));
}

#[test]
fn unknown_type_of_a_parameter() {
    let d = edit(&DOMAIN, 7, &["    :parameters (?b - blok ?t - table)"]);
    check_bad(&d, None, ("unknown type `blok`", 7, 23));
}

#[test]
fn unknown_type_of_an_object() {
    let pr = edit(&PROBLEM, 3, &["  (:objects b1 b2 - brick)"]);
    check_bad(&domain(), Some(&pr), ("unknown type `brick`", 3, 21));
}

#[test]
fn unknown_object_in_init() {
    let pr = edit(&PROBLEM, 4, &["  (:init (clear b3))"]);
    check_bad(
        &domain(),
        Some(&pr),
        ("unknown object or constant `b3`", 4, 17),
    );
}

#[test]
fn unknown_object_in_goal() {
    let pr = edit(&PROBLEM, 5, &["  (:goal (on b1 t9)))"]);
    check_bad(
        &domain(),
        Some(&pr),
        ("unknown object or constant `t9`", 5, 17),
    );
}

#[test]
fn unknown_constant_in_an_action() {
    let d = edit(&DOMAIN, 9, &["    :effect (on ?b t1)))"]);
    check_bad(&d, None, ("unknown object or constant `t1`", 9, 20));
}

#[test]
fn undeclared_variable_in_a_precondition() {
    let d = edit(&DOMAIN, 8, &["    :precondition (clear ?x)"]);
    check_bad(&d, None, ("undeclared variable `?x`", 8, 26));
}

#[test]
fn undeclared_variable_in_an_effect() {
    let d = edit(&DOMAIN, 9, &["    :effect (on ?b ?z)))"]);
    check_bad(&d, None, ("undeclared variable `?z`", 9, 20));
}

#[test]
fn wrong_arity_in_an_action() {
    let d = edit(&DOMAIN, 8, &["    :precondition (clear ?b ?t)"]);
    check_bad(&d, None, ("`clear` takes 1 argument but is given 2", 8, 19));
}

#[test]
fn wrong_arity_in_init() {
    let pr = edit(&PROBLEM, 4, &["  (:init (clear b1 b2))"]);
    check_bad(
        &domain(),
        Some(&pr),
        ("`clear` takes 1 argument but is given 2", 4, 10),
    );
}

#[test]
fn wrong_arity_in_goal() {
    let pr = edit(&PROBLEM, 5, &["  (:goal (on b1)))"]);
    check_bad(
        &domain(),
        Some(&pr),
        ("`on` takes 2 arguments but is given 1", 5, 10),
    );
}

#[test]
fn argument_of_the_wrong_type_in_an_action() {
    let d = edit(&DOMAIN, 8, &["    :precondition (clear ?t)"]);
    check_bad(
        &d,
        None,
        (
            "parameter `?t` has type `table`, but `block` is expected here",
            8,
            26,
        ),
    );
}

#[test]
fn constant_of_the_wrong_type_in_an_action() {
    let d = edit(&DOMAIN, 9, &["    :effect (on t0 ?t)))"]);
    check_bad(
        &d,
        None,
        (
            "constant `t0` has type `table`, but `block` is expected here",
            9,
            17,
        ),
    );
}

#[test]
fn object_of_the_wrong_type_in_init() {
    let pr = edit(&PROBLEM, 4, &["  (:init (clear b1) (clear t0))"]);
    check_bad(
        &domain(),
        Some(&pr),
        (
            "object `t0` has type `table`, but `block` is expected here",
            4,
            28,
        ),
    );
}

#[test]
fn duplicate_predicate() {
    let d = edit(
        &DOMAIN,
        5,
        &["  (:predicates (on ?b - block ?t - table) (clear ?b - block) (clear ?b - block))"],
    );
    check_bad(&d, None, ("duplicate predicate `clear`", 5, 63));
}

#[test]
fn duplicate_action() {
    let mut lines = DOMAIN.to_vec();
    lines[8] = "    :effect (on ?b ?t))";
    lines.extend([
        "  (:action put",
        "    :parameters (?b - block)",
        "    :effect (clear ?b)))",
    ]);
    check_bad(&text(&lines), None, ("duplicate action `put`", 10, 12));
}

#[test]
fn duplicate_object() {
    let pr = edit(&PROBLEM, 3, &["  (:objects b1 b2 b1 - block)"]);
    check_bad(&domain(), Some(&pr), ("duplicate object `b1`", 3, 19));
}

#[test]
fn object_named_like_a_domain_constant() {
    let pr = edit(&PROBLEM, 3, &["  (:objects b1 b2 - block t0 - table)"]);
    check_bad(
        &domain(),
        Some(&pr),
        ("duplicate object (already a domain constant) `t0`", 3, 27),
    );
}

#[test]
fn duplicate_parameter() {
    let d = edit(&DOMAIN, 7, &["    :parameters (?b - block ?b - table)"]);
    check_bad(&d, None, ("duplicate parameter", 7, 29));
}

#[test]
fn problem_naming_a_different_domain() {
    let pr = edit(&PROBLEM, 2, &["  (:domain blocksworld)"]);
    check_bad(
        &domain(),
        Some(&pr),
        (
            "the problem is for domain `blocksworld`, but the domain file defines `blocks`",
            2,
            12,
        ),
    );
}

#[test]
fn unknown_requirement() {
    let d = edit(&DOMAIN, 2, &["  (:requirements :strips :typo)"]);
    check_bad(&d, None, ("unknown requirement `:typo`", 2, 26));
}

#[test]
fn unsupported_requirement_adl_with_strips_content() {
    let d = edit(&DOMAIN, 2, &["  (:requirements :adl)"]);
    check_bad(
        &d,
        None,
        ("unsupported PDDL feature: requirement `:adl`", 2, 18),
    );
}

#[test]
fn unsupported_requirement_in_a_problem() {
    let pr = edit(
        &PROBLEM,
        2,
        &["  (:domain blocks)", "  (:requirements :action-costs)"],
    );
    check_bad(&domain(), Some(&pr), ("requirement `:action-costs`", 3, 18));
}

#[test]
fn unsupported_forall_in_a_precondition() {
    let d = edit(
        &DOMAIN,
        8,
        &["    :precondition (forall (?x - block) (clear ?x))"],
    );
    check_bad(&d, None, ("universal quantification (`forall`", 8, 20));
}

#[test]
fn unsupported_forall_in_an_effect() {
    let d = edit(
        &DOMAIN,
        9,
        &["    :effect (forall (?x - block) (clear ?x))))"],
    );
    check_bad(&d, None, ("universal effects (`forall`", 9, 14));
}

#[test]
fn unsupported_when() {
    let d = edit(&DOMAIN, 9, &["    :effect (when (clear ?b) (on ?b ?t))))"]);
    check_bad(&d, None, ("conditional effects (`when`)", 9, 14));
}

#[test]
fn unsupported_or() {
    let d = edit(
        &DOMAIN,
        8,
        &["    :precondition (or (clear ?b) (clear ?b))"],
    );
    check_bad(&d, None, ("disjunctive conditions (`or`)", 8, 20));
}

#[test]
fn unsupported_or_in_a_goal() {
    let pr = edit(&PROBLEM, 5, &["  (:goal (or (on b1 t0) (on b2 t0))))"]);
    check_bad(
        &domain(),
        Some(&pr),
        ("disjunctive conditions (`or`)", 5, 11),
    );
}

#[test]
fn unsupported_exists() {
    let d = edit(
        &DOMAIN,
        8,
        &["    :precondition (exists (?x - block) (clear ?x))"],
    );
    check_bad(&d, None, ("existential quantification (`exists`)", 8, 20));
}

#[test]
fn unsupported_functions_section() {
    let d = edit(&DOMAIN, 6, &["  (:functions (total-cost))", DOMAIN[5]]);
    check_bad(&d, None, ("numeric fluents (`:functions`)", 6, 3));
}

#[test]
fn unsupported_increase() {
    let d = edit(&DOMAIN, 9, &["    :effect (increase (total-cost) 1)))"]);
    check_bad(&d, None, ("numeric effects", 9, 14));
}

#[test]
fn unsupported_derived_section() {
    let d = edit(
        &DOMAIN,
        6,
        &["  (:derived (clear ?b) (on ?b t0))", DOMAIN[5]],
    );
    check_bad(&d, None, ("derived predicates (`:derived`)", 6, 3));
}

#[test]
fn unsupported_durative_action() {
    let d = edit(
        &DOMAIN,
        6,
        &[
            "  (:durative-action fly :parameters () :duration (= ?duration 1)",
            "    :condition () :effect ())",
            DOMAIN[5],
        ],
    );
    check_bad(&d, None, ("durative actions (`:durative-action`)", 6, 3));
}

#[test]
fn unsupported_numeric_init() {
    let pr = edit(&PROBLEM, 4, &["  (:init (clear b1) (= (total-cost) 0))"]);
    check_bad(&domain(), Some(&pr), ("numeric fluents", 4, 21));
}

#[test]
fn unknown_section() {
    let d = edit(&DOMAIN, 6, &["  (:foo bar (baz))", DOMAIN[5]]);
    check_bad(&d, None, ("unknown section `:foo`", 6, 3));
}

#[test]
fn unknown_section_in_a_problem() {
    let pr = edit(&PROBLEM, 4, &["  (:bar)", PROBLEM[3]]);
    check_bad(&domain(), Some(&pr), ("unknown section `:bar`", 4, 3));
}

#[test]
fn variable_in_init() {
    let pr = edit(&PROBLEM, 4, &["  (:init (clear ?b))"]);
    check_bad(&domain(), Some(&pr), ("variable `?b` in :init", 4, 17));
}

#[test]
fn variable_in_goal() {
    let pr = edit(&PROBLEM, 5, &["  (:goal (on ?b t0)))"]);
    check_bad(&domain(), Some(&pr), ("variable `?b` in :goal", 5, 14));
}

#[test]
fn type_hierarchy_cycle() {
    let d = edit(&DOMAIN, 3, &["  (:types block - table table - block)"]);
    check_bad(
        &d,
        None,
        ("the type hierarchy has a cycle through `block`", 3, 11),
    );
}

#[test]
fn type_that_is_its_own_parent() {
    let d = edit(&DOMAIN, 3, &["  (:types block - block table)"]);
    check_bad(
        &d,
        None,
        ("the type hierarchy has a cycle through `block`", 3, 19),
    );
}

#[test]
fn a_problem_file_given_as_the_domain() {
    check_bad(&problem(), None, ("syntax error: expected `domain`", 1, 10));
}

#[test]
fn a_domain_file_given_as_the_problem() {
    check_bad(
        &domain(),
        Some(&domain()),
        ("syntax error: expected `problem`", 1, 10),
    );
}

#[test]
fn every_subcommand_reports_bad_input_the_same_way() {
    let dir = TempDir::new().unwrap();
    let d = write(
        &dir,
        "domain.pddl",
        edit(&DOMAIN, 8, &["    :precondition (clearr ?b)"]),
    );
    let pr = write(&dir, "problem.pddl", problem());
    let plan = write(&dir, "plan.txt", "(put b1 t0)\n");
    let expected = format!("error: {}:8:20: unknown predicate `clearr`", p(&d));
    for args in [
        vec!["plan", p(&d), p(&pr)],
        vec!["validate", p(&d), p(&pr), p(&plan)],
        vec!["inspect", p(&d)],
        vec!["inspect", p(&d), p(&pr), "--json"],
        vec!["bench", "search", p(&d), p(&pr)],
    ] {
        let run = gasp(&args);
        assert_eq!(run.code, 2, "{args:?}\n{run:?}");
        assert_eq!(run.first_stderr_line(), expected, "{args:?}\n{run:?}");
        assert!(run.stdout.is_empty(), "{args:?}\n{run:?}");
        assert_no_panic(&run);
    }
}

#[test]
fn the_base_inputs_are_valid() {
    // The cases above are single edits of these, so these must solve.
    let dir = TempDir::new().unwrap();
    let d = write(&dir, "domain.pddl", domain());
    let pr = write(&dir, "problem.pddl", problem());
    let run = gasp(&["plan", p(&d), p(&pr)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(run.stdout, "(put b1 t0)\n; cost = 1 (unit cost)\n");
}

// ---------------------------------------------------------------------------------------------
// Usage errors

#[test]
fn missing_arguments_are_usage_errors() {
    let d = simple();
    for args in [
        vec![],
        vec!["plan"],
        vec!["plan", p(&d)],
        vec!["validate", p(&d), p(&d)],
        vec!["inspect"],
        vec!["generate", "--width", "3", "--seed", "1"],
        vec!["generate", "--domain", "droneworld_simple", "--width", "3"],
        vec!["bench"],
        vec!["frobnicate"],
    ] {
        let run = gasp(&args);
        assert_eq!(run.code, 2, "{args:?}\n{run:?}");
        assert!(run.stdout.is_empty(), "{args:?}\n{run:?}");
        assert!(run.stderr.contains("Usage:"), "{args:?}\n{run:?}");
        assert_no_panic(&run);
    }
}

#[test]
fn unknown_search_is_a_usage_error() {
    let run = gasp(&["plan", p(&simple()), p(&simple()), "--search", "dfs"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(run.stdout.is_empty(), "{run:?}");
    assert!(run.stderr.contains("invalid value 'dfs'"), "{run:?}");
    for name in ["bfs", "astar-hmax", "gbfs-hadd", "gbfs-ff"] {
        assert!(run.stderr.contains(name), "{run:?}");
    }
}

#[test]
fn nonexistent_files_are_named() {
    let dir = TempDir::new().unwrap();
    let missing = dir.path().join("no-such-file.pddl");
    let gen = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "3"],
    );
    let plan = write(&dir, "plan.txt", "");
    for args in [
        vec!["plan", p(&missing), p(&gen)],
        vec!["plan", p(&simple()), p(&missing)],
        vec!["validate", p(&simple()), p(&gen), p(&missing)],
        vec!["validate", p(&missing), p(&gen), p(&plan)],
        vec!["inspect", p(&missing)],
        vec!["inspect", p(&simple()), p(&missing)],
    ] {
        let run = gasp(&args);
        assert_eq!(run.code, 2, "{args:?}\n{run:?}");
        assert!(run.stdout.is_empty(), "{args:?}\n{run:?}");
        let first = run.first_stderr_line();
        assert!(
            first.starts_with(&format!("error: {}: ", p(&missing))),
            "{args:?}\n{run:?}"
        );
        assert!(first.contains("No such file"), "{args:?}\n{run:?}");
        assert_no_panic(&run);
    }
}

#[test]
fn negative_time_limit_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let gen = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "3"],
    );
    for limit in ["-1", "0", "NaN", "-inf"] {
        let arg = format!("--time-limit={limit}");
        let apart = gasp(&["plan", p(&simple()), p(&gen), "--time-limit", limit]);
        assert_eq!(apart.code, 2, "{apart:?}");
        let run = gasp(&["plan", p(&simple()), p(&gen), &arg]);
        assert_eq!(run.stderr, apart.stderr);
        assert_eq!(run.code, 2, "{arg}\n{run:?}");
        assert!(run.stdout.is_empty(), "{arg}\n{run:?}");
        assert!(
            run.first_stderr_line().contains(&format!(
                "'--time-limit <SEC>': must be a positive number of seconds (or `inf`), got `{limit}`"
            )),
            "{arg}\n{run:?}"
        );
    }
    let run = gasp(&["plan", p(&simple()), p(&gen), "--time-limit", "soon"]);
    assert_eq!(run.code, 2, "{run:?}");
}

#[test]
fn output_into_a_missing_folder_is_an_error_naming_it() {
    let dir = TempDir::new().unwrap();
    let gen = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "3"],
    );
    let out = dir.path().join("missing").join("plan.txt");
    let run = gasp(&["plan", p(&simple()), p(&gen), "-o", p(&out)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr.contains(&format!(
            "error: cannot write {}: the directory {} does not exist",
            p(&out),
            p(out.parent().unwrap())
        )),
        "{run:?}"
    );
    assert!(
        !run.stderr.contains("solved"),
        "refused before the search\n{run:?}"
    );
}

#[test]
fn help_works_for_every_subcommand() {
    let cases: [(&[&str], &[&str]); 7] = [
        (
            &["--help"],
            &["plan", "validate", "generate", "inspect", "bench"],
        ),
        (
            &["plan", "--help"],
            &[
                "<DOMAIN>",
                "<PROBLEM>",
                "--search",
                "--time-limit",
                "--max-expansions",
                "--output",
                "--stats-json",
                "--verbose",
                "astar-hmax",
            ],
        ),
        (
            &["validate", "--help"],
            &["<DOMAIN>", "<PROBLEM>", "<PLAN>"],
        ),
        (
            &["generate", "--help"],
            &[
                "--domain",
                "--width",
                "--height",
                "--obstacles",
                "--targets",
                "--seed",
                "--output",
                "droneworld_simple",
                "droneworld_scan",
            ],
        ),
        (&["inspect", "--help"], &["<DOMAIN>", "[PROBLEM]", "--json"]),
        (&["bench", "--help"], &["search"]),
        (
            &["bench", "search", "--help"],
            &["<DOMAIN>", "<PROBLEM>", "--search", "--engine", "--exhaust"],
        ),
    ];
    for (args, mentions) in cases {
        let run = gasp(args);
        assert_eq!(run.code, 0, "{args:?}\n{run:?}");
        assert!(run.stdout.contains("Usage: gasp"), "{args:?}\n{run:?}");
        for m in mentions {
            assert!(run.stdout.contains(m), "{args:?} lacks {m}\n{run:?}");
        }
    }
    // Every subcommand `gasp --help` lists, including any added later.
    let top = gasp(&["--help"]);
    let listed: Vec<&str> = top
        .stdout
        .split("Commands:")
        .nth(1)
        .expect("a Commands: section")
        .split("\n\n")
        .next()
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&sub| sub != "help")
        .collect();
    for sub in ["plan", "validate", "generate", "inspect", "bench"] {
        assert!(listed.contains(&sub), "{sub} not in {listed:?}");
    }
    for &sub in &listed {
        let run = gasp(&[sub, "--help"]);
        assert_eq!(run.code, 0, "{sub}\n{run:?}");
        assert!(
            run.stdout.contains(&format!("Usage: gasp {sub}")),
            "{run:?}"
        );
        let run = gasp(&["help", sub]);
        assert_eq!(run.code, 0, "{sub}\n{run:?}");
        assert!(
            run.stdout.contains(&format!("Usage: gasp {sub}")),
            "{run:?}"
        );
    }
    let run = gasp(&["--version"]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run.stdout.starts_with("gasp "), "{run:?}");
}

// ---------------------------------------------------------------------------------------------
// Planning

/// Runs `gasp generate ARGS --seed 1 -o DIR/NAME` (a `--seed` in ARGS wins) and returns the
/// path.
fn generated(dir: &TempDir, name: &str, args: &[&str]) -> PathBuf {
    let path = dir.path().join(name);
    let mut all = vec!["generate"];
    all.extend_from_slice(args);
    if !args.contains(&"--seed") {
        all.extend(["--seed", "1"]);
    }
    all.extend(["-o", p(&path)]);
    let run = gasp(&all);
    assert_eq!(run.code, 0, "{all:?}\n{run:?}");
    assert!(run.stdout.is_empty(), "{run:?}");
    path
}

/// Checks IPC plan text; returns its number of steps.
fn assert_ipc_plan(plan: &str) -> usize {
    assert!(plan.ends_with('\n'), "{plan:?}");
    let lines: Vec<&str> = plan.lines().collect();
    let (last, steps) = lines.split_last().expect("a cost line");
    assert_eq!(*last, format!("; cost = {} (unit cost)", steps.len()));
    for step in steps {
        let inner = step
            .strip_prefix('(')
            .and_then(|s| s.strip_suffix(')'))
            .unwrap_or_else(|| panic!("not `(action args)`: {step:?}"));
        for word in inner.split(' ') {
            assert!(
                word.starts_with(|c: char| c.is_ascii_lowercase())
                    && word.chars().all(|c| c.is_ascii_lowercase()
                        || c.is_ascii_digit()
                        || c == '-'
                        || c == '_'),
                "not a lower-case name: {word:?} in {step:?}"
            );
        }
    }
    steps.len()
}

/// `gasp validate` that must succeed with `steps` steps.
fn assert_valid(domain: &Path, problem: &Path, plan: &Path, steps: usize) {
    let run = gasp(&["validate", p(domain), p(problem), p(plan)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(
        run.stdout,
        format!("valid plan: {steps} step(s) reach the goal\n"),
        "{run:?}"
    );
}

#[test]
fn plan_prints_an_ipc_plan_to_stdout() {
    let dir = TempDir::new().unwrap();
    let pr = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "5"],
    );
    let run = gasp(&["plan", p(&simple()), p(&pr)]);
    assert_eq!(run.code, 0, "{run:?}");
    let steps = assert_ipc_plan(&run.stdout);
    assert!(steps > 0);
    assert!(run.stdout.starts_with("(move-"), "{run:?}");
    assert!(
        run.stderr
            .contains(&format!("gbfs-ff: solved, plan length {steps}")),
        "{run:?}"
    );
    let plan = write(&dir, "plan.txt", &run.stdout);
    assert_valid(&simple(), &pr, &plan, steps);
}

#[test]
fn plan_with_output_writes_the_same_plan_to_the_file() {
    let dir = TempDir::new().unwrap();
    let pr = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_scan", "--width", "4"],
    );
    let to_stdout = gasp(&["plan", p(&scan()), p(&pr)]);
    assert_eq!(to_stdout.code, 0, "{to_stdout:?}");
    for flag in ["-o", "--output"] {
        let out = dir.path().join(format!("plan{flag}.txt"));
        let run = gasp(&["plan", p(&scan()), p(&pr), flag, p(&out)]);
        assert_eq!(run.code, 0, "{run:?}");
        assert!(run.stdout.is_empty(), "{run:?}");
        let written = std::fs::read_to_string(&out).unwrap();
        assert_eq!(written, to_stdout.stdout);
        assert_ipc_plan(&written);
    }
    // Only the plan is left in the folder: no temporary files.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["p.pddl", "plan--output.txt", "plan-o.txt"]);
}

#[test]
fn plan_overwrites_an_existing_output_file() {
    let dir = TempDir::new().unwrap();
    let d = write(&dir, "domain.pddl", domain());
    let pr = write(&dir, "problem.pddl", problem());
    let out = write(
        &dir,
        "plan.txt",
        "old contents that are longer than the plan\n".repeat(9),
    );
    let run = gasp(&["plan", p(&d), p(&pr), "-o", p(&out)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "(put b1 t0)\n; cost = 1 (unit cost)\n"
    );
}

#[test]
fn stats_json_has_the_documented_keys() {
    let dir = TempDir::new().unwrap();
    let pr = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "4"],
    );
    let stats = dir.path().join("stats.json");
    for search in ["bfs", "gbfs-ff"] {
        let run = gasp(&[
            "plan",
            p(&simple()),
            p(&pr),
            "--search",
            search,
            "--stats-json",
            p(&stats),
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        let steps = assert_ipc_plan(&run.stdout);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        for key in [
            "solved",
            "expanded",
            "generated",
            "plan_length",
            "wall_s",
            "search",
            "engine",
        ] {
            assert!(json.get(key).is_some(), "no `{key}` in {json}");
        }
        assert_eq!(json["solved"], true, "{json}");
        assert_eq!(
            json["engine"], "compiled",
            "droneworld_simple is in domains/: {json}"
        );
        assert_eq!(json["search"], search, "{json}");
        assert_eq!(json["plan_length"].as_u64(), Some(steps as u64), "{json}");
        assert!(json["expanded"].as_u64().is_some(), "{json}");
        assert!(
            json["generated"].as_u64().unwrap() >= json["expanded"].as_u64().unwrap() - 1,
            "{json}"
        );
        assert!(json["wall_s"].as_f64().unwrap() >= 0.0, "{json}");
    }
}

#[test]
fn every_search_solves_an_8x8_problem_and_its_plan_validates() {
    let dir = TempDir::new().unwrap();
    let pr = generated(
        &dir,
        "p.pddl",
        &[
            "--domain",
            "droneworld_simple",
            "--width",
            "8",
            "--seed",
            "7",
        ],
    );
    let mut lengths = Vec::new();
    for search in ["bfs", "astar-hmax", "gbfs-hadd", "gbfs-ff"] {
        let run = gasp(&["plan", p(&simple()), p(&pr), "--search", search]);
        assert_eq!(run.code, 0, "{search}\n{run:?}");
        let steps = assert_ipc_plan(&run.stdout);
        let plan = write(&dir, &format!("{search}.txt"), &run.stdout);
        assert_valid(&simple(), &pr, &plan, steps);
        lengths.push((search, steps));
    }
    let optimal = lengths[0].1;
    assert!(optimal > 0);
    assert_eq!(lengths[1].1, optimal, "bfs and astar-hmax: {lengths:?}");
    for &(search, steps) in &lengths {
        assert!(steps >= optimal, "{search} beat bfs: {lengths:?}");
    }
}

#[test]
fn optimal_searches_agree_on_scan_problems() {
    let dir = TempDir::new().unwrap();
    for seed in ["1", "2", "3"] {
        let pr = generated(
            &dir,
            &format!("p{seed}.pddl"),
            &[
                "--domain",
                "droneworld_scan",
                "--width",
                "4",
                "--targets",
                "2",
                "--seed",
                seed,
            ],
        );
        let mut lengths = Vec::new();
        for search in ["bfs", "astar-hmax"] {
            let run = gasp(&["plan", p(&scan()), p(&pr), "--search", search]);
            assert_eq!(run.code, 0, "{run:?}");
            lengths.push(assert_ipc_plan(&run.stdout));
        }
        assert_eq!(lengths[0], lengths[1], "seed {seed}");
    }
}

/// droneworld_simple on 3 cells in a row; `cut` leaves out the link between the 2nd and the
/// 3rd cell, which makes the goal unreachable.
fn line3(cut: bool) -> String {
    let links = if cut {
        ""
    } else {
        " (east-of p_2_0 p_1_0) (west-of p_1_0 p_2_0)"
    };
    format!(
        "(define (problem line3)
  (:domain droneworld_simple_dir)
  (:objects drone - unit p_0_0 p_1_0 p_2_0 - position)
  (:init (at drone p_0_0)
    (east-of p_1_0 p_0_0) (west-of p_0_0 p_1_0){links})
  (:goal (at drone p_2_0)))
"
    )
}

#[test]
fn unsolvable_problem_exits_1_for_every_search() {
    let dir = TempDir::new().unwrap();
    let pr = write(&dir, "cut.pddl", line3(true));
    let out = dir.path().join("plan.txt");
    let stats = dir.path().join("stats.json");
    for search in ["bfs", "astar-hmax", "gbfs-hadd", "gbfs-ff"] {
        let run = gasp(&[
            "plan",
            p(&simple()),
            p(&pr),
            "--search",
            search,
            "--stats-json",
            p(&stats),
        ]);
        assert_eq!(run.code, 1, "{search}\n{run:?}");
        assert!(run.stdout.is_empty(), "{search}\n{run:?}");
        assert!(
            run.stderr.contains(&format!("{search}: no plan exists")),
            "{search}\n{run:?}"
        );
        assert_no_panic(&run);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(json["solved"], false, "{json}");
        let run = gasp(&[
            "plan",
            p(&simple()),
            p(&pr),
            "--search",
            search,
            "-o",
            p(&out),
        ]);
        assert_eq!(run.code, 1, "{run:?}");
        assert!(!out.exists(), "a plan file was written for {search}");
    }
}

#[test]
fn expansion_limit_is_no_plan_found() {
    let dir = TempDir::new().unwrap();
    let pr = write(&dir, "line.pddl", line3(false));
    let run = gasp(&[
        "plan",
        p(&simple()),
        p(&pr),
        "--search",
        "bfs",
        "--max-expansions",
        "0",
    ]);
    assert_eq!(run.code, 1, "{run:?}");
    assert!(run.stdout.is_empty(), "{run:?}");
    assert!(run.stderr.contains("expansion limit reached"), "{run:?}");
}

#[test]
fn goal_true_initially_gives_the_empty_plan() {
    let dir = TempDir::new().unwrap();
    let pr = write(
        &dir,
        "triv.pddl",
        line3(false).replace("(:goal (at drone p_2_0))", "(:goal (at drone p_0_0))"),
    );
    for search in ["bfs", "astar-hmax", "gbfs-hadd", "gbfs-ff"] {
        let run = gasp(&["plan", p(&simple()), p(&pr), "--search", search]);
        assert_eq!(run.code, 0, "{run:?}");
        assert_eq!(run.stdout, "; cost = 0 (unit cost)\n", "{search}");
    }
    let plan = write(&dir, "empty.txt", "");
    assert_valid(&simple(), &pr, &plan, 0);
}

// ---------------------------------------------------------------------------------------------
// generate -> plan -> validate

fn round_trip(domain: &Path, args: &[&str]) -> usize {
    let dir = TempDir::new().unwrap();
    let pr = generated(&dir, "p.pddl", args);
    let out = dir.path().join("plan.txt");
    let run = gasp(&["plan", p(domain), p(&pr), "-o", p(&out)]);
    assert_eq!(run.code, 0, "{args:?}\n{run:?}");
    assert!(run.stdout.is_empty(), "{run:?}");
    let steps = assert_ipc_plan(&std::fs::read_to_string(&out).unwrap());
    assert_valid(domain, &pr, &out, steps);
    steps
}

#[test]
fn round_trip_droneworld_simple() {
    for args in [
        vec!["--width", "5"],
        vec!["--width", "5", "--obstacles", "0", "--seed", "9"],
        vec!["--width", "12", "--height", "7"],
        vec!["--width", "1", "--height", "9", "--obstacles", "0"],
        vec!["--width", "20"],
        vec!["--width", "20", "--obstacles", "0.3", "--seed", "4"],
    ] {
        let mut all = vec!["--domain", "droneworld_simple"];
        all.extend(args);
        assert!(round_trip(&simple(), &all) > 0, "{all:?}");
    }
}

#[test]
fn round_trip_droneworld_scan() {
    for args in [
        vec!["--width", "5", "--targets", "1"],
        vec!["--width", "5", "--targets", "2"],
        vec!["--width", "5", "--targets", "3"],
        vec![
            "--width",
            "6",
            "--height",
            "4",
            "--targets",
            "3",
            "--seed",
            "5",
        ],
        vec!["--width", "8"],
        vec!["--width", "4", "--targets", "0"],
    ] {
        let mut all = vec!["--domain", "droneworld_scan"];
        all.extend(args);
        assert!(round_trip(&scan(), &all) > 0, "{all:?}");
    }
}

#[test]
fn generate_respects_width_and_height() {
    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_simple",
        "--width",
        "12",
        "--height",
        "7",
        "--seed",
        "1",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run.stdout.contains("(:domain droneworld_simple_dir)"));
    assert!(run.stdout.contains(" p_11_6 "), "{run:?}");
    assert!(!run.stdout.contains("p_12_"), "{run:?}");
    assert!(!run.stdout.contains("_7 "), "{run:?}");
    let rows = run
        .stdout
        .lines()
        .filter(|l| {
            l.trim_start().starts_with("p_0_") && l.trim_end_matches(')').ends_with("- position")
        })
        .count();
    assert_eq!(rows, 7);
    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_scan",
        "--width",
        "5",
        "--targets",
        "3",
        "--seed",
        "1",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run.stdout.contains("(:domain droneworld_scan)"));
    assert!(run.stdout.contains("t1 t2 t3 - unit"), "{run:?}");
    assert!(
        run.stdout
            .contains("(scanned t1) (scanned t2) (scanned t3)"),
        "{run:?}"
    );
}

#[test]
fn generate_is_deterministic_and_seeds_differ() {
    let dir = TempDir::new().unwrap();
    for domain in ["droneworld_simple", "droneworld_scan"] {
        let args = |seed: &'static str| {
            vec![
                "generate", "--domain", domain, "--width", "6", "--seed", seed,
            ]
        };
        let a = gasp(&args("42"));
        let b = gasp(&args("42"));
        let c = gasp(&args("43"));
        for run in [&a, &b, &c] {
            assert_eq!(run.code, 0, "{run:?}");
        }
        assert_eq!(
            a.stdout, b.stdout,
            "{domain}: same arguments, different text"
        );
        assert_ne!(
            a.stdout, c.stdout,
            "{domain}: seeds 42 and 43 give the same text"
        );
        let out = dir.path().join(format!("{domain}.pddl"));
        let mut with_file = args("42");
        with_file.extend(["-o", p(&out)]);
        let run = gasp(&with_file);
        assert_eq!(run.code, 0, "{run:?}");
        assert!(run.stdout.is_empty(), "{run:?}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), a.stdout);
    }
}

#[test]
fn generate_errors_exit_2() {
    for (args, message) in [
        (
            vec!["--domain", "droneworld_simple", "--width", "0"],
            "grid must have at least one column and one row, got 0x0",
        ),
        (
            vec![
                "--domain",
                "droneworld_scan",
                "--width",
                "3",
                "--height",
                "0",
            ],
            "got 3x0",
        ),
        (
            vec![
                "--domain",
                "droneworld_simple",
                "--width",
                "3",
                "--targets",
                "2",
            ],
            "droneworld_simple has no targets, but 2 were requested",
        ),
        (
            vec![
                "--domain",
                "droneworld_simple",
                "--width",
                "3",
                "--obstacles",
                "1.5",
            ],
            "obstacle fraction must be a finite number in [0, 1), got 1.5",
        ),
        (
            vec!["--domain", "droneworld_simple", "--width", "1"],
            "too few for distinct start, goal",
        ),
    ] {
        let mut all = vec!["generate", "--seed", "1"];
        all.extend(&args);
        let run = gasp(&all);
        assert_eq!(run.code, 2, "{all:?}\n{run:?}");
        assert!(run.stdout.is_empty(), "{all:?}\n{run:?}");
        assert!(run.first_stderr_line().starts_with("error: "), "{run:?}");
        assert!(run.first_stderr_line().contains(message), "{run:?}");
        assert_no_panic(&run);
    }
    // Values clap itself rejects.
    for args in [
        ["--domain", "droneworld_simple", "--width", "-3"],
        ["--domain", "droneworld_simple", "--width", "three"],
        ["--domain", "droneworld_simple", "--obstacles", "lots"],
        ["--domain", "droneworld_other", "--width", "3"],
    ] {
        let mut all = vec!["generate", "--seed", "1", "--width", "3"];
        if args[2] == "--width" {
            all.truncate(3);
        }
        all.extend(args);
        let run = gasp(&all);
        assert_eq!(run.code, 2, "{all:?}\n{run:?}");
        assert!(run.stdout.is_empty(), "{all:?}\n{run:?}");
        assert!(run.stderr.contains("error: "), "{all:?}\n{run:?}");
        assert!(
            !run.stderr.contains("cannot be used multiple times"),
            "{all:?}\n{run:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// validate

struct ValidateCase {
    dir: TempDir,
    problem: PathBuf,
}

impl ValidateCase {
    fn new() -> ValidateCase {
        let dir = TempDir::new().unwrap();
        let problem = write(&dir, "line.pddl", line3(false));
        ValidateCase { dir, problem }
    }

    fn run(&self, plan_text: &str) -> (PathBuf, Run) {
        let plan = write(&self.dir, "plan.txt", plan_text);
        let run = gasp(&["validate", p(&simple()), p(&self.problem), p(&plan)]);
        assert_no_panic(&run);
        (plan, run)
    }
}

const GOOD_PLAN: &str = "(move-east drone p_0_0 p_1_0)\n(move-east drone p_1_0 p_2_0)\n";

#[test]
fn validate_accepts_a_valid_plan() {
    let case = ValidateCase::new();
    let (_, run) = case.run(GOOD_PLAN);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(run.stdout, "valid plan: 2 step(s) reach the goal\n");
    // Upper case, comments and the cost line are accepted.
    let (_, run) = case.run(
        "; a comment\n(MOVE-EAST Drone P_0_0 p_1_0)\n  (move-east drone p_1_0 p_2_0) ; two\n; cost = 2 (unit cost)\n",
    );
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run.stdout.starts_with("valid plan"), "{run:?}");
}

#[test]
fn validate_accepts_what_plan_writes() {
    let case = ValidateCase::new();
    let run = gasp(&["plan", p(&simple()), p(&case.problem), "--search", "bfs"]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(run.stdout, format!("{GOOD_PLAN}; cost = 2 (unit cost)\n"));
    let (_, run) = case.run(&run.stdout);
    assert_eq!(run.code, 0, "{run:?}");
}

#[test]
fn validate_reports_the_first_inapplicable_step() {
    let case = ValidateCase::new();
    // Step 2 moves from p_0_0 again, but the drone is at p_1_0.
    let (plan, run) = case.run(
        "(move-east drone p_0_0 p_1_0)\n; comment\n  (move-east drone p_0_0 p_1_0)\n(move-east drone p_1_0 p_2_0)\n",
    );
    assert_eq!(run.code, 1, "{run:?}");
    let out = format!("{}{}", run.stdout, run.stderr);
    assert!(out.contains("step 2"), "{run:?}");
    assert!(out.contains("(move-east drone p_0_0 p_1_0)"), "{run:?}");
    assert!(out.contains("(at drone p_0_0)"), "{run:?}");
    assert!(run.stderr.contains(&format!("{}:3:3", p(&plan))), "{run:?}");
    assert_eq!(
        run.first_stderr_line(),
        format!(
            "error: {}:3:3: step 2 (move-east drone p_0_0 p_1_0) is not applicable: (at drone p_0_0) does not hold",
            p(&plan)
        )
    );
    assert!(
        run.stderr.contains(&format!("[{}:3:3]", p(&plan))),
        "{run:?}"
    );
}

#[test]
fn validate_reports_a_failing_static_precondition() {
    let case = ValidateCase::new();
    // There is no north-of fact at all.
    let (plan, run) = case.run("(move-north drone p_0_0 p_1_0)\n");
    assert_eq!(run.code, 1, "{run:?}");
    let out = format!("{}{}", run.stdout, run.stderr);
    assert!(out.contains("step 1"), "{run:?}");
    assert!(out.contains("(north-of p_1_0 p_0_0)"), "{run:?}");
    assert!(run.stderr.contains(&format!("{}:1:1", p(&plan))), "{run:?}");
}

#[test]
fn validate_reports_an_unmet_goal() {
    let case = ValidateCase::new();
    let (_, run) = case.run("(move-east drone p_0_0 p_1_0)\n");
    assert_eq!(run.code, 1, "{run:?}");
    let out = format!("{}{}", run.stdout, run.stderr);
    assert!(out.contains("goal"), "{run:?}");
    assert!(out.contains("(at drone p_2_0)"), "{run:?}");
    let (_, run) = case.run("");
    assert_eq!(run.code, 1, "{run:?}");
    assert!(run.stdout.contains("(at drone p_2_0)"), "{run:?}");
}

#[test]
fn validate_reports_unresolvable_steps_with_their_position() {
    let case = ValidateCase::new();
    for (plan_text, message, line, col) in [
        (
            "(move-east drone p_0_0 p_1_0)\n(fly drone p_1_0 p_2_0)\n",
            "unknown action `fly`",
            2,
            2,
        ),
        (
            "(move-east drone p_0_0)\n",
            "`move-east` takes 3 arguments but is given 2",
            1,
            1,
        ),
        (
            "(move-east drone p_0_0 p_1_0)\n(move-east drone p_1_0 p_9_9)\n",
            "unknown object or constant `p_9_9`",
            2,
            24,
        ),
        (
            "(move-east p_1_0 p_0_0 p_1_0)\n",
            "object `p_1_0` has type `position`, but `unit` is expected here",
            1,
            12,
        ),
    ] {
        let (plan, run) = case.run(plan_text);
        assert_eq!(run.code, 1, "{plan_text}\n{run:?}");
        assert_eq!(
            run.stdout,
            format!("invalid plan: {message}\n"),
            "{plan_text}\n{run:?}"
        );
        let at = format!("{}:{line}:{col}", p(&plan));
        assert!(
            run.first_stderr_line() == format!("error: {at}: {message}"),
            "expected `{at}: {message}`\n{run:?}"
        );
        assert!(run.stderr.contains(&format!("[{at}]")), "{run:?}");
    }
}

#[test]
fn validate_rejects_a_syntactically_broken_plan() {
    let case = ValidateCase::new();
    for (plan_text, line, col) in [
        ("(move-east drone p_0_0 p_1_0\n", 1, 1),
        ("(move-east drone p_0_0 p_1_0))\n", 1, 30),
        ("move-east drone p_0_0 p_1_0\n", 1, 1),
        ("(move-east ?u p_0_0 p_1_0)\n", 1, 12),
    ] {
        let (plan, run) = case.run(plan_text);
        assert_eq!(run.code, 2, "{plan_text}\n{run:?}");
        assert!(run.stdout.is_empty(), "{run:?}");
        assert!(
            run.first_stderr_line()
                .starts_with(&format!("error: {}:{line}:{col}: syntax error", p(&plan))),
            "{plan_text}\n{run:?}"
        );
    }
    let plan = write(&case.dir, "bin.txt", [0xffu8, 0x00, 0xfe]);
    let run = gasp(&["validate", p(&simple()), p(&case.problem), p(&plan)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.first_stderr_line().starts_with(&format!(
            "error: {}:1:1: the file is not valid UTF-8",
            p(&plan)
        )),
        "{run:?}"
    );
    let plan = write(&case.dir, "deep.txt", "(".repeat(100_000));
    let run = gasp(&["validate", p(&simple()), p(&case.problem), p(&plan)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(run.first_stderr_line().contains("nest deeper"), "{run:?}");
}

// ---------------------------------------------------------------------------------------------
// inspect

#[test]
fn inspect_a_domain() {
    let run = gasp(&["inspect", p(&simple())]);
    assert_eq!(run.code, 0, "{run:?}");
    for line in [
        "domain:",
        "droneworld_simple_dir",
        "move-north/3 move-south/3 move-east/3 move-west/3",
        "north-of/2 south-of/2 east-of/2 west-of/2",
        "at/2",
    ] {
        assert!(run.stdout.contains(line), "{line}\n{run:?}");
    }
    let run = gasp(&["inspect", p(&scan()), "--json"]);
    assert_eq!(run.code, 0, "{run:?}");
    let json: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(json["domain"], "droneworld_scan");
    assert_eq!(json["types"], 3);
    assert_eq!(json["constants"], 5);
    assert_eq!(json["predicates"], 8);
    assert_eq!(json["schemas"].as_array().unwrap().len(), 20);
    assert_eq!(
        json["fluent_predicates"],
        serde_json::json!(["at/2", "drone-to/1", "scanned/1"])
    );
    assert_eq!(
        json["static_predicates"],
        serde_json::json!([
            "safe-at/1",
            "adjacent-north/2",
            "adjacent-south/2",
            "adjacent-east/2",
            "adjacent-west/2"
        ])
    );
    assert!(json.get("objects").is_none(), "{json}");
}

#[test]
fn inspect_a_problem_as_json() {
    let dir = TempDir::new().unwrap();
    let pr = generated(
        &dir,
        "p.pddl",
        &[
            "--domain",
            "droneworld_simple",
            "--width",
            "3",
            "--obstacles",
            "0",
        ],
    );
    let run = gasp(&["inspect", p(&simple()), p(&pr), "--json"]);
    assert_eq!(run.code, 0, "{run:?}");
    let json: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    // 3x3 free cells: 12 undirected neighbour pairs, 24 directed ones.
    assert_eq!(json["domain"], "droneworld_simple_dir");
    assert_eq!(json["objects"], 10, "drone + 9 cells");
    assert_eq!(
        json["init_atoms"], 25,
        "(at drone START) + 24 adjacency facts"
    );
    assert_eq!(json["static_atoms"], 24);
    assert_eq!(json["goal_literals"], 1);
    assert_eq!(json["fluent_atoms"], 9, "(at drone p) for each cell");
    assert_eq!(json["ground_actions"], 24, "one move per directed pair");
    assert_eq!(json["goal_reachable_in_relaxation"], true);
    assert_eq!(json["predicates"], 5);
    assert_eq!(json["types"], 2);
    assert_eq!(json["constants"], 0);

    // The hand-made cut line: 2 links, the goal cell is out of reach.
    let cut = write(&dir, "cut.pddl", line3(true));
    let run = gasp(&["inspect", p(&simple()), p(&cut), "--json"]);
    assert_eq!(run.code, 0, "{run:?}");
    let json: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(json["problem"], "line3");
    assert_eq!(json["objects"], 4);
    assert_eq!(json["init_atoms"], 3);
    assert_eq!(json["ground_actions"], 2);
    assert_eq!(json["goal_reachable_in_relaxation"], false);

    // Without --json: one `key: value` line each.
    let run = gasp(&["inspect", p(&simple()), p(&pr)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run
        .stdout
        .lines()
        .any(|l| l.starts_with("ground actions:") && l.split_whitespace().last() == Some("24")));
}

/// Shortening alone: plan neighbourhood graph search, which would shorten the plan too, is
/// off.
#[test]
fn plans_are_shortened_and_still_validate() {
    let dir = TempDir::new().unwrap();
    let problem = generated(
        &dir,
        "scan.pddl",
        &[
            "--domain",
            "droneworld_scan",
            "--width",
            "20",
            "--targets",
            "3",
            "--seed",
            "4",
        ],
    );
    let mut lengths = Vec::new();
    for depth in ["0", "3"] {
        let plan = dir.path().join(format!("plan{depth}"));
        let stats = dir.path().join(format!("stats{depth}.json"));
        let run = gasp(&[
            "plan",
            p(&scan()),
            p(&problem),
            "--shorten",
            depth,
            "--neighbourhood",
            "0",
            "-o",
            p(&plan),
            "--stats-json",
            p(&stats),
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let (final_len, found) = (
            json["plan_length"].as_u64().unwrap(),
            json["plan_length_found"].as_u64().unwrap(),
        );
        let validated = gasp(&["validate", p(&scan()), p(&problem), p(&plan)]);
        assert_eq!(validated.code, 0, "{validated:?}");
        assert_eq!(
            validated.stdout,
            format!("valid plan: {final_len} step(s) reach the goal\n")
        );
        lengths.push((found, final_len));
    }
    assert_eq!(
        lengths[0].0, lengths[0].1,
        "depth 0 leaves the plan as found"
    );
    assert_eq!(
        lengths[1].0, lengths[0].0,
        "shortening does not change the search"
    );
    assert!(
        lengths[1].1 < lengths[1].0,
        "this plan has detours to cut: {lengths:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Engines

/// Runs `gasp plan` with `extra` arguments and returns (run, stats JSON).
fn plan_with(domain: &Path, problem: &Path, extra: &[&str]) -> (Run, serde_json::Value) {
    let dir = TempDir::new().unwrap();
    let stats = dir.path().join("stats.json");
    let plan = dir.path().join("plan");
    let mut args = vec![
        "plan",
        p(domain),
        p(problem),
        "-o",
        p(&plan),
        "--stats-json",
        p(&stats),
    ];
    args.extend_from_slice(extra);
    let run = gasp(&args);
    let json = std::fs::read_to_string(&stats)
        .map(|t| serde_json::from_str(&t).unwrap())
        .unwrap_or_default();
    if run.code == 0 {
        let validated = gasp(&["validate", p(domain), p(problem), p(&plan)]);
        assert_eq!(validated.code, 0, "{validated:?}");
    }
    (run, json)
}

#[test]
fn compiled_and_interpreted_engines_give_the_same_optimal_plan_length() {
    let dir = TempDir::new().unwrap();
    for (domain, args) in [
        (
            simple(),
            vec!["--domain", "droneworld_simple", "--width", "9"],
        ),
        (
            scan(),
            vec![
                "--domain",
                "droneworld_scan",
                "--width",
                "7",
                "--targets",
                "2",
            ],
        ),
    ] {
        let problem = generated(&dir, "p.pddl", &args);
        let (run_c, compiled) = plan_with(&domain, &problem, &["--search", "bfs"]);
        let (run_i, interpreted) = plan_with(
            &domain,
            &problem,
            &["--search", "bfs", "--engine", "interpreted"],
        );
        assert_eq!((run_c.code, run_i.code), (0, 0), "{run_c:?}\n{run_i:?}");
        assert_eq!(
            (compiled["engine"].as_str(), interpreted["engine"].as_str()),
            (Some("compiled"), Some("interpreted"))
        );
        assert_eq!(compiled["plan_length"], interpreted["plan_length"]);
        let reachable = |engine: &str| {
            let run = gasp(&[
                "bench",
                "search",
                p(&domain),
                p(&problem),
                "--search",
                "bfs",
                "--exhaust",
                "--engine",
                engine,
            ]);
            assert_eq!(run.code, 0, "{run:?}");
            let json: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
            assert_eq!(json["engine"], engine);
            (
                json["states"].as_u64().unwrap(),
                json["generated"].as_u64().unwrap(),
            )
        };
        assert_eq!(
            reachable("compiled"),
            reachable("interpreted"),
            "the same reachable space"
        );
        assert!(
            compiled["state_bytes"].as_u64() <= interpreted["state_bytes"].as_u64(),
            "packed states are no larger"
        );
        let (run, ff) = plan_with(
            &domain,
            &problem,
            &["--search", "gbfs-ff", "--engine", "compiled"],
        );
        assert_eq!(
            (run.code, ff["engine"].as_str()),
            (0, Some("compiled")),
            "{run:?}"
        );
    }
}

#[test]
fn a_same_named_domain_with_another_structure_runs_interpreted() {
    let dir = TempDir::new().unwrap();
    let text = std::fs::read_to_string(simple()).unwrap().replace(
        "(and (at ?u ?from) (north-of ?to ?from))",
        "(and (north-of ?to ?from) (at ?u ?from))",
    );
    let domain = write(&dir, "renamed.pddl", text);
    let problem = generated(
        &dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "5"],
    );
    let (run, json) = plan_with(&domain, &problem, &["-v"]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(json["engine"], "interpreted");
    let why = json["engine_fallback"].as_str().unwrap();
    assert!(
        why.contains("name of a compiled domain but not its structure"),
        "{why}"
    );
    assert!(
        run.stderr
            .contains("engine interpreted (domain `droneworld_simple_dir` has the name"),
        "{run:?}"
    );
    let (run, _) = plan_with(&domain, &problem, &["--engine", "compiled"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr
            .contains("--engine compiled: domain `droneworld_simple_dir`"),
        "{run:?}"
    );
}

#[test]
fn a_problem_breaking_the_packing_invariant_runs_interpreted() {
    let dir = TempDir::new().unwrap();
    let problem = write(
        &dir,
        "two.pddl",
        "(define (problem two) (:domain droneworld_simple_dir)
           (:objects drone - unit p_0_0 p_1_0 - position)
           (:init (at drone p_0_0) (at drone p_1_0) (east-of p_1_0 p_0_0) (west-of p_0_0 p_1_0))
           (:goal (at drone p_1_0)))",
    );
    let (run, json) = plan_with(&simple(), &problem, &[]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(json["engine"], "interpreted");
    let why = json["engine_fallback"].as_str().unwrap();
    assert!(
        why.contains("exactly one `at` atom per group") && why.contains("second atom in :init"),
        "{why}"
    );
}

#[test]
fn corpus_problems_of_a_compiled_domain_run_compiled() {
    let dir = common::shared().join("pddl/ipc/blocks");
    let (run, json) = plan_with(
        &dir.join("domain.pddl"),
        &dir.join("probBLOCKS-9-2.pddl"),
        &["--search", "gbfs-ff"],
    );
    assert_eq!(
        (run.code, json["engine"].as_str()),
        (0, Some("compiled")),
        "{run:?}"
    );
}

#[test]
fn compile_prints_the_generated_module() {
    let run = gasp(&["compile", p(&simple())]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(
        run.stdout
            .starts_with("// @generated by gasp-compiler from "),
        "{run:?}"
    );
    assert!(run.stdout.contains("pub fn succ_move_north"), "{run:?}");
    assert!(run.stdout.contains("/// (:action move-north"), "{run:?}");
    let dir = TempDir::new().unwrap();
    let bad = write(
        &dir,
        "bad.pddl",
        "(define (domain d) (:predicates (p)) (:action a :effect (q)))",
    );
    let run = gasp(&["compile", p(&bad)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.first_stderr_line()
            .contains("bad.pddl:1:58: unknown predicate `q`"),
        "{run:?}"
    );
}

#[test]
fn a_closed_output_pipe_ends_quietly() {
    let script = format!(
        "'{GASP}' compile '{}' | head -c 10 > /dev/null",
        p(&simple())
    );
    let out = Command::new("sh").arg("-c").arg(&script).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// 8,200 blocks need 8200^2 bits for `on` alone, more than a compiled state may have: the
/// compiled engine refuses it with the reason (the interpreted one would ground 67M actions).
#[test]
fn a_problem_too_large_for_compiled_states_is_refused() {
    let dir = TempDir::new().unwrap();
    let n = 8200;
    let objects: Vec<String> = (0..n).map(|i| format!("b{i}")).collect();
    let init: Vec<String> = (0..n)
        .map(|i| format!("(ontable b{i}) (clear b{i})"))
        .collect();
    let problem = write(
        &dir,
        "big.pddl",
        format!(
            "(define (problem big) (:domain blocks) (:objects {}) (:init (handempty) {}) (:goal (on b0 b1)))",
            objects.join(" "),
            init.join(" ")
        ),
    );
    let domain = domain_file("blocksworld.pddl");
    let run = gasp(&["plan", p(&domain), p(&problem), "--engine", "compiled"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr
            .contains("too large for the compiled engine: more than 67108864 state bits"),
        "{run:?}"
    );
}

fn bench_json(args: &[&str]) -> (Run, serde_json::Value) {
    let run = gasp(args);
    let json = serde_json::from_str(run.stdout.trim()).unwrap_or(serde_json::Value::Null);
    (run, json)
}

/// PPO forward + backward passes on a small batch: sizes as generated, the chunks cut by
/// states and by edges, and the same loss and gradient norm with one thread as with two.
#[test]
fn bench_memory_reports_the_batch_and_is_thread_count_independent() {
    let args = |threads: &'static str| {
        vec![
            "bench",
            "memory",
            "--width",
            "4",
            "--batch",
            "6",
            "--hidden",
            "8",
            "--chunk-edges",
            "60",
            "--threads",
            threads,
        ]
    };
    let (run, one) = bench_json(&args("1"));
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(one["nodes"], 6 * 17, "16 cells and the drone per state");
    assert_eq!(one["mode"], "sparse");
    assert!(one["chunks"].as_u64().unwrap() > 1, "{one}");
    for key in [
        "edges",
        "peak_rss_mb",
        "wall_s",
        "first_s",
        "states_per_s",
        "loss",
        "grad_norm",
        "params",
    ] {
        assert!(one[key].is_number(), "{key}: {one}");
    }
    let (_, two) = bench_json(&args("2"));
    assert_eq!(one["loss"], two["loss"]);
    assert_eq!(one["grad_norm"], two["grad_norm"]);
    let (run, by_states) = bench_json(&[
        "bench",
        "memory",
        "--width",
        "4",
        "--batch",
        "6",
        "--hidden",
        "8",
        "--chunk-states",
        "4",
        "--repeats",
        "2",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(by_states["chunks"], 2, "{by_states}");
    assert_eq!(by_states["repeats"], 2, "{by_states}");
    let (run, full) = bench_json(&[
        "bench", "memory", "--mode", "full", "--width", "3", "--batch", "2", "--hidden", "4",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(
        full["edges"],
        2 * 10 * 10,
        "every ordered pair of 10 objects"
    );
}

#[test]
fn bench_memory_refuses_what_would_not_fit_and_bad_sizes() {
    let run = gasp(&[
        "bench",
        "memory",
        "--width",
        "20",
        "--batch",
        "20",
        "--hidden",
        "512",
        "--max-memory",
        "64M",
    ]);
    assert_eq!(run.code, 1, "{run:?}");
    let line: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
    assert_eq!(line["fits"], false, "{run:?}");
    assert!(line["estimated_gb"].as_f64().unwrap() > 0.0625, "{run:?}");
    assert!(
        run.stderr.contains(
            "a batch of 20 states, each a sparse graph of 401 nodes and up to 1522 edges, in \
             chunks of 10 run"
        ),
        "{run:?}"
    );
    let run = gasp(&["bench", "memory", "--batch", "0"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr.contains(
            "invalid value '0' for '--batch <BATCH>': must be a whole number of at least 1"
        ),
        "{run:?}"
    );
}

/// Issue 20: a pass count of 2^64 - 1 made `bench memory` reserve room for as many pass times
/// and panic with "capacity overflow"; it is refused as an argument, before any work.
#[test]
fn bench_memory_refuses_a_pass_count_beyond_its_bound() {
    for repeats in ["18446744073709551615", "1000001"] {
        let run = gasp(&[
            "bench",
            "memory",
            "--width",
            "10",
            "--batch",
            "4",
            "--repeats",
            repeats,
        ]);
        assert_eq!(run.code, 2, "{run:?}");
        assert!(
            run.stderr.contains(&format!(
                "invalid value '{repeats}' for '--repeats <REPEATS>': must be a whole number \
                 from 1 to 1000000"
            )),
            "{run:?}"
        );
        assert!(!run.stderr.contains("panicked"), "{run:?}");
        assert!(run.stdout.is_empty(), "{run:?}");
    }
}

#[test]
fn bench_forward_times_one_state() {
    let (run, json) = bench_json(&[
        "bench",
        "forward",
        "--width",
        "5",
        "--hidden",
        "8",
        "--repeats",
        "3",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(json["nodes"], 26);
    assert!(json["forward_ms"].as_f64().unwrap() > 0.0);
    assert!(json["infer_ms"].as_f64().unwrap() > 0.0);
    assert!(json["actions"].as_u64().unwrap() >= 1);
}

/// `gasp model init` writes a checkpoint whose weights file follows the safetensors format
/// (an 8-byte little-endian header length, a JSON header of dtype, shape and data offsets,
/// row-major little-endian data), and `gasp model info --domain` accepts it for its domain.
#[test]
fn model_init_writes_a_safetensors_checkpoint_that_fits_its_domain() {
    let dir = TempDir::new().unwrap();
    let stem = dir.path().join("policy");
    let run = gasp(&["model", "init", p(&scan()), "-o", p(&stem), "--hidden", "8"]);
    assert_eq!(run.code, 0, "{run:?}");
    let bytes = std::fs::read(dir.path().join("policy.safetensors")).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let w = &header["block0.edge.w_src"];
    assert_eq!(w["dtype"], "F32");
    assert_eq!(
        w["shape"],
        serde_json::json!([8, 41]),
        "(out, in): 41 node features"
    );
    let offsets = w["data_offsets"].as_array().unwrap();
    let size = offsets[1].as_u64().unwrap() - offsets[0].as_u64().unwrap();
    assert_eq!(size, 8 * 41 * 4);
    let tensors = header
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| *k != "__metadata__")
        .count();
    assert_eq!(tensors, 57);
    assert!(header["action.w_constants"].is_object());
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("policy.json")).unwrap())
            .unwrap();
    assert_eq!(meta["domain"], "droneworld_scan");
    assert_eq!(meta["features"]["node"][4], "const:drone");
    assert_eq!(meta["features"]["node"][9], "drone-to");
    assert_eq!(meta["model"]["hidden"], 8);

    let (run, info) = bench_json(&["model", "info", p(&stem), "--domain", p(&scan())]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(info["tensors"], 57);
    assert_eq!(info["widths"]["node"], 41);
    let (run, bare) = bench_json(&["model", "info", p(&stem)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(
        bare["tensors"], 57,
        "the constants counted from the feature names"
    );
}

/// A checkpoint is refused by a domain of another structure; one written before checkpoints
/// recorded their domain reads a domain only with its sidecar, and without it is refused by
/// its layout; a damaged or missing file is named.
#[test]
fn a_checkpoint_is_refused_by_another_domain_or_layout() {
    let dir = TempDir::new().unwrap();
    let stem = dir.path().join("policy");
    let run = gasp(&["model", "init", p(&scan()), "-o", p(&stem), "--hidden", "4"]);
    assert_eq!(run.code, 0, "{run:?}");
    let check = |domain: &Path, expected: &str| {
        let run = gasp(&["model", "info", p(&stem), "--domain", p(domain)]);
        assert_eq!(run.code, 2, "{run:?}");
        assert!(run.stderr.contains(expected), "{run:?}");
    };
    check(
        &simple(),
        "policy.json: the checkpoint was trained on a domain of another structure: the \
         checkpoint's domain declares type `direction`, which this domain does not",
    );
    let json = dir.path().join("policy.json");
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in ["trained_on", "checksum"] {
        old.as_object_mut().unwrap().remove(key);
    }
    std::fs::write(&json, serde_json::to_string_pretty(&old).unwrap()).unwrap();
    let fits = gasp(&["model", "info", p(&stem), "--domain", p(&scan())]);
    assert_eq!(fits.code, 0, "{fits:?}");
    let bare = write(&dir, "scan.pddl", std::fs::read(scan()).unwrap());
    check(
        &bare,
        "node features differ from this domain's: 14 here, 41 in the checkpoint; the first \
         difference is at column 14: `(none)` here, `x` there",
    );
    let weights = dir.path().join("policy.safetensors");
    let bytes = std::fs::read(&weights).unwrap();
    std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();
    check(&scan(), "invalid weights file");
    std::fs::remove_file(dir.path().join("policy.json")).unwrap();
    check(&scan(), "policy.json: No such file or directory");
}

#[test]
fn a_bad_sidecar_is_reported_at_its_line() {
    let dir = TempDir::new().unwrap();
    let domain = write(&dir, "scan.pddl", std::fs::read(scan()).unwrap());
    write(
        &dir,
        "scan.toml",
        "[[step]]\npredicate = \"adjacent-up\"\nfrom = 0\nto = 1\ndx = 0\ndy = 1\n",
    );
    let run = gasp(&["model", "init", p(&domain), "-o", p(&dir.path().join("x"))]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr
            .contains("scan.toml:2:13: unknown predicate `adjacent-up`"),
        "{run:?}"
    );
}

#[test]
fn bench_forward_refuses_a_graph_beyond_its_memory_budget() {
    let run = gasp(&[
        "bench",
        "forward",
        "--mode",
        "full",
        "--width",
        "30",
        "--hidden",
        "8",
        "--max-memory",
        "64M",
    ]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr
            .contains("a full graph of 901 nodes and 811801 edges needs about"),
        "{run:?}"
    );
}

#[test]
fn generated_blocksworld_problems_plan_and_validate_and_wrong_flags_are_refused() {
    let dir = TempDir::new().unwrap();
    let domain = domain_file("blocksworld.pddl");
    for (blocks, seed) in [("2", "1"), ("8", "2"), ("20", "3")] {
        let problem = generated(
            &dir,
            &format!("b{blocks}.pddl"),
            &[
                "--domain",
                "blocksworld",
                "--blocks",
                blocks,
                "--seed",
                seed,
            ],
        );
        let again = gasp(&[
            "generate",
            "--domain",
            "blocksworld",
            "--blocks",
            blocks,
            "--seed",
            seed,
        ]);
        assert_eq!(again.stdout, std::fs::read_to_string(&problem).unwrap());
        let plan = dir.path().join(format!("b{blocks}.plan"));
        let run = gasp(&["plan", p(&domain), p(&problem), "-o", p(&plan), "-v"]);
        assert_eq!(run.code, 0, "{run:?}");
        assert!(run.stderr.starts_with("engine compiled;"), "{run:?}");
        let run = gasp(&["validate", p(&domain), p(&problem), p(&plan)]);
        assert_eq!(run.code, 0, "{run:?}");
    }
    for (args, expected) in [
        (
            &["--domain", "blocksworld", "--seed", "1"][..],
            "error: blocksworld needs --blocks N",
        ),
        (
            &["--domain", "blocksworld", "--blocks", "1", "--seed", "1"][..],
            "error: a blocksworld problem needs at least 2 blocks (one can only stand on the table), got 1",
        ),
        (
            &["--domain", "blocksworld", "--blocks", "4", "--width", "3", "--seed", "1"][..],
            "error: --width does not apply to blocksworld",
        ),
        (
            &["--domain", "droneworld_scan", "--blocks", "4", "--seed", "1"][..],
            "error: --blocks does not apply to droneworld_scan",
        ),
        (
            &["--domain", "droneworld_simple", "--seed", "1"][..],
            "error: droneworld_simple_dir needs --width W",
        ),
    ] {
        let run = gasp(&[&["generate"][..], args].concat());
        assert_eq!(run.code, 2, "{args:?}: {run:?}");
        assert_eq!(run.first_stderr_line(), expected, "{run:?}");
        assert!(run.stdout.is_empty(), "{run:?}");
    }
}

/// A problem whose `:init` puts a unit in two places breaks the invariant that packs `at`:
/// the interpreted engine keeps `at` as bits, still solves the problem, and says why in the
/// stats JSON and under `--verbose`; with one place per unit, `at` is packed.
#[test]
fn a_problem_breaking_a_packed_invariant_runs_unpacked_and_says_why() {
    let dir = TempDir::new().unwrap();
    let domain = write(
        &dir,
        "line.pddl",
        "(define (domain line) (:predicates (at ?u ?c) (next ?a ?b))
           (:action go :parameters (?u ?a ?b) :precondition (and (at ?u ?a) (next ?a ?b))
            :effect (and (not (at ?u ?a)) (at ?u ?b))))",
    );
    let problem = |init: &str| {
        format!(
            "(define (problem p) (:domain line) (:objects r c0 c1 c2)
               (:init (next c0 c1) (next c1 c2) {init}) (:goal (at r c2)))"
        )
    };
    let stats = dir.path().join("stats.json");
    let plan = |init: &str| {
        let path = write(&dir, "p.pddl", problem(init));
        let run = gasp(&[
            "plan",
            p(&domain),
            p(&path),
            "--engine",
            "interpreted",
            "--verbose",
            "--stats-json",
            p(&stats),
        ]);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (run, json["packing"].clone())
    };
    let (run, packing) = plan("(at r c0) (at r c1)");
    assert_eq!(run.code, 0, "{run:?}");
    let reason =
        "`at` grouped by argument 1 is not an invariant: :init holds (at r c0) and (at r c1)";
    assert_eq!(packing["unpacked"], serde_json::json!([reason]));
    assert_eq!(packing["fields"], 0);
    assert!(
        run.stderr.contains(&format!("unpacked: {reason}")),
        "{run:?}"
    );
    let (run, packing) = plan("(at r c0)");
    assert_eq!(run.code, 0, "{run:?}");
    assert_eq!(packing["unpacked"], serde_json::json!([]));
    assert_eq!(packing["fields"], 1);
    assert!(!run.stderr.contains("unpacked:"), "{run:?}");
}
