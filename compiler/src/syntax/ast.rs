//! The syntax tree of a domain or problem file, as written: names lower-cased, every node
//! with its span. Nothing is resolved here; `semantic` turns it into the checked model.
//!
//! Names are interned: each distinct name of a file is stored once in its [`Symbols`], and a
//! [`Name`] holds its number, so a syntax tree holds no string per token.
//!
//! Rationale: a `String` per name was a sixth of loading droneworld_simple 100x100 (130,000
//! names, 10,000 distinct); numbers also let `semantic` resolve names by indexing a table.

use std::hash::BuildHasher;

use crate::diagnostics::Span;

/// A name's number in its file's [`Symbols`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Sym(pub u32);

/// The distinct names of one file, lower-cased, numbered in order of first occurrence.
///
/// Rationale: the names lie end to end in one string and the table holds only their numbers,
/// so a new name allocates nothing of its own (a `Box<str>` in a list and another as the
/// table's key were two allocations a name). Hashed with foldhash (hashbrown's default), not
/// FxHash: on the names of a grid (`p_12_34`) FxHash's table probes compared strings several
/// times a lookup.
#[derive(Clone, Default)]
pub struct Symbols {
    text: String,
    /// Per name: where it ends in `text` (it starts where the one before ends).
    ends: Vec<u32>,
    ids: hashbrown::HashTable<Sym>,
    hasher: hashbrown::DefaultHashBuilder,
    /// Scratch space for lower-casing a name that has upper-case letters.
    lower: String,
}

impl Symbols {
    /// The number of `text` lower-cased, numbering it if it is new.
    pub fn intern(&mut self, text: &str) -> Sym {
        let text = if text.bytes().any(|b| b.is_ascii_uppercase()) {
            self.lower.clear();
            self.lower.push_str(text);
            self.lower.make_ascii_lowercase();
            self.lower.as_str()
        } else {
            text
        };
        let Symbols {
            text: all,
            ends,
            ids,
            hasher,
            ..
        } = self;
        let name = |sym: Sym| {
            let start = (sym.0 as usize).checked_sub(1).map_or(0, |i| ends[i]);
            &all[start as usize..ends[sym.0 as usize] as usize]
        };
        let hash = hasher.hash_one(text);
        match ids.entry(
            hash,
            |&sym| name(sym) == text,
            |&sym| hasher.hash_one(name(sym)),
        ) {
            hashbrown::hash_table::Entry::Occupied(entry) => *entry.get(),
            hashbrown::hash_table::Entry::Vacant(entry) => {
                let sym = Sym(ends.len() as u32);
                entry.insert(sym);
                all.push_str(text);
                ends.push(all.len() as u32);
                sym
            }
        }
    }

    /// The number of `text` (lower-case), if the file has that name.
    pub fn get(&self, text: &str) -> Option<Sym> {
        self.ids
            .find(self.hasher.hash_one(text), |&sym| self.text(sym) == text)
            .copied()
    }

    pub fn text(&self, sym: Sym) -> &str {
        let i = sym.0 as usize;
        let start = i.checked_sub(1).map_or(0, |j| self.ends[j]);
        &self.text[start as usize..self.ends[i] as usize]
    }

    /// How many distinct names: every [`Sym`] of the file is below it.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    fn texts(&self) -> impl Iterator<Item = &str> {
        (0..self.len() as u32).map(|i| self.text(Sym(i)))
    }
}

/// Two tables are equal when they number the same names alike.
impl PartialEq for Symbols {
    fn eq(&self, other: &Symbols) -> bool {
        self.text == other.text && self.ends == other.ends
    }
}

impl Eq for Symbols {}

impl std::fmt::Debug for Symbols {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.texts()).finish()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Name {
    pub sym: Sym,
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

impl Atom {
    pub fn as_ref(&self) -> AtomRef<'_> {
        AtomRef {
            predicate: self.predicate,
            args: &self.args,
            span: self.span,
        }
    }
}

/// An atom borrowed from an [`Atom`] or an [`AtomList`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtomRef<'a> {
    pub predicate: Name,
    pub args: &'a [Term],
    pub span: Span,
}

/// Atoms with their arguments end to end in one list (a problem's `:init`).
///
/// Rationale: an argument vector per atom was an allocation per atom and a third of the
/// memory of a large problem's syntax tree (droneworld_simple 300x300: 360,000 atoms).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct AtomList {
    /// Per atom: its predicate, its span and where its arguments end in `args`.
    heads: Vec<(Name, Span, u32)>,
    args: Vec<Term>,
}

impl AtomList {
    /// Makes room for `atoms` more atoms of `args` more arguments in all.
    pub fn reserve(&mut self, atoms: usize, args: usize) {
        self.heads.reserve(atoms);
        self.args.reserve(args);
    }

    pub fn push(&mut self, predicate: Name, args: impl IntoIterator<Item = Term>, span: Span) {
        self.args.extend(args);
        self.heads.push((predicate, span, self.args.len() as u32));
    }

    pub fn len(&self) -> usize {
        self.heads.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heads.is_empty()
    }

    pub fn get(&self, i: usize) -> AtomRef<'_> {
        let (predicate, span, end) = self.heads[i];
        let start = match i {
            0 => 0,
            _ => self.heads[i - 1].2,
        };
        AtomRef {
            predicate,
            args: &self.args[start as usize..end as usize],
            span,
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = AtomRef<'_>> {
        (0..self.len()).map(|i| self.get(i))
    }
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
    pub symbols: Symbols,
    pub name: Name,
    pub requirements: Vec<Name>,
    pub types: Vec<TypedName>,
    pub constants: Vec<TypedName>,
    pub predicates: Vec<PredicateDecl>,
    pub actions: Vec<ActionDecl>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProblemAst {
    pub symbols: Symbols,
    pub name: Name,
    pub domain: Name,
    pub requirements: Vec<Name>,
    pub objects: Vec<TypedName>,
    pub init: AtomList,
    pub goal: Option<Condition>,
}

/// A plan file: its steps and their names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub symbols: Symbols,
    pub steps: Vec<PlanStep>,
}

/// One step of a plan file: `(name arg ...)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanStep {
    pub action: Name,
    pub args: Vec<Name>,
    pub span: Span,
}
