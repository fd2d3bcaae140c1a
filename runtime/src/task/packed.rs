//! Packed states for the grounded task: the interpreted engine's counterpart of the domain
//! compiler's state layout.
//!
//! Every mutex group the task proves (a balanced candidate whose groups hold at most one atom
//! in the initial state, [`Task::mutexes`]) becomes a *field* of `ceil(log2(n + 1))` bits that
//! holds which of its `n` atoms is true, 0 for none (Fast Downward's SAS+ variables play this
//! role); a fluent no action changes is true in every state and takes no bits; every other
//! fluent stays one bit. [`Packed`] runs the task's own actions on such
//! states: each action's positive preconditions become one `(word, mask, value)` test per
//! word, and its effects one `word = word & !mask | value` write per word. Actions keep their
//! [`ActionId`]s, so plans, the validator and the heuristics (through [`Unpacking`], which
//! unpacks a state into the task's fluent bitset) work unchanged.
//!
//! Invariant: in every reachable state a group holds at most one true atom, so "the field
//! holds atom g" is exactly "g is true"; a state unpacks to the one the task reaches by the
//! same actions. An add of a group atom overwrites its field. A delete of one is an
//! unconditional clear when the action requires the atom, is dropped when the action adds
//! another atom of the group, and is otherwise a clear conditional on the field holding it.
//!
//! Successors come from a decision tree over the fields ([`SuccessorTree`]) for the actions
//! that require a field's value, and from the per-fluent index of the grounded task (an
//! action watched on its rarest single-bit precondition) for the others.
//!
//! Rationale: the tree reads a field once for all the actions that test it, and a per-bit
//! index visits only the bits that are set; a tree over single bits walks a long chain of
//! don't-care nodes instead. Breadth-first search, 200,000-300,000 expansions, the two
//! builds run back to back (2 cores, load 1.5-4): tpp p23 (169 fields) 57k-66k expansions/s
//! with the index alone, 119k-198k with the tree (2.1-3.0x); rovers p21, logistics00 12-0,
//! driverlog p15 and gripper prob15 within the noise of either. The tree over bits as well
//! took logistics to 0.67x and driverlog to 0.6x.
//!
//! Rationale: groups overlap (`(at ?u ?p)` is balanced both per unit and per cell), so they
//! are chosen greedily, largest first, each taking the fluents no chosen field holds yet
//! (Fast Downward's choice of mutex groups for its variables).
//!
//! Rationale: a balanced candidate that the initial state breaks is not an invariant, and
//! its atoms stay bits; [`Packing::unpacked`] names it, with the two initial atoms that break it.

use super::successor_tree::SuccessorTree;
use super::{ActionId, BrokenMutex, Csr, FluentId, Task};
use crate::heuristics::Heuristic;
use crate::search::SearchTask;
use crate::state::bitset;

/// `state[word] & mask == value`, or, as a write, `state[word] = state[word] & !mask | value`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Test {
    word: u32,
    mask: u64,
    value: u64,
}

impl Test {
    #[inline]
    fn holds(&self, state: &[u64]) -> bool {
        state[self.word as usize] & self.mask == self.value
    }

    /// A test no state passes.
    const NEVER: Test = Test {
        word: 0,
        mask: 0,
        value: 1,
    };

    /// A test every state passes: the place of a fluent no action changes.
    const ALWAYS: Test = Test {
        word: 0,
        mask: 0,
        value: 0,
    };
}

/// A group of `n` fluents stored as which of them is true: `value - 1` indexes the group's
/// fluents from `base` in [`Packing::field_fluents`].
#[derive(Clone, Copy, Debug)]
struct Field {
    word: u32,
    shift: u32,
    /// The field's mask, unshifted.
    width_mask: u64,
    base: u32,
}

