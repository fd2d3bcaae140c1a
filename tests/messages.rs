//! What the `gasp` binary says about bad input, end to end: the `error: FILE:LINE:COL:` line
//! and miette's snippet name the same place (whatever the line ends or the encoding), quoted
//! names and texts are cut to excerpts so that the output stays small, and each message says
//! what is allowed.

mod common;

use std::path::PathBuf;

use common::run::{gasp, Run};
use tempfile::TempDir;

/// A small typed STRIPS domain, solved for [`PROBLEM`] by `(put b1 t0)`.
const DOMAIN: &str = "(define (domain blocks)
  (:requirements :strips :typing)
  (:types block table)
  (:constants t0 - table)
  (:predicates (on ?b - block ?t - table) (clear ?b - block))
  (:action put
    :parameters (?b - block ?t - table)
    :precondition (clear ?b)
    :effect (on ?b ?t)))
";

const PROBLEM: &str = "(define (problem p1)
  (:domain blocks)
  (:objects b1 b2 - block)
  (:init (clear b1))
  (:goal (on b1 t0)))
";

/// `text` with `from` (which it must contain) replaced by `to`, once.
fn with(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

/// A name of one mebibyte.
fn huge(prefix: &str) -> String {
    format!("{prefix}{}", "x".repeat(1 << 20))
}

/// Which file of a [`Case`] the diagnostic is about.
#[derive(Clone, Copy)]
enum Bad {
    Domain,
    Problem,
    Plan,
}

/// The files of one run: with a plan, `gasp validate`, without, `gasp plan`.
struct Case {
    domain: Vec<u8>,
    problem: Vec<u8>,
    plan: Option<Vec<u8>>,
}

impl Case {
    fn domain(domain: impl Into<Vec<u8>>) -> Case {
        Case {
            domain: domain.into(),
            problem: PROBLEM.into(),
            plan: None,
        }
    }

    fn problem(problem: impl Into<Vec<u8>>) -> Case {
        Case {
            domain: DOMAIN.into(),
            problem: problem.into(),
            plan: None,
        }
    }

    fn plan(plan: impl Into<Vec<u8>>) -> Case {
        Case {
            domain: DOMAIN.into(),
            problem: PROBLEM.into(),
            plan: Some(plan.into()),
        }
    }

    fn with_problem(mut self, problem: impl Into<Vec<u8>>) -> Case {
        self.problem = problem.into();
        self
    }

    fn run(&self) -> (TempDir, Vec<PathBuf>, Run) {
        let dir = TempDir::new().unwrap();
        let mut files = vec![
            ("domain.pddl", &self.domain),
            ("problem.pddl", &self.problem),
        ];
        if let Some(plan) = &self.plan {
            files.push(("plan.txt", plan));
        }
        let paths: Vec<PathBuf> = files
            .iter()
            .map(|(name, bytes)| {
                let path = dir.path().join(name);
                std::fs::write(&path, bytes).unwrap();
                path
            })
            .collect();
        let command = if self.plan.is_some() {
            "validate"
        } else {
            "plan"
        };
        let mut args = vec![PathBuf::from(command)];
        args.extend(paths.iter().cloned());
        let run = gasp(&args);
        (dir, paths, run)
    }
}

/// Runs `case` and expects exit code `code` and a diagnostic about the `bad` file at
/// `line:col` whose first line contains `message`: the same place in the `error:` line and
/// in miette's snippet header, a few KB of output at most, no carriage return, no panic.
/// Returns the run for checks of the label.
fn check(case: Case, bad: Bad, code: i32, message: &str, line: usize, col: usize) -> Run {
    let (_dir, paths, run) = case.run();
    let file = &paths[bad as usize];
    let at = format!("{}:{line}:{col}", file.display());
    assert_eq!(run.code, code, "{run:?}");
    assert!(!run.stderr.contains("panicked"), "{run:?}");
    let first = run.stderr.lines().next().unwrap_or("");
    assert!(
        first.starts_with(&format!("error: {at}: ")),
        "expected {at}\n{run:?}"
    );
    assert!(first.contains(message), "expected `{message}`\n{run:?}");
    assert!(
        run.stderr.contains(&format!("[{at}]")),
        "snippet header\n{run:?}"
    );
    assert!(!run.stderr.contains('\r'), "{run:?}");
    assert!(
        run.stderr.len() < 4096,
        "{} bytes on stderr",
        run.stderr.len()
    );
    assert!(
        run.stdout.len() < 1024,
        "{} bytes on stdout",
        run.stdout.len()
    );
    run
}

/// Runs `case` and expects it to succeed.
fn check_ok(case: Case) {
    let (_dir, _, run) = case.run();
    assert_eq!(run.code, 0, "{run:?}");
}

// --- 10: output is bounded ---------------------------------------------------------------------

/// The excerpt of a huge name as messages quote it: 60 characters, then its length.
fn cut(name: &str) -> String {
    format!("{}… ({} bytes)", &name[..60], name.len())
}

#[test]
fn a_huge_predicate_name_in_a_domain_is_quoted_as_an_excerpt() {
    let name = huge("clear");
    let d = with(DOMAIN, "(clear ?b)\n", &format!("({name} ?b)\n"));
    let run = check(
        Case::domain(d),
        Bad::Domain,
        2,
        &format!("unknown predicate `{}`", cut(&name)),
        8,
        20,
    );
    assert!(run.stderr.contains("╰── not declared"), "{run:?}");
}

#[test]
fn a_huge_type_name_is_quoted_as_an_excerpt_in_expected_and_found() {
    let ty = huge("big");
    let d = with(
        DOMAIN,
        "(:types block table)",
        &format!("(:types block table {ty})"),
    );
    let p = with(PROBLEM, "b1 b2 - block", &format!("b1 - {ty} b2 - block"));
    let run = check(
        Case::domain(d).with_problem(p),
        Bad::Problem,
        2,
        &format!(
            "object `b1` has type `{}`, but `block` is expected",
            cut(&ty)
        ),
        4,
        17,
    );
    assert!(run.stderr.contains("╰── expected `block`"), "{run:?}");
}

#[test]
fn a_huge_domain_name_is_quoted_as_an_excerpt() {
    let name = huge("blocks");
    let d = with(DOMAIN, "(domain blocks)", &format!("(domain {name})"));
    let run = check(
        Case::domain(d),
        Bad::Problem,
        2,
        &format!("defines `{}`", cut(&name)),
        2,
        12,
    );
    assert!(run
        .stderr
        .contains(&format!("╰── expected `{}`", cut(&name))));
}

#[test]
fn a_huge_object_name_in_a_problem_is_quoted_as_an_excerpt() {
    let name = huge("b");
    let p = with(PROBLEM, "(clear b1)", &format!("(clear {name})"));
    check(
        Case::problem(p),
        Bad::Problem,
        2,
        &format!("unknown object or constant `{}`", cut(&name)),
        4,
        17,
    );
}

#[test]
fn a_huge_token_in_a_syntax_error_is_quoted_as_an_excerpt() {
    let token = huge("junk");
    let d = with(DOMAIN, "(:types", &format!("{token} (:types"));
    let run = check(Case::domain(d), Bad::Domain, 2, "syntax error", 3, 3);
    assert!(
        run.stderr.contains(&format!("found `{}`", cut(&token))),
        "{run:?}"
    );
}

#[test]
fn a_huge_action_name_in_a_plan_is_quoted_as_an_excerpt() {
    let name = huge("put");
    check(
        Case::plan(format!("({name} b1 t0)\n")),
        Bad::Plan,
        1,
        &format!("unknown action `{}`", cut(&name)),
        1,
        2,
    );
}

#[test]
fn a_failing_step_with_a_huge_object_name_is_quoted_as_an_excerpt() {
    let name = huge("b");
    let p = with(PROBLEM, "b1 b2 - block", &format!("b1 {name} - block"));
    let step = format!("(put {name} t0)");
    let run = check(
        Case::plan(format!("{step}\n")).with_problem(p),
        Bad::Plan,
        1,
        &format!(
            "step 1 {} is not applicable: {} does not hold",
            cut(&step),
            cut(&format!("(clear {name})"))
        ),
        1,
        1,
    );
    assert!(run.stdout.starts_with("invalid plan: step 1"), "{run:?}");
}

#[test]
fn a_goal_of_many_atoms_lists_the_first_unsatisfied_ones() {
    let objects: Vec<String> = (0..5000).map(|i| format!("b{i}")).collect();
    let goal: Vec<String> = objects.iter().map(|o| format!("(on {o} t0)")).collect();
    let p = format!(
        "(define (problem p1) (:domain blocks) (:objects {} - block) (:init) (:goal (and {})))",
        objects.join(" "),
        goal.join(" ")
    );
    let run = check(
        Case::plan("").with_problem(p),
        Bad::Plan,
        1,
        "(on b0 t0) (on b1 t0)",
        1,
        1,
    );
    assert!(
        run.stdout.contains("(on b9 t0) and 4990 more unsatisfied"),
        "{run:?}"
    );
}

#[test]
fn a_huge_predicate_name_in_a_sidecar_is_quoted_as_an_excerpt() {
    let dir = TempDir::new().unwrap();
    let domain = dir.path().join("domain.pddl");
    std::fs::write(&domain, DOMAIN).unwrap();
    let name = huge("adjacent");
    let sidecar = format!("[[step]]\npredicate = \"{name}\"\nfrom = 0\nto = 1\ndx = 0\ndy = 1\n");
    std::fs::write(dir.path().join("domain.toml"), sidecar).unwrap();
    let out = dir.path().join("policy");
    let run = gasp(&[
        "model".as_ref(),
        "init".as_ref(),
        domain.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(run.code, 2, "{run:?}");
    let message = format!(
        "domain.toml:2:13: unknown predicate `{}` in the sidecar of domain `blocks`",
        cut(&name)
    );
    assert!(
        run.stderr.lines().next().unwrap().ends_with(&message),
        "{run:?}"
    );
    assert!(
        run.stderr.len() < 4096,
        "{} bytes on stderr",
        run.stderr.len()
    );
}

// --- 11: one place for the header and the snippet ------------------------------------------

#[test]
fn cr_only_line_ends_are_line_ends() {
    let d = with(DOMAIN, "(clear ?b)\n", "(clearr ?b)\n").replace('\n', "\r");
    check(
        Case::domain(d),
        Bad::Domain,
        2,
        "unknown predicate `clearr`",
        8,
        20,
    );
    let commented = format!("; a comment\r{}", DOMAIN.replace('\n', "\r"));
    check_ok(Case::domain(commented).with_problem(PROBLEM.replace('\n', "\r")));
}

#[test]
fn crlf_line_ends_are_line_ends() {
    let d = with(DOMAIN, "(clear ?b)\n", "(clearr ?b)\n").replace('\n', "\r\n");
    check(
        Case::domain(d),
        Bad::Domain,
        2,
        "unknown predicate `clearr`",
        8,
        20,
    );
    let p = with(PROBLEM, "(clear b1)", "(clear b9)").replace('\n', "\r\n");
    check(Case::problem(p), Bad::Problem, 2, "unknown object", 4, 17);
    check(
        Case::plan("(put b1 t0)\r\n(put b9 t0)\r\n"),
        Bad::Plan,
        1,
        "`b9`",
        2,
        6,
    );
}

#[test]
fn columns_count_characters_after_non_ascii_text() {
    let d = "; h\u{e9}llo w\u{f6}rld";
    check(Case::domain(d), Bad::Domain, 2, "expected a domain", 1, 14);
}

#[test]
fn invalid_utf8_is_reported_at_its_first_bad_byte() {
    let mut d = with(DOMAIN, "(clear ?b)\n", "(clear ?b) ; h\u{e9}llo #\n").into_bytes();
    let at = d.iter().position(|&b| b == b'#').unwrap();
    d[at] = 0xff;
    let run = check(Case::domain(d), Bad::Domain, 2, "not valid UTF-8", 8, 38);
    assert!(run.stderr.contains(&format!("offset {at}")), "{run:?}");
    let mut plan = b"(put b1 t0)\r\n(put b\xe4".to_vec();
    plan.extend(b" t0)\r\n");
    check(Case::plan(plan), Bad::Plan, 2, "not valid UTF-8", 2, 7);
}

// --- 12: messages that say what is allowed -------------------------------------------------

#[test]
fn a_problem_without_a_goal_is_an_error_at_its_end() {
    let p = with(PROBLEM, "\n  (:goal (on b1 t0)))", ")");
    let run = check(
        Case::problem(p),
        Bad::Problem,
        2,
        "the problem has no `:goal` section",
        4,
        21,
    );
    assert!(run.stderr.contains("(:goal (and))"), "{run:?}");
    check_ok(Case::problem(with(
        PROBLEM,
        "(:goal (on b1 t0))",
        "(:goal (and))",
    )));
}

#[test]
fn a_byte_order_mark_starting_a_file_is_skipped() {
    let bom = |text: &str| format!("\u{feff}{text}");
    check_ok(Case::plan(bom("(put b1 t0)\n")).with_problem(bom(PROBLEM)));
    check_ok(Case::domain(bom(DOMAIN)));
    let mut d = bom(DOMAIN).into_bytes();
    d.push(0xff);
    let run = check(Case::domain(d), Bad::Domain, 2, "not valid UTF-8", 10, 1);
    let offset = 3 + DOMAIN.len();
    assert!(run.stderr.contains(&format!("offset {offset}")), "{run:?}");
}

#[test]
fn a_byte_order_mark_inside_a_file_is_named() {
    let d = with(DOMAIN, "  (:types", "\u{feff}(:types");
    let run = check(Case::domain(d), Bad::Domain, 2, "syntax error", 3, 1);
    assert!(
        run.stderr.contains("found a byte order mark (U+FEFF)"),
        "{run:?}"
    );
}

/// A Unicode space that PDDL does not read as white space is pointed at and named, even
/// where the grammar fails at the start of the list it is in (after `define`).
#[test]
fn a_no_break_space_is_pointed_at_and_named() {
    let cases = [
        (
            "(define (domain",
            "(define\u{a0}(domain",
            1,
            8,
            "a no-break space (U+00A0)",
        ),
        (
            "(:types block",
            "(:types\u{a0}block",
            3,
            10,
            "a no-break space (U+00A0)",
        ),
        (
            ":effect (on",
            ":effect\u{2003}(on",
            9,
            12,
            "a Unicode space (U+2003)",
        ),
    ];
    for (from, to, line, col, name) in cases {
        let run = check(
            Case::domain(with(DOMAIN, from, to)),
            Bad::Domain,
            2,
            "syntax error: expected white space of PDDL (a space, a tab or a line end)",
            line,
            col,
        );
        assert!(run.stderr.contains(&format!("found {name}")), "{run:?}");
    }
    let comment = with(DOMAIN, "(:types", "; a\u{a0}comment\n  (:types");
    check_ok(Case::domain(comment));
}

#[test]
fn a_negated_atom_in_init_says_what_init_holds() {
    let p = with(
        PROBLEM,
        "(:init (clear b1))",
        "(:init (clear b1) (not (on b1 t0)))",
    );
    check(
        Case::problem(p),
        Bad::Problem,
        2,
        ":init holds only positive ground atoms",
        4,
        21,
    );
}

#[test]
fn a_character_outside_pddl_names_says_which_ones_are_allowed() {
    let allowed = "a name may contain only ASCII letters, digits, `-` and `_`";
    let d = with(DOMAIN, "(:action put", "(:action pu.t");
    let run = check(Case::domain(d), Bad::Domain, 2, allowed, 6, 14);
    assert!(run.stderr.contains("`pu.t` is not a PDDL name"), "{run:?}");
    let p = with(PROBLEM, "b1 b2 - block", "b1 b\u{e4}r - block");
    let run = check(Case::problem(p), Bad::Problem, 2, allowed, 3, 17);
    assert!(run.stderr.contains("`\u{e4}` is not allowed"), "{run:?}");
    let plan = "(put b1 t0)\n(put b1 t.0)\n";
    check(
        Case::plan(plan),
        Bad::Plan,
        2,
        "`t.0` is not a PDDL name",
        2,
        10,
    );
}

#[test]
fn an_unclosed_plan_step_is_reported_where_it_opens() {
    let never_closed = "this plan step is never closed";
    let plan = "(put b1 t0\n(put b2 t0)\n";
    check(Case::plan(plan), Bad::Plan, 2, never_closed, 1, 1);
    let plan = "(put b1 t0)\n (put b1 t0\n; cost = 2 (unit cost)\n";
    check(Case::plan(plan), Bad::Plan, 2, never_closed, 2, 2);
}
