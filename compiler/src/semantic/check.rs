//! Name resolution and type checking: syntax tree -> checked model.
//!
//! Names are resolved through [`SymIndex`]es, tables indexed by a name's [`ast::Sym`]: a
//! problem's tens of thousands of :init arguments are looked up without hashing a string.

use std::hash::BuildHasher;
use std::sync::Arc;

use hashbrown::HashTable;

use super::*;
use crate::diagnostics::{excerpt, Error, ErrorKind, Source, Span};
use crate::syntax::ast;

type Result<T> = std::result::Result<T, Error>;

/// What each name of a file denotes in one namespace (types, objects, ...), by its number.
type SymIndex = Vec<Option<usize>>;

struct Checker<'a> {
    source: &'a Arc<Source>,
    symbols: &'a ast::Symbols,
}

impl Checker<'_> {
    fn error(&self, kind: ErrorKind, span: Span, label: impl Into<String>) -> Error {
        Error::new(kind, self.source.clone(), span, label)
    }

    fn text(&self, name: &ast::Name) -> &str {
        self.symbols.text(name.sym)
    }

    /// An index of every name of the file, none yet denoting anything.
    fn index(&self) -> SymIndex {
        vec![None; self.symbols.len()]
    }

    /// `index` with the file's names among `names` (in order) denoting their position.
    fn index_of<'n>(&self, names: impl Iterator<Item = &'n str>) -> SymIndex {
        let mut index = self.index();
        for (i, name) in names.enumerate() {
            if let Some(sym) = self.symbols.get(name) {
                index[sym.0 as usize] = Some(i);
            }
        }
        index
    }

    fn unknown_type(&self, name: &ast::Name) -> Error {
        self.error(
            ErrorKind::UnknownType {
                name: self.text(name).into(),
            },
            name.span,
            "not declared in :types",
        )
    }
}

fn lookup(index: &SymIndex, name: &ast::Name) -> Option<usize> {
    index[name.sym.0 as usize]
}

struct TypeTable {
    types: Vec<Type>,
    index: SymIndex,
}

impl TypeTable {
    fn resolve_set(&self, ck: &Checker<'_>, spec: &Option<ast::TypeSpec>) -> Result<TypeSet> {
        let lookup = |n: &ast::Name| lookup(&self.index, n).ok_or_else(|| ck.unknown_type(n));
        match spec {
            None => Ok(vec![OBJECT_TYPE]),
            Some(ast::TypeSpec::Single(n)) => Ok(vec![lookup(n)?]),
            Some(ast::TypeSpec::Either { members, .. }) => {
                let mut set = members.iter().map(lookup).collect::<Result<Vec<_>>>()?;
                set.sort_unstable();
                set.dedup();
                Ok(set)
            }
        }
    }
}

pub(super) fn domain(source: &Arc<Source>, ast: &ast::DomainAst) -> Result<Domain> {
    let ck = Checker {
        source,
        symbols: &ast.symbols,
    };
    let table = types(&ck, &ast.types)?;
    let subtype = subtype_matrix(&ck, &table.types)?;
    let mut domain = Domain {
        name: ck.text(&ast.name).into(),
        source: source.clone(),
        requirements: ast.requirements.iter().map(|r| ck.text(r).into()).collect(),
        types: table.types.clone(),
        subtype,
        constants: Vec::new(),
        predicates: Vec::new(),
        schemas: Vec::new(),
    };
    let mut constant_index = ck.index();
    for c in &ast.constants {
        let types = table.resolve_set(&ck, &c.ty)?;
        declare(
            &ck,
            &mut constant_index,
            &c.name,
            domain.constants.len(),
            "constant",
        )?;
        domain.constants.push(Object {
            name: ck.text(&c.name).into(),
            types,
            span: c.name.span,
        });
    }
    let mut predicate_index = ck.index();
    for p in &ast.predicates {
        declare(
            &ck,
            &mut predicate_index,
            &p.name,
            domain.predicates.len(),
            "predicate",
        )?;
        let params = p
            .params
            .iter()
            .map(|param| table.resolve_set(&ck, &param.ty))
            .collect::<Result<_>>()?;
        domain.predicates.push(Predicate {
            name: ck.text(&p.name).into(),
            params,
            span: p.name.span,
        });
    }
    let mut schema_index = ck.index();
    for a in &ast.actions {
        declare(
            &ck,
            &mut schema_index,
            &a.name,
            domain.schemas.len(),
            "action",
        )?;
        let mut param_index = ck.index();
        let mut params = Vec::new();
        for (i, p) in a.params.iter().enumerate() {
            declare(&ck, &mut param_index, &p.name, i, "parameter")?;
            params.push(Param {
                name: ck.text(&p.name).into(),
                types: table.resolve_set(&ck, &p.ty)?,
            });
        }
        let scope = Scope {
            domain: &domain,
            predicate_index: &predicate_index,
            constant_index: &constant_index,
            param_index: &param_index,
            params: &params,
        };
        let mut precondition = Vec::new();
        if let Some(cond) = &a.precondition {
            scope.literals(&ck, cond, true, &mut precondition)?;
        }
        let mut add = Vec::new();
        let mut delete = Vec::new();
        for effect in &a.effects {
            match effect {
                ast::Effect::Add(atom) => add.push(scope.atom(&ck, atom)?),
                ast::Effect::Delete { atom, .. } => delete.push(scope.atom(&ck, atom)?),
            }
        }
        let text = source.text()[a.span.start()..a.span.end()].to_string();
        domain.schemas.push(Schema {
            name: ck.text(&a.name).into(),
            params,
            precondition,
            add,
            delete,
            text,
            span: a.span,
        });
    }
    Ok(domain)
}