/// Where every fluent of a task lives in a packed state.
#[derive(Clone, Debug)]
pub struct Packing {
    /// Per fluent: its word, the mask of its field (or its bit) and its value there.
    place: Vec<Test>,
    fields: Vec<Field>,
    field_fluents: Vec<FluentId>,
    /// Per word: the bits that hold single fluents.
    single_masks: Vec<u64>,
    /// `single_fluent[w * 64 + b]` is the fluent of bit `b` of word `w`, if that bit holds one.
    single_fluent: Vec<FluentId>,
    /// The fluents no action adds or deletes: true in the initial state, hence in every
    /// state, and given no bits.
    constant: Vec<FluentId>,
    /// Per fluent in a field: the field and the value that means the fluent holds
    /// (`u32::MAX` for the other fluents).
    condition: Vec<(u32, u64)>,
    bits: usize,
    unpacked: Vec<BrokenMutex>,
}

impl Packing {
    pub fn new(task: &Task) -> Packing {
        let n = task.fluents.len();
        let mut changed = vec![false; n];
        for a in 0..task.actions.len() {
            for &f in task
                .actions
                .add
                .row(a)
                .iter()
                .chain(task.actions.del.row(a))
            {
                changed[f as usize] = true;
            }
        }
        let mut groups: Vec<Vec<FluentId>> = Vec::new();
        for m in &task.mutexes {
            let mut by_key: rustc_hash::FxHashMap<[usize; 4], usize> = Default::default();
            for (f, atom) in task.fluents.iter().enumerate() {
                if atom.predicate != m.predicate || !changed[f] {
                    continue;
                }
                let mut key = [usize::MAX; 4];
                for (k, &i) in key.iter_mut().zip(&m.fixed) {
                    *k = atom.args[i];
                }
                let next = groups.len();
                let g = *by_key.entry(key).or_insert(next);
                if g == next {
                    groups.push(Vec::new());
                }
                groups[g].push(f as FluentId);
            }
        }
        groups.sort_by_key(|g| std::cmp::Reverse(g.len()));
        let mut covered = vec![false; n];
        let mut chosen: Vec<Vec<FluentId>> = Vec::new();
        for g in groups {
            let free: Vec<FluentId> = g.into_iter().filter(|&f| !covered[f as usize]).collect();
            if free.len() >= 2 {
                for &f in &free {
                    covered[f as usize] = true;
                }
                chosen.push(free);
            }
        }
        let width = |g: &Vec<FluentId>| usize::BITS - g.len().leading_zeros();
        chosen.sort_by_key(|g| std::cmp::Reverse(width(g)));

        let mut place = vec![Test::ALWAYS; n];
        let mut fields = Vec::with_capacity(chosen.len());
        let mut field_fluents = Vec::with_capacity(n);
        let mut next = 0usize;
        let mut allocate = |w: u32| {
            if next % 64 + w as usize > 64 {
                next = next.div_ceil(64) * 64;
            }
            let at = next;
            next += w as usize;
            ((at / 64) as u32, (at % 64) as u32)
        };
        for g in &chosen {
            let w = width(g);
            let (word, shift) = allocate(w);
            let width_mask = (1u64 << w) - 1;
            fields.push(Field {
                word,
                shift,
                width_mask,
                base: field_fluents.len() as u32,
            });
            for (i, &f) in g.iter().enumerate() {
                place[f as usize] = Test {
                    word,
                    mask: width_mask << shift,
                    value: (i as u64 + 1) << shift,
                };
            }
            field_fluents.extend_from_slice(g);
        }
        let mut singles = Vec::new();
        let mut constant = Vec::new();
        for f in 0..n {
            if !changed[f] {
                constant.push(f as FluentId);
            } else if !covered[f] {
                let (word, shift) = allocate(1);
                place[f] = Test {
                    word,
                    mask: 1 << shift,
                    value: 1 << shift,
                };
                singles.push((word, shift, f as FluentId));
            }
        }
        let mut condition = vec![(u32::MAX, 0); n];
        for (i, field) in fields.iter().enumerate() {
            let members = &field_fluents[field.base as usize..];
            for (v, &f) in members.iter().take(chosen[i].len()).enumerate() {
                condition[f as usize] = (i as u32, v as u64 + 1);
            }
        }
        let words = bitset::words_for(next).max(1);
        let mut single_masks = vec![0; words];
        let mut single_fluent = vec![FluentId::MAX; words * 64];
        for (word, shift, f) in singles {
            single_masks[word as usize] |= 1 << shift;
            single_fluent[word as usize * 64 + shift as usize] = f;
        }
        let unpacked = task
            .broken_mutexes
            .iter()
            .filter(|b| {
                let finer = |fixed: &[usize]| {
                    fixed.len() > b.candidate.fixed.len()
                        && b.candidate.fixed.iter().all(|i| fixed.contains(i))
                };
                let p = b.candidate.predicate;
                !task
                    .mutexes
                    .iter()
                    .filter(|m| m.predicate == p)
                    .map(|m| &m.fixed)
                    .chain(
                        task.broken_mutexes
                            .iter()
                            .filter(|o| o.candidate.predicate == p)
                            .map(|o| &o.candidate.fixed),
                    )
                    .any(|fixed| finer(fixed))
            })
            .cloned()
            .collect();
        Packing {
            place,
            fields,
            field_fluents,
            single_masks,
            single_fluent,
            constant,
            condition,
            bits: next,
            unpacked,
        }
    }

