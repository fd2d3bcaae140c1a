//! The landmark-count heuristic of LAMA (Richter and Westphal 2010; Fast Downward's
//! `landmark_sum` over `lm_reasonable_orders_hps(lm_rhw())`): landmarks (literals every plan
//! makes true at some point) with orderings between them, and the count of those a state
//! still needs.
//!
//! A literal is a fluent `f` (`f`) or its negation (`num_fluents + f`), so that negative
//! preconditions and goals take part: an action makes `not f` true when it deletes `f`
//! without adding it. The landmarks are found by backchaining from the goals (Richter,
//! Helmert and Westphal 2008): for a landmark L false initially, the actions that can make L
//! true first are those adding it whose preconditions are reachable in the delete relaxation
//! without any action that adds L; the preconditions they all share are landmarks, ordered
//! greedy-necessarily before L (true just before L first becomes true). In the domain
//! transition graph of a mutex group of L (which of its atoms holds, or none), an atom on
//! every path from the initial one to L that avoids the atoms unreachable before L is a
//! landmark ordered naturally before L, and a landmark unreachable without L's achievers
//! that no achiever of L adds comes naturally after L. Reasonable orderings (Hoffmann,
//! Porteous and Sebastia 2004) follow: A goes reasonably before B when achieving A would
//! destroy B ([`LandmarkGraph::interferes`]) and B is a goal or is needed (greedy-necessarily)
//! for a landmark that A, or a landmark ordered before A, goes before too.
//!
//! A state's landmarks are *past* (reached on the path to it) or not, and *future* (still
//! needed) or not; the value is the count of future ones. From the parent's: a landmark the
//! parent needed stays needed unless it holds now, and is past if it was or holds now; then
//! a goal that does not hold is needed, a past landmark that does not hold is needed again
//! while a landmark it is greedy-necessary for is not past, and a landmark is needed while a
//! landmark reasonably before it is not past. The value depends on the path, not only on the
//! state: the search announces which state it evaluates next and from which parent
//! ([`Heuristic::reached`]).
//!
//! Invariant: the value is 0 exactly when every landmark is past, every goal holds and no
//! ordering asks for a landmark again; greedy-necessary and natural orderings never point
//! to a landmark true in the initial state.
//!
//! Invariant: finding the landmarks holds to the search's [`Budget`]. Each landmark costs a
//! relaxed exploration of the whole task (0.4 s for the 600 of droneworld_simple 300x300)
//! and keeps its reachable literals (a bit each) until the orderings are done, so the budget
//! is checked before each, with room for half as much memory again as is in use (for the
//! search); once it has run out, the graph keeps the landmarks and orderings found so far
//! (each a landmark still) and the search stops at its first check if its own limit is
//! reached.

use std::collections::{HashMap, VecDeque};

use super::Heuristic;
use crate::budget::Budget;
use crate::state::{bitset, StateId};
use crate::task::{ActionId, Csr, FluentId, Task};

/// Kinds of landmark orderings, weakest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Ordering {
    /// B is achieved, then A destroys it: A should come first.
    Reasonable,
    /// A is true at some point before B first is.
    Natural,
    /// A is true just before B first is.
    GreedyNecessary,
}

/// Fact landmarks and orderings between them (landmark indices, `from` before `to`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LandmarkGraph {
    /// The landmarks' literals in the order they were found (goals first).
    pub landmarks: Vec<u32>,
    /// Per landmark: it is a goal.
    pub is_goal: Vec<bool>,
    /// `(from, to, kind)`, at most one (the strongest) a pair, sorted.
    pub orderings: Vec<(usize, usize, Ordering)>,
}

/// What the landmark search needs of the task: the actions on literals, the achievers and
/// users of each literal, and the mutex groups with their domain transition graphs.
struct Index {
    /// Per action, its preconditions, the literals it makes true and those it makes false.
    pre: Csr,
    add: Csr,
    del: Csr,
    /// The literals of the initial state.
    init: Vec<u64>,
    /// Per literal, the actions making it true and those requiring it.
    achievers: Csr,
    precondition_of: Csr,
    /// Per literal, the ground mutex groups it is in, with its position in each (none for a
    /// negation).
    groups: Vec<Vec<(u32, u32)>>,
    dtgs: Vec<Dtg>,
}

