//! Grounding by relaxed reachability.
//!
//! Starting from the initial atoms, every schema is instantiated with the bindings that
//! satisfy its positive precondition atoms among the atoms reached so far; the add effects of
//! the new ground actions become reached atoms; this repeats to a fixpoint. Negative fluent
//! preconditions are ignored while exploring (they only over-approximate); static literals and
//! equalities are checked exactly. Work is never the cross product of parameter domains:
//! bindings come from joining precondition atoms through a per-(predicate, position, object)
//! index, and parameters bound by no positive atom range over their type only.
//!
//! Actions whose positive preconditions hold two distinct atoms of one mutex group (see
//! [`gasp_compiler::analysis::invariants`]) are never applicable and are not grounded.
//!
//! Invariant: grounding holds to its [`Budget`]. The join steps are counted as the joins
//! proceed, and every `CHECK_EVERY` (4,096) of them the deadline and the memory in use are checked
//! ([`Budget::check_with_growth`]: the tables grow by doubling);
//! grounding then stops with a [`GroundError`] that says how far it got and how large the
//! schema it was in could become, instead of allocating until the process dies.
//!
//! Rationale: the exploration is semi-naive. In round `r` a binding is only enumerated from a
//! seed atom new in round `r - 1` (the delta); any action first instantiable in round `r` uses
//! at least one such atom, so nothing is missed, and old combinations are not rejoined. Static
//! atoms are new only in the first round, where every action is found from its fluent atoms:
//! they seed only schemas whose positive atoms are all static. On droneworld_simple 100x100
//! the 32,000 adjacency atoms seeded joins that found nothing: 68,020 joins, 35,988 without
//! (grounding 122 -> 100 million instructions). Actions are numbered in the order they are
//! found, so this numbered them differently from before on 22 of the 94 corpus problems.

use gasp_compiler::analysis::invariants::{balanced_candidates, MutexCandidate};
use gasp_compiler::{Domain, GroundAtom, GroundAtomRef, Literal, Problem, Schema, Term};
use hashbrown::HashTable;
use rustc_hash::{FxHashMap, FxHashSet, FxHasher};

use super::{Actions, BrokenMutex, Csr, Names, Task};
use crate::budget::{bytes_text, Budget, Exhausted};
use crate::state::bitset;

const UNBOUND: u32 = u32::MAX;

/// Bindings tried between two checks of the budget.
const CHECK_EVERY: u64 = 4096;

/// Grounding ran out of its budget.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "grounding stopped: {exhausted} after {bindings} join steps and {actions} ground \
     actions; action `{schema}` has {params} parameter(s) over up to {objects} object(s) \
     each, up to {} bindings{}",
    format_count(*.candidates),
    .estimate.map(|b| format!(" (about {} as ground actions)", bytes_text(b))).unwrap_or_default()
)]
pub struct GroundError {
    pub exhausted: Exhausted,
    /// The schema being instantiated when the budget ran out.
    pub schema: String,
    pub params: usize,
    /// The most objects any of its parameters' types admits.
    pub objects: usize,
    /// The cross product of its parameters' domains, as a float (it may exceed `u64`).
    pub candidates: f64,
    /// Bytes the whole cross product would take as ground actions, when it fits in `u64`.
    pub estimate: Option<u64>,
    pub bindings: u64,
    pub actions: usize,
}

/// `a == b`, compared in place: rows are a few ids long, shorter than a call to memcmp pays
/// for.
#[inline]
fn same_row(a: &[u32], b: &[u32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y)
}

fn row_hash(row: &[u32]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = FxHasher::default();
    row.hash(&mut h);
    h.finish()
}

fn format_count(n: f64) -> String {
    if n < 1e6 {
        format!("{n:.0}")
    } else {
        format!("{n:.1e}")
    }
}

/// Lists of atom ids, one per object, each appended to in order: a chain through `entries`,
/// so that no list has an allocation of its own.
///
/// Rationale: a `Vec` per (predicate, position, object) was 900,000 vectors on
/// droneworld_simple 300x300, 45 MB for 360,000 atoms.
struct Chains {
    /// Per object: its first and its last entry (their index + 1; 0 for none), its length.
    first: Vec<u32>,
    last: Vec<u32>,
    len: Vec<u32>,
    /// `(atom, the next entry's index + 1 or 0)`.
    entries: Vec<(u32, u32)>,
}

impl Chains {
    /// Empty lists for `objects` objects, with room for `entries` entries.
    fn new(objects: usize, entries: usize) -> Chains {
        Chains {
            first: vec![0; objects],
            last: vec![0; objects],
            len: vec![0; objects],
            entries: Vec::with_capacity(entries),
        }
    }

    fn push(&mut self, object: usize, atom: u32) {
        self.entries.push((atom, 0));
        let entry = self.entries.len() as u32;
        match self.last[object] {
            0 => self.first[object] = entry,
            last => self.entries[last as usize - 1].1 = entry,
        }
        self.last[object] = entry;
        self.len[object] += 1;
    }

