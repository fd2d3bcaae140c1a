//! pest pairs -> [`ast`](super::ast). Unsupported constructs become errors here.
//!
//! The atomic rules of the fast path (`init_atoms_fast`, `typed_names_fast`) yield one pair
//! for a whole section's atoms or list; their text is split and checked by
//! [`fast_words`](super::fast_words), and any word `problem_file` would read otherwise marks
//! the tree rejected.
//!
//! Invariant: a file read by `problem_file_fast` gives the syntax tree `problem_file` gives,
//! names interned in the same order (tested on the corpus).

use std::cell::{Cell, RefCell};
use std::sync::Arc;

use pest::iterators::Pair;

use super::ast::*;
use super::Rule;
use crate::diagnostics::{Error, ErrorKind, Source, Span};

pub(super) struct Builder<'s> {
    source: &'s Arc<Source>,
    /// An unsupported requirement, reported only if the content itself uses nothing
    /// unsupported (the construct is the more precise diagnostic).
    unsupported_requirement: RefCell<Option<Error>>,
    symbols: RefCell<Symbols>,
    /// A list of the fast path holds words `problem_file` reads otherwise: the tree is not
    /// the one `problem_file` gives.
    rejected: Cell<bool>,
    /// The `:init` section pest did not see, if the pairs are of a shortened text.
    cut: Option<super::Cut>,
}

type Result<T> = std::result::Result<T, Error>;

impl<'s> Builder<'s> {
    pub(super) fn new(source: &'s Arc<Source>) -> Builder<'s> {
        Builder {
            source,
            unsupported_requirement: Default::default(),
            symbols: Default::default(),
            rejected: Cell::new(false),
            cut: None,
        }
    }

    /// A builder of pairs parsed from `source`'s text shortened by `cut`.
    pub(super) fn with_cut(self, cut: Option<super::Cut>) -> Builder<'s> {
        Builder { cut, ..self }
    }

    /// The offset in the file of offset `at` of the text pest parsed.
    fn in_file(&self, at: usize) -> usize {
        self.cut.as_ref().map_or(at, |cut| cut.in_file(at))
    }

    fn span_of(&self, pair: &Pair<'_, Rule>) -> Span {
        let s = pair.as_span();
        Span::new(self.in_file(s.start()), self.in_file(s.end()))
    }

    /// Whether a list of the fast path held words that `problem_file` reads otherwise (a
    /// variable, `not`, a character no name has, a misplaced `-`, a non-blank between atoms).
    pub(super) fn rejected(&self) -> bool {
        self.rejected.get()
    }

    fn reject(&self) {
        self.rejected.set(true);
    }

    fn reject_unless(&self, valid: bool) {
        if !valid {
            self.reject();
        }
    }

    fn error(&self, kind: ErrorKind, span: Span, label: impl Into<String>) -> Error {
        Error::new(kind, self.source.clone(), span, label)
    }

    fn name(&self, pair: Pair<'_, Rule>) -> Name {
        self.name_at(self.in_file(pair.as_span().start()), pair.as_str())
    }

    /// The name (or variable, whose `?` is dropped) `text` at offset `start`.
    fn name_at(&self, start: usize, text: &str) -> Name {
        let span = Span::new(start, start + text.len());
        let text = text.strip_prefix('?').unwrap_or(text);
        Name {
            sym: self.symbols.borrow_mut().intern(text),
            span,
        }
    }

    fn text(&self, name: Name) -> String {
        self.symbols.borrow().text(name.sym).to_string()
    }