/// The domain transition graph of a mutex group: its members, then a node for none of them.
struct Dtg {
    members: Vec<FluentId>,
    /// Per node, the nodes an action can change it to.
    successors: Vec<Vec<u32>>,
    /// Nodes some action makes hold whatever holds before.
    from_anywhere: Vec<u32>,
    /// The node of the initial state.
    init: u32,
}

impl Dtg {
    /// Whether some path from the initial node reaches `target` through no node `blocked`
    /// says, and if so the nodes of one such path, without the target.
    fn path(&self, target: u32, blocked: impl Fn(u32) -> bool) -> Option<Vec<u32>> {
        if blocked(self.init) {
            return None;
        }
        let n = self.successors.len();
        let mut parent = vec![u32::MAX; n];
        parent[self.init as usize] = self.init;
        let mut queue = VecDeque::from([self.init]);
        let mut anywhere_done = false;
        while let Some(u) = queue.pop_front() {
            if u == target {
                let mut path = Vec::new();
                let mut v = u;
                while v != self.init {
                    v = parent[v as usize];
                    path.push(v);
                }
                return Some(path);
            }
            let anywhere = if anywhere_done {
                &[][..]
            } else {
                anywhere_done = true;
                &self.from_anywhere[..]
            };
            for &v in self.successors[u as usize].iter().chain(anywhere) {
                if parent[v as usize] == u32::MAX && !blocked(v) {
                    parent[v as usize] = u;
                    queue.push_back(v);
                }
            }
        }
        None
    }
}