    fn list(&self, object: usize) -> Candidates<'_> {
        Candidates::Chain {
            entries: &self.entries,
            next: self.first[object],
            len: self.len[object],
        }
    }
}

/// Atom ids to try, in the order they were reached.
#[derive(Clone)]
enum Candidates<'a> {
    All(std::slice::Iter<'a, u32>),
    Chain {
        entries: &'a [(u32, u32)],
        next: u32,
        len: u32,
    },
}

impl Candidates<'_> {
    fn len(&self) -> usize {
        match self {
            Candidates::All(ids) => ids.len(),
            Candidates::Chain { len, .. } => *len as usize,
        }
    }
}

impl Iterator for Candidates<'_> {
    type Item = u32;

    fn next(&mut self) -> Option<u32> {
        match self {
            Candidates::All(ids) => ids.next().copied(),
            Candidates::Chain { entries, next, .. } => {
                let (atom, following) = *entries.get((*next as usize).checked_sub(1)?)?;
                *next = following;
                Some(atom)
            }
        }
    }
}

/// Atoms reached so far, numbered; atom `i`'s key `[predicate, args...]` is `keys.row(i)`.
///
/// Rationale: the keys live end to end in one [`Csr`] and the hash table holds only ids, so
/// reaching an atom allocates nothing of its own; a `Box<[u32]>` per atom (twice: map key and
/// list) was a third of grounding droneworld_simple 100x100, mostly in malloc and free.
struct AtomTable {
    keys: Csr,
    /// Atom ids, by the hash of their keys.
    ids: HashTable<u32>,
    /// `index[predicate][position]`: by object, the atoms with that object at that position.
    index: Vec<Vec<Chains>>,
    by_predicate: Vec<Vec<u32>>,
}

impl AtomTable {
    /// An empty table, with room for the atoms of `problem`'s initial state.
    fn new(domain: &Domain, problem: &Problem) -> AtomTable {
        let objects = problem.objects.len();
        let mut initial = vec![0; domain.predicates.len()];
        for atom in &problem.init {
            initial[atom.predicate] += 1;
        }
        let args = problem.init.iter().map(|a| a.args.len()).sum::<usize>();
        AtomTable {
            keys: Csr::with_capacity(problem.init.len(), problem.init.len() + args),
            ids: HashTable::with_capacity(problem.init.len()),
            index: domain
                .predicates
                .iter()
                .zip(&initial)
                .map(|(p, &n)| (0..p.arity()).map(|_| Chains::new(objects, n)).collect())
                .collect(),
            by_predicate: initial.iter().map(|&n| Vec::with_capacity(n)).collect(),
        }
    }

    fn len(&self) -> usize {
        self.keys.len()
    }

    fn key(&self, id: u32) -> &[u32] {
        self.keys.row(id as usize)
    }

    fn id(&self, key: &[u32]) -> Option<u32> {
        self.ids
            .find(row_hash(key), |&i| same_row(self.keys.row(i as usize), key))
            .copied()
    }

    fn insert(&mut self, key: &[u32]) -> Option<u32> {
        let hash = row_hash(key);
        let keys = &self.keys;
        if self
            .ids
            .find(hash, |&i| same_row(keys.row(i as usize), key))
            .is_some()
        {
            return None;
        }
        let id = self.keys.len() as u32;
        self.keys.push_row(key.iter().copied());
        let keys = &self.keys;
        self.ids
            .insert_unique(hash, id, |&i| row_hash(keys.row(i as usize)));
        let p = key[0] as usize;
        for (pos, &obj) in key[1..].iter().enumerate() {
            self.index[p][pos].push(obj as usize, id);
        }
        self.by_predicate[p].push(id);
        Some(id)
    }
}

/// A schema prepared for joining.
struct Prepared<'d> {
    index: usize,
    schema: &'d Schema,
    /// Positive precondition atoms (static and fluent), the join's inputs.
    positive: Vec<&'d gasp_compiler::Atom>,
    /// Per parameter: which objects its type admits.
    allowed: Vec<Vec<bool>>,
    /// Parameters no positive atom binds.
    free: Vec<usize>,
    /// The completions of the free parameters of one binding of the others, when no
    /// precondition literal mentions a free parameter: then either all of them are ground
    /// actions or none is.
    unconstrained_completions: Option<f64>,
    /// Per delete effect: the positive atom it is, if it is one (its id is then known).
    delete_of: Vec<Option<usize>>,
    /// Pairs of positive atoms (indices into `positive`) in one mutex candidate's groups when
    /// the candidate's fixed positions agree: an action needing both distinct atoms is never
    /// applicable.
    mutex_pairs: Vec<(usize, usize, &'d [usize])>,
}

/// Per set of parameter types seen so far: which objects it admits.
type ObjectsOfTypes<'d> = Vec<(&'d [gasp_compiler::TypeId], Vec<bool>)>;

