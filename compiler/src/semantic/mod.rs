//! The checked model of a domain and a problem: every name resolved to an index, every
//! argument type-checked, conditions flattened to conjunctions of literals.
//!
//! Invariant: objects are numbered with the domain's constants first (`0..constants.len()`),
//! then the problem's own objects, so a [`Term::Object`] in a schema means the same object in
//! every problem of the domain.

mod check;

use std::sync::Arc;

use crate::diagnostics::{excerpt, Error, Source, Span};
use crate::syntax;

pub type TypeId = usize;
pub type PredicateId = usize;
pub type ObjectId = usize;

/// The built-in root type.
pub const OBJECT_TYPE: TypeId = 0;

#[derive(Clone, Debug)]
pub struct Type {
    pub name: String,
    pub parents: Vec<TypeId>,
    pub span: Span,
}

/// A union of types (`(either a b)`); a single type is a union of one.
pub type TypeSet = Vec<TypeId>;

#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub types: TypeSet,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Predicate {
    pub name: String,
    pub params: Vec<TypeSet>,
    pub span: Span,
}

impl Predicate {
    pub fn arity(&self) -> usize {
        self.params.len()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Term {
    /// The schema's i-th parameter.
    Param(usize),
    /// A domain constant.
    Object(ObjectId),
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Atom {
    pub predicate: PredicateId,
    pub args: Vec<Term>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Literal {
    Atom {
        atom: Atom,
        positive: bool,
    },
    Equal {
        left: Term,
        right: Term,
        positive: bool,
    },
}

#[derive(Clone, Debug)]
pub struct Param {
    pub name: String,
    pub types: TypeSet,
}

/// An action schema.
#[derive(Clone, Debug)]
pub struct Schema {
    pub name: String,
    pub params: Vec<Param>,
    pub precondition: Vec<Literal>,
    pub add: Vec<Atom>,
    pub delete: Vec<Atom>,
    /// The schema's PDDL text as written in the domain file.
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Domain {
    pub name: String,
    pub source: Arc<Source>,
    pub requirements: Vec<String>,
    /// `types[0]` is `object`.
    pub types: Vec<Type>,
    /// `subtype[a][b]`: `a` is `b` or a descendant of `b`.
    pub subtype: Vec<Vec<bool>>,
    pub constants: Vec<Object>,
    pub predicates: Vec<Predicate>,
    pub schemas: Vec<Schema>,
}

impl Domain {
    pub fn type_name(&self, set: &[TypeId]) -> String {
        match set {
            [one] => format!("`{}`", excerpt(&self.types[*one].name)),
            many => {
                let names: Vec<_> = many.iter().map(|t| self.types[*t].name.as_str()).collect();
                format!("`{}`", excerpt(&format!("(either {})", names.join(" "))))
            }
        }
    }

    /// Every member of `inner` is a subtype of some member of `outer`.
    pub fn fits(&self, inner: &[TypeId], outer: &[TypeId]) -> bool {
        inner
            .iter()
            .all(|&i| outer.iter().any(|&o| self.subtype[i][o]))
    }

    /// Per predicate: static, that is no schema adds or deletes it.
    pub fn static_predicates(&self) -> Vec<bool> {
        let mut s = vec![true; self.predicates.len()];
        for schema in &self.schemas {
            for a in schema.add.iter().chain(&schema.delete) {
                s[a.predicate] = false;
            }
        }
        s
    }

    /// An object whose declared types are `object_types` belongs to `set`.
    pub fn is_of(&self, object_types: &[TypeId], set: &[TypeId]) -> bool {
        object_types
            .iter()
            .any(|&i| set.iter().any(|&o| self.subtype[i][o]))
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroundAtom {
    pub predicate: PredicateId,
    pub args: Vec<ObjectId>,
}

/// A ground atom borrowed from [`GroundAtoms`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GroundAtomRef<'a> {
    pub predicate: PredicateId,
    pub args: &'a [ObjectId],
}

impl GroundAtomRef<'_> {
    pub fn to_owned(self) -> GroundAtom {
        GroundAtom {
            predicate: self.predicate,
            args: self.args.to_vec(),
        }
    }
}

impl<'a> From<&'a GroundAtom> for GroundAtomRef<'a> {
    fn from(atom: &'a GroundAtom) -> GroundAtomRef<'a> {
        GroundAtomRef {
            predicate: atom.predicate,
            args: &atom.args,
        }
    }
}

/// Ground atoms with their arguments end to end in one list (a problem's `:init`).
///
/// Rationale: a vector of arguments per atom was an allocation and a free per atom, 32,000
/// of each on droneworld_simple 100x100.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GroundAtoms {
    /// Per atom: its predicate and where its arguments end in `args`.
    heads: Vec<(PredicateId, u32)>,
    args: Vec<ObjectId>,
}

impl GroundAtoms {
    pub fn with_capacity(atoms: usize, args: usize) -> GroundAtoms {
        GroundAtoms {
            heads: Vec::with_capacity(atoms),
            args: Vec::with_capacity(args),
        }
    }

    pub fn push(&mut self, atom: GroundAtomRef<'_>) {
        self.args.extend_from_slice(atom.args);
        self.heads.push((atom.predicate, self.args.len() as u32));
    }

    pub fn len(&self) -> usize {
        self.heads.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heads.is_empty()
    }

    pub fn get(&self, i: usize) -> GroundAtomRef<'_> {
        let (predicate, end) = self.heads[i];
        let start = i.checked_sub(1).map_or(0, |j| self.heads[j].1);
        GroundAtomRef {
            predicate,
            args: &self.args[start as usize..end as usize],
        }
    }

    pub fn iter(&self) -> GroundAtomsIter<'_> {
        GroundAtomsIter {
            atoms: self,
            next: 0,
        }
    }
}

/// The atoms of a [`GroundAtoms`], in order.
#[derive(Clone)]
pub struct GroundAtomsIter<'a> {
    atoms: &'a GroundAtoms,
    next: usize,
}

impl<'a> Iterator for GroundAtomsIter<'a> {
    type Item = GroundAtomRef<'a>;