    pub(super) fn domain(&self, file: Pair<'_, Rule>) -> Result<DomainAst> {
        let mut items = file.into_inner();
        let _define = items.next();
        let _domain = items.next();
        let name = self.name(items.next().expect("domain name"));
        let mut ast = DomainAst {
            symbols: Symbols::default(),
            name,
            requirements: Vec::new(),
            types: Vec::new(),
            constants: Vec::new(),
            predicates: Vec::new(),
            actions: Vec::new(),
        };
        for item in items {
            match item.as_rule() {
                Rule::requirements => ast.requirements.extend(self.requirements(item)?),
                Rule::types => ast
                    .types
                    .extend(self.typed_names(inner_of(item, Rule::typed_names))),
                Rule::constants => ast
                    .constants
                    .extend(self.typed_names(inner_of(item, Rule::typed_names))),
                Rule::predicates => {
                    for decl in item
                        .into_inner()
                        .filter(|p| p.as_rule() == Rule::predicate_decl)
                    {
                        let span = self.span_of(&decl);
                        let mut parts = decl.into_inner();
                        let name = self.name(parts.next().expect("predicate name"));
                        let params = self.typed_names(parts.next().expect("predicate params"));
                        ast.predicates.push(PredicateDecl { name, params, span });
                    }
                }
                Rule::action => ast.actions.push(self.action(item)?),
                Rule::unsupported_section | Rule::unknown_section => {
                    return Err(self.section_error(item))
                }
                Rule::EOI => {}
                _ => unreachable!("domain item {:?}", item.as_rule()),
            }
        }
        ast.symbols = self.symbols.take();
        self.finish(ast)
    }

    pub(super) fn problem(&self, file: Pair<'_, Rule>) -> Result<ProblemAst> {
        let mut items = file.into_inner();
        let _define = items.next();
        let _problem = items.next();
        let name = self.name(items.next().expect("problem name"));
        let _domain_kw = items.next();
        let domain = self.name(items.next().expect("domain name"));
        let mut ast = ProblemAst {
            symbols: Symbols::default(),
            name,
            domain,
            requirements: Vec::new(),
            objects: Vec::new(),
            init: AtomList::default(),
            goal: None,
        };
        let mut goal_seen = false;
        // The end of the last list read: `(:domain NAME)`, then each section.
        let mut end = super::skip_blank(self.source.text(), ast.domain.span.end()) + 1;
        for item in items {
            if item.as_rule() != Rule::EOI {
                end = self.span_of(&item).end();
            }
            match item.as_rule() {
                Rule::requirements => ast.requirements.extend(self.requirements(item)?),
                Rule::objects => ast
                    .objects
                    .extend(self.typed_names(inner_of(item, Rule::typed_names))),
                Rule::objects_fast => {
                    let list = inner_of(item, Rule::typed_names_fast);
                    self.typed_names_fast(list, &mut ast.objects);
                }
                Rule::init_fast => {
                    let (base, atoms) = match &self.cut {
                        Some(cut) if cut.open == item.as_span().start() => {
                            (cut.atoms.start, &self.source.text()[cut.atoms.clone()])
                        }
                        _ => {
                            let atoms = inner_of(item, Rule::init_atoms_fast);
                            (self.in_file(atoms.as_span().start()), atoms.as_str())
                        }
                    };
                    let (count, words) = super::fast_size(atoms);
                    ast.init.reserve(count, words.saturating_sub(count));
                    for atom in super::fast_atoms(atoms) {
                        match atom {
                            Some((at, text)) => self.atom_fast(base + at, text, &mut ast.init),
                            None => self.reject(),
                        }
                    }
                }
                Rule::init => {
                    for el in item.into_inner() {
                        match el.as_rule() {
                            Rule::atom => {
                                let atom = self.atom(el);
                                ast.init.push(atom.predicate, atom.args, atom.span);
                            }
                            Rule::init_not => {
                                return Err(self.error(
                                    ErrorKind::Malformed {
                                        message: "`(not ...)` in :init: :init holds only \
                                                  positive ground atoms"
                                            .into(),
                                    },
                                    self.span_of(&el),
                                    "every atom :init does not list is false",
                                ))
                            }
                            Rule::unsupported_init => {
                                let kw = el.clone().into_inner().next().expect("keyword");
                                let feature = if kw.as_str() == "=" {
                                    "numeric fluents (`(= (f ...) value)` in :init)"
                                } else {
                                    "timed initial literals (`(at TIME ...)` in :init)"
                                };
                                return Err(self.error(
                                    ErrorKind::Unsupported {
                                        feature: feature.into(),
                                    },
                                    self.span_of(&el),
                                    "GASP reads STRIPS problems: :init is a list of ground atoms",
                                ));
                            }
                            Rule::kw_init => {}
                            _ => unreachable!("init element {:?}", el.as_rule()),
                        }
                    }
                }
                Rule::goal => {
                    let span = self.span_of(&item);
                    if goal_seen {
                        return Err(self.error(
                            ErrorKind::Duplicate {
                                what: "section",
                                name: ":goal".into(),
                            },
                            span,
                            "a problem has one :goal",
                        ));
                    }
                    goal_seen = true;
                    let cond = item.into_inner().nth(1).expect("goal condition");
                    ast.goal = self.condition(cond)?;
                }
                Rule::unsupported_section | Rule::unknown_section => {
                    return Err(self.section_error(item))
                }
                Rule::EOI => {}
                _ => unreachable!("problem item {:?}", item.as_rule()),
            }
        }
        if !goal_seen {
            let close = super::skip_blank(self.source.text(), end);
            return Err(self
                .error(
                    ErrorKind::MissingSection { section: ":goal" },
                    Span::new(close, close + 1),
                    "the problem ends here without a :goal",
                )
                .with_help("the empty goal is written `(:goal (and))`"));
        }
        ast.symbols = self.symbols.take();
        self.finish(ast)
    }