fn prepare<'d>(
    domain: &'d Domain,
    problem: &Problem,
    mutexes: &'d [MutexCandidate],
    types: &mut ObjectsOfTypes<'d>,
    index: usize,
    schema: &'d Schema,
) -> Prepared<'d> {
    let mut distinct = FxHashSet::default();
    let positive: Vec<_> = schema
        .precondition
        .iter()
        .filter_map(|l| match l {
            Literal::Atom {
                atom,
                positive: true,
            } if distinct.insert(atom) => Some(atom),
            _ => None,
        })
        .collect();
    let binds = |atom: &gasp_compiler::Atom| -> Vec<usize> {
        atom.args
            .iter()
            .filter_map(|t| {
                if let Term::Param(i) = t {
                    Some(*i)
                } else {
                    None
                }
            })
            .collect()
    };
    let allowed: Vec<Vec<bool>> = schema
        .params
        .iter()
        .map(
            |p| match types.iter().find(|(t, _)| *t == p.types.as_slice()) {
                Some((_, objects)) => objects.clone(),
                None => {
                    let objects: Vec<bool> = problem
                        .objects
                        .iter()
                        .map(|o| domain.is_of(&o.types, &p.types))
                        .collect();
                    types.push((&p.types, objects.clone()));
                    objects
                }
            },
        )
        .collect();
    let mut bound = vec![false; schema.params.len()];
    for a in &positive {
        for p in binds(a) {
            bound[p] = true;
        }
    }
    let free: Vec<usize> = (0..schema.params.len()).filter(|&p| !bound[p]).collect();
    let mentions_free = |t: &Term| matches!(t, Term::Param(i) if !bound[*i]);
    let constrained = schema.precondition.iter().any(|l| match l {
        Literal::Equal { left, right, .. } => mentions_free(left) || mentions_free(right),
        Literal::Atom { atom, .. } => atom.args.iter().any(mentions_free),
    });
    let unconstrained_completions = (!free.is_empty() && !constrained).then(|| {
        free.iter()
            .map(|&p| allowed[p].iter().filter(|&&ok| ok).count() as f64)
            .product()
    });
    let delete_of = schema
        .delete
        .iter()
        .map(|d| positive.iter().position(|&a| a == d))
        .collect();
    let mut mutex_pairs = Vec::new();
    for (i, a) in positive.iter().enumerate() {
        for (j, b) in positive.iter().enumerate().skip(i + 1) {
            for m in mutexes
                .iter()
                .filter(|m| m.predicate == a.predicate && a.predicate == b.predicate)
            {
                mutex_pairs.push((i, j, m.fixed.as_slice()));
            }
        }
    }
    Prepared {
        index,
        schema,
        positive,
        allowed,
        free,
        unconstrained_completions,
        delete_of,
        mutex_pairs,
    }
}

/// What grounding reads while a round runs: the reached atoms do not change within a round.
struct Context<'a> {
    problem: &'a Problem,
    budget: &'a Budget,
    atoms: AtomTable,
    static_predicates: Vec<bool>,
}

/// What a round writes.
#[derive(Default)]
struct Output {
    /// Bindings tried so far, counted for the budget.
    bindings: u64,
    /// Set when the budget ran out: every loop unwinds.
    stopped: Option<(Exhausted, usize)>,
    /// The rows of `found`, by the hash of their contents.
    seen_actions: HashTable<u32>,
    /// Ground actions found: rows `[schema, args...]`.
    found: Csr,
    /// Per row of `found`: the ids of the atoms its positive precondition atoms are.
    found_pre: Csr,
    /// The atom id each positive atom of the schema being joined is bound to.
    bound: Vec<u32>,
    /// Keys of atoms added this round that were not reached before (possibly repeated).
    pending_atoms: Csr,
    /// Parameters bound so far, in binding order (undone by truncation).
    trail: Vec<usize>,
    key: Vec<u32>,
}

fn instantiate(atom: &gasp_compiler::Atom, binding: &[u32], key: &mut Vec<u32>) {
    key.clear();
    key.push(atom.predicate as u32);
    key.extend(atom.args.iter().map(|t| match *t {
        Term::Param(i) => binding[i],
        Term::Object(o) => o as u32,
    }));
}

