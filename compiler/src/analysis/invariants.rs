//! Mutex invariants proved from the schemas: "at most one atom of this group is true".
//!
//! A candidate is a fluent predicate `p` and a set of *fixed* argument positions; a group is
//! the atoms of `p` that agree on the fixed positions (for `(at ?u ?p)` with position 0
//! fixed: one group per unit). The candidate is *balanced* if every schema that adds an atom
//! of `p` adds exactly one, and deletes an atom of the same group that its precondition
//! requires — so no action can raise a group's count (Helmert 2009, restricted to a single
//! predicate). A balanced candidate is an invariant of a problem when its initial state has at
//! most one atom per group; the grounder checks that per problem.
//!
//! Rationale: syntactic identity of terms is the (conservative) test for "same group": two
//! different parameters may denote the same object, so they never prove balance.

use crate::semantic::{Atom, Domain, Literal, PredicateId};

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MutexCandidate {
    pub predicate: PredicateId,
    /// Argument positions that identify a group, ascending.
    pub fixed: Vec<usize>,
}

impl MutexCandidate {
    pub fn counted(&self, arity: usize) -> impl Iterator<Item = usize> + '_ {
        (0..arity).filter(|i| !self.fixed.contains(i))
    }
}

fn same_group(a: &Atom, b: &Atom, fixed: &[usize]) -> bool {
    a.predicate == b.predicate && fixed.iter().all(|&i| a.args[i] == b.args[i])
}

/// Balanced candidates of every fluent predicate of arity 1 to 4, weakest (most fixed
/// positions) first per predicate.
pub fn balanced_candidates(domain: &Domain) -> Vec<MutexCandidate> {
    let mut out = Vec::new();
    for (p, pred) in domain.predicates.iter().enumerate() {
        let arity = pred.arity();
        let touched = domain
            .schemas
            .iter()
            .any(|s| s.add.iter().chain(&s.delete).any(|a| a.predicate == p));
        if !touched || arity == 0 || arity > 4 {
            continue;
        }
        let mut subsets: Vec<Vec<usize>> = (0u32..(1 << arity) - 1)
            .map(|mask| (0..arity).filter(|i| mask >> i & 1 == 1).collect())
            .collect();
        subsets.sort_by_key(|s: &Vec<usize>| std::cmp::Reverse(s.len()));
        for fixed in subsets {
            if domain.schemas.iter().all(|s| balanced(s, p, &fixed)) {
                out.push(MutexCandidate {
                    predicate: p,
                    fixed,
                });
            }
        }
    }
    out
}

/// Balanced candidates that no schema can empty either: every delete of an atom of `p` comes
/// with an add in the same group. Where a problem's initial state has exactly one atom in
/// every group, each group then holds exactly one atom in every reachable state, and can be
/// stored as one small integer (the domain compiler's state packing).
pub fn exactly_one_candidates(domain: &Domain) -> Vec<MutexCandidate> {
    balanced_candidates(domain)
        .into_iter()
        .filter(|m| {
            domain.schemas.iter().all(|s| {
                s.delete
                    .iter()
                    .filter(|d| d.predicate == m.predicate)
                    .all(|d| s.add.iter().any(|a| same_group(a, d, &m.fixed)))
            })
        })
        .collect()
}

fn balanced(schema: &crate::semantic::Schema, p: PredicateId, fixed: &[usize]) -> bool {
    let adds: Vec<&Atom> = schema.add.iter().filter(|a| a.predicate == p).collect();
    match adds.as_slice() {
        [] => true,
        [add] => schema.delete.iter().any(|d| {
            same_group(d, add, fixed)
                && schema
                    .precondition
                    .iter()
                    .any(|l| matches!(l, Literal::Atom { atom, positive: true } if atom == d))
        }),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::{balanced_candidates, exactly_one_candidates};
    use crate::{load_domain, Source};

    /// `(predicate, fixed positions)` of the balanced candidates of a domain text.
    fn check(domain: &str, expected: &[(&str, &[usize])]) {
        let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
        let found: Vec<(String, Vec<usize>)> = balanced_candidates(&d)
            .into_iter()
            .map(|m| (d.predicates[m.predicate].name.clone(), m.fixed))
            .collect();
        let expected: Vec<(String, Vec<usize>)> = expected
            .iter()
            .map(|(p, f)| (p.to_string(), f.to_vec()))
            .collect();
        assert_eq!(found, expected);
    }

    #[test]
    fn droneworld_positions_and_headings_are_balanced() {
        check(
            include_str!("../../../domains/droneworld_simple.pddl"),
            &[("at", &[0]), ("at", &[])],
        );
        check(
            include_str!("../../../domains/droneworld_scan.pddl"),
            &[("at", &[0]), ("at", &[]), ("drone-to", &[])],
        );
    }

    #[test]
    fn exactly_one_needs_every_delete_matched_by_an_add() {
        let d = load_domain(&Source::new(
            "d.pddl",
            include_str!("../../../domains/droneworld_scan.pddl"),
        ))
        .unwrap();
        let found: Vec<_> = exactly_one_candidates(&d)
            .into_iter()
            .map(|m| (d.predicates[m.predicate].name.clone(), m.fixed))
            .collect();
        assert_eq!(
            found,
            vec![
                ("at".to_string(), vec![0]),
                ("at".to_string(), vec![]),
                ("drone-to".to_string(), vec![])
            ]
        );
        let drop = "(define (domain t) (:predicates (at ?u ?p) (gone ?u))
          (:action go :parameters (?u ?a ?b) :precondition (at ?u ?a)
           :effect (and (not (at ?u ?a)) (at ?u ?b)))
          (:action vanish :parameters (?u ?a) :precondition (at ?u ?a)
           :effect (and (not (at ?u ?a)) (gone ?u))))";
        let d = load_domain(&Source::new("d.pddl", drop)).unwrap();
        assert!(exactly_one_candidates(&d).is_empty());
        assert_eq!(balanced_candidates(&d).len(), 2);
    }

    #[test]
    fn an_add_without_a_required_delete_is_not_balanced() {
        let teleport = "(define (domain t) (:predicates (at ?u ?p) (ok ?p))
          (:action go :parameters (?u ?a ?b) :precondition (ok ?a)
           :effect (and (not (at ?u ?a)) (at ?u ?b))))";
        check(teleport, &[]);
        let two_units = "(define (domain t) (:predicates (at ?u ?p))
          (:action swap :parameters (?u ?v ?a ?b) :precondition (at ?u ?a)
           :effect (and (not (at ?u ?a)) (at ?v ?b))))";
        check(two_units, &[("at", &[])]);
    }
}