    /// Words of a packed state.
    pub fn words(&self) -> usize {
        self.single_masks.len()
    }

    /// Bits of a packed state that can be set (all in the low bits of its words).
    pub fn bits(&self) -> usize {
        self.bits
    }

    /// The number of fields (packed groups).
    pub fn fields(&self) -> usize {
        self.fields.len()
    }

    /// The number of fluents stored in fields rather than as bits.
    pub fn packed_fluents(&self) -> usize {
        self.field_fluents.len()
    }

    /// The balanced candidates whose atoms stay bits because the initial state breaks them
    /// (only the finest such candidate of a predicate).
    pub fn unpacked(&self) -> &[BrokenMutex] {
        &self.unpacked
    }

    /// The packed state of a fluent bitset in which every field's group holds at most one
    /// true fluent.
    pub fn pack(&self, fluents: &[u64]) -> Vec<u64> {
        let mut out = vec![0; self.words()];
        for f in bitset::ones(fluents) {
            let t = self.place[f as usize];
            out[t.word as usize] |= t.value;
        }
        out
    }

    /// Writes the task's fluent bitset of packed `state` into `out`.
    pub fn unpack(&self, state: &[u64], out: &mut [u64]) {
        out.fill(0);
        self.for_each_true(state, |f| bitset::set(out, f));
        for &f in &self.constant {
            bitset::set(out, f);
        }
    }

    /// Whether no action changes fluent `f` (it is true in every state and has no bits).
    pub fn is_constant(&self, f: FluentId) -> bool {
        self.place[f as usize] == Test::ALWAYS
    }

    /// The field holding fluent `f` and the field's value when `f` holds; `None` for a
    /// single-bit or constant fluent.
    pub fn condition(&self, f: FluentId) -> Option<(u32, u64)> {
        let c = self.condition[f as usize];
        (c.0 != u32::MAX).then_some(c)
    }

    /// The value of field `field` in packed `state` (0: none of its atoms holds).
    #[inline]
    pub fn value(&self, state: &[u64], field: u32) -> u64 {
        let f = &self.fields[field as usize];
        (state[f.word as usize] >> f.shift) & f.width_mask
    }

    /// Calls `f` with every fluent true in packed `state` that some action changes: fields
    /// first, then single bits.
    #[inline]
    pub fn for_each_true(&self, state: &[u64], mut f: impl FnMut(FluentId)) {
        for field in &self.fields {
            let v = (state[field.word as usize] >> field.shift) & field.width_mask;
            if v != 0 {
                f(self.field_fluents[(field.base as u64 + v - 1) as usize]);
            }
        }
        self.for_each_true_single(state, f);
    }

    /// Calls `f` with every fluent true in packed `state` that is a single bit.
    #[inline]
    fn for_each_true_single(&self, state: &[u64], mut f: impl FnMut(FluentId)) {
        for (w, &mask) in self.single_masks.iter().enumerate() {
            let mut rest = state[w] & mask;
            while rest != 0 {
                let b = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                f(self.single_fluent[w * 64 + b]);
            }
        }
    }