impl Context<'_> {
    /// Candidates for `atom` under `binding`: the shortest index list over its bound positions.
    fn candidates(&self, atom: &gasp_compiler::Atom, binding: &[u32]) -> Candidates<'_> {
        let p = atom.predicate;
        let mut best = Candidates::All(self.atoms.by_predicate[p].iter());
        for (pos, t) in atom.args.iter().enumerate() {
            let obj = match *t {
                Term::Object(o) => o as u32,
                Term::Param(i) if binding[i] != UNBOUND => binding[i],
                Term::Param(_) => continue,
            };
            let list = self.atoms.index[p][pos].list(obj as usize);
            if list.len() < best.len() {
                best = list;
            }
        }
        best
    }

    /// Joins the positive atoms not yet `joined`, always next the one with the fewest
    /// candidates under the current binding, then completes the free parameters.
    fn join(
        &self,
        prep: &Prepared<'_>,
        joined: &mut [bool],
        binding: &mut [u32],
        out: &mut Output,
    ) {
        let Some((next, candidates)) = (0..prep.positive.len())
            .filter(|&i| !joined[i])
            .map(|i| (i, self.candidates(prep.positive[i], binding)))
            .min_by_key(|(i, c)| (c.len(), *i))
        else {
            self.complete(prep, 0, binding, out);
            return;
        };
        let atom = prep.positive[next];
        joined[next] = true;
        for id in candidates {
            if self.spent(prep, out) {
                break;
            }
            let mark = out.trail.len();
            out.bound[next] = id;
            if self.bind(prep, atom, id, binding, &mut out.trail) {
                self.join(prep, joined, binding, out);
            }
            for &i in &out.trail[mark..] {
                binding[i] = UNBOUND;
            }
            out.trail.truncate(mark);
        }
        joined[next] = false;
    }

    /// Unifies `atom` with reached atom `id`, pushing the parameters it binds on `trail`.
    fn bind(
        &self,
        prep: &Prepared<'_>,
        atom: &gasp_compiler::Atom,
        id: u32,
        binding: &mut [u32],
        trail: &mut Vec<usize>,
    ) -> bool {
        let key = self.atoms.key(id);
        for (t, &obj) in atom.args.iter().zip(&key[1..]) {
            match *t {
                Term::Object(o) if o as u32 != obj => return false,
                Term::Object(_) => {}
                Term::Param(i) if binding[i] == UNBOUND => {
                    if !prep.allowed[i][obj as usize] {
                        return false;
                    }
                    binding[i] = obj;
                    trail.push(i);
                }
                Term::Param(i) if binding[i] != obj => return false,
                Term::Param(_) => {}
            }
        }
        true
    }

    /// Counts one binding tried; `true` once the budget ran out (now or before).
    fn spent(&self, prep: &Prepared<'_>, out: &mut Output) -> bool {
        if out.stopped.is_some() {
            return true;
        }
        out.bindings += 1;
        if out.bindings % CHECK_EVERY == 0 {
            if let Err(e) = self.budget.check_with_growth() {
                out.stopped = Some((e, prep.index));
                return true;
            }
        }
        false
    }

    fn complete(&self, prep: &Prepared<'_>, k: usize, binding: &mut [u32], out: &mut Output) {
        if k == 0 && !self.completions_fit(prep, binding, out) {
            return;
        }
        if k == prep.free.len() {
            self.emit(prep, binding, out);
            return;
        }
        let p = prep.free[k];
        for obj in 0..self.problem.objects.len() {
            if self.spent(prep, out) {
                break;
            }
            if prep.allowed[p][obj] {
                binding[p] = obj as u32;
                self.complete(prep, k + 1, binding, out);
            }
        }
        binding[p] = UNBOUND;
    }

    /// `false`, with the budget marked spent, if the free parameters' completions of
    /// `binding` are all ground actions and their tables would not fit in the memory left.
    ///
    /// Rationale: a schema whose parameters no precondition constrains (an action of 8
    /// parameters over 50 objects: 3.9e13 actions) is refused at once by this lower bound,
    /// instead of filling the memory limit one action at a time for minutes.
    fn completions_fit(&self, prep: &Prepared<'_>, binding: &mut [u32], out: &mut Output) -> bool {
        let Some(completions) = prep.unconstrained_completions else {
            return true;
        };
        for &p in &prep.free {
            binding[p] = prep.allowed[p].iter().position(|&ok| ok).unwrap_or(0) as u32;
        }
        let mut key = std::mem::take(&mut out.key);
        let admitted = completions >= 1.0 && self.admits(prep, binding, &mut key);
        out.key = key;
        for &p in &prep.free {
            binding[p] = UNBOUND;
        }
        if !admitted {
            return true;
        }
        let bytes = completions * bytes_per_action(prep.schema);
        match self.budget.check_memory(bytes.min(u64::MAX as f64) as u64) {
            Ok(()) => true,
            Err(e) => {
                out.stopped = Some((e, prep.index));
                false
            }
        }
    }

    /// Whether `binding` passes the checks grounding makes: the mutex pairs, equalities and
    /// static negative literals.
    fn admits(&self, prep: &Prepared<'_>, binding: &[u32], key: &mut Vec<u32>) -> bool {
        let value = |t: &Term| match *t {
            Term::Param(i) => binding[i],
            Term::Object(o) => o as u32,
        };
        let value_at = |atom: &gasp_compiler::Atom, pos: usize| value(&atom.args[pos]);
        let mutex = prep.mutex_pairs.iter().any(|&(i, j, fixed)| {
            let (a, b) = (prep.positive[i], prep.positive[j]);
            fixed
                .iter()
                .all(|&pos| value_at(a, pos) == value_at(b, pos))
                && (0..a.args.len()).any(|pos| value_at(a, pos) != value_at(b, pos))
        });
        if mutex {
            return false;
        }
        prep.schema.precondition.iter().all(|lit| match lit {
            Literal::Equal {
                left,
                right,
                positive,
            } => (value(left) == value(right)) == *positive,
            Literal::Atom {
                atom,
                positive: false,
            } if self.static_predicates[atom.predicate] => {
                instantiate(atom, binding, key);
                self.atoms.id(key).is_none()
            }
            _ => true,
        })
    }

    /// Records `binding` as a new ground action if it passes [`Context::admits`].
    fn emit(&self, prep: &Prepared<'_>, binding: &[u32], out: &mut Output) {
        let mut key = std::mem::take(&mut out.key);
        if self.admits(prep, binding, &mut key) {
            key.clear();
            key.push(prep.index as u32);
            key.extend_from_slice(binding);
            let Output {
                seen_actions,
                found,
                found_pre,
                bound,
                ..
            } = out;
            let hash = row_hash(&key);
            let row = |&i: &u32| found.row(i as usize);
            if seen_actions
                .find(hash, |i| same_row(row(i), &key))
                .is_none()
            {
                let id = found.len() as u32;
                found.push_row(key.iter().copied());
                found_pre.push_row(bound.iter().copied());
                seen_actions.insert_unique(hash, id, |&i| row_hash(found.row(i as usize)));
                for add in &prep.schema.add {
                    instantiate(add, binding, &mut key);
                    if self.atoms.id(&key).is_none() {
                        out.pending_atoms.push_row(key.iter().copied());
                    }
                }
            }
        }
        out.key = key;
    }
}

