//! Grounded STRIPS tasks.
//!
//! A [`Task`] is what search runs on: fluent atoms numbered `0..fluents`, states as bitsets
//! over them, ground actions with precondition and effect lists, the goal as literals.
//! Static atoms (of predicates no schema touches) are consumed by grounding and do not appear
//! in states.
//!
//! Invariant: every ground action is reachable in the delete relaxation from the initial
//! state (see [`ground`]); every fluent atom is in the initial state or added by some action.

mod csr;
pub mod ground;
pub mod packed;
mod successor_tree;

use gasp_compiler::analysis::invariants::MutexCandidate;
use gasp_compiler::{Domain, GroundAtom, Problem};

pub use csr::Csr;
pub use ground::GroundError;
pub use packed::{Packed, Packing, Unpacking};

use crate::budget::Budget;
use crate::state::bitset;

pub type FluentId = u32;
pub type ActionId = u32;

/// Names needed to print atoms and actions, copied from the domain and problem.
#[derive(Clone, Debug)]
pub struct Names {
    pub domain: String,
    pub problem: String,
    pub objects: Vec<String>,
    pub predicates: Vec<String>,
    pub schemas: Vec<String>,
}

/// A balanced mutex candidate that is not an invariant of the task: its initial state holds
/// two atoms of one group.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BrokenMutex {
    pub candidate: MutexCandidate,
    pub atoms: [GroundAtom; 2],
}

/// The ground actions of a task, each list in a [`Csr`] indexed by [`ActionId`].
#[derive(Clone, Debug, Default)]
pub struct Actions {
    pub schema: Vec<u32>,
    pub args: Csr,
    pub pre_pos: Csr,
    pub pre_neg: Csr,
    pub add: Csr,
    pub del: Csr,
}

impl Actions {
    pub fn len(&self) -> usize {
        self.schema.len()
    }

    pub fn is_empty(&self) -> bool {
        self.schema.is_empty()
    }
}

#[derive(Clone, Debug)]
pub struct Task {
    pub names: Names,
    /// `fluents[f]` is the atom of fluent `f`.
    pub fluents: Vec<GroundAtom>,
    /// Number of static atoms true in the initial state.
    pub static_atoms: usize,
    /// Per predicate: no schema adds or deletes it.
    pub static_predicates: Vec<bool>,
    pub actions: Actions,
    pub init: Vec<u64>,
    pub goal_pos: Vec<FluentId>,
    pub goal_neg: Vec<FluentId>,
    /// Some goal literal can never hold (an unreachable atom, a false equality, a static
    /// literal that is false): no plan exists.
    pub goal_unreachable: bool,
    /// Mutex invariants (at most one true atom per group) that hold in this task.
    pub mutexes: Vec<MutexCandidate>,
    /// Balanced candidates whose groups the initial state breaks (they are not invariants).
    pub broken_mutexes: Vec<BrokenMutex>,
    /// Actions indexed by one of their positive preconditions (see [`Task::applicable`]).
    watch: Csr,
    /// Actions without positive fluent preconditions.
    unwatched: Vec<ActionId>,
}

impl Task {
    /// Grounds `problem` of `domain` by relaxed reachability, without limits.
    pub fn ground(domain: &Domain, problem: &Problem) -> Task {
        match ground::ground(domain, problem, &Budget::UNLIMITED) {
            Ok(task) => task,
            Err(e) => unreachable!("an unlimited budget is never exhausted: {e}"),
        }
    }

    /// Grounds `problem` of `domain` within `budget`.
    pub fn ground_within(
        domain: &Domain,
        problem: &Problem,
        budget: &Budget,
    ) -> Result<Task, GroundError> {
        ground::ground(domain, problem, budget)
    }

    pub fn num_fluents(&self) -> usize {
        self.fluents.len()
    }

    pub fn state_words(&self) -> usize {
        bitset::words_for(self.fluents.len())
    }

    /// The fluent atoms true in `state`.
    pub fn true_atoms<'a>(&'a self, state: &'a [u64]) -> impl Iterator<Item = &'a GroundAtom> {
        (0..self.fluents.len())
            .filter(move |&f| bitset::get(state, f as FluentId))
            .map(move |f| &self.fluents[f])
    }