    /// Whether fluent `f` holds in packed `state`.
    #[inline]
    pub fn holds(&self, state: &[u64], f: FluentId) -> bool {
        self.place[f as usize].holds(state)
    }

    /// Appends to `out` one test per word for the conjunction of `fluents`, or
    /// [`Test::NEVER`] when two of them are different atoms of one field.
    fn conjunction(&self, fluents: &[FluentId], out: &mut Vec<Test>) {
        let start = out.len();
        for &f in fluents {
            let t = self.place[f as usize];
            if t == Test::ALWAYS {
                continue;
            }
            match out[start..].iter_mut().find(|u| u.word == t.word) {
                Some(u) if u.mask & t.mask != 0 && u.value & t.mask != t.value => {
                    out.truncate(start);
                    out.push(Test::NEVER);
                    return;
                }
                Some(u) => {
                    u.mask |= t.mask;
                    u.value |= t.value;
                }
                None => out.push(t),
            }
        }
    }
}

/// The grounded task over packed states (see the module's overview).
pub struct Packed<'t> {
    pub task: &'t Task,
    pub packing: Packing,
    init: Vec<u64>,
    /// Per action `a`, `programs[a]..programs[a + 1]` starts: positive tests, negative
    /// tests, conditional deletes, writes; `programs[a + 1][0]` ends the writes.
    programs: Vec<[u32; 4]>,
    tests: Vec<Test>,
    goal: Vec<Test>,
    goal_neg: Vec<Test>,
    /// The actions with a precondition on a field, by the values of their fields.
    tree: SuccessorTree,
    /// The other actions, each watched on its rarest single-bit positive precondition.
    watch: Csr,
    /// Actions whose positive preconditions no action changes.
    unwatched: Vec<ActionId>,
}

impl<'t> Packed<'t> {
    pub fn new(task: &'t Task) -> Packed<'t> {
        let packing = Packing::new(task);
        let actions = &task.actions;
        let mut programs = Vec::with_capacity(actions.len() + 1);
        let mut tests = Vec::new();
        let mut writes: Vec<Test> = Vec::new();
        for a in 0..actions.len() {
            let pre = actions.pre_pos.row(a);
            let add = actions.add.row(a);
            let start = |tests: &Vec<Test>| tests.len() as u32;
            let mut program = [0; 4];
            program[0] = start(&tests);
            packing.conjunction(pre, &mut tests);
            program[1] = start(&tests);
            tests.extend(
                actions
                    .pre_neg
                    .row(a)
                    .iter()
                    .map(|&f| packing.place[f as usize]),
            );
            program[2] = start(&tests);
            writes.clear();
            let mut write = |t: Test| match writes.iter_mut().find(|u| u.word == t.word) {
                Some(u) => {
                    u.mask |= t.mask;
                    u.value |= t.value;
                }
                None => writes.push(t),
            };
            for &f in actions.del.row(a) {
                let t = packing.place[f as usize];
                let field = t.mask.count_ones() > 1;
                let overwritten = add.iter().any(|&g| {
                    let u = packing.place[g as usize];
                    u.word == t.word && u.mask == t.mask
                });
                if !field || pre.contains(&f) {
                    write(Test { value: 0, ..t });
                } else if !overwritten {
                    tests.push(t);
                }
            }
            program[3] = start(&tests);
            for &f in add {
                write(packing.place[f as usize]);
            }
            tests.extend_from_slice(&writes);
            programs.push(program);
        }
        programs.push([tests.len() as u32; 4]);
        let mut on_fields: Vec<(u32, u64)> = Vec::new();
        let mut conditions: Vec<(ActionId, std::ops::Range<usize>)> = Vec::new();
        let mut rest = Vec::new();
        for (a, &[pos, neg, cdel, _]) in programs[..actions.len()].iter().enumerate() {
            let tests = &tests[pos as usize..cdel as usize];
            if tests[..(neg - pos) as usize].contains(&Test::NEVER)
                || tests[(neg - pos) as usize..].contains(&Test::ALWAYS)
            {
                continue;
            }
            let start = on_fields.len();
            on_fields.extend(
                actions
                    .pre_pos
                    .row(a)
                    .iter()
                    .filter_map(|&f| packing.condition(f)),
            );
            if on_fields.len() == start {
                rest.push(a as ActionId);
            } else {
                on_fields[start..].sort_unstable();
                let mut end = start + 1;
                for i in start + 1..on_fields.len() {
                    if on_fields[i] != on_fields[end - 1] {
                        on_fields[end] = on_fields[i];
                        end += 1;
                    }
                }
                on_fields.truncate(end);
                conditions.push((a as ActionId, start..end));
            }
        }
        let tree = SuccessorTree::new(
            conditions
                .into_iter()
                .map(|(a, range)| (a, &on_fields[range]))
                .collect(),
        );
        let (watch, unwatched) = task.watch_index(rest.into_iter(), |f| !packing.is_constant(f));
        let (goal, goal_neg) = if task.goal_unreachable {
            (vec![Test::NEVER], Vec::new())
        } else {
            let mut goal = Vec::new();
            packing.conjunction(&task.goal_pos, &mut goal);
            (
                goal,
                task.goal_neg
                    .iter()
                    .map(|&f| packing.place[f as usize])
                    .collect(),
            )
        };
        Packed {
            init: packing.pack(&task.init),
            task,
            packing,
            programs,
            tests,
            goal,
            goal_neg,
            tree,
            watch,
            unwatched,
        }
    }

    #[inline]
    fn is_applicable(&self, state: &[u64], a: ActionId) -> bool {
        let [pos, neg, cdel, _] = self.programs[a as usize];
        self.tests[pos as usize..neg as usize]
            .iter()
            .all(|t| t.holds(state))
            && !self.tests[neg as usize..cdel as usize]
                .iter()
                .any(|t| t.holds(state))
    }

    #[inline]
    fn for_each_applicable(&self, state: &[u64], mut f: impl FnMut(ActionId)) {
        let mut test = |a| {
            if self.is_applicable(state, a) {
                f(a);
            }
        };
        for &a in &self.unwatched {
            test(a);
        }
        self.tree
            .for_each(&|var| self.packing.value(state, var), &mut test);
        self.packing.for_each_true_single(state, |fluent| {
            for &a in self.watch.row(fluent as usize) {
                test(a);
            }
        });
    }
}

impl SearchTask for Packed<'_> {
    type Action = ActionId;

