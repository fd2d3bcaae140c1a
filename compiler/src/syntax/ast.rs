//! The syntax tree of a domain or problem file, as written: names lower-cased, every node
//! with its span. Nothing is resolved here; `semantic` turns it into the checked model.

use crate::diagnostics::Span;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Name {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TypeSpec {
    Single(Name),
    Either { members: Vec<Name>, span: Span },
}

/// A name (object, constant, type or variable without its `?`) with its declared type;
/// `None` means untyped, that is `object`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypedName {
    pub name: Name,
    pub ty: Option<TypeSpec>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Term {
    Variable(Name),
    Constant(Name),
}

impl Term {
    pub fn span(&self) -> Span {
        match self {
            Term::Variable(n) | Term::Constant(n) => n.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Atom {
    pub predicate: Name,
    pub args: Vec<Term>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Condition {
    And { parts: Vec<Condition>, span: Span },
    Not { inner: Box<Condition>, span: Span },
    Atom(Atom),
    Equal { left: Term, right: Term, span: Span },
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Effect {
    Add(Atom),
    Delete { atom: Atom, span: Span },
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PredicateDecl {
    pub name: Name,
    pub params: Vec<TypedName>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ActionDecl {
    pub name: Name,
    pub params: Vec<TypedName>,
    pub precondition: Option<Condition>,
    pub effects: Vec<Effect>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DomainAst {
    pub name: Name,
    pub requirements: Vec<Name>,
    pub types: Vec<TypedName>,
    pub constants: Vec<TypedName>,
    pub predicates: Vec<PredicateDecl>,
    pub actions: Vec<ActionDecl>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProblemAst {
    pub name: Name,
    pub domain: Name,
    pub requirements: Vec<Name>,
    pub objects: Vec<TypedName>,
    pub init: Vec<Atom>,
    pub goal: Option<Condition>,
}

/// One step of a plan file: `(name arg ...)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanStep {
    pub action: Name,
    pub args: Vec<Name>,
    pub span: Span,
}