fn declare(
    ck: &Checker<'_>,
    index: &mut SymIndex,
    name: &ast::Name,
    id: usize,
    what: &'static str,
) -> Result<()> {
    if index[name.sym.0 as usize].replace(id).is_some() {
        let shown = match what {
            "parameter" => format!("?{}", ck.text(name)),
            _ => ck.text(name).into(),
        };
        return Err(ck.error(
            ErrorKind::Duplicate { what, name: shown },
            name.span,
            format!("this {what} is declared twice"),
        ));
    }
    Ok(())
}

/// Declared types; a type listed twice gets the union of its parents (multiple inheritance,
/// as in IPC Storage), a parent that is never listed itself is a child of `object`.
fn types(ck: &Checker<'_>, decls: &[ast::TypedName]) -> Result<TypeTable> {
    let mut table = TypeTable {
        types: vec![Type {
            name: "object".into(),
            parents: Vec::new(),
            span: Span::default(),
        }],
        index: ck.index_of(["object"].into_iter()),
    };
    let intern = |table: &mut TypeTable, n: &ast::Name| -> TypeId {
        if let Some(id) = lookup(&table.index, n) {
            return id;
        }
        table.types.push(Type {
            name: ck.text(n).into(),
            parents: Vec::new(),
            span: n.span,
        });
        table.index[n.sym.0 as usize] = Some(table.types.len() - 1);
        table.types.len() - 1
    };
    for d in decls {
        let child = intern(&mut table, &d.name);
        let parents: Vec<&ast::Name> = match &d.ty {
            None => Vec::new(),
            Some(ast::TypeSpec::Single(n)) => vec![n],
            Some(ast::TypeSpec::Either { members, .. }) => members.iter().collect(),
        };
        for p in parents {
            let parent = intern(&mut table, p);
            if parent == child && child != OBJECT_TYPE {
                return Err(ck.error(
                    ErrorKind::CyclicType {
                        name: ck.text(p).into(),
                    },
                    p.span,
                    "a type cannot be its own parent",
                ));
            }
            if child != OBJECT_TYPE && !table.types[child].parents.contains(&parent) {
                table.types[child].parents.push(parent);
            }
        }
    }
    for t in table.types.iter_mut().skip(1) {
        if t.parents.is_empty() {
            t.parents.push(OBJECT_TYPE);
        }
    }
    Ok(table)
}

fn subtype_matrix(ck: &Checker<'_>, types: &[Type]) -> Result<Vec<Vec<bool>>> {
    let n = types.len();
    let mut sub = vec![vec![false; n]; n];
    for (start, row) in sub.iter_mut().enumerate() {
        let mut stack = vec![start];
        while let Some(t) = stack.pop() {
            if row[t] {
                continue;
            }
            row[t] = true;
            for &p in &types[t].parents {
                if p == start {
                    return Err(ck.error(
                        ErrorKind::CyclicType {
                            name: types[start].name.clone(),
                        },
                        types[start].span,
                        "this type is (indirectly) its own ancestor",
                    ));
                }
                stack.push(p);
            }
        }
    }
    Ok(sub)
}

struct Scope<'a> {
    domain: &'a Domain,
    predicate_index: &'a SymIndex,
    constant_index: &'a SymIndex,
    param_index: &'a SymIndex,
    params: &'a [Param],
}