    fn state_len(&self) -> usize {
        self.packing.words()
    }

    fn state_bits(&self) -> usize {
        self.packing.bits()
    }

    fn initial_state(&self) -> Vec<u64> {
        self.init.clone()
    }

    fn is_goal(&self, state: &[u64]) -> bool {
        self.goal.iter().all(|t| t.holds(state)) && !self.goal_neg.iter().any(|t| t.holds(state))
    }

    fn applicable(&self, state: &[u64], out: &mut Vec<ActionId>) {
        self.for_each_applicable(state, |a| out.push(a));
    }

    #[inline]
    fn apply(&self, state: &[u64], a: ActionId, out: &mut [u64]) {
        let [_, _, cdel, writes] = self.programs[a as usize];
        let end = self.programs[a as usize + 1][0];
        out.copy_from_slice(state);
        for t in &self.tests[cdel as usize..writes as usize] {
            if t.holds(state) {
                out[t.word as usize] &= !t.mask;
            }
        }
        for t in &self.tests[writes as usize..end as usize] {
            let w = &mut out[t.word as usize];
            *w = *w & !t.mask | t.value;
        }
    }

    #[inline]
    fn for_each_successor<F: FnMut(ActionId, &[u64])>(
        &self,
        state: &[u64],
        scratch: &mut [u64],
        mut f: F,
    ) {
        self.for_each_applicable(state, |a| {
            self.apply(state, a, scratch);
            f(a, scratch);
        });
    }
}

/// Evaluates packed states with a heuristic of the task's fluent bitsets.
pub struct Unpacking<'p, H> {
    inner: H,
    packing: &'p Packing,
    bits: Vec<u64>,
}

impl<'p, H> Unpacking<'p, H> {
    pub fn new(inner: H, packed: &'p Packed<'_>) -> Unpacking<'p, H> {
        Unpacking {
            inner,
            packing: &packed.packing,
            bits: vec![0; packed.task.state_words()],
        }
    }
}

