//! Every error kind of the front end, with its location: one `check` per case.

use crate::diagnostics::{ErrorKind, Source};
use crate::{load_domain, load_problem};

const DOMAIN: &str = "(define (domain d)
  (:requirements :strips :typing)
  (:types cell unit)
  (:constants home - cell)
  (:predicates (at ?u - unit ?c - cell) (adj ?a ?b - cell) (free ?c - cell))
  (:action move
    :parameters (?u - unit ?from ?to - cell)
    :precondition (and (at ?u ?from) (adj ?from ?to) (not (= ?from ?to)))
    :effect (and (not (at ?u ?from)) (at ?u ?to))))
";

const PROBLEM: &str = "(define (problem p) (:domain d)
  (:objects a b - cell r - unit)
  (:init (at r a) (adj a b))
  (:goal (at r b)))
";

/// Loads `domain` (and `problem` against it) and expects an error of `code` at line:col.
fn check(domain: &str, problem: Option<&str>, code: &str, line: usize, col: usize) {
    let d = load_domain(&Source::new("d.pddl", domain));
    let err = match (d, problem) {
        (Err(e), _) => e,
        (Ok(d), Some(p)) => {
            load_problem(&d, &Source::new("p.pddl", p)).expect_err("the problem should fail")
        }
        (Ok(_), None) => panic!("the domain should fail with {code}"),
    };
    let loc = err.location();
    assert_eq!(
        (err.kind.code(), loc.line, loc.col),
        (code, line, col),
        "{:?} at `{}`",
        err.kind,
        err.snippet()
    );
}

fn domain_with(from: &str, to: &str) -> String {
    assert!(DOMAIN.contains(from), "{from}");
    DOMAIN.replacen(from, to, 1)
}

fn problem_with(from: &str, to: &str) -> String {
    assert!(PROBLEM.contains(from), "{from}");
    PROBLEM.replacen(from, to, 1)
}

#[test]
fn the_reference_domain_and_problem_load() {
    let d = load_domain(&Source::new("d.pddl", DOMAIN)).unwrap();
    let p = load_problem(&d, &Source::new("p.pddl", PROBLEM)).unwrap();
    assert_eq!(
        (
            d.types.len(),
            d.constants.len(),
            d.predicates.len(),
            d.schemas.len()
        ),
        (3, 1, 3, 1)
    );
    assert_eq!((p.objects.len(), p.init.len(), p.goal.len()), (4, 2, 1));
    assert_eq!(p.objects[0].name, "home");
    assert!(
        d.schemas[0].text.starts_with("(:action move")
            && d.schemas[0].text.ends_with("(at ?u ?to)))")
    );
}

#[test]
fn syntax_errors() {
    check("", None, "gasp::syntax", 1, 1);
    check("  ; only a comment\n", None, "gasp::syntax", 2, 1);
    check(&DOMAIN[..DOMAIN.len() - 10], None, "gasp::syntax", 9, 42);
    check(&format!("{DOMAIN})"), None, "gasp::syntax", 10, 1);
    check(
        &domain_with("(:action move", "(:action"),
        None,
        "gasp::syntax",
        7,
        5,
    );
    check(
        DOMAIN,
        Some(&problem_with("(at r a)", "(at r ?x)")),
        "gasp::malformed",
        3,
        16,
    );
    check(
        DOMAIN,
        Some(&problem_with(
            "(:goal (at r b))",
            "(:goal (at r b)) (:goal (at r a))",
        )),
        "gasp::duplicate",
        4,
        20,
    );
}