    fn finish<T>(&self, ast: T) -> Result<T> {
        match self.unsupported_requirement.take() {
            Some(err) => Err(err),
            None => Ok(ast),
        }
    }

    pub(super) fn plan(&self, file: Pair<'_, Rule>) -> Plan {
        let steps = file
            .into_inner()
            .filter(|p| p.as_rule() == Rule::plan_step)
            .map(|step| {
                let span = self.span_of(&step);
                let mut names = step.into_inner().map(|n| self.name(n));
                let action = names.next().expect("plan step name");
                PlanStep {
                    action,
                    args: names.collect(),
                    span,
                }
            })
            .collect();
        Plan {
            symbols: self.symbols.take(),
            steps,
        }
    }

    fn requirements(&self, item: Pair<'_, Rule>) -> Result<Vec<Name>> {
        let mut out = Vec::new();
        for req in item
            .into_inner()
            .filter(|p| p.as_rule() == Rule::requirement)
        {
            let name = self.name(req);
            let text = self.text(name);
            match text.as_str() {
                ":strips" | ":typing" | ":negative-preconditions" | ":equality" => out.push(name),
                ":adl"
                | ":conditional-effects"
                | ":disjunctive-preconditions"
                | ":existential-preconditions"
                | ":universal-preconditions"
                | ":quantified-preconditions"
                | ":action-costs"
                | ":fluents"
                | ":numeric-fluents"
                | ":object-fluents"
                | ":derived-predicates"
                | ":durative-actions"
                | ":duration-inequalities"
                | ":continuous-effects"
                | ":timed-initial-literals"
                | ":preferences"
                | ":constraints" => {
                    let mut first = self.unsupported_requirement.borrow_mut();
                    first.get_or_insert_with(|| {
                        self.error(
                            ErrorKind::Unsupported {
                                feature: format!("requirement `{text}`"),
                            },
                            name.span,
                            "GASP supports :strips, :typing, :negative-preconditions and :equality",
                        )
                    });
                }
                _ => {
                    return Err(self
                        .error(
                            ErrorKind::UnknownRequirement { name: text },
                            name.span,
                            "not a PDDL requirement",
                        )
                        .with_help(
                            "GASP supports :strips, :typing, :negative-preconditions and :equality",
                        ))
                }
            }
        }
        Ok(out)
    }

    fn section_error(&self, item: Pair<'_, Rule>) -> Error {
        let span = self.span_of(&item);
        let kw = item.into_inner().next().expect("section keyword");
        let kw_text = kw.as_str().to_ascii_lowercase();
        let feature = match kw_text.as_str() {
            ":functions" => "numeric fluents (`:functions`)",
            ":derived" => "derived predicates (`:derived`)",
            ":durative-action" => "durative actions (`:durative-action`)",
            ":constraints" => "state trajectory constraints (`:constraints`)",
            ":metric" => "plan metrics (`:metric`)",
            ":process" | ":event" => "processes and events (PDDL+)",
            ":timed-initial-literals" => "timed initial literals",
            ":length" => "plan length bounds (`:length`)",
            _ => {
                return self.error(
                    ErrorKind::UnknownSection {
                        name: kw_text.clone(),
                    },
                    Span::new(span.start(), self.span_of(&kw).end()),
                    "not a section of a PDDL domain or problem",
                )
            }
        };
        self.error(
            ErrorKind::Unsupported {
                feature: feature.into(),
            },
            Span::new(span.start(), self.span_of(&kw).end()),
            "GASP reads STRIPS with typing, negative preconditions and equality",
        )
    }

