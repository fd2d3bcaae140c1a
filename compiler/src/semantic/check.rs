//! Name resolution and type checking: syntax tree -> checked model.

use std::sync::Arc;

use rustc_hash::FxHashMap;

use super::*;
use crate::diagnostics::{excerpt, Error, ErrorKind, Source, Span};
use crate::syntax::ast;

type Result<T> = std::result::Result<T, Error>;

struct Checker<'a> {
    source: &'a Arc<Source>,
}

impl Checker<'_> {
    fn error(&self, kind: ErrorKind, span: Span, label: impl Into<String>) -> Error {
        Error::new(kind, self.source.clone(), span, label)
    }

    fn unknown_type(&self, name: &ast::Name) -> Error {
        self.error(
            ErrorKind::UnknownType {
                name: name.text.clone(),
            },
            name.span,
            "not declared in :types",
        )
    }
}

struct TypeTable {
    types: Vec<Type>,
    index: FxHashMap<String, TypeId>,
}

impl TypeTable {
    fn resolve_set(&self, ck: &Checker<'_>, spec: &Option<ast::TypeSpec>) -> Result<TypeSet> {
        let lookup = |n: &ast::Name| {
            self.index
                .get(&n.text)
                .copied()
                .ok_or_else(|| ck.unknown_type(n))
        };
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
    let ck = Checker { source };
    let table = types(&ck, &ast.types)?;
    let subtype = subtype_matrix(&ck, &table.types)?;
    let mut domain = Domain {
        name: ast.name.text.clone(),
        source: source.clone(),
        requirements: ast.requirements.iter().map(|r| r.text.clone()).collect(),
        types: table.types.clone(),
        subtype,
        constants: Vec::new(),
        predicates: Vec::new(),
        schemas: Vec::new(),
    };
    let mut constant_index = FxHashMap::default();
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
            name: c.name.text.clone(),
            types,
            span: c.name.span,
        });
    }
    let mut predicate_index = FxHashMap::default();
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
            name: p.name.text.clone(),
            params,
            span: p.name.span,
        });
    }
    let mut schema_index = FxHashMap::default();
    for a in &ast.actions {
        declare(
            &ck,
            &mut schema_index,
            &a.name,
            domain.schemas.len(),
            "action",
        )?;
        let mut param_index = FxHashMap::default();
        let mut params = Vec::new();
        for (i, p) in a.params.iter().enumerate() {
            declare(&ck, &mut param_index, &p.name, i, "parameter")?;
            params.push(Param {
                name: p.name.text.clone(),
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
        let text = source.text()[a.span.start..a.span.end].to_string();
        domain.schemas.push(Schema {
            name: a.name.text.clone(),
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
    index: &mut FxHashMap<String, usize>,
    name: &ast::Name,
    id: usize,
    what: &'static str,
) -> Result<()> {
    if index.insert(name.text.clone(), id).is_some() {
        let shown = match what {
            "parameter" => format!("?{}", name.text),
            _ => name.text.clone(),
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
        index: FxHashMap::default(),
    };
    table.index.insert("object".into(), OBJECT_TYPE);
    let intern = |table: &mut TypeTable, n: &ast::Name| -> TypeId {
        if let Some(&id) = table.index.get(&n.text) {
            return id;
        }
        table.types.push(Type {
            name: n.text.clone(),
            parents: Vec::new(),
            span: n.span,
        });
        table.index.insert(n.text.clone(), table.types.len() - 1);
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
                        name: p.text.clone(),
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
    predicate_index: &'a FxHashMap<String, PredicateId>,
    constant_index: &'a FxHashMap<String, ObjectId>,
    param_index: &'a FxHashMap<String, usize>,
    params: &'a [Param],
}

impl Scope<'_> {
    fn term(&self, ck: &Checker<'_>, term: &ast::Term) -> Result<(Term, TypeSet)> {
        match term {
            ast::Term::Variable(n) => match self.param_index.get(&n.text) {
                Some(&i) => Ok((Term::Param(i), self.params[i].types.clone())),
                None => Err(ck.error(
                    ErrorKind::UndeclaredVariable {
                        name: n.text.clone(),
                    },
                    n.span,
                    "not a parameter of this action",
                )),
            },
            ast::Term::Constant(n) => match self.constant_index.get(&n.text) {
                Some(&i) => Ok((Term::Object(i), self.domain.constants[i].types.clone())),
                None => Err(ck.error(
                    ErrorKind::UnknownObject {
                        name: n.text.clone(),
                    },
                    n.span,
                    "not declared in the domain's :constants",
                )),
            },
        }
    }

    fn atom(&self, ck: &Checker<'_>, atom: &ast::Atom) -> Result<Atom> {
        let predicate = resolve_predicate(ck, self.domain, self.predicate_index, atom)?;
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
                    ast::Term::Variable(n) => format!("parameter `?{}`", excerpt(&n.text)),
                    ast::Term::Constant(n) => format!("constant `{}`", excerpt(&n.text)),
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
    index: &FxHashMap<String, PredicateId>,
    atom: &ast::Atom,
) -> Result<PredicateId> {
    let Some(&predicate) = index.get(&atom.predicate.text) else {
        return Err(ck.error(
            ErrorKind::UnknownPredicate {
                name: atom.predicate.text.clone(),
            },
            atom.predicate.span,
            "not declared in the domain's :predicates",
        ));
    };
    let expected = domain.predicates[predicate].arity();
    if atom.args.len() != expected {
        return Err(ck.error(
            ErrorKind::WrongArity {
                name: atom.predicate.text.clone(),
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
    let ck = Checker { source };
    if ast.domain.text != domain.name {
        return Err(ck.error(
            ErrorKind::DomainMismatch {
                expected: domain.name.clone(),
                found: ast.domain.text.clone(),
            },
            ast.domain.span,
            format!("expected `{}`", excerpt(&domain.name)),
        ));
    }
    let table = TypeTable {
        index: domain
            .types
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.clone(), i))
            .collect(),
        types: domain.types.clone(),
    };
    let mut objects = domain.constants.clone();
    let mut object_index: FxHashMap<String, ObjectId> = objects
        .iter()
        .enumerate()
        .map(|(i, o)| (o.name.clone(), i))
        .collect();
    for o in &ast.objects {
        let types = table.resolve_set(&ck, &o.ty)?;
        if let Some(&existing) = object_index.get(&o.name.text) {
            let what = if existing < domain.constants.len() {
                "object (already a domain constant)"
            } else {
                "object"
            };
            return Err(ck.error(
                ErrorKind::Duplicate {
                    what,
                    name: o.name.text.clone(),
                },
                o.name.span,
                "declared twice",
            ));
        }
        object_index.insert(o.name.text.clone(), objects.len());
        objects.push(Object {
            name: o.name.text.clone(),
            types,
            span: o.name.span,
        });
    }
    let predicate_index: FxHashMap<String, PredicateId> = domain
        .predicates
        .iter()
        .enumerate()
        .map(|(i, p)| (p.name.clone(), i))
        .collect();
    let ground = |atom: &ast::Atom, section: &str| -> Result<GroundAtom> {
        let predicate = resolve_predicate(&ck, domain, &predicate_index, atom)?;
        let mut args = Vec::with_capacity(atom.args.len());
        for (arg, expected) in atom.args.iter().zip(&domain.predicates[predicate].params) {
            let n = match arg {
                ast::Term::Constant(n) => n,
                ast::Term::Variable(n) => {
                    return Err(ck.error(
                        ErrorKind::Malformed {
                            message: format!("variable `?{}` in {section}", excerpt(&n.text)),
                        },
                        n.span,
                        format!("{section} atoms are ground: expected an object"),
                    ))
                }
            };
            let Some(&obj) = object_index.get(&n.text) else {
                return Err(ck.error(
                    ErrorKind::UnknownObject {
                        name: n.text.clone(),
                    },
                    n.span,
                    "not declared in :objects or the domain's :constants",
                ));
            };
            if !domain.is_of(&objects[obj].types, expected) {
                return Err(ck.error(
                    ErrorKind::WrongType {
                        what: format!("object `{}`", excerpt(&n.text)),
                        found: domain.type_name(&objects[obj].types),
                        expected: domain.type_name(expected),
                    },
                    n.span,
                    format!("expected {}", domain.type_name(expected)),
                ));
            }
            args.push(obj);
        }
        Ok(GroundAtom { predicate, args })
    };
    let mut init = Vec::with_capacity(ast.init.len());
    let mut seen = rustc_hash::FxHashSet::default();
    for atom in &ast.init {
        let g = ground(atom, ":init")?;
        if seen.insert(g.clone()) {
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
                    atom: ground(atom, ":goal")?,
                    positive,
                }),
                ast::Condition::Equal { left, right, span } => {
                    let resolve = |t: &ast::Term| match t {
                        ast::Term::Constant(n) => {
                            object_index.get(&n.text).copied().ok_or_else(|| {
                                ck.error(
                                    ErrorKind::UnknownObject {
                                        name: n.text.clone(),
                                    },
                                    n.span,
                                    "not declared in :objects or the domain's :constants",
                                )
                            })
                        }
                        ast::Term::Variable(n) => Err(ck.error(
                            ErrorKind::Malformed {
                                message: format!("variable `?{}` in :goal", excerpt(&n.text)),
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
        name: ast.name.text.clone(),
        source: source.clone(),
        objects,
        init,
        goal,
        goal_contradiction,
    })
}