impl Index {
    fn new(task: &Task) -> Index {
        let n = task.num_fluents();
        let actions = &task.actions;
        let neg = |f: &FluentId| n as u32 + f;
        let (mut pre, mut add, mut del) = (Csr::new(), Csr::new(), Csr::new());
        let (mut adds, mut pres) = (Vec::new(), Vec::new());
        for a in 0..actions.len() {
            let (added, deleted) = (actions.add.row(a), actions.del.row(a));
            let lost = || deleted.iter().filter(|f| !added.contains(f));
            pre.push_row(
                actions
                    .pre_pos
                    .row(a)
                    .iter()
                    .copied()
                    .chain(actions.pre_neg.row(a).iter().map(neg)),
            );
            add.push_row(added.iter().copied().chain(lost().map(neg)));
            del.push_row(lost().copied().chain(added.iter().map(neg)));
            adds.extend(add.row(a).iter().map(|&f| (f, a as u32)));
            pres.extend(pre.row(a).iter().map(|&f| (f, a as u32)));
        }
        let mut init = vec![0u64; bitset::words_for(2 * n)];
        for f in 0..n as u32 {
            bitset::set(
                &mut init,
                if bitset::get(&task.init, f) {
                    f
                } else {
                    neg(&f)
                },
            );
        }
        let mut groups: Vec<Vec<(u32, u32)>> = vec![Vec::new(); 2 * n];
        let mut members: Vec<Vec<FluentId>> = Vec::new();
        for m in &task.mutexes {
            let mut by_key: HashMap<Vec<usize>, u32> = HashMap::new();
            for (f, atom) in task.fluents.iter().enumerate() {
                if atom.predicate != m.predicate {
                    continue;
                }
                let key: Vec<usize> = m.fixed.iter().map(|&i| atom.args[i]).collect();
                let g = *by_key.entry(key).or_insert_with(|| {
                    members.push(Vec::new());
                    members.len() as u32 - 1
                });
                groups[f].push((g, members[g as usize].len() as u32));
                members[g as usize].push(f as FluentId);
            }
        }
        let mut dtgs: Vec<Dtg> = members
            .into_iter()
            .map(|members| {
                let none = members.len() as u32;
                let init = members
                    .iter()
                    .position(|&f| bitset::get(&task.init, f))
                    .map_or(none, |i| i as u32);
                Dtg {
                    successors: vec![Vec::new(); members.len() + 1],
                    members,
                    from_anywhere: Vec::new(),
                    init,
                }
            })
            .collect();
        let node = |f: FluentId, g: u32| {
            groups[f as usize]
                .iter()
                .find(|&&(h, _)| h == g)
                .map(|&(_, i)| i)
        };
        for a in 0..actions.len() {
            let (pre, add, del) = (
                actions.pre_pos.row(a),
                actions.add.row(a),
                actions.del.row(a),
            );
            let mut touched: Vec<u32> = add
                .iter()
                .chain(del)
                .flat_map(|&f| groups[f as usize].iter().map(|&(g, _)| g))
                .collect();
            touched.sort_unstable();
            touched.dedup();
            for g in touched {
                let dtg = &mut dtgs[g as usize];
                let none = dtg.members.len() as u32;
                let from = pre.iter().find_map(|&p| node(p, g));
                let to = add.iter().find_map(|&q| node(q, g));
                let deleted = del.iter().find_map(|&p| node(p, g));
                match (from, to) {
                    (Some(p), Some(q)) if p != q => dtg.successors[p as usize].push(q),
                    (Some(_), Some(_)) => {}
                    (None, Some(q)) => dtg.from_anywhere.push(q),
                    (Some(p), None) => dtg.successors[p as usize].push(none),
                    (None, None) => {
                        if let Some(p) = deleted {
                            dtg.successors[p as usize].push(none);
                        }
                    }
                }
            }
        }
        for dtg in &mut dtgs {
            for s in &mut dtg.successors {
                s.sort_unstable();
                s.dedup();
            }
            dtg.from_anywhere.sort_unstable();
            dtg.from_anywhere.dedup();
        }
        Index {
            pre,
            add,
            del,
            init,
            achievers: Csr::from_pairs(2 * n, &adds),
            precondition_of: Csr::from_pairs(2 * n, &pres),
            groups,
            dtgs,
        }
    }

    /// Literals `a` and `b` cannot hold together: one is the other's negation, or both are
    /// in a mutex group.
    fn mutex(&self, a: u32, b: u32) -> bool {
        let n = self.groups.len() as u32 / 2;
        a.abs_diff(b) == n && a.min(b) < n
            || a != b
                && self.groups[a as usize]
                    .iter()
                    .any(|&(g, _)| self.groups[b as usize].iter().any(|&(h, _)| h == g))
    }

