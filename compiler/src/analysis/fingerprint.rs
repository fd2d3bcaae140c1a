//! A structural fingerprint of a checked domain: two files with the same fingerprint declare
//! the same types, constants, predicates and schemas, in the same order, up to case, comments,
//! layout and parameter names.
//!
//! Rationale: the compiled engine is chosen for an input domain only when its fingerprint
//! equals that of the compiled file, so a same-named but different domain is never run on
//! code generated for another one.
//!
//! [`Structure`] is the same reading without the domain's name, one declaration at a time:
//! the fingerprint of all of them, and each declaration's name with a digest of what the
//! fingerprint reads of it. A checkpoint records it, so that a policy reads a copy of its
//! domain under another name, and refuses a different domain naming the first declaration
//! that differs rather than only saying that two numbers do not match.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use crate::semantic::{Atom, Domain, Literal, Term};

/// What a domain declares, in the order the fingerprint reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Type,
    Constant,
    Predicate,
    Schema,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Type => "type",
            Kind::Constant => "constant",
            Kind::Predicate => "predicate",
            Kind::Schema => "action",
        }
    }

    /// What the fingerprint reads of a declaration of this kind besides its name.
    fn contents(self) -> &'static str {
        match self {
            Kind::Type => "its parent types",
            Kind::Constant => "its types",
            Kind::Predicate => "its arguments' types",
            Kind::Schema => "its parameters' types, its precondition or its effects",
        }
    }
}

/// Every declaration of `domain` in order: its kind, its name and its canonical text.
fn declarations(domain: &Domain) -> Vec<(Kind, &str, String)> {
    let mut all = Vec::new();
    for t in &domain.types {
        all.push((
            Kind::Type,
            &*t.name,
            format!("type {} {:?}\n", t.name, t.parents),
        ));
    }
    for c in &domain.constants {
        all.push((
            Kind::Constant,
            &*c.name,
            format!("constant {} {:?}\n", c.name, c.types),
        ));
    }
    for p in &domain.predicates {
        all.push((
            Kind::Predicate,
            &*p.name,
            format!("predicate {} {:?}\n", p.name, p.params),
        ));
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
        let mut s = String::new();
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
        all.push((Kind::Schema, &*schema.name, s));
    }
    all
}

/// The canonical text the fingerprint hashes.
pub fn canonical(domain: &Domain) -> String {
    let mut s = format!("domain {}\n", domain.name);
    for (_, _, text) in declarations(domain) {
        s.push_str(&text);
    }
    s
}

/// FNV-1a (64 bit): stable across builds and platforms.
fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// FNV-1a (64 bit) of [`canonical`].
pub fn fingerprint(domain: &Domain) -> u64 {
    fnv(canonical(domain).bytes())
}

/// A declaration's name and the digest of its canonical text (FNV-1a folded to 32 bits),
/// written `NAME DIGEST` with the digest in 8 hex digits.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct Declared {
    pub name: String,
    pub digest: u32,
}

impl From<Declared> for String {
    fn from(d: Declared) -> String {
        format!("{} {:08x}", d.name, d.digest)
    }
}

impl TryFrom<String> for Declared {
    type Error = String;

    fn try_from(text: String) -> Result<Declared, String> {
        let expected = || {
            format!(
                "expected a name and an 8-digit hex digest (such as `at 0a1b2c3d`), found `{}`",
                crate::excerpt(&text)
            )
        };
        let (name, digest) = text.rsplit_once(' ').ok_or_else(expected)?;
        if name.is_empty() || digest.len() != 8 {
            return Err(expected());
        }
        let digest = u32::from_str_radix(digest, 16).map_err(|_| expected())?;
        Ok(Declared {
            name: name.to_string(),
            digest,
        })
    }
}

/// A domain's structure without its name: what [`fingerprint`] reads, declaration by
/// declaration.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Structure {
    /// FNV-1a (64 bit) of [`canonical`] without its `domain NAME` line, in 16 hex digits.
    pub fingerprint: String,
    pub types: Vec<Declared>,
    pub constants: Vec<Declared>,
    pub predicates: Vec<Declared>,
    pub schemas: Vec<Declared>,
}

