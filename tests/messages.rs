//! What the `gasp` binary says about bad input, end to end: the `error: FILE:LINE:COL:` line
//! and miette's snippet name the same place (whatever the line ends or the encoding), quoted
//! names and texts are cut to excerpts so that the output stays small, and each message says
//! what is allowed.

use std::path::PathBuf;
use std::process::Command;

use tempfile::TempDir;

const GASP: &str = env!("CARGO_BIN_EXE_gasp");

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

impl std::fmt::Debug for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cut = |s: &str| -> String { s.chars().take(4000).collect() };
        write!(
            f,
            "exit code {}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.code,
            cut(&self.stdout),
            cut(&self.stderr)
        )
    }
}

fn gasp(args: &[PathBuf], command: &str) -> Run {
    let out = Command::new(GASP)
        .arg(command)
        .args(args)
        .env("NO_COLOR", "1")
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("run gasp");
    Run {
        code: out.status.code().expect("gasp exited by a signal"),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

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
        let run = gasp(&paths, command);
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