impl Scope<'_> {
    fn term(&self, ck: &Checker<'_>, term: &ast::Term) -> Result<(Term, TypeSet)> {
        match term {
            ast::Term::Variable(n) => match lookup(self.param_index, n) {
                Some(i) => Ok((Term::Param(i), self.params[i].types.clone())),
                None => Err(ck.error(
                    ErrorKind::UndeclaredVariable {
                        name: ck.text(n).into(),
                    },
                    n.span,
                    "not a parameter of this action",
                )),
            },
            ast::Term::Constant(n) => match lookup(self.constant_index, n) {
                Some(i) => Ok((Term::Object(i), self.domain.constants[i].types.clone())),
                None => Err(ck.error(
                    ErrorKind::UnknownObject {
                        name: ck.text(n).into(),
                    },
                    n.span,
                    "not declared in the domain's :constants",
                )),
            },
        }
    }

    fn atom(&self, ck: &Checker<'_>, atom: &ast::Atom) -> Result<Atom> {
        let predicate = resolve_predicate(ck, self.domain, self.predicate_index, atom.as_ref())?;
        let mut args = Vec::with_capacity(atom.args.len());
        for (arg, expected) in atom
            .args
            .iter()
            .zip(&self.domain.predicates[predicate].params)
        {
            let (term, types) = self.term(ck, arg)?;
            let ok = match term {
                Term::Param(_) => self.domain.fits(&types, expected),
                Term::Object(_) => self.domain.is_of(&types, expected),
            };
            if !ok {
                let what = match arg {
                    ast::Term::Variable(n) => format!("parameter `?{}`", excerpt(ck.text(n))),
                    ast::Term::Constant(n) => format!("constant `{}`", excerpt(ck.text(n))),
                };
                return Err(ck.error(
                    ErrorKind::WrongType {
                        what,
                        found: self.domain.type_name(&types),
                        expected: self.domain.type_name(expected),
                    },
                    arg.span(),
                    format!("expected {}", self.domain.type_name(expected)),
                ));
            }
            args.push(term);
        }
        Ok(Atom { predicate, args })
    }

    fn literals(
        &self,
        ck: &Checker<'_>,
        cond: &ast::Condition,
        positive: bool,
        out: &mut Vec<Literal>,
    ) -> Result<()> {
        match cond {
            ast::Condition::And { parts, span } => {
                if !positive {
                    return Err(ck.error(
                        ErrorKind::Unsupported {
                            feature: "negation of a compound formula".into(),
                        },
                        *span,
                        "`not` may only wrap an atom or an equality",
                    ));
                }
                for p in parts {
                    self.literals(ck, p, true, out)?;
                }
            }
            ast::Condition::Not { inner, .. } => self.literals(ck, inner, !positive, out)?,
            ast::Condition::Atom(atom) => out.push(Literal::Atom {
                atom: self.atom(ck, atom)?,
                positive,
            }),
            ast::Condition::Equal { left, right, .. } => {
                let (left, _) = self.term(ck, left)?;
                let (right, _) = self.term(ck, right)?;
                out.push(Literal::Equal {
                    left,
                    right,
                    positive,
                });
            }
        }
        Ok(())
    }
}

fn resolve_predicate(
    ck: &Checker<'_>,
    domain: &Domain,
    index: &SymIndex,
    atom: ast::AtomRef<'_>,
) -> Result<PredicateId> {
    let Some(predicate) = lookup(index, &atom.predicate) else {
        return Err(ck.error(
            ErrorKind::UnknownPredicate {
                name: ck.text(&atom.predicate).into(),
            },
            atom.predicate.span,
            "not declared in the domain's :predicates",
        ));
    };
    let expected = domain.predicates[predicate].arity();
    if atom.args.len() != expected {
        return Err(ck.error(
            ErrorKind::WrongArity {
                name: ck.text(&atom.predicate).into(),
                expected,
                found: atom.args.len(),
            },
            atom.span,
            format!("expected {expected} argument(s)"),
        ));
    }
    Ok(predicate)
}