/// Grounds `problem` within `budget`.
pub fn ground(domain: &Domain, problem: &Problem, budget: &Budget) -> Result<Task, GroundError> {
    let static_predicates = domain.static_predicates();
    let mut ctx = Context {
        problem,
        budget,
        atoms: AtomTable::new(domain, problem),
        static_predicates,
    };
    // Rationale: room for as many actions as initial atoms (a grid has about one action per
    // adjacency atom): growing the table of actions by doubling rehashed each action's row
    // about twice. Grounding droneworld_simple 100x100: 127.5 -> 122.1 million instructions.
    let mut out = Output {
        found: Csr::with_capacity(problem.init.len(), 0),
        found_pre: Csr::new(),
        pending_atoms: Csr::new(),
        seen_actions: HashTable::with_capacity(problem.init.len()),
        ..Output::default()
    };
    let mut delta = Vec::with_capacity(problem.init.len());
    let mut key = Vec::new();
    for atom in &problem.init {
        atom_key(atom, &mut key);
        delta.extend(ctx.atoms.insert(&key));
    }
    assert_eq!(
        delta.len(),
        problem.init.len(),
        "the initial atoms are distinct: atom i is the i-th initial atom"
    );
    let (mutexes, broken) = holding_mutexes(domain, problem);
    let mut types = Vec::new();
    let prepared: Vec<Prepared<'_>> = domain
        .schemas
        .iter()
        .enumerate()
        .map(|(i, s)| prepare(domain, problem, &mutexes, &mut types, i, s))
        .collect();
    let mut binding = Vec::new();
    let mut joined = Vec::new();
    for prep in prepared.iter().filter(|p| p.positive.is_empty()) {
        binding.clear();
        binding.resize(prep.schema.params.len(), UNBOUND);
        out.bound.clear();
        ctx.complete(prep, 0, &mut binding, &mut out);
    }
    let stop = |out: &Output, prepared: &[Prepared<'_>]| {
        out.stopped
            .map(|(e, schema)| stopped(problem, &prepared[schema], e, out))
    };
    if let Some(e) = stop(&out, &prepared) {
        return Err(e);
    }
    let mut seeds: Vec<Vec<(&Prepared<'_>, usize)>> = vec![Vec::new(); domain.predicates.len()];
    for prep in &prepared {
        let fluent = |a: &&gasp_compiler::Atom| !ctx.static_predicates[a.predicate];
        let has_fluent = prep.positive.iter().any(fluent);
        for (i, atom) in prep.positive.iter().enumerate() {
            if !has_fluent || fluent(atom) {
                seeds[atom.predicate].push((prep, i));
            }
        }
    }
    loop {
        for &id in &delta {
            let predicate = ctx.atoms.key(id)[0] as usize;
            for &(prep, seed) in &seeds[predicate] {
                let atom = prep.positive[seed];
                binding.clear();
                binding.resize(prep.schema.params.len(), UNBOUND);
                out.trail.clear();
                out.bound.clear();
                out.bound.resize(prep.positive.len(), UNBOUND);
                out.bound[seed] = id;
                if ctx.bind(prep, atom, id, &mut binding, &mut out.trail) {
                    joined.clear();
                    joined.resize(prep.positive.len(), false);
                    joined[seed] = true;
                    ctx.join(prep, &mut joined, &mut binding, &mut out);
                }
                if let Some(e) = stop(&out, &prepared) {
                    return Err(e);
                }
            }
        }
        delta.clear();
        let pending = std::mem::replace(&mut out.pending_atoms, Csr::new());
        for key in (0..pending.len()).map(|i| pending.row(i)) {
            if let Some(id) = ctx.atoms.insert(key) {
                delta.push(id);
            }
        }
        if delta.is_empty() {
            break;
        }
    }
    let table_bytes: u64 = (0..out.found.len())
        .map(|a| action_bytes(&domain.schemas[out.found.row(a)[0] as usize]))
        .sum();
    if let Err(e) = budget.check_memory(table_bytes) {
        let last = out
            .found
            .len()
            .checked_sub(1)
            .map_or(0, |a| out.found.row(a)[0] as usize);
        return Err(stopped(problem, &prepared[last], e, &out));
    }
    let mutexes = mutexes.clone();
    Ok(finish(
        domain, problem, ctx, &prepared, &out, mutexes, broken,
    ))
}

/// Bytes a ground action of `schema` takes in the task's tables (schema id, arguments,
/// precondition and effect lists, their row offsets, and its entry in the watch lists).
fn action_bytes(schema: &Schema) -> u64 {
    let ids = 1
        + schema.params.len()
        + schema.precondition.len()
        + schema.add.len()
        + schema.delete.len();
    (4 * ids + 4 * 5 + 8) as u64
}

/// Bytes a ground action of `schema` takes while grounding: its tables' share, its row in
/// the table of actions found and that row's entry in the table of those seen.
fn bytes_per_action(schema: &Schema) -> f64 {
    action_bytes(schema) as f64 + 16.0 * (1 + schema.params.len()) as f64
}

fn stopped(
    problem: &Problem,
    prep: &Prepared<'_>,
    exhausted: Exhausted,
    out: &Output,
) -> GroundError {
    let sizes: Vec<usize> = prep
        .allowed
        .iter()
        .map(|a| a.iter().filter(|&&ok| ok).count())
        .collect();
    let candidates: f64 = sizes.iter().map(|&n| n as f64).product();
    let estimate = candidates * bytes_per_action(prep.schema);
    GroundError {
        exhausted,
        schema: prep.schema.name.clone(),
        params: sizes.len(),
        objects: sizes
            .iter()
            .copied()
            .max()
            .unwrap_or(0)
            .min(problem.objects.len()),
        candidates,
        estimate: (estimate < u64::MAX as f64).then_some(estimate as u64),
        bindings: out.bindings,
        actions: out.found.len(),
    }
}

/// The domain's balanced mutex candidates whose groups hold at most one atom initially, and
/// those the initial state breaks, each with two of its initial atoms in one group.
fn holding_mutexes(domain: &Domain, problem: &Problem) -> (Vec<MutexCandidate>, Vec<BrokenMutex>) {
    let mut holding = Vec::new();
    let mut broken = Vec::new();
    for m in balanced_candidates(domain) {
        let mut groups: FxHashMap<Vec<usize>, GroundAtomRef<'_>> = FxHashMap::default();
        let clash = problem
            .init
            .iter()
            .filter(|a| a.predicate == m.predicate)
            .find_map(|a| {
                let group: Vec<usize> = m.fixed.iter().map(|&i| a.args[i]).collect();
                match groups.insert(group, a) {
                    Some(first) if first != a => Some([first.to_owned(), a.to_owned()]),
                    _ => None,
                }
            });
        match clash {
            None => holding.push(m),
            Some(atoms) => broken.push(BrokenMutex {
                candidate: m,
                atoms,
            }),
        }
    }
    (holding, broken)
}

/// `key` becomes `[predicate, args...]` of `atom`.
fn atom_key(atom: GroundAtomRef<'_>, key: &mut Vec<u32>) {
    key.clear();
    key.push(atom.predicate as u32);
    key.extend(atom.args.iter().map(|&a| a as u32));
}

/// Numbers the fluent atoms and builds the action tables.
fn finish(
    domain: &Domain,
    problem: &Problem,
    ctx: Context<'_>,
    prepared: &[Prepared<'_>],
    out: &Output,
    mutexes: Vec<MutexCandidate>,
    broken_mutexes: Vec<BrokenMutex>,
) -> Task {
    let Context {
        atoms,
        static_predicates,
        ..
    } = ctx;
    let mut fluent_of = vec![u32::MAX; atoms.len()];
    let fluent_atoms = (0..atoms.len() as u32)
        .filter(|&i| !static_predicates[atoms.key(i)[0] as usize])
        .count();
    let static_atoms = atoms.len() - fluent_atoms;
    let mut fluents = Vec::with_capacity(fluent_atoms);
    for (id, key) in (0..atoms.len()).map(|i| (i, atoms.key(i as u32))) {
        if !static_predicates[key[0] as usize] {
            fluent_of[id] = fluents.len() as u32;
            fluents.push(GroundAtom {
                predicate: key[0] as usize,
                args: key[1..].iter().map(|&o| o as usize).collect(),
            });
        }
    }
    let fluent = |key: &[u32]| atoms.id(key).map(|id| fluent_of[id as usize]);
    let found = &out.found;
    // Rationale: the tables are allocated once, with room for the lists' longest possible
    // contents, instead of growing by doubling (each growth a copy): on droneworld_simple
    // 300x300 the process's memcpy went from 70.4 to 50.4 million instructions (callgrind).
    let mut actions_of = vec![0usize; prepared.len()];
    for a in 0..found.len() {
        actions_of[found.row(a)[0] as usize] += 1;
    }
    let room = |size: fn(&Schema) -> usize| -> usize {
        prepared
            .iter()
            .zip(&actions_of)
            .map(|(prep, &n)| n * size(prep.schema))
            .sum()
    };
    let rows = found.len();
    let mut actions = Actions {
        schema: Vec::with_capacity(rows),
        args: Csr::with_capacity(rows, room(|s| s.params.len())),
        pre_pos: Csr::with_capacity(rows, out.found_pre.item_count()),
        pre_neg: Csr::with_capacity(
            rows,
            room(|s| {
                let negative = |l: &&Literal| {
                    matches!(
                        l,
                        Literal::Atom {
                            positive: false,
                            ..
                        }
                    )
                };
                s.precondition.iter().filter(negative).count()
            }),
        ),
        add: Csr::with_capacity(rows, room(|s| s.add.len())),
        del: Csr::with_capacity(rows, room(|s| s.delete.len())),
    };
    let mut key = Vec::new();
    let mut pos = Vec::new();
    let mut neg = Vec::new();
    let mut add = Vec::new();
    let mut del = Vec::new();
    for (action, atoms) in (0..found.len()).map(|a| (found.row(a), out.found_pre.row(a))) {
        let prep = &prepared[action[0] as usize];
        let schema = prep.schema;
        let binding = &action[1..];
        let inst = |atom: &gasp_compiler::Atom, key: &mut Vec<u32>| {
            key.clear();
            key.push(atom.predicate as u32);
            key.extend(atom.args.iter().map(|t| match *t {
                Term::Param(i) => binding[i],
                Term::Object(o) => o as u32,
            }));
        };
        pos.clear();
        pos.extend(
            atoms
                .iter()
                .map(|&id| fluent_of[id as usize])
                .filter(|&f| f != u32::MAX),
        );
        neg.clear();
        for lit in &schema.precondition {
            if let Literal::Atom {
                atom,
                positive: false,
            } = lit
            {
                if !static_predicates[atom.predicate] {
                    inst(atom, &mut key);
                    neg.extend(fluent(&key));
                }
            }
        }
        add.clear();
        for atom in &schema.add {
            inst(atom, &mut key);
            add.push(fluent(&key).expect("add effects of reached actions are reached"));
        }
        del.clear();
        for (atom, of) in schema.delete.iter().zip(&prep.delete_of) {
            let f = match *of {
                Some(i) => Some(fluent_of[atoms[i] as usize]),
                None => {
                    inst(atom, &mut key);
                    fluent(&key)
                }
            };
            if let Some(f) = f.filter(|f| !add.contains(f)) {
                del.push(f);
            }
        }
        for list in [&mut pos, &mut neg, &mut add, &mut del] {
            list.sort_unstable();
            list.dedup();
        }
        actions.schema.push(action[0]);
        actions.args.push_row(binding.iter().copied());
        actions.pre_pos.push_row(pos.iter().copied());
        actions.pre_neg.push_row(neg.iter().copied());
        actions.add.push_row(add.iter().copied());
        actions.del.push_row(del.iter().copied());
    }
    let mut init = vec![0u64; bitset::words_for(fluents.len())];
    for &f in &fluent_of[..problem.init.len()] {
        if f != u32::MAX {
            bitset::set(&mut init, f);
        }
    }
    let mut goal_pos = Vec::new();
    let mut goal_neg = Vec::new();
    let mut goal_unreachable = problem.goal_contradiction;
    for lit in &problem.goal {
        atom_key((&lit.atom).into(), &mut key);
        if static_predicates[lit.atom.predicate] {
            goal_unreachable |= atoms.id(&key).is_some() != lit.positive;
            continue;
        }
        match (fluent(&key), lit.positive) {
            (Some(f), true) => goal_pos.push(f),
            (Some(f), false) => goal_neg.push(f),
            (None, true) => goal_unreachable = true,
            (None, false) => {}
        }
    }
    goal_pos.sort_unstable();
    goal_pos.dedup();
    goal_neg.sort_unstable();
    goal_neg.dedup();
    goal_unreachable |= goal_pos.iter().any(|f| goal_neg.contains(f));
    let mut task = Task {
        names: Names {
            domain: domain.name.clone(),
            problem: problem.name.clone(),
            objects: problem.objects.iter().map(|o| o.name.clone()).collect(),
            predicates: domain.predicates.iter().map(|p| p.name.clone()).collect(),
            schemas: domain.schemas.iter().map(|s| s.name.clone()).collect(),
        },
        fluents,
        static_atoms,
        static_predicates,
        actions,
        init,
        goal_pos,
        goal_neg,
        goal_unreachable,
        mutexes,
        broken_mutexes,
        watch: Csr::new(),
        unwatched: Vec::new(),
    };
    task.build_watch();
    task
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use gasp_compiler::{load_domain, load_problem, Source};

    use super::*;

    /// An action of `params` untyped parameters with no precondition over `objects` objects:
    /// `objects^params` ground actions.
    /// One action of `params` parameters over `objects` objects, with `precondition`.
    fn cross_product(params: usize, objects: usize, precondition: &str) -> (Domain, Problem) {
        let vars: String = (0..params).map(|i| format!(" ?x{i}")).collect();
        let domain = format!(
            "(define (domain wide) (:requirements :equality) (:predicates (p{vars}))
               (:action spread :parameters ({vars}) :precondition ({precondition})
                :effect (p{vars})))"
        );
        let objs: String = (0..objects).map(|i| format!(" o{i}")).collect();
        let problem = format!(
            "(define (problem w) (:domain wide) (:objects{objs}) (:init) (:goal (p{})))",
            " o0".repeat(params)
        );
        let domain = load_domain(&Source::new("d.pddl", domain)).unwrap();
        let problem = load_problem(&domain, &Source::new("p.pddl", problem)).unwrap();
        (domain, problem)
    }

    /// The cross product grounds until the deadline or the memory limit stops it, except
    /// that with no literal constraining its parameters every binding is an action, which
    /// the memory limit refuses before the first one.
    #[test]
    fn grounding_stops_at_the_deadline_and_the_memory_limit_with_the_schema_and_its_size() {
        let within = || within_budget(64);
        let deadline = || Budget::starting_now(Some(Duration::from_millis(50)), None);
        let check = |precondition: &str, budget: fn() -> Budget, refused_at_once: bool| {
            let (domain, problem) = cross_product(8, 50, precondition);
            let e = ground(&domain, &problem, &budget()).unwrap_err();
            assert_eq!(e.schema, "spread");
            assert_eq!((e.params, e.objects), (8, 50));
            assert_eq!(e.candidates, 50f64.powi(8));
            let text = e.to_string();
            assert!(text.contains("3.9e13 bindings"), "{text}");
            if refused_at_once {
                assert_eq!((e.bindings, e.actions), (0, 0), "{e}");
                assert!(
                    matches!(e.exhausted, Exhausted::Memory { needed, .. }
                        if needed as f64 >= 50f64.powi(8) * bytes_per_action(&domain.schemas[0])),
                    "{e}"
                );
            } else {
                assert!(e.bindings >= CHECK_EVERY && e.actions > 0, "{e}");
            }
        };
        check("", deadline, false);
        check("", within, true);
        check("not (= ?x6 ?x7)", within, false);
        check("not (= ?x6 ?x7)", deadline, false);
    }

    fn within_budget(mib: u64) -> Budget {
        Budget {
            deadline: None,
            max_bytes: Some(Budget::used_bytes() + (mib << 20)),
        }
    }

    #[test]
    fn repeated_precondition_atoms_are_joined_once() {
        let atoms = "(p ?a) (p ?b) ".repeat(1500);
        let domain = format!(
            "(define (domain rep) (:predicates (p ?x) (q ?x))
               (:action go :parameters (?a ?b) :precondition (and {atoms}) :effect (q ?a)))"
        );
        let domain = load_domain(&Source::new("d.pddl", domain)).unwrap();
        let problem = "(define (problem r) (:domain rep) (:objects o1 o2 o3) \
                       (:init (p o1) (p o2) (p o3)) (:goal (q o1)))";
        let problem = load_problem(&domain, &Source::new("p.pddl", problem)).unwrap();
        let prep = prepare(
            &domain,
            &problem,
            &[],
            &mut Vec::new(),
            0,
            &domain.schemas[0],
        );
        assert_eq!(prep.positive.len(), 2);
        assert_eq!(Task::ground(&domain, &problem).actions.len(), 9);
    }

    /// Free parameters whose completions fit in the memory left are ground.
    #[test]
    fn a_task_within_the_budget_grounds_completely() {
        let (domain, problem) = cross_product(3, 20, "");
        let budget = Budget {
            deadline: Budget::starting_now(Some(Duration::from_secs(600)), None).deadline,
            ..within_budget(256)
        };
        let task = ground(&domain, &problem, &budget).unwrap();
        assert_eq!(task.actions.len(), 8000);
    }
}
