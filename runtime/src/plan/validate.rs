//! The plan validator: replays a plan on the domain's schemas (not on the grounded task, so
//! it also checks the grounder) and reports the first step whose precondition fails, with the
//! failing literal, or the goal literals left unsatisfied.

use std::sync::Arc;

use gasp_compiler::{
    excerpt, syntax, Domain, Error, ErrorKind, GroundAtom, Literal, ObjectId, Problem, Source,
    Span, Term,
};
use rustc_hash::{FxHashMap, FxHashSet};

/// A plan step resolved against the domain and problem.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Step {
    pub schema: usize,
    pub args: Vec<ObjectId>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Failure {
    /// Step `step` (1-based) is not applicable: `literal` does not hold.
    Precondition {
        step: usize,
        action: String,
        literal: String,
        span: Span,
    },
    /// All steps apply but these goal literals do not hold at the end.
    Goal { unsatisfied: Vec<String> },
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Validation {
    pub steps: usize,
    pub failure: Option<Failure>,
}

impl Validation {
    pub fn is_valid(&self) -> bool {
        self.failure.is_none()
    }
}

/// Parses a plan file and resolves its steps. Syntax errors, unknown actions or objects,
/// wrong arities and argument types are errors with the step's position.
pub fn read_plan(
    domain: &Domain,
    problem: &Problem,
    source: &Arc<Source>,
) -> Result<Vec<Step>, Error> {
    let schemas: FxHashMap<&str, usize> = domain
        .schemas
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.as_str(), i))
        .collect();
    let objects: FxHashMap<&str, ObjectId> = problem
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| (o.name.as_str(), i))
        .collect();
    let err = |kind, span, label: String| Error::new(kind, source.clone(), span, label);
    let mut steps = Vec::new();
    let plan = syntax::parse_plan(source)?;
    let text = |name: &syntax::Name| plan.symbols.text(name.sym);
    for raw in &plan.steps {
        let Some(&schema) = schemas.get(text(&raw.action)) else {
            return Err(err(
                ErrorKind::UnknownAction {
                    name: text(&raw.action).into(),
                },
                raw.action.span,
                format!("domain `{}` has no such action", excerpt(&domain.name)),
            ));
        };
        let params = &domain.schemas[schema].params;
        if raw.args.len() != params.len() {
            return Err(err(
                ErrorKind::WrongArity {
                    name: text(&raw.action).into(),
                    expected: params.len(),
                    found: raw.args.len(),
                },
                raw.span,
                format!("expected {} argument(s)", params.len()),
            ));
        }
        let mut args = Vec::with_capacity(params.len());
        for (name, param) in raw.args.iter().zip(params) {
            let Some(&obj) = objects.get(text(name)) else {
                return Err(err(
                    ErrorKind::UnknownObject {
                        name: text(name).into(),
                    },
                    name.span,
                    "not an object of the problem".into(),
                ));
            };
            if !domain.is_of(&problem.objects[obj].types, &param.types) {
                return Err(err(
                    ErrorKind::WrongType {
                        what: format!("object `{}`", excerpt(text(name))),
                        found: domain.type_name(&problem.objects[obj].types),
                        expected: domain.type_name(&param.types),
                    },
                    name.span,
                    format!(
                        "parameter `?{}` is {}",
                        excerpt(&param.name),
                        domain.type_name(&param.types)
                    ),
                ));
            }
            args.push(obj);
        }
        steps.push(Step {
            schema,
            args,
            span: raw.span,
        });
    }
    Ok(steps)
}

/// Replays `steps` from the initial state.
pub fn validate(domain: &Domain, problem: &Problem, steps: &[Step]) -> Validation {
    let mut state: FxHashSet<GroundAtom> = problem
        .init
        .iter()
        .map(gasp_compiler::GroundAtomRef::to_owned)
        .collect();
    for (i, step) in steps.iter().enumerate() {
        let schema = &domain.schemas[step.schema];
        let value = |t: &Term| match *t {
            Term::Param(p) => step.args[p],
            Term::Object(o) => o,
        };
        let ground = |atom: &gasp_compiler::Atom| GroundAtom {
            predicate: atom.predicate,
            args: atom.args.iter().map(value).collect(),
        };
        for lit in &schema.precondition {
            let (holds, text) = match lit {
                Literal::Atom { atom, positive } => {
                    let g = ground(atom);
                    let text = problem.atom_text(domain, &g);
                    (
                        state.contains(&g) == *positive,
                        if *positive {
                            text
                        } else {
                            format!("(not {text})")
                        },
                    )
                }
                Literal::Equal {
                    left,
                    right,
                    positive,
                } => {
                    let (l, r) = (value(left), value(right));
                    let text = format!(
                        "(= {} {})",
                        problem.objects[l].name, problem.objects[r].name
                    );
                    (
                        (l == r) == *positive,
                        if *positive {
                            text
                        } else {
                            format!("(not {text})")
                        },
                    )
                }
            };
            if !holds {
                let mut action = format!("({}", schema.name);
                for &a in &step.args {
                    action.push(' ');
                    action.push_str(&problem.objects[a].name);
                }
                action.push(')');
                return Validation {
                    steps: i,
                    failure: Some(Failure::Precondition {
                        step: i + 1,
                        action,
                        literal: text,
                        span: step.span,
                    }),
                };
            }
        }
        let deleted: Vec<GroundAtom> = schema.delete.iter().map(ground).collect();
        let added: Vec<GroundAtom> = schema.add.iter().map(ground).collect();
        for d in &deleted {
            state.remove(d);
        }
        state.extend(added);
    }
    let mut unsatisfied: Vec<String> = problem
        .goal
        .iter()
        .filter(|g| state.contains(&g.atom) != g.positive)
        .map(|g| {
            let text = problem.atom_text(domain, &g.atom);
            if g.positive {
                text
            } else {
                format!("(not {text})")
            }
        })
        .collect();
    if problem.goal_contradiction {
        unsatisfied.push("a ground equality in the goal is false".into());
    }
    Validation {
        steps: steps.len(),
        failure: (!unsatisfied.is_empty()).then_some(Failure::Goal { unsatisfied }),
    }
}
