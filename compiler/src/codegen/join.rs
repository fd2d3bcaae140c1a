//! Join planning for one schema: the order, fixed at compile time, in which its parameters are
//! bound and its literals checked, and the Rust code of its successor function.
//!
//! The order starts from the most selective fluent atom: a packed group atom whose fixed
//! arguments are known is one read of a state field; then static atoms with a known argument
//! (one row of a per-problem index table), or, for a group atom whose value is known, the
//! groups holding that value (the few that move, then an index of the frozen ones); then loops
//! over the true atoms of a bit predicate;
//! then loops over the objects of a parameter's type, preferring parameters that unlock a
//! group read. Every literal is checked as soon as all its
//! arguments are bound.

use proc_macro2::{Ident, Span, TokenStream};
use quote::{format_ident, quote};

use super::names::snake;
use super::{Plan, PredicateStorage};
use crate::semantic::{Atom, Domain, Literal, Schema, Term};

/// How one literal is used.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Use {
    Pending,
    Done,
}

pub(super) struct SchemaCode<'a> {
    plan: &'a Plan<'a>,
    domain: &'a Domain,
    index: usize,
    schema: &'a Schema,
    bound: Vec<bool>,
    uses: Vec<Use>,
}

fn num(n: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(n)
}

/// `body`, inside `if cond { ... }` when there is a condition.
fn guarded(cond: Option<TokenStream>, body: TokenStream) -> TokenStream {
    match cond {
        Some(c) => quote!(if #c { #body }),
        None => body,
    }
}

fn var(schema: &Schema, p: usize) -> Ident {
    Ident::new(
        &format!("v_{}", snake(&schema.params[p].name)),
        Span::call_site(),
    )
}

pub(super) fn successor_fn_name(schema: &Schema) -> Ident {
    format_ident!("succ_{}", snake(&schema.name))
}

impl<'a> SchemaCode<'a> {
    pub(super) fn new(plan: &'a Plan<'a>, index: usize) -> SchemaCode<'a> {
        let schema = &plan.domain.schemas[index];
        SchemaCode {
            plan,
            domain: plan.domain,
            index,
            schema,
            bound: vec![false; schema.params.len()],
            uses: vec![Use::Pending; schema.precondition.len()],
        }
    }

    fn term(&self, t: &Term) -> TokenStream {
        match *t {
            Term::Param(p) => {
                let v = var(self.schema, p);
                quote!(#v)
            }
            Term::Object(o) => {
                let o = self.plan.object(o as u32);
                quote!(#o)
            }
        }
    }

    fn is_bound(&self, t: &Term) -> bool {
        match *t {
            Term::Param(p) => self.bound[p],
            Term::Object(_) => true,
        }
    }

    fn args(&self, atom: &Atom) -> TokenStream {
        let args = atom.args.iter().map(|t| self.term(t));
        quote!(&[#(#args),*])
    }

    /// Arguments with unknown positions (not yet bound) passed as 0, for group reads that
    /// only look at the fixed positions.
    fn fixed_args(&self, atom: &Atom) -> TokenStream {
        let args = atom.args.iter().map(|t| {
            if self.is_bound(t) {
                self.term(t)
            } else {
                quote!(0)
            }
        });
        quote!(&[#(#args),*])
    }

    fn storage(&self, atom: &Atom) -> &PredicateStorage {
        &self.plan.storage[atom.predicate]
    }

    fn fixed(&self, atom: &Atom) -> &[usize] {
        self.plan.fixed(atom.predicate)
    }

    /// The condition of a literal whose arguments are all bound.
    fn check(&self, lit: &Literal) -> TokenStream {
        match lit {
            Literal::Equal {
                left,
                right,
                positive,
            } => {
                let (l, r) = (self.term(left), self.term(right));
                if *positive {
                    quote!(#l == #r)
                } else {
                    quote!(#l != #r)
                }
            }
            Literal::Atom { atom, positive } => {
                let p = self.plan.predicate(atom.predicate);
                let args = self.args(atom);
                let holds = match (self.storage(atom), self.plan.constant_atom(atom)) {
                    (PredicateStorage::Static, _) => quote!(inst.holds_static(#p, #args)),
                    (_, Some(k)) => quote!(inst.holds_constant(state, #k)),
                    (PredicateStorage::Bits, None) => quote!(inst.test(state, #p, #args)),
                    (PredicateStorage::Group(_), None) => quote!(inst.holds(state, #p, #args)),
                };
                if *positive {
                    holds
                } else {
                    quote!(!(#holds))
                }
            }
        }
    }

    fn literal_bound(&self, lit: &Literal) -> bool {
        match lit {
            Literal::Equal { left, right, .. } => self.is_bound(left) && self.is_bound(right),
            Literal::Atom { atom, .. } => atom.args.iter().all(|t| self.is_bound(t)),
        }
    }

    /// Binds the unbound arguments of `atom` from `source(pos)` (an expression giving the
    /// object at each position), checking bound ones, type membership and repeated
    /// parameters; then `rest`.
    fn bind_from(
        &mut self,
        atom: &Atom,
        positions: &[usize],
        source: &dyn Fn(usize) -> TokenStream,
    ) -> (TokenStream, Option<TokenStream>, Vec<usize>) {
        let mut lets = TokenStream::new();
        let mut conds = Vec::new();
        let mut newly = Vec::new();
        for &pos in positions {
            let value = source(pos);
            match atom.args[pos] {
                Term::Param(p) if !self.bound[p] => {
                    let v = var(self.schema, p);
                    lets.extend(quote!(let #v: u32 = #value;));
                    let arg_set = &self.domain.predicates[atom.predicate].params[pos];
                    if !self.domain.fits(arg_set, &self.schema.params[p].types) {
                        let set = self.plan.type_set(&self.schema.params[p].types);
                        conds.push(quote!(inst.member(#set, #v)));
                    }
                    self.bound[p] = true;
                    newly.push(p);
                }
                ref t => {
                    let known = self.term(t);
                    conds.push(quote!(#value == #known));
                }
            }
        }
        let cond = if conds.is_empty() {
            None
        } else {
            Some(quote!(#(#conds)&&*))
        };
        (lets, cond, newly)
    }

    fn next_step(&self) -> Option<Step> {
        let pending = |i: &usize| self.uses[*i] == Use::Pending;
        let positive = |i: usize| match &self.schema.precondition[i] {
            Literal::Atom {
                atom,
                positive: true,
            } => Some(atom),
            _ => None,
        };
        let indices: Vec<usize> = (0..self.schema.precondition.len())
            .filter(pending)
            .collect();
        if let Some(&i) = indices
            .iter()
            .find(|&&i| self.literal_bound(&self.schema.precondition[i]))
        {
            return Some(Step::Check(i));
        }
        for &i in &indices {
            if let Some(atom) = positive(i) {
                if matches!(self.storage(atom), PredicateStorage::Group(_))
                    && self
                        .fixed(atom)
                        .iter()
                        .all(|&f| self.is_bound(&atom.args[f]))
                {
                    return Some(Step::ReadGroup(i));
                }
            }
        }
        for &i in &indices {
            if let Some(atom) = positive(i) {
                let counted_bound = (0..atom.args.len())
                    .filter(|pos| !self.fixed(atom).contains(pos))
                    .all(|pos| self.is_bound(&atom.args[pos]));
                if self.plan.moving[atom.predicate].is_some() && counted_bound {
                    return Some(Step::Frozen(i));
                }
            }
        }
        for &i in &indices {
            if let Some(atom) = positive(i) {
                if *self.storage(atom) == PredicateStorage::Static {
                    if let Some(pos) = atom.args.iter().position(|t| self.is_bound(t)) {
                        return Some(Step::StaticRows(i, pos));
                    }
                }
            }
        }
        for &i in &indices {
            if let Some(atom) = positive(i) {
                if *self.storage(atom) == PredicateStorage::Bits
                    && !atom.args.iter().all(|t| self.is_bound(t))
                {
                    return Some(Step::BitsScan(i));
                }
            }
        }
        let group_param = indices
            .iter()
            .filter_map(|&i| positive(i))
            .filter(|a| matches!(self.storage(a), PredicateStorage::Group(_)))
            .flat_map(|a| self.fixed(a).iter().map(move |&f| &a.args[f]))
            .find_map(|t| match *t {
                Term::Param(p) if !self.bound[p] => Some(p),
                _ => None,
            });
        if let Some(p) = group_param {
            return Some(Step::ForParam(p));
        }
        if let Some(&i) = indices.iter().find(|&&i| {
            positive(i)
                .is_some_and(|a| *self.storage(a) == PredicateStorage::Static && !a.args.is_empty())
        }) {
            return Some(Step::StaticAll(i));
        }
        let in_bits = indices
            .iter()
            .filter_map(|&i| positive(i))
            .flat_map(|a| a.args.iter())
            .find_map(|t| match *t {
                Term::Param(p) if !self.bound[p] => Some(p),
                _ => None,
            });
        in_bits
            .or_else(|| (0..self.bound.len()).find(|&p| !self.bound[p]))
            .map(Step::ForParam)
    }

    /// The body: steps until every literal is used and every parameter bound, then the effect.
    fn body(&mut self) -> TokenStream {
        let Some(step) = self.next_step() else {
            return self.effect();
        };
        match step {
            Step::Check(i) => {
                self.uses[i] = Use::Done;
                let cond = self.check(&self.schema.precondition[i]);
                let rest = self.body();
                self.uses[i] = Use::Pending;
                quote!(if #cond { #rest })
            }
            Step::ForParam(p) => {
                let v = var(self.schema, p);
                let set = self.plan.type_set(&self.schema.params[p].types);
                self.bound[p] = true;
                let rest = self.body();
                self.bound[p] = false;
                quote!(for &#v in inst.domain(#set) { #rest })
            }
            Step::ReadGroup(i) => {
                let atom = self.positive_atom(i);
                let p = self.plan.predicate(atom.predicate);
                let counted: Vec<usize> = (0..atom.args.len())
                    .filter(|pos| !self.fixed(atom).contains(pos))
                    .collect();
                let value = Ident::new(
                    &format!(
                        "value_{}",
                        snake(&self.domain.predicates[atom.predicate].name)
                    ),
                    Span::call_site(),
                );
                let read = match self.plan.constant_slot(atom) {
                    Some(k) => quote!(inst.read_constant(state, #k)),
                    None => {
                        let fixed_args = self.fixed_args(atom);
                        quote!(inst.read(state, #p, #fixed_args))
                    }
                };
                let rest = self.bound_body(i, atom, &counted, &|pos| {
                    let pos = num(pos);
                    quote!(inst.counted(#p, #value, #pos))
                });
                quote!({
                    let #value = #read;
                    #rest
                })
            }
            Step::StaticRows(i, key) => {
                let atom = self.positive_atom(i);
                let p = self.plan.predicate(atom.predicate);
                let key_value = self.term(&atom.args[key]);
                let others: Vec<usize> = (0..atom.args.len()).filter(|&pos| pos != key).collect();
                let rest = self.bound_body(i, atom, &others, &|pos| {
                    let pos = num(pos);
                    quote!(row[#pos])
                });
                let key = num(key);
                quote!(for row in inst.rows(#p, #key, #key_value) { #rest })
            }
            Step::Frozen(i) => {
                let atom = self.positive_atom(i);
                let p = self.plan.predicate(atom.predicate);
                let args = self.fixed_args(atom);
                let fixed = self.fixed(atom).to_vec();
                let index = |pos: usize| {
                    fixed
                        .iter()
                        .position(|&f| f == pos)
                        .expect("a fixed position")
                };
                let mut branches = TokenStream::new();
                for tuple in self.plan.moving[atom.predicate].clone().unwrap_or_default() {
                    let k = self.plan.slot_of(atom.predicate, &tuple);
                    let rest = self.bound_body(i, atom, &fixed, &|pos| {
                        let o = self.plan.object(tuple[index(pos)]);
                        quote!(#o)
                    });
                    branches.extend(quote!(if inst.read_constant(state, #k) == value { #rest }));
                }
                let rest = self.bound_body(i, atom, &fixed, &|pos| {
                    let k = num(index(pos));
                    quote!(group[#k])
                });
                quote!(if let Some(value) = inst.value(#p, #args) {
                    #branches
                    for group in inst.frozen(#p, value) { #rest }
                })
            }
            Step::BitsScan(i) => {
                let atom = self.positive_atom(i);
                let p = self.plan.predicate(atom.predicate);
                let all: Vec<usize> = (0..atom.args.len()).collect();
                let rest = self.bound_body(i, atom, &all, &|pos| {
                    let pos = num(pos);
                    quote!(inst.bit_arg(#p, atom, #pos))
                });
                quote!(for atom in inst.set_bits(state, #p) { #rest })
            }
            Step::StaticAll(i) => {
                let atom = self.positive_atom(i);
                let p = self.plan.predicate(atom.predicate);
                let all: Vec<usize> = (0..atom.args.len()).collect();
                let rest = self.bound_body(i, atom, &all, &|pos| {
                    let pos = num(pos);
                    quote!(row[#pos])
                });
                quote!(for row in inst.all_rows(#p) { #rest })
            }
        }
    }

    /// Precondition `i`, which the planner only picks as a binding step when it is a positive
    /// atom.
    fn positive_atom(&self, i: usize) -> &'a Atom {
        match &self.schema.precondition[i] {
            Literal::Atom {
                atom,
                positive: true,
            } => atom,
            _ => unreachable!("binding steps use positive atoms"),
        }
    }

    /// With literal `i` used and the `positions` of `atom` bound from `source`: the bindings,
    /// their checks and the rest of the body; then both are undone for the next branch.
    fn bound_body(
        &mut self,
        i: usize,
        atom: &Atom,
        positions: &[usize],
        source: &dyn Fn(usize) -> TokenStream,
    ) -> TokenStream {
        self.uses[i] = Use::Done;
        let (lets, cond, newly) = self.bind_from(atom, positions, source);
        let rest = guarded(cond, self.body());
        for q in newly {
            self.bound[q] = false;
        }
        self.uses[i] = Use::Pending;
        quote!(#lets #rest)
    }

    /// Writes the successor into `scratch` (deletes, then adds) and emits it.
    fn effect(&self) -> TokenStream {
        let mut ops = TokenStream::new();
        for atom in &self.schema.delete {
            if *self.storage(atom) == PredicateStorage::Bits {
                let p = self.plan.predicate(atom.predicate);
                let args = self.args(atom);
                ops.extend(
                    quote!(if let Some(bit) = inst.bit(#p, #args) { bitset::clear(scratch, bit); }),
                );
            }
        }
        for atom in &self.schema.add {
            let p = self.plan.predicate(atom.predicate);
            let args = self.args(atom);
            ops.extend(match self.storage(atom) {
                PredicateStorage::Group(_) => match self.plan.constant_slot(atom) {
                    Some(k) => quote!(inst.write_constant(scratch, #k, #p, #args);),
                    None => quote!(inst.write(scratch, #p, #args);),
                },
                _ => quote!(if let Some(bit) = inst.bit(#p, #args) { bitset::set(scratch, bit); }),
            });
        }
        let s = &self.plan.names.schemas[self.index];
        let params = (0..self.schema.params.len()).map(|p| var(self.schema, p));
        quote! {
            scratch.copy_from_slice(state);
            #ops
            emit(inst.label(#s, &[#(#params),*]), scratch);
        }
    }

    pub(super) fn function(mut self) -> TokenStream {
        let name = successor_fn_name(self.schema);
        let doc = self
            .schema
            .text
            .lines()
            .map(|l| format!(" {}", l.trim_end()))
            .collect::<Vec<_>>();
        let body = self.body();
        quote! {
            #(#[doc = #doc])*
            #[inline]
            pub fn #name<F: FnMut(u64, &[u64])>(inst: &Instance, state: &[u64], scratch: &mut [u64], emit: &mut F) {
                #body
            }
        }
    }
}

enum Step {
    Check(usize),
    ForParam(usize),
    ReadGroup(usize),
    StaticRows(usize, usize),
    StaticAll(usize),
    /// Loop over the true atoms of a bit predicate.
    BitsScan(usize),
    /// A group atom with its value known and its group not: the moving groups' fields, then
    /// the frozen groups holding that value.
    Frozen(usize),
}