pub(super) fn problem(
    domain: &Domain,
    source: &Arc<Source>,
    ast: &ast::ProblemAst,
) -> Result<Problem> {
    let ck = Checker {
        source,
        symbols: &ast.symbols,
    };
    if ck.text(&ast.domain) != domain.name {
        return Err(ck.error(
            ErrorKind::DomainMismatch {
                expected: domain.name.clone(),
                found: ck.text(&ast.domain).into(),
            },
            ast.domain.span,
            format!("expected `{}`", excerpt(&domain.name)),
        ));
    }
    let table = TypeTable {
        index: ck.index_of(domain.types.iter().map(|t| t.name.as_str())),
        types: Vec::new(),
    };
    let mut objects = domain.constants.clone();
    let mut object_index = ck.index_of(objects.iter().map(|o| o.name.as_str()));
    objects.reserve(ast.objects.len());
    for o in &ast.objects {
        let types = table.resolve_set(&ck, &o.ty)?;
        let slot = &mut object_index[o.name.sym.0 as usize];
        if let Some(existing) = *slot {
            let what = if existing < domain.constants.len() {
                "object (already a domain constant)"
            } else {
                "object"
            };
            return Err(ck.error(
                ErrorKind::Duplicate {
                    what,
                    name: ck.text(&o.name).into(),
                },
                o.name.span,
                "declared twice",
            ));
        }
        *slot = Some(objects.len());
        objects.push(Object {
            name: ck.text(&o.name).into(),
            types,
            span: o.name.span,
        });
    }
    let predicate_index = ck.index_of(domain.predicates.iter().map(|p| p.name.as_str()));
    let ground = |atom: ast::AtomRef<'_>,
                  section: &str,
                  args: &mut Vec<ObjectId>|
     -> Result<PredicateId> {
        let predicate = resolve_predicate(&ck, domain, &predicate_index, atom)?;
        args.clear();
        for (arg, expected) in atom.args.iter().zip(&domain.predicates[predicate].params) {
            let n = match arg {
                ast::Term::Constant(n) => n,
                ast::Term::Variable(n) => {
                    return Err(ck.error(
                        ErrorKind::Malformed {
                            message: format!("variable `?{}` in {section}", excerpt(ck.text(n))),
                        },
                        n.span,
                        format!("{section} atoms are ground: expected an object"),
                    ))
                }
            };
            let Some(obj) = lookup(&object_index, n) else {
                return Err(ck.error(
                    ErrorKind::UnknownObject {
                        name: ck.text(n).into(),
                    },
                    n.span,
                    "not declared in :objects or the domain's :constants",
                ));
            };
            if !domain.is_of(&objects[obj].types, expected) {
                return Err(ck.error(
                    ErrorKind::WrongType {
                        what: format!("object `{}`", excerpt(ck.text(n))),
                        found: domain.type_name(&objects[obj].types),
                        expected: domain.type_name(expected),
                    },
                    n.span,
                    format!("expected {}", domain.type_name(expected)),
                ));
            }
            args.push(obj);
        }
        Ok(predicate)
    };
    let mut args = Vec::new();
    let init_args = ast.init.iter().map(|a| a.args.len()).sum();
    let mut init = GroundAtoms::with_capacity(ast.init.len(), init_args);
    // The atoms of `init`, by position: a repeated atom is recognised without a copy of it.
    let mut seen = HashTable::<u32>::with_capacity(ast.init.len());
    let hasher = rustc_hash::FxBuildHasher;
    for atom in ast.init.iter() {
        let predicate = ground(atom, ":init", &mut args)?;
        let g = GroundAtomRef {
            predicate,
            args: &args,
        };
        let hash = hasher.hash_one(g);
        if seen.find(hash, |&i| init.get(i as usize) == g).is_none() {
            seen.insert_unique(hash, init.len() as u32, |&i| {
                hasher.hash_one(init.get(i as usize))
            });
            init.push(g);
        }
    }
    let mut goal = Vec::new();
    let mut goal_contradiction = false;
    if let Some(cond) = &ast.goal {
        let mut stack = vec![(cond, true)];
        while let Some((c, positive)) = stack.pop() {
            match c {
                ast::Condition::And { parts, span } => {
                    if !positive {
                        return Err(ck.error(
                            ErrorKind::Unsupported {
                                feature: "negation of a compound formula".into(),
                            },
                            *span,
                            "`not` may only wrap an atom or an equality",
                        ));
                    }
                    stack.extend(parts.iter().rev().map(|p| (p, true)));
                }
                ast::Condition::Not { inner, .. } => stack.push((inner, !positive)),
                ast::Condition::Atom(atom) => goal.push(GoalLiteral {
                    atom: GroundAtom {
                        predicate: ground(atom.as_ref(), ":goal", &mut args)?,
                        args: args.clone(),
                    },
                    positive,
                }),
                ast::Condition::Equal { left, right, span } => {
                    let resolve = |t: &ast::Term| match t {
                        ast::Term::Constant(n) => lookup(&object_index, n).ok_or_else(|| {
                            ck.error(
                                ErrorKind::UnknownObject {
                                    name: ck.text(n).into(),
                                },
                                n.span,
                                "not declared in :objects or the domain's :constants",
                            )
                        }),
                        ast::Term::Variable(n) => Err(ck.error(
                            ErrorKind::Malformed {
                                message: format!("variable `?{}` in :goal", excerpt(ck.text(n))),
                            },
                            *span,
                            ":goal literals are ground: expected an object",
                        )),
                    };
                    if (resolve(left)? == resolve(right)?) != positive {
                        goal_contradiction = true;
                    }
                }
            }
        }
    }
    Ok(Problem {
        name: ck.text(&ast.name).into(),
        source: source.clone(),
        objects,
        init,
        goal,
        goal_contradiction,
    })
}
