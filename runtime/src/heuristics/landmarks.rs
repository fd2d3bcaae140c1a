//! The landmark-count heuristic (Richter, Helmert and Westphal 2008, LAMA's `hlm`): fact
//! landmarks (facts every plan makes true at some point) found by label propagation over the
//! delete relaxation from the initial state (Zhu and Givan 2003), and the count of those the
//! path to a state has not yet reached, plus the goal landmarks it reached and lost again.
//!
//! The value depends on the path, not only on the state: the search announces which state
//! it evaluates next and from which parent ([`Heuristic::reached`]), and the reached
//! landmarks of a state are its parent's plus those true in it.
//!
//! Invariant: a label is the set of facts every relaxed path from the initial state to its
//! fact passes through; labels only shrink once set, so the propagation ends. The landmarks
//! are the union of the goals' labels; the value is 0 exactly when every landmark was
//! reached and every goal holds.

use std::collections::VecDeque;

use super::Heuristic;
use crate::state::{bitset, StateId};
use crate::task::{ActionId, Csr, FluentId, Task};

pub struct LandmarkCount<'t> {
    task: &'t Task,
    /// The landmarks' fluents, ascending.
    landmarks: Vec<FluentId>,
    /// Per landmark: it is a goal.
    is_goal: Vec<bool>,
    /// Per state id, `words` words: the landmarks its path reached.
    reached: Vec<u64>,
    words: usize,
    /// The state the next evaluation is of, and its parent.
    next: Option<(StateId, Option<StateId>)>,
    scratch: Vec<u64>,
}

/// Every task fluent's label: `None` if unreachable in the relaxation.
fn labels(task: &Task) -> Vec<Option<Vec<FluentId>>> {
    let n = task.num_fluents();
    let mut pairs = Vec::new();
    for a in 0..task.actions.len() {
        pairs.extend(task.actions.pre_pos.row(a).iter().map(|&f| (f, a as u32)));
    }
    let precondition_of = Csr::from_pairs(n, &pairs);
    let mut label: Vec<Option<Vec<FluentId>>> = vec![None; n];
    for f in bitset::ones(&task.init) {
        label[f as usize] = Some(vec![f]);
    }
    let mut queue: VecDeque<usize> = (0..task.actions.len()).collect();
    let mut queued = vec![true; task.actions.len()];
    let mut union = Vec::new();
    while let Some(a) = queue.pop_front() {
        queued[a] = false;
        union.clear();
        let pre = task.actions.pre_pos.row(a);
        if pre.iter().any(|&p| label[p as usize].is_none()) {
            continue;
        }
        for &p in pre {
            union.extend_from_slice(label[p as usize].as_deref().unwrap_or(&[]));
        }
        union.sort_unstable();
        union.dedup();
        for &e in task.actions.add.row(a) {
            let changed = match &mut label[e as usize] {
                Some(old) if old.len() == 1 && old[0] == e => false,
                Some(old) => {
                    let before = old.len();
                    old.retain(|&f| f == e || union.binary_search(&f).is_ok());
                    old.len() != before
                }
                slot @ None => {
                    let mut new = union.clone();
                    if let Err(i) = new.binary_search(&e) {
                        new.insert(i, e);
                    }
                    *slot = Some(new);
                    true
                }
            };
            if changed {
                for &b in precondition_of.row(e as usize) {
                    if !queued[b as usize] {
                        queued[b as usize] = true;
                        queue.push_back(b as usize);
                    }
                }
            }
        }
    }
    label
}

impl<'t> LandmarkCount<'t> {
    pub fn new(task: &'t Task) -> LandmarkCount<'t> {
        let label = labels(task);
        let mut landmarks: Vec<FluentId> = task
            .goal_pos
            .iter()
            .filter_map(|&g| label[g as usize].as_deref())
            .flatten()
            .copied()
            .collect();
        landmarks.sort_unstable();
        landmarks.dedup();
        let is_goal = landmarks
            .iter()
            .map(|l| task.goal_pos.binary_search(l).is_ok())
            .collect();
        let words = bitset::words_for(landmarks.len()).max(1);
        LandmarkCount {
            task,
            landmarks,
            is_goal,
            reached: Vec::new(),
            words,
            next: None,
            scratch: vec![0; words],
        }
    }

    /// The landmarks found, as task fluents.
    pub fn landmarks(&self) -> &[FluentId] {
        &self.landmarks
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
        self.scratch.fill(0);
        let (id, parent) = self.next.take().unwrap_or((0, None));
        if let Some(p) = parent {
            let from = p as usize * w;
            if let Some(words) = self.reached.get(from..from + w) {
                self.scratch.copy_from_slice(words);
            }
        }
        let mut h = 0;
        for (i, &l) in self.landmarks.iter().enumerate() {
            let holds = bitset::get(state, l);
            if holds {
                bitset::set(&mut self.scratch, i as u32);
            }
            let reached = bitset::get(&self.scratch, i as u32);
            if !reached || (self.is_goal[i] && !holds) {
                h += 1;
            }
        }
        let at = id as usize * w;
        if self.reached.len() < at + w {
            self.reached.resize(at + w, 0);
        }
        self.reached[at..at + w].copy_from_slice(&self.scratch);
        Some(h)
    }
}

#[cfg(test)]
mod tests;
