//! A structural fingerprint of a checked domain: two files with the same fingerprint declare
//! the same types, constants, predicates and schemas, in the same order, up to case, comments,
//! layout and parameter names.
//!
//! Rationale: the compiled engine is chosen for an input domain only when its fingerprint
//! equals that of the compiled file, so a same-named but different domain is never run on
//! code generated for another one.

use std::fmt::Write;

use crate::semantic::{Atom, Domain, Literal, Term};

/// The canonical text the fingerprint hashes.
pub fn canonical(domain: &Domain) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "domain {}", domain.name);
    for t in &domain.types {
        let _ = writeln!(s, "type {} {:?}", t.name, t.parents);
    }
    for c in &domain.constants {
        let _ = writeln!(s, "constant {} {:?}", c.name, c.types);
    }
    for p in &domain.predicates {
        let _ = writeln!(s, "predicate {} {:?}", p.name, p.params);
    }
    let atom = |a: &Atom| {
        let args: Vec<String> = a
            .args
            .iter()
            .map(|t| match t {
                Term::Param(i) => format!("?{i}"),
                Term::Object(o) => format!("#{o}"),
            })
            .collect();
        format!("({} {})", a.predicate, args.join(" "))
    };
    for schema in &domain.schemas {
        let params: Vec<String> = schema
            .params
            .iter()
            .map(|p| format!("{:?}", p.types))
            .collect();
        let _ = writeln!(s, "schema {} {}", schema.name, params.join(" "));
        for l in &schema.precondition {
            let _ = match l {
                Literal::Atom { atom: a, positive } => writeln!(s, " pre {positive} {}", atom(a)),
                Literal::Equal {
                    left,
                    right,
                    positive,
                } => writeln!(s, " pre {positive} (= {left:?} {right:?})"),
            };
        }
        for a in &schema.add {
            let _ = writeln!(s, " add {}", atom(a));
        }
        for a in &schema.delete {
            let _ = writeln!(s, " del {}", atom(a));
        }
    }
    s
}

/// FNV-1a (64 bit) of [`canonical`]: stable across builds and platforms.
pub fn fingerprint(domain: &Domain) -> u64 {
    canonical(domain)
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
}

#[cfg(test)]
mod tests {
    use super::fingerprint;
    use crate::{load_domain, Source};

    fn of(text: &str) -> u64 {
        fingerprint(&load_domain(&Source::new("d.pddl", text)).unwrap())
    }

    #[test]
    fn layout_case_and_parameter_names_do_not_matter_but_structure_does() {
        let a = "(define (domain d) (:predicates (p ?x) (q ?x))
                 (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))";
        let b = "; same domain\n(DEFINE (DOMAIN D) (:PREDICATES (P ?Y) (Q ?Y))\n(:action A :parameters (?z) :precondition (P ?z) :effect (Q ?z)))";
        let c = "(define (domain d) (:predicates (p ?x) (q ?x))
                 (:action a :parameters (?x) :precondition (q ?x) :effect (p ?x)))";
        assert_eq!(of(a), of(b));
        assert_ne!(of(a), of(c));
    }
}
