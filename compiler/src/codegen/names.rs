//! The names of the indices the generated code uses: every index into a `SPEC` table, and
//! every domain constant, is a `pub const` named after the PDDL, and the successor functions
//! and `SPEC` refer to those constants instead of bare numbers.
//!
//! Scheme: a prefix naming the table, then PDDL names in SCREAMING_SNAKE_CASE (ASCII letters
//! upper-cased, digits kept, every other character `_`):
//!
//! - `PRED_<predicate>`: `SPEC.predicates`;
//! - `SCHEMA_<schema>`: `SPEC.schemas` (and the schema of an action label);
//! - `TYPES_<type>` or `TYPES_<type>_OR_<type>...`: `SPEC.type_sets`;
//! - `GROUP_<predicate>_<object>...`: `SPEC.constant_slots`, the packed group fields of an
//!   exactly-one invariant whose fixed arguments are constants;
//! - `ATOM_<predicate>_<object>...`: `SPEC.constant_atoms`, fluent atoms of constants only;
//! - `OBJ_<constant>`: the object id of a domain constant.
//!
//! Names are given table by table in that order, each table in index order; a name already
//! given gets the first free suffix `_2`, `_3`, ... (a predicate `at_x` declared after `at-x`
//! is `PRED_AT_X_2`). The prefixes keep the names apart from the module's other items
//! (`SPEC`, `GLOBAL_WIDTH`, `NODE_WIDTH`, `EDGE_WIDTH`, `succ_*`, the CamelCase domain type).

use std::collections::HashSet;

use proc_macro2::{Ident, Span};

use crate::semantic::{Domain, TypeId};

pub(super) struct Names {
    pub(super) predicates: Vec<Ident>,
    pub(super) schemas: Vec<Ident>,
    pub(super) type_sets: Vec<Ident>,
    pub(super) groups: Vec<Ident>,
    pub(super) atoms: Vec<Ident>,
    pub(super) objects: Vec<Ident>,
}

/// A PDDL name as a Rust identifier fragment: ASCII letters lower-cased, digits kept, every
/// other character `_`.
pub(super) fn snake(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// A PDDL name in SCREAMING_SNAKE_CASE.
fn screaming(name: &str) -> String {
    snake(name).to_ascii_uppercase()
}

struct Namer {
    taken: HashSet<String>,
}

impl Namer {
    /// `prefix` and the SCREAMING_SNAKE_CASE `parts` joined by `_`, with the first free suffix
    /// if that is taken.
    fn name<'n>(&mut self, prefix: &str, parts: impl IntoIterator<Item = &'n str>) -> Ident {
        let base = std::iter::once(prefix.to_owned())
            .chain(parts.into_iter().map(screaming))
            .collect::<Vec<_>>()
            .join("_");
        let mut name = base.clone();
        let mut suffix = 2;
        while !self.taken.insert(name.clone()) {
            name = format!("{base}_{suffix}");
            suffix += 1;
        }
        Ident::new(&name, Span::call_site())
    }
}

impl Names {
    /// Names for `domain`'s tables, with `type_sets`, `constant_slots` and `constant_atoms` as
    /// the generated `SPEC` lists them.
    pub(super) fn new(
        domain: &Domain,
        type_sets: &[Vec<TypeId>],
        constant_slots: &[(usize, Vec<u32>)],
        constant_atoms: &[(usize, Vec<u32>)],
    ) -> Names {
        let mut namer = Namer {
            taken: HashSet::new(),
        };
        let predicates = domain
            .predicates
            .iter()
            .map(|p| namer.name("PRED", [p.name.as_str()]))
            .collect();
        let schemas = domain
            .schemas
            .iter()
            .map(|s| namer.name("SCHEMA", [s.name.as_str()]))
            .collect();
        let type_sets = type_sets
            .iter()
            .map(|set| {
                let types = set.iter().map(|&t| domain.types[t].name.as_str());
                let parts = interspersed(types, "or");
                namer.name("TYPES", parts)
            })
            .collect();
        let mut fields = |prefix: &str, table: &[(usize, Vec<u32>)]| -> Vec<Ident> {
            table
                .iter()
                .map(|(p, objects)| {
                    let objects = objects
                        .iter()
                        .map(|&o| domain.constants[o as usize].name.as_str());
                    let parts = std::iter::once(domain.predicates[*p].name.as_str()).chain(objects);
                    namer.name(prefix, parts)
                })
                .collect()
        };
        let groups = fields("GROUP", constant_slots);
        let atoms = fields("ATOM", constant_atoms);
        let objects = domain
            .constants
            .iter()
            .map(|c| namer.name("OBJ", [c.name.as_str()]))
            .collect();
        Names {
            predicates,
            schemas,
            type_sets,
            groups,
            atoms,
            objects,
        }
    }
}

/// `items` with `separator` between each two.
fn interspersed<'n>(
    items: impl Iterator<Item = &'n str>,
    separator: &'n str,
) -> impl Iterator<Item = &'n str> {
    items
        .enumerate()
        .flat_map(move |(i, item)| (i > 0).then_some(separator).into_iter().chain([item]))
}

#[cfg(test)]
mod tests {
    use super::Namer;
    use std::collections::HashSet;

    #[test]
    fn colliding_names_get_the_first_free_suffix_in_order() {
        let mut namer = Namer {
            taken: HashSet::new(),
        };
        let names: Vec<String> = ["at-x", "at_x", "at-x-2", "AT-X"]
            .iter()
            .map(|n| namer.name("PRED", [*n]).to_string())
            .collect();
        assert_eq!(
            names,
            ["PRED_AT_X", "PRED_AT_X_2", "PRED_AT_X_2_2", "PRED_AT_X_3"]
        );
    }
}