#[test]
fn goals_init_and_names() {
    check(
        DOMAIN,
        Some(&problem_with("\n  (:goal (at r b)))", ")")),
        "gasp::missing_section",
        3,
        29,
    );
    check(
        DOMAIN,
        Some(&problem_with(
            "(:goal (at r b))",
            "(:goal ()) (:goal (at r b))",
        )),
        "gasp::duplicate",
        4,
        14,
    );
    check(
        DOMAIN,
        Some(&problem_with("(adj a b))", "(adj a b) (not (adj b a)))")),
        "gasp::malformed",
        3,
        29,
    );
    check(
        &domain_with("(:action move", "(:action mo.ve"),
        None,
        "gasp::invalid_name",
        6,
        14,
    );
    check(
        DOMAIN,
        Some(&problem_with("a b - cell", "a b\u{e4} - cell")),
        "gasp::invalid_name",
        2,
        16,
    );
    check(
        DOMAIN,
        Some(&problem_with("a b - cell", "a ?b - cell")),
        "gasp::syntax",
        2,
        15,
    );
    check(
        &domain_with("(at ?u ?to))", "(at ?u ?to) (= ?u ?u))"),
        None,
        "gasp::syntax",
        9,
        51,
    );
    for goal in ["(:goal ())", "(:goal (and))"] {
        let d = load_domain(&Source::new("d.pddl", DOMAIN)).unwrap();
        let p = problem_with("(:goal (at r b))", goal);
        let p = load_problem(&d, &Source::new("p.pddl", p)).unwrap();
        assert!(p.goal.is_empty(), "{goal}");
    }
}

#[test]
fn nesting_and_encoding() {
    let deep = "(".repeat(300);
    check(&deep, None, "gasp::too_deep", 1, 257);
    let err = Source::from_bytes("bin.pddl", vec![b'(', b'd', 0xff, 0xfe]).unwrap_err();
    assert_eq!(
        (err.kind.clone(), err.location().line, err.location().col),
        (ErrorKind::NotUtf8 { offset: 2 }, 1, 3)
    );
    let err = Source::from_bytes("bom.pddl", b"\xef\xbb\xbf(d\xff".to_vec()).unwrap_err();
    assert_eq!(
        (err.kind.clone(), err.location().line, err.location().col),
        (ErrorKind::NotUtf8 { offset: 5 }, 1, 3)
    );
    let bom = Source::from_bytes("bom.pddl", [b"\xef\xbb\xbf", DOMAIN.as_bytes()].concat());
    assert_eq!(bom.unwrap().text(), DOMAIN);
}

#[test]
fn requirements_and_sections() {
    check(
        &domain_with(":strips :typing", ":strips :typing :frobnicate"),
        None,
        "gasp::unknown_requirement",
        2,
        34,
    );
    check(
        &domain_with(":strips :typing", ":strips :adl"),
        None,
        "gasp::unsupported",
        2,
        26,
    );
    check(
        &domain_with("(:types", "(:foo bar) (:types"),
        None,
        "gasp::unknown_section",
        3,
        3,
    );
    check(
        &domain_with("(:types", "(:functions (f)) (:types"),
        None,
        "gasp::unsupported",
        3,
        3,
    );
    check(
        &domain_with("(:types", "(:derived (free ?c) (free ?c)) (:types"),
        None,
        "gasp::unsupported",
        3,
        3,
    );
    check(
        &domain_with("(adj ?from ?to)", "(or (adj ?from ?to))"),
        None,
        "gasp::unsupported",
        8,
        39,
    );
    check(
        &domain_with("(adj ?from ?to)", "(exists (?c) (adj ?from ?c))"),
        None,
        "gasp::unsupported",
        8,
        39,
    );
    check(
        &domain_with("(adj ?from ?to)", "(forall (?c) (adj ?from ?c))"),
        None,
        "gasp::unsupported",
        8,
        39,
    );
    check(
        &domain_with("(not (= ?from ?to))", "(not (and (adj ?to ?from)))"),
        None,
        "gasp::unsupported",
        8,
        59,
    );
    check(
        &domain_with("(at ?u ?to)))", "(when (free ?to) (at ?u ?to))))"),
        None,
        "gasp::unsupported",
        9,
        39,
    );
    check(
        &domain_with("(at ?u ?to)))", "(increase (f) 1)))"),
        None,
        "gasp::unsupported",
        9,
        39,
    );
    check(
        DOMAIN,
        Some(&problem_with("(adj a b))", "(adj a b) (= (f) 1))")),
        "gasp::unsupported",
        3,
        29,
    );
    check(
        DOMAIN,
        Some(&problem_with(
            "(:goal (at r b))",
            "(:goal (at r b)) (:metric minimize (f))",
        )),
        "gasp::unsupported",
        4,
        20,
    );
}