impl<H: Heuristic<ActionId>> Heuristic<ActionId> for Unpacking<'_, H> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn reached(&mut self, id: crate::state::StateId, parent: Option<crate::state::StateId>) {
        self.inner.reached(id, parent);
    }

    fn evaluate(&mut self, state: &[u64], preferred: Option<&mut Vec<ActionId>>) -> Option<u32> {
        self.packing.unpack(state, &mut self.bits);
        self.inner.evaluate(&self.bits, preferred)
    }
}

#[cfg(test)]
mod tests {
    use gasp_compiler::{load_domain, load_problem, GroundAtom, Source};

    use super::*;
    use crate::search::{bfs, BfsConfig};

    /// Robots on a line of cells (`at` is balanced per robot), a crate that a robot can
    /// carry, `wreck` deleting a robot's `at` atom that it does not require (a conditional
    /// delete), `wait` with a negative precondition on a packed atom, and `blink` whose
    /// delete of `(at ?r ?c)` an add into the same group overwrites.
    const DOMAIN: &str = "(define (domain line)
      (:predicates (at ?r ?c) (next ?a ?b) (robot ?r) (free ?c) (holding ?r) (gone ?r)
                   (lamp ?c))
      (:action move :parameters (?r ?a ?b)
        :precondition (and (robot ?r) (at ?r ?a) (next ?a ?b))
        :effect (and (not (at ?r ?a)) (at ?r ?b)))
      (:action wreck :parameters (?r ?c)
        :precondition (and (robot ?r) (free ?c) (not (gone ?r)))
        :effect (and (not (at ?r ?c)) (gone ?r)))
      (:action blink :parameters (?r ?a ?b)
        :precondition (and (robot ?r) (at ?r ?a) (lamp ?b) (not (holding ?r)))
        :effect (and (not (at ?r ?b)) (not (at ?r ?a)) (at ?r ?b) (holding ?r)))
      (:action wait :parameters (?r ?c)
        :precondition (and (robot ?r) (free ?c) (not (at ?r ?c)) (holding ?r))
        :effect (not (holding ?r))))";

    /// The grounded task of a problem of [`DOMAIN`], and the text of its atoms.
    fn task(init: &str, goal: &str) -> (Task, impl Fn(&GroundAtom) -> String) {
        let domain = load_domain(&Source::new("line.pddl", DOMAIN)).unwrap();
        let problem = format!(
            "(define (problem p) (:domain line) (:objects r1 r2 c0 c1 c2 c3)
               (:init (robot r1) (robot r2) (next c0 c1) (next c1 c2) (next c2 c3)
                      (free c0) (free c1) (free c2) (free c3) (lamp c3) {init})
               (:goal {goal}))"
        );
        let problem = load_problem(&domain, &Source::new("p.pddl", problem)).unwrap();
        let task = Task::ground(&domain, &problem);
        (task, move |atom: &GroundAtom| {
            problem.atom_text(&domain, atom)
        })
    }

    /// Every state reachable in `task`: the packed engine's successors unpack to the task's,
    /// action for action; returns the number of states.
    fn check_every_state(task: &Task) -> usize {
        let packed = Packed::new(task);
        let mut seen = vec![task.initial_state()];
        let mut todo = vec![(task.initial_state(), packed.initial_state())];
        let mut bits = vec![0; task.state_words()];
        while let Some((ours, theirs)) = todo.pop() {
            packed.packing.unpack(&theirs, &mut bits);
            assert_eq!(bits, ours);
            assert_eq!(packed.is_goal(&theirs), task.is_goal(&ours));
            let mut expected = Vec::new();
            task.applicable(&ours, &mut expected);
            let mut found = Vec::new();
            packed.applicable(&theirs, &mut found);
            expected.sort();
            found.sort();
            assert_eq!(
                found,
                expected,
                "{:?}",
                task.true_atoms(&ours).collect::<Vec<_>>()
            );
            for a in found {
                let mut next = vec![0; ours.len()];
                task.apply(&ours, a, &mut next);
                let mut packed_next = vec![0; theirs.len()];
                packed.apply(&theirs, a, &mut packed_next);
                packed.packing.unpack(&packed_next, &mut bits);
                assert_eq!(bits, next, "{}", task.action_text(a));
                if !seen.contains(&next) {
                    seen.push(next.clone());
                    todo.push((next, packed_next));
                }
            }
        }
        seen.len()
    }

    #[test]
    fn packed_states_follow_the_task_through_every_reachable_state() {
        let (task, _) = task("(at r1 c0) (at r2 c2)", "(and (at r1 c3) (gone r2))");
        let packed = Packed::new(&task);
        let at = |r: &str| {
            task.fluents
                .iter()
                .enumerate()
                .filter(|(_, a)| {
                    task.names.predicates[a.predicate] == "at" && task.names.objects[a.args[0]] == r
                })
                .map(|(f, _)| f as FluentId)
                .collect::<Vec<_>>()
        };
        assert_eq!((at("r1").len(), at("r2").len()), (4, 2));
        assert_eq!(
            (packed.packing.fields(), packed.packing.packed_fluents()),
            (2, 6),
            "one field per robot"
        );
        assert!(packed.packing.unpacked().is_empty());
        assert_eq!(packed.packing.bits(), 3 + 2 + task.num_fluents() - 6);
        let exhaust = BfsConfig {
            exhaust: true,
            ..BfsConfig::default()
        };
        let every = bfs(&task, &exhaust).stats.states as usize;
        assert!(every > 20, "{every} states");
        assert_eq!(check_every_state(&task), every);
        assert_eq!(bfs(&packed, &exhaust).stats.states as usize, every);
        let plan = bfs(&packed, &BfsConfig::default());
        let unpacked = bfs(&task, &BfsConfig::default());
        assert_eq!(plan.stats.plan_length, Some(2));
        assert_eq!(
            (plan.stats.plan_length, plan.stats.states),
            (unpacked.stats.plan_length, unpacked.stats.states)
        );
    }

    #[test]
    fn a_conditional_delete_clears_only_the_atom_it_names() {
        let (task, atom_text) = task("(at r1 c1)", "(gone r1)");
        let packed = Packed::new(&task);
        let action = |text: &str| {
            (0..task.actions.len() as ActionId)
                .find(|&a| task.action_text(a) == text)
                .unwrap()
        };
        let holds = |state: &[u64], atom: &str| {
            task.fluents
                .iter()
                .enumerate()
                .any(|(f, a)| atom_text(a) == atom && packed.packing.holds(state, f as FluentId))
        };
        let init = packed.initial_state();
        let mut out = vec![0; init.len()];
        packed.apply(&init, action("(wreck r1 c2)"), &mut out);
        assert!(holds(&out, "(at r1 c1)") && holds(&out, "(gone r1)"));
        packed.apply(&init, action("(wreck r1 c1)"), &mut out);
        assert!(!holds(&out, "(at r1 c1)") && holds(&out, "(gone r1)"));
        packed.apply(&init, action("(blink r1 c1 c3)"), &mut out);
        assert!(holds(&out, "(at r1 c3)") && !holds(&out, "(at r1 c1)"));
    }

    #[test]
    fn an_initial_state_that_breaks_a_group_leaves_its_atoms_unpacked_and_says_why() {
        let (task, atom_text) = task("(at r1 c0) (at r1 c2)", "(at r1 c3)");
        let packed = Packed::new(&task);
        let reasons: Vec<(String, [String; 2])> = packed
            .packing
            .unpacked()
            .iter()
            .map(|b| {
                (
                    format!(
                        "{} {:?}",
                        task.names.predicates[b.candidate.predicate], b.candidate.fixed
                    ),
                    b.atoms.clone().map(|a| atom_text(&a)),
                )
            })
            .collect();
        assert_eq!(
            reasons,
            [(
                "at [0]".to_string(),
                ["(at r1 c0)".to_string(), "(at r1 c2)".to_string()]
            )]
        );
        assert_eq!(packed.packing.packed_fluents(), 0);
        assert_eq!(packed.state_len(), task.state_len());
        check_every_state(&task);
    }
}