    /// The facts of `l`'s mutex groups that every path of the group's values from the initial
    /// state to `l` passes through when the facts `reached` says are unreachable before `l`
    /// are left out (Richter, Helmert and Westphal's domain transition graph landmarks).
    fn dtg_landmarks(&self, l: FluentId, reached: &[u64]) -> Vec<FluentId> {
        let mut out = Vec::new();
        for &(g, target) in &self.groups[l as usize] {
            let dtg = &self.dtgs[g as usize];
            let none = dtg.members.len() as u32;
            let unreached =
                |v: u32| v != none && v != target && !bitset::get(reached, dtg.members[v as usize]);
            let Some(path) = dtg.path(target, unreached) else {
                continue;
            };
            for v in path {
                if v != none && dtg.path(target, |u| u == v || unreached(u)).is_none() {
                    out.push(dtg.members[v as usize]);
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The literals reachable in the delete relaxation from the initial state when no action
    /// adding `excluded` is applied.
    fn reachable_without(&self, excluded: u32, unsatisfied: &mut [u32]) -> Vec<u64> {
        let mut reached = self.init.clone();
        let mut stack: Vec<u32> = bitset::ones(&self.init).collect();
        let blocked = |a: usize| self.add.row(a).contains(&excluded);
        let apply = |a: usize, reached: &mut Vec<u64>, stack: &mut Vec<u32>| {
            if !blocked(a) {
                for &e in self.add.row(a) {
                    if !bitset::get(reached, e) {
                        bitset::set(reached, e);
                        stack.push(e);
                    }
                }
            }
        };
        for (a, u) in unsatisfied.iter_mut().enumerate() {
            *u = self.pre.row(a).len() as u32;
            if *u == 0 {
                apply(a, &mut reached, &mut stack);
            }
        }
        while let Some(f) = stack.pop() {
            for &a in self.precondition_of.row(f as usize) {
                let a = a as usize;
                unsatisfied[a] -= 1;
                if unsatisfied[a] == 0 {
                    apply(a, &mut reached, &mut stack);
                }
            }
        }
        reached
    }
}

impl LandmarkGraph {
    /// The landmarks and orderings of `task` (none if its goal is unreachable), as far as
    /// `budget` allows.
    pub fn new(task: &Task, budget: &Budget) -> LandmarkGraph {
        let index = Index::new(task);
        let n = task.num_fluents() as u32;
        let mut graph = LandmarkGraph {
            landmarks: Vec::new(),
            is_goal: Vec::new(),
            orderings: Vec::new(),
        };
        if task.goal_unreachable {
            return graph;
        }
        let mut id: HashMap<u32, usize> = HashMap::new();
        let mut ordering: HashMap<(usize, usize), Ordering> = HashMap::new();
        let goals = task.goal_pos.iter().copied();
        for g in goals.chain(task.goal_neg.iter().map(|&f| n + f)) {
            let l = graph.add(&mut id, g);
            graph.is_goal[l] = true;
        }
        let mut unsatisfied = vec![0u32; task.actions.len()];
        let mut unreachable_after: Vec<(usize, Vec<u64>)> = Vec::new();
        let mut next = 0;
        while next < graph.landmarks.len() {
            if budget.check_with_growth().is_err() {
                graph.orderings = sorted(&ordering);
                return graph;
            }
            let (l, lf) = (next, graph.landmarks[next]);
            next += 1;
            if bitset::get(&index.init, lf) {
                continue;
            }
            let reached = index.reachable_without(lf, &mut unsatisfied);
            let mut shared: Option<Vec<u32>> = None;
            for &a in index.achievers.row(lf as usize) {
                let pre = index.pre.row(a as usize);
                if !pre.iter().all(|&p| bitset::get(&reached, p)) {
                    continue;
                }
                shared = Some(match shared {
                    None => pre.to_vec(),
                    Some(mut s) => {
                        s.retain(|p| pre.contains(p));
                        s
                    }
                });
            }
            let mut shared = shared.unwrap_or_default();
            shared.sort_unstable();
            shared.dedup();
            for p in shared {
                let pl = graph.add(&mut id, p);
                add_ordering(&mut ordering, pl, l, Ordering::GreedyNecessary);
            }
            for v in index.dtg_landmarks(lf, &reached) {
                let vl = graph.add(&mut id, v);
                add_ordering(&mut ordering, vl, l, Ordering::Natural);
            }
            unreachable_after.push((l, reached));
        }
        for (l, reached) in &unreachable_after {
            let achievers = index.achievers.row(graph.landmarks[*l] as usize);
            for (f, &fl) in graph.landmarks.iter().enumerate() {
                if f != *l
                    && !bitset::get(reached, fl)
                    && !index
                        .achievers
                        .row(fl as usize)
                        .iter()
                        .any(|a| achievers.contains(a))
                {
                    add_ordering(&mut ordering, *l, f, Ordering::Natural);
                }
            }
        }
        graph.orderings = sorted(&ordering);
        graph.add_reasonable_orderings(&index, &mut ordering);
        graph.orderings = sorted(&ordering);
        graph
    }

    /// The index of the landmark `f`, added (not a goal) if it is new.
    fn add(&mut self, id: &mut HashMap<u32, usize>, f: u32) -> usize {
        *id.entry(f).or_insert_with(|| {
            self.landmarks.push(f);
            self.is_goal.push(false);
            self.landmarks.len() - 1
        })
    }

    /// Achieving landmark `a` would make landmark `b` false, or they cannot hold together: `a`
    /// and `b` are mutex, every action adding `a` makes `b` false, or every action adding `a`
    /// also adds a literal mutex with `b`.
    fn interferes(&self, index: &Index, a: usize, b: usize) -> bool {
        let (fa, fb) = (self.landmarks[a], self.landmarks[b]);
        if fa == fb {
            return false;
        }
        if index.mutex(fa, fb) {
            return true;
        }
        let achievers = index.achievers.row(fa as usize);
        let Some((&first, rest)) = achievers.split_first() else {
            return false;
        };
        if achievers
            .iter()
            .all(|&x| index.del.row(x as usize).contains(&fb))
        {
            return true;
        }
        index.add.row(first as usize).iter().any(|&e| {
            e != fa
                && e != fb
                && index.mutex(e, fb)
                && rest.iter().all(|&x| index.add.row(x as usize).contains(&e))
        })
    }

    /// Reasonable orderings (Hoffmann, Porteous and Sebastia 2004, as Fast Downward's
    /// `lm_reasonable_orders_hps` approximates them) on top of `ordering`.
    fn add_reasonable_orderings(
        &self,
        index: &Index,
        ordering: &mut HashMap<(usize, usize), Ordering>,
    ) {
        let n = self.landmarks.len();
        let mut parents: Vec<Vec<(usize, Ordering)>> = vec![Vec::new(); n];
        let mut children: Vec<Vec<(usize, Ordering)>> = vec![Vec::new(); n];
        for &(from, to, kind) in &self.orderings {
            parents[to].push((from, kind));
            children[from].push((to, kind));
        }
        let mut found = Vec::new();
        for b in 0..n {
            let candidates: Vec<usize> = if self.is_goal[b] {
                (0..n).collect()
            } else {
                let mut seen = vec![false; n];
                let mut stack = Vec::new();
                for &(c, kind) in &children[b] {
                    if kind < Ordering::GreedyNecessary {
                        continue;
                    }
                    for &(p, kind) in &parents[c] {
                        if kind >= Ordering::Natural && p != b && !seen[p] {
                            seen[p] = true;
                            stack.push(p);
                        }
                    }
                }
                while let Some(p) = stack.pop() {
                    for &(q, kind) in &parents[p] {
                        if kind >= Ordering::Natural && !seen[q] {
                            seen[q] = true;
                            stack.push(q);
                        }
                    }
                }
                (0..n).filter(|&p| seen[p]).collect()
            };
            for a in candidates {
                if a != b && self.interferes(index, a, b) {
                    found.push((a, b));
                }
            }
        }
        for (a, b) in found {
            add_ordering(ordering, a, b, Ordering::Reasonable);
        }
    }
}

fn add_ordering(
    ordering: &mut HashMap<(usize, usize), Ordering>,
    from: usize,
    to: usize,
    kind: Ordering,
) {
    let old = ordering.entry((from, to)).or_insert(kind);
    *old = (*old).max(kind);
}

fn sorted(ordering: &HashMap<(usize, usize), Ordering>) -> Vec<(usize, usize, Ordering)> {
    let mut out: Vec<_> = ordering.iter().map(|(&(a, b), &k)| (a, b, k)).collect();
    out.sort_unstable();
    out
}

pub struct LandmarkCount<'t> {
    task: &'t Task,
    graph: LandmarkGraph,
    /// Greedy-necessary orderings `(from, to)`.
    greedy_necessary: Vec<(usize, usize)>,
    /// Reasonable orderings `(from, to)`.
    reasonable: Vec<(usize, usize)>,
    /// Landmarks something is ordered before.
    has_parent: Vec<bool>,
    /// Per state id, `2 * words` words: its past landmarks, then its future ones.
    status: Vec<u64>,
    words: usize,
    /// The state the next evaluation is of, and its parent.
    next: Option<(StateId, Option<StateId>)>,
    past: Vec<u64>,
    future: Vec<u64>,
}

impl<'t> LandmarkCount<'t> {
    /// The heuristic of `task`'s landmarks, as many as `budget` allows finding.
    pub fn new(task: &'t Task, budget: &Budget) -> LandmarkCount<'t> {
        let graph = LandmarkGraph::new(task, budget);
        let n = graph.landmarks.len();
        let of_kind = |kind| {
            graph
                .orderings
                .iter()
                .filter(|o| o.2 == kind)
                .map(|&(a, b, _)| (a, b))
                .collect::<Vec<_>>()
        };
        let mut has_parent = vec![false; n];
        for &(_, b, _) in &graph.orderings {
            has_parent[b] = true;
        }
        let words = bitset::words_for(n).max(1);
        LandmarkCount {
            task,
            greedy_necessary: of_kind(Ordering::GreedyNecessary),
            reasonable: of_kind(Ordering::Reasonable),
            has_parent,
            graph,
            status: Vec::new(),
            words,
            next: None,
            past: vec![0; words],
            future: vec![0; words],
        }
    }

    /// The landmarks found, as literals, ascending.
    pub fn landmarks(&self) -> Vec<u32> {
        let mut out = self.graph.landmarks.clone();
        out.sort_unstable();
        out
    }

    pub fn graph(&self) -> &LandmarkGraph {
        &self.graph
    }
}

impl Heuristic for LandmarkCount<'_> {
    fn name(&self) -> &'static str {
        "h_lm"
    }

    fn reached(&mut self, id: StateId, parent: Option<StateId>) {
        self.next = Some((id, parent));
    }

    fn evaluate(&mut self, state: &[u64], _preferred: Option<&mut Vec<ActionId>>) -> Option<u32> {
        if self.task.goal_unreachable {
            return None;
        }
        let w = self.words;
        let (id, parent) = self.next.take().unwrap_or((0, None));
        let landmarks = &self.graph.landmarks;
        let n = self.task.num_fluents() as u32;
        let holds = |l: usize| match landmarks[l].checked_sub(n) {
            None => bitset::get(state, landmarks[l]),
            Some(f) => !bitset::get(state, f),
        };
        self.past.fill(0);
        self.future.fill(0);
        let from = parent.map(|p| p as usize * 2 * w);
        match from.and_then(|at| self.status.get(at..at + 2 * w)) {
            None => {
                for l in 0..landmarks.len() {
                    if holds(l) {
                        bitset::set(&mut self.past, l as u32);
                    }
                    if !holds(l) || self.has_parent[l] {
                        bitset::set(&mut self.future, l as u32);
                    }
                }
            }
            Some(before) => {
                let (past_before, future_before) = before.split_at(w);
                self.past.copy_from_slice(past_before);
                for l in bitset::ones(future_before) {
                    if holds(l as usize) {
                        bitset::set(&mut self.past, l);
                    } else {
                        bitset::set(&mut self.future, l);
                    }
                }
            }
        }
        for (l, &goal) in self.graph.is_goal.iter().enumerate() {
            if goal && !holds(l) {
                bitset::set(&mut self.future, l as u32);
            }
        }
        for &(a, b) in &self.greedy_necessary {
            if !bitset::get(&self.past, b as u32) && !holds(a) {
                bitset::set(&mut self.future, a as u32);
            }
        }
        for &(a, b) in &self.reasonable {
            if !bitset::get(&self.past, a as u32) {
                bitset::set(&mut self.future, b as u32);
            }
        }
        let at = id as usize * 2 * w;
        if self.status.len() < at + 2 * w {
            self.status.resize(at + 2 * w, 0);
        }
        self.status[at..at + w].copy_from_slice(&self.past);
        self.status[at + w..at + 2 * w].copy_from_slice(&self.future);
        Some(self.future.iter().map(|x| x.count_ones()).sum())
    }
}

#[cfg(test)]
mod tests;