#[test]
fn unknown_names() {
    check(
        &domain_with("(adj ?from ?to)", "(adjacent ?from ?to)"),
        None,
        "gasp::unknown_predicate",
        8,
        39,
    );
    check(
        &domain_with("?from ?to - cell)", "?from ?to - place)"),
        None,
        "gasp::unknown_type",
        7,
        40,
    );
    check(
        &domain_with("(at ?u ?to)))", "(at ?u nowhere)))"),
        None,
        "gasp::unknown_object",
        9,
        45,
    );
    check(
        &domain_with("(at ?u ?to)))", "(at ?w ?to)))"),
        None,
        "gasp::undeclared_variable",
        9,
        42,
    );
    check(
        &domain_with("(adj ?from ?to)", "(adj ?from ?x)"),
        None,
        "gasp::undeclared_variable",
        8,
        49,
    );
    check(
        DOMAIN,
        Some(&problem_with("(adj a b))", "(adj a c))")),
        "gasp::unknown_object",
        3,
        26,
    );
    check(
        DOMAIN,
        Some(&problem_with("(:goal (at r b))", "(:goal (at r c))")),
        "gasp::unknown_object",
        4,
        16,
    );
    check(
        DOMAIN,
        Some(&problem_with("(at r a)", "(on r a)")),
        "gasp::unknown_predicate",
        3,
        11,
    );
    check(
        DOMAIN,
        Some(&problem_with("(:domain d)", "(:domain other)")),
        "gasp::domain_mismatch",
        1,
        30,
    );
}

#[test]
fn arity_and_types() {
    check(
        &domain_with("(adj ?from ?to)", "(adj ?from)"),
        None,
        "gasp::wrong_arity",
        8,
        38,
    );
    check(
        DOMAIN,
        Some(&problem_with("(adj a b))", "(adj a b a))")),
        "gasp::wrong_arity",
        3,
        19,
    );
    check(
        &domain_with("(adj ?from ?to)", "(adj ?u ?to)"),
        None,
        "gasp::wrong_type",
        8,
        43,
    );
    check(
        &domain_with("(at ?u ?to)))", "(at home ?to)))"),
        None,
        "gasp::wrong_type",
        9,
        42,
    );
    check(
        DOMAIN,
        Some(&problem_with("(at r a)", "(at a r)")),
        "gasp::wrong_type",
        3,
        14,
    );
    check(
        &domain_with("(:types cell unit)", "(:types cell - unit unit - cell)"),
        None,
        "gasp::cyclic_type",
        3,
        11,
    );
    check(
        &domain_with("(:types cell unit)", "(:types cell - cell unit)"),
        None,
        "gasp::cyclic_type",
        3,
        18,
    );
}

#[test]
fn duplicates() {
    check(
        &domain_with("(free ?c - cell))", "(free ?c - cell) (adj ?x ?y))"),
        None,
        "gasp::duplicate",
        5,
        78,
    );
    check(
        &domain_with("(:constants home - cell)", "(:constants home home - cell)"),
        None,
        "gasp::duplicate",
        4,
        20,
    );
    check(
        &domain_with("(?u - unit ?from ?to - cell)", "(?u - unit ?u ?to - cell)"),
        None,
        "gasp::duplicate",
        7,
        28,
    );
    let twice = format!(
        "{}{})",
        &DOMAIN[..DOMAIN.len() - 2],
        &DOMAIN[DOMAIN.find("  (:action").unwrap()..DOMAIN.len() - 2]
    );
    check(&twice, None, "gasp::duplicate", 9, 62);
    check(
        DOMAIN,
        Some(&problem_with("a b - cell", "a b a - cell")),
        "gasp::duplicate",
        2,
        17,
    );
    check(
        DOMAIN,
        Some(&problem_with("a b - cell", "a b home - cell")),
        "gasp::duplicate",
        2,
        17,
    );
}

#[test]
fn lenient_where_real_pddl_is() {
    let upper = DOMAIN
        .to_uppercase()
        .replace("(DEFINE (DOMAIN D)", "(define (domain D)");
    let d = load_domain(&Source::new("d.pddl", upper)).unwrap();
    let p = load_problem(
        &d,
        &Source::new("p.pddl", PROBLEM.replace("(:domain d)", "(:domain D)")),
    )
    .unwrap();
    assert_eq!((d.name.as_str(), p.init.len()), ("d", 2));
    let dup = load_problem(
        &d,
        &Source::new("p.pddl", problem_with("(adj a b))", "(adj a b) (ADJ A B))")),
    )
    .unwrap();
    assert_eq!(dup.init.len(), 2, "duplicate init atoms are one atom");
}