/// How a domain's structure differs from another's (the other's declarations are "there").
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StructureDifference {
    /// The other domain declares a `kind` named `name`, this one does not.
    Missing { kind: Kind, name: String },
    /// This domain declares a `kind` named `name`, the other does not.
    Extra { kind: Kind, name: String },
    /// Both declare it, at other places among their declarations of its kind (from 1).
    Order {
        kind: Kind,
        name: String,
        here: usize,
        there: usize,
    },
    /// Both declare it at the same place, with other contents.
    Changed { kind: Kind, name: String },
    /// Every declaration agrees but the fingerprints do not (a record edited by hand).
    Fingerprint { here: String, there: String },
}

impl StructureDifference {
    /// The difference in words, the other domain named `there` (such as "the checkpoint's
    /// domain").
    pub fn describe(&self, there: &str) -> String {
        match self {
            StructureDifference::Missing { kind, name } => format!(
                "{there} declares {} `{name}`, which this domain does not",
                kind.name()
            ),
            StructureDifference::Extra { kind, name } => format!(
                "this domain declares {} `{name}`, which {there} does not",
                kind.name()
            ),
            StructureDifference::Order {
                kind,
                name,
                here,
                there: at,
            } => format!(
                "{} `{name}` is the {} {} declared here, the {} in {there}",
                kind.name(),
                ordinal(*here),
                kind.name(),
                ordinal(*at)
            ),
            StructureDifference::Changed { kind, name } => format!(
                "{} `{name}` differs from that of {there} in {}",
                kind.name(),
                kind.contents()
            ),
            StructureDifference::Fingerprint {
                here,
                there: theirs,
            } => format!(
                "every declaration agrees but the structural fingerprints do not: {here} here, \
                 {theirs} in {there}"
            ),
        }
    }
}

/// `n` as "1st", "2nd", ...
fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

impl Structure {
    pub fn of(domain: &Domain) -> Structure {
        let all = declarations(domain);
        let fingerprint = fnv(all.iter().flat_map(|(_, _, text)| text.bytes()));
        let of = |kind: Kind| {
            all.iter()
                .filter(|(k, _, _)| *k == kind)
                .map(|(_, name, text)| {
                    let h = fnv(text.bytes());
                    Declared {
                        name: name.to_string(),
                        digest: (h ^ (h >> 32)) as u32,
                    }
                })
                .collect()
        };
        Structure {
            fingerprint: format!("{fingerprint:016x}"),
            types: of(Kind::Type),
            constants: of(Kind::Constant),
            predicates: of(Kind::Predicate),
            schemas: of(Kind::Schema),
        }
    }