    /// `typed_names` or `typed_variables`: groups `a b - t` then untyped trailing names.
    fn typed_names(&self, list: Pair<'_, Rule>) -> Vec<TypedName> {
        let mut out = Vec::new();
        for group in list.into_inner() {
            match group.as_rule() {
                Rule::typed_group | Rule::typed_var_group => {
                    let mut names = Vec::new();
                    let mut ty = None;
                    for part in group.into_inner() {
                        match part.as_rule() {
                            Rule::type_spec => ty = Some(self.type_spec(part)),
                            _ => names.push(self.name(part)),
                        }
                    }
                    out.extend(names.into_iter().map(|name| TypedName {
                        name,
                        ty: ty.clone(),
                    }));
                }
                Rule::untyped_names | Rule::untyped_variables => {
                    out.extend(group.into_inner().map(|n| TypedName {
                        name: self.name(n),
                        ty: None,
                    }))
                }
                _ => unreachable!("typed list element {:?}", group.as_rule()),
            }
        }
        out
    }

    /// The text of `typed_names_fast`: the groups of [`Builder::typed_names`], split by hand.
    fn typed_names_fast(&self, list: Pair<'_, Rule>, out: &mut Vec<TypedName>) {
        let mut group = out.len();
        let mut words = super::fast_words(list.as_str(), self.in_file(list.as_span().start()));
        while let Some((at, word, is_name)) = words.next() {
            if word != "-" {
                self.reject_unless(is_name);
                out.push(TypedName {
                    name: self.name_at(at, word),
                    ty: None,
                });
                continue;
            }
            let Some((at, name, _)) = words.next().filter(|&(_, _, is_name)| is_name) else {
                self.reject();
                return;
            };
            self.reject_unless(group < out.len());
            let ty = TypeSpec::Single(self.name_at(at, name));
            for typed in &mut out[group..] {
                typed.ty = Some(ty.clone());
            }
            group = out.len();
        }
    }

    /// An atom of `init_atoms_fast` whose `(` is at `start`, of `text` between its
    /// parentheses: a ground atom, split by hand.
    fn atom_fast(&self, start: usize, text: &str, out: &mut AtomList) {
        let span = Span::new(start, start + text.len() + 2);
        let mut words = super::fast_words(text, start + 1);
        let Some((at, predicate, is_name)) = words.next() else {
            self.reject();
            return;
        };
        self.reject_unless(is_name && !predicate.eq_ignore_ascii_case("not"));
        let predicate = self.name_at(at, predicate);
        let args = words.map(|(at, w, is_name)| {
            self.reject_unless(is_name);
            Term::Constant(self.name_at(at, w))
        });
        out.push(predicate, args, span);
    }

    fn type_spec(&self, spec: Pair<'_, Rule>) -> TypeSpec {
        let inner = spec.into_inner().next().expect("type spec");
        match inner.as_rule() {
            Rule::name => TypeSpec::Single(self.name(inner)),
            Rule::either_type => {
                let span = self.span_of(&inner);
                let members = inner
                    .into_inner()
                    .filter(|p| p.as_rule() == Rule::name)
                    .map(|n| self.name(n));
                TypeSpec::Either {
                    members: members.collect(),
                    span,
                }
            }
            _ => unreachable!("type spec {:?}", inner.as_rule()),
        }
    }

    fn action(&self, item: Pair<'_, Rule>) -> Result<ActionDecl> {
        let span = self.span_of(&item);
        let mut parts = item.into_inner();
        let _kw = parts.next();
        let name = self.name(parts.next().expect("action name"));
        let mut action = ActionDecl {
            name,
            params: Vec::new(),
            precondition: None,
            effects: Vec::new(),
            span,
        };
        let mut section = Rule::kw_action;
        for part in parts {
            match part.as_rule() {
                Rule::kw_parameters | Rule::kw_precondition | Rule::kw_effect => {
                    section = part.as_rule()
                }
                Rule::typed_variables => action.params = self.typed_names(part),
                _ if section == Rule::kw_precondition => {
                    action.precondition = self.condition(part)?
                }
                _ if section == Rule::kw_effect => self.effect(part, &mut action.effects)?,
                _ => unreachable!("action part {:?}", part.as_rule()),
            }
        }
        Ok(action)
    }