    fn next(&mut self) -> Option<GroundAtomRef<'a>> {
        let atom = (self.next < self.atoms.len()).then(|| self.atoms.get(self.next))?;
        self.next += 1;
        Some(atom)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.atoms.len() - self.next;
        (n, Some(n))
    }
}

impl ExactSizeIterator for GroundAtomsIter<'_> {}

impl<'a> IntoIterator for &'a GroundAtoms {
    type Item = GroundAtomRef<'a>;
    type IntoIter = GroundAtomsIter<'a>;

    fn into_iter(self) -> GroundAtomsIter<'a> {
        self.iter()
    }
}

impl FromIterator<GroundAtom> for GroundAtoms {
    fn from_iter<I: IntoIterator<Item = GroundAtom>>(atoms: I) -> GroundAtoms {
        let mut all = GroundAtoms::default();
        for atom in atoms {
            all.push((&atom).into());
        }
        all
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GoalLiteral {
    pub atom: GroundAtom,
    pub positive: bool,
}

#[derive(Clone, Debug)]
pub struct Problem {
    pub name: String,
    pub source: Arc<Source>,
    /// Domain constants first, then the problem's objects.
    pub objects: Vec<Object>,
    /// Duplicates removed, in first-seen order.
    pub init: GroundAtoms,
    pub goal: Vec<GoalLiteral>,
    /// The goal holds a ground equality that is false (`(= a b)` or `(not (= a a))`).
    pub goal_contradiction: bool,
}

impl Problem {
    pub fn atom_text(&self, domain: &Domain, atom: &GroundAtom) -> String {
        let mut s = format!("({}", domain.predicates[atom.predicate].name);
        for &a in &atom.args {
            s.push(' ');
            s.push_str(&self.objects[a].name);
        }
        s.push(')');
        s
    }
}

/// Parses and checks a domain file.
pub fn load_domain(source: &Arc<Source>) -> Result<Domain, Error> {
    let ast = syntax::parse_domain(source)?;
    check::domain(source, &ast)
}

/// Parses and checks a problem file against its domain.
pub fn load_problem(domain: &Domain, source: &Arc<Source>) -> Result<Problem, Error> {
    let ast = syntax::parse_problem(source)?;
    check_problem(domain, source, &ast)
}

/// Checks the syntax tree of a problem file (`source`) against its domain.
pub fn check_problem(
    domain: &Domain,
    source: &Arc<Source>,
    ast: &syntax::ProblemAst,
) -> Result<Problem, Error> {
    check::problem(domain, source, ast)
}

#[cfg(test)]
mod tests;