    pub fn is_goal(&self, state: &[u64]) -> bool {
        !self.goal_unreachable
            && self.goal_pos.iter().all(|&f| bitset::get(state, f))
            && !self.goal_neg.iter().any(|&f| bitset::get(state, f))
    }

    #[inline]
    pub fn is_applicable(&self, state: &[u64], a: ActionId) -> bool {
        let a = a as usize;
        self.actions
            .pre_pos
            .row(a)
            .iter()
            .all(|&f| bitset::get(state, f))
            && !self
                .actions
                .pre_neg
                .row(a)
                .iter()
                .any(|&f| bitset::get(state, f))
    }

    /// Appends the actions applicable in `state` to `out`, in a fixed order.
    pub fn applicable(&self, state: &[u64], out: &mut Vec<ActionId>) {
        for &a in &self.unwatched {
            if self.is_applicable(state, a) {
                out.push(a);
            }
        }
        for f in bitset::ones(state) {
            for &a in self.watch.row(f as usize) {
                if self.is_applicable(state, a) {
                    out.push(a);
                }
            }
        }
    }

    /// Whether applying `a` in `state` changes it: it adds a fluent that is false or deletes
    /// one that is true and not added back.
    pub fn changes(&self, state: &[u64], a: ActionId) -> bool {
        let add = self.actions.add.row(a as usize);
        add.iter().any(|&f| !bitset::get(state, f))
            || self
                .actions
                .del
                .row(a as usize)
                .iter()
                .any(|&f| bitset::get(state, f) && !add.contains(&f))
    }

    /// Writes the successor of `state` under `a` (which must be applicable) into `out`.
    #[inline]
    pub fn apply(&self, state: &[u64], a: ActionId, out: &mut [u64]) {
        out.copy_from_slice(state);
        for &f in self.actions.del.row(a as usize) {
            bitset::clear(out, f);
        }
        for &f in self.actions.add.row(a as usize) {
            bitset::set(out, f);
        }
    }

    /// `(schema arg ...)` in lower case, as in IPC plan files.
    pub fn action_text(&self, a: ActionId) -> String {
        let mut s = format!(
            "({}",
            self.names.schemas[self.actions.schema[a as usize] as usize]
        );
        for &o in self.actions.args.row(a as usize) {
            s.push(' ');
            s.push_str(&self.names.objects[o as usize]);
        }
        s.push(')');
        s
    }

    /// Bytes held by the action tables and fluent list (for memory reports).
    pub fn heap_bytes(&self) -> usize {
        let a = &self.actions;
        a.schema.capacity() * 4
            + a.args.heap_bytes()
            + a.pre_pos.heap_bytes()
            + a.pre_neg.heap_bytes()
            + a.add.heap_bytes()
            + a.del.heap_bytes()
            + self.watch.heap_bytes()
            + self
                .fluents
                .iter()
                .map(|f| f.args.capacity() * 8 + 32)
                .sum::<usize>()
    }

    fn build_watch(&mut self) {
        let (watch, unwatched) = self.watch_index(0..self.actions.len() as ActionId, |_| true);
        self.watch = watch;
        self.unwatched = unwatched;
    }

    /// `actions` indexed by fluent, each action in the list of its rarest positive
    /// precondition among the `watched` fluents (rarest in all the task's actions); the
    /// actions with no such precondition, apart.
    pub(crate) fn watch_index(
        &self,
        actions: impl Iterator<Item = ActionId>,
        watched: impl Fn(FluentId) -> bool,
    ) -> (Csr, Vec<ActionId>) {
        let pre_pos = &self.actions.pre_pos;
        let mut occurrences = vec![0u32; self.fluents.len()];
        for a in 0..self.actions.len() {
            for &f in pre_pos.row(a) {
                occurrences[f as usize] += 1;
            }
        }
        let mut pairs = Vec::with_capacity(self.actions.len());
        let mut unwatched = Vec::new();
        for a in actions {
            match pre_pos
                .row(a as usize)
                .iter()
                .filter(|&&f| watched(f))
                .min_by_key(|&&f| (occurrences[f as usize], f))
            {
                Some(&f) => pairs.push((f, a)),
                None => unwatched.push(a),
            }
        }
        (Csr::from_pairs(self.fluents.len(), &pairs), unwatched)
    }
}