    /// The first way this domain's structure differs from `other`'s, or `None` if they are
    /// the same: kinds in the fingerprint's order, and within a kind a missing declaration
    /// before one declared elsewhere, before one with other contents (the contents of a
    /// declaration name earlier ones by their place, so a move shows first).
    pub fn difference(&self, other: &Structure) -> Option<StructureDifference> {
        let kinds = [
            (Kind::Type, &self.types, &other.types),
            (Kind::Constant, &self.constants, &other.constants),
            (Kind::Predicate, &self.predicates, &other.predicates),
            (Kind::Schema, &self.schemas, &other.schemas),
        ];
        for (kind, here, there) in kinds {
            let position = |list: &[Declared], name: &str| list.iter().position(|d| d.name == name);
            if let Some(d) = there.iter().find(|d| position(here, &d.name).is_none()) {
                return Some(StructureDifference::Missing {
                    kind,
                    name: d.name.clone(),
                });
            }
            if let Some(d) = here.iter().find(|d| position(there, &d.name).is_none()) {
                return Some(StructureDifference::Extra {
                    kind,
                    name: d.name.clone(),
                });
            }
            for (i, d) in here.iter().enumerate() {
                let j = position(there, &d.name).unwrap_or(i);
                if i != j {
                    return Some(StructureDifference::Order {
                        kind,
                        name: d.name.clone(),
                        here: i + 1,
                        there: j + 1,
                    });
                }
            }
            if let Some(d) = here.iter().zip(there.iter()).find(|(a, b)| a != b) {
                return Some(StructureDifference::Changed {
                    kind,
                    name: d.0.name.clone(),
                });
            }
        }
        (self.fingerprint != other.fingerprint).then(|| StructureDifference::Fingerprint {
            here: self.fingerprint.clone(),
            there: other.fingerprint.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{fingerprint, Declared, Structure};
    use crate::{load_domain, Domain, Source};

    fn domain(text: &str) -> Domain {
        load_domain(&Source::new("d.pddl", text)).unwrap()
    }

    fn of(text: &str) -> u64 {
        fingerprint(&domain(text))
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

    const BASE: &str = "(define (domain d) (:types cell - object)
        (:predicates (at ?c - cell) (next ?a ?b - cell))
        (:action go :parameters (?a ?b - cell) :precondition (and (at ?a) (next ?a ?b))
         :effect (and (at ?b) (not (at ?a)))))";

    /// The structure ignores the domain's name (the fingerprint does not), and each way two
    /// domains differ is named by the first declaration it concerns.
    #[test]
    fn a_structure_names_the_first_declaration_that_differs() {
        let base = Structure::of(&domain(BASE));
        let renamed = domain(&BASE.replace("(domain d)", "(domain other)"));
        assert_eq!(Structure::of(&renamed), base);
        assert_ne!(fingerprint(&renamed), fingerprint(&domain(BASE)));
        let there = "the checkpoint's domain";
        for (edit, expected) in [
            (
                (
                    "(next ?a ?b - cell))",
                    "(next ?a ?b - cell) (seen ?c - cell))",
                ),
                "this domain declares predicate `seen`, which the checkpoint's domain does not",
            ),
            (
                (
                    "(at ?c - cell) (next ?a ?b - cell)",
                    "(next ?a ?b - cell) (at ?c - cell)",
                ),
                "predicate `next` is the 1st predicate declared here, the 2nd in the \
                 checkpoint's domain",
            ),
            (
                ("(at ?c - cell)", "(at ?c)"),
                "predicate `at` differs from that of the checkpoint's domain in its arguments' \
                 types",
            ),
            (
                ("(at ?b) (not (at ?a))", "(at ?b)"),
                "action `go` differs from that of the checkpoint's domain in its parameters' \
                 types, its precondition or its effects",
            ),
            (
                ("cell - object", "cell place - object"),
                "this domain declares type `place`, which the checkpoint's domain does not",
            ),
        ] {
            let changed = Structure::of(&domain(&BASE.replace(edit.0, edit.1)));
            let difference = changed.difference(&base).expect(expected);
            assert_eq!(difference.describe(there), expected);
        }
        let seen = Structure::of(&domain(&BASE.replace("cell))", "cell) (seen ?c - cell))")));
        assert_eq!(
            base.difference(&seen).unwrap().describe(there),
            "the checkpoint's domain declares predicate `seen`, which this domain does not"
        );
        let mut edited = base.clone();
        edited.fingerprint = "0000000000000000".into();
        assert!(base
            .difference(&edited)
            .unwrap()
            .describe(there)
            .starts_with("every declaration agrees but the structural fingerprints do not"));
    }

    #[test]
    fn a_declaration_is_written_as_its_name_and_digest() {
        let d = Declared {
            name: "north-of".into(),
            digest: 0x0a1b_2c3d,
        };
        assert_eq!(String::from(d.clone()), "north-of 0a1b2c3d");
        assert_eq!(Declared::try_from("north-of 0a1b2c3d".to_string()), Ok(d));
        for bad in [
            "north-of",
            "north-of 0a1b2c3",
            " 0a1b2c3d",
            "north-of 0a1b2c3z",
        ] {
            let e = Declared::try_from(bad.to_string()).unwrap_err();
            assert!(
                e.starts_with("expected a name and an 8-digit hex digest"),
                "{e}"
            );
        }
    }
}
