//! The fixed feature layout of a domain: which predicate fills which column of the graph the
//! GNN reads, for the current state and for the goal.
//!
//! Rule: a nullary predicate is a global feature, a unary one a node feature (of its
//! argument's object), a binary one an edge type (from its first argument to its second).
//! A predicate of arity k >= 3 becomes k - 1 edge types, one from its first argument to each
//! other argument (a star around the first argument), so every argument is reachable in one
//! hop and the position of each is kept in the edge type. Each predicate gets these columns
//! twice: `goal == false` says the atom holds in the state, `goal == true` that it is in the
//! goal. Static predicates get state columns only (they never change, and a goal on them is
//! decided before search). Columns are numbered per scope in predicate order, state before goal.

use crate::semantic::Domain;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scope {
    Global,
    Node,
    Edge,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Column {
    pub predicate: usize,
    pub scope: Scope,
    pub goal: bool,
    /// For edges: the argument positions the edge runs between; for nodes `source` is the
    /// argument (0) and `target` equals it; 0 for globals.
    pub source: usize,
    pub target: usize,
}

/// Columns of `domain` in their fixed order (see the module documentation).
pub fn columns(domain: &Domain, static_predicates: &[bool]) -> Vec<Column> {
    let mut out = Vec::new();
    for goal in [false, true] {
        for (p, pred) in domain.predicates.iter().enumerate() {
            if goal && static_predicates[p] {
                continue;
            }
            let column = |scope, source, target| Column {
                predicate: p,
                scope,
                goal,
                source,
                target,
            };
            match pred.arity() {
                0 => out.push(column(Scope::Global, 0, 0)),
                1 => out.push(column(Scope::Node, 0, 0)),
                k => out.extend((1..k).map(|target| column(Scope::Edge, 0, target))),
            }
        }
    }
    out
}

/// Width of `scope` in `columns`.
pub fn width(columns: &[Column], scope: Scope) -> usize {
    columns.iter().filter(|c| c.scope == scope).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{load_domain, Source};

    #[test]
    fn droneworld_scan_layout() {
        let d = load_domain(&Source::new(
            "d.pddl",
            include_str!("../../../domains/droneworld_scan.pddl"),
        ))
        .unwrap();
        let cols = columns(&d, &d.static_predicates());
        let names: Vec<String> = cols
            .iter()
            .map(|c| {
                format!(
                    "{}{}:{:?}",
                    if c.goal { "goal:" } else { "" },
                    d.predicates[c.predicate].name,
                    c.scope
                )
            })
            .collect();
        assert_eq!(
            names,
            [
                "at:Edge",
                "drone-to:Node",
                "safe-at:Node",
                "adjacent-north:Edge",
                "adjacent-south:Edge",
                "adjacent-east:Edge",
                "adjacent-west:Edge",
                "scanned:Node",
                "goal:at:Edge",
                "goal:drone-to:Node",
                "goal:scanned:Node",
            ]
        );
        assert_eq!(
            (
                width(&cols, Scope::Global),
                width(&cols, Scope::Node),
                width(&cols, Scope::Edge)
            ),
            (0, 5, 6)
        );
    }

    #[test]
    fn higher_arity_becomes_a_star_of_edges() {
        let d = load_domain(&Source::new(
            "d.pddl",
            "(define (domain d) (:predicates (r ?a ?b ?c) (z))
            (:action x :parameters (?a ?b ?c) :precondition (z) :effect (r ?a ?b ?c)))",
        ))
        .unwrap();
        let cols = columns(&d, &d.static_predicates());
        let edges: Vec<(bool, usize, usize)> = cols
            .iter()
            .filter(|c| c.scope == Scope::Edge)
            .map(|c| (c.goal, c.source, c.target))
            .collect();
        assert_eq!(
            edges,
            [(false, 0, 1), (false, 0, 2), (true, 0, 1), (true, 0, 2)]
        );
        assert_eq!(
            width(&cols, Scope::Global),
            1,
            "z is static: no goal column"
        );
    }
}