    fn term(&self, pair: Pair<'_, Rule>) -> Term {
        match pair.as_rule() {
            Rule::variable => Term::Variable(self.name(pair)),
            _ => Term::Constant(self.name(pair)),
        }
    }

    fn atom(&self, pair: Pair<'_, Rule>) -> Atom {
        let span = self.span_of(&pair);
        let mut parts = pair.into_inner();
        let predicate = self.name(parts.next().expect("predicate"));
        Atom {
            predicate,
            args: parts.map(|t| self.term(t)).collect(),
            span,
        }
    }

    /// `None` for the empty condition `()`.
    fn condition(&self, pair: Pair<'_, Rule>) -> Result<Option<Condition>> {
        let span = self.span_of(&pair);
        Ok(Some(match pair.as_rule() {
            Rule::empty => return Ok(None),
            Rule::atom => Condition::Atom(self.atom(pair)),
            Rule::equality => {
                let mut terms = pair.into_inner().map(|t| self.term(t));
                let left = terms.next().expect("left term");
                let right = terms.next().expect("right term");
                Condition::Equal { left, right, span }
            }
            Rule::and_condition => {
                let mut parts = Vec::new();
                for p in pair.into_inner().skip(1) {
                    parts.extend(self.condition(p)?);
                }
                Condition::And { parts, span }
            }
            Rule::not_condition => {
                let inner = pair.into_inner().nth(1).expect("negated condition");
                let inner_span = self.span_of(&inner);
                match self.condition(inner)? {
                    Some(c @ (Condition::Atom(_) | Condition::Equal { .. })) => Condition::Not {
                        inner: Box::new(c),
                        span,
                    },
                    _ => {
                        return Err(self.error(
                            ErrorKind::Unsupported {
                                feature: "negation of a compound formula".into(),
                            },
                            inner_span,
                            "`not` may only wrap an atom or an equality",
                        ))
                    }
                }
            }
            Rule::unsupported_condition => {
                let kw = pair.into_inner().next().expect("keyword");
                let kw_span = self.span_of(&kw);
                let feature = match kw.as_str().to_ascii_lowercase().as_str() {
                    "or" => "disjunctive conditions (`or`)",
                    "imply" => "implications (`imply`)",
                    "exists" => "existential quantification (`exists`)",
                    "forall" => "universal quantification (`forall` in a condition)",
                    "preference" => "preferences",
                    _ => "numeric comparisons",
                };
                return Err(self.error(
                    ErrorKind::Unsupported {
                        feature: feature.into(),
                    },
                    kw_span,
                    "conditions are conjunctions of literals and equalities",
                ));
            }
            other => unreachable!("condition {:?}", other),
        }))
    }

    fn effect(&self, pair: Pair<'_, Rule>, out: &mut Vec<Effect>) -> Result<()> {
        let span = self.span_of(&pair);
        match pair.as_rule() {
            Rule::empty => {}
            Rule::atom => out.push(Effect::Add(self.atom(pair))),
            Rule::not_effect => {
                let atom = pair.into_inner().nth(1).expect("deleted atom");
                out.push(Effect::Delete {
                    atom: self.atom(atom),
                    span,
                });
            }
            Rule::and_effect => {
                for p in pair.into_inner().skip(1) {
                    self.effect(p, out)?;
                }
            }
            Rule::unsupported_effect => {
                let kw = pair.into_inner().next().expect("keyword");
                let kw_span = self.span_of(&kw);
                let feature = match kw.as_str().to_ascii_lowercase().as_str() {
                    "when" => "conditional effects (`when`)",
                    "forall" => "universal effects (`forall` in an effect)",
                    _ => "numeric effects (`increase`/`decrease`/`assign`)",
                };
                return Err(self.error(
                    ErrorKind::Unsupported {
                        feature: feature.into(),
                    },
                    kw_span,
                    "effects are conjunctions of atoms and negated atoms",
                ));
            }
            other => unreachable!("effect {:?}", other),
        }
        Ok(())
    }
}

fn inner_of(pair: Pair<'_, Rule>, rule: Rule) -> Pair<'_, Rule> {
    pair.into_inner()
        .find(|p| p.as_rule() == rule)
        .expect("grammar guarantees the child")
}
