//! The packed engine's successor generator: a decision tree over the state's variables
//! (Fast Downward's successor generator, over the fields of a [`Packing`](super::Packing)).
//!
//! Each action's positive preconditions are a list of `(variable, value)` conditions, sorted
//! by variable. A node holds the actions whose conditions are all decided above it, and
//! switches on one variable: a child per value that some action below requires, and a
//! *don't care* child for the actions that do not test that variable. A state walks the
//! tree reading only the variables of the branches it takes, so an action is looked at only
//! when every positive precondition holds; negative preconditions are tested at the end.
//!
//! Rationale: the per-fluent index of actions (an action watched on its rarest precondition,
//! [`Task::applicable`](super::Task::applicable)) tests every action watched on a true
//! fluent. In tpp p23 a state's true fluents watch hundreds of actions for the 24 applicable
//! ones, and those tests took 57% of breadth-first search's time.

use super::ActionId;

const NONE: u32 = u32::MAX;

#[derive(Clone, Debug)]
struct Node {
    /// `actions[first..end]`: the actions whose positive conditions are all decided here.
    first: u32,
    end: u32,
    /// The variable switched on, or [`NONE`] for a leaf.
    var: u32,
    /// `children[base + value]`, for values below `values`.
    base: u32,
    values: u32,
    dont_care: u32,
}

/// A decision tree over a packing's variables, yielding the actions whose positive
/// conditions hold in a state.
#[derive(Clone, Debug, Default)]
pub struct SuccessorTree {
    nodes: Vec<Node>,
    children: Vec<u32>,
    actions: Vec<ActionId>,
}

/// An action and its `(variable, value)` conditions, sorted by variable.
pub type Item<'c> = (ActionId, &'c [(u32, u64)]);

impl SuccessorTree {
    /// A tree over `items`; an action with no condition is yielded in every state.
    pub fn new(mut items: Vec<Item<'_>>) -> SuccessorTree {
        let mut tree = SuccessorTree::default();
        if !items.is_empty() {
            tree.build(&mut items);
        }
        tree
    }

    /// Builds the node of `items` and the chain of its don't-care nodes; returns its id.
    /// Children recurse once per condition, so the depth is at most an action's conditions.
    fn build(&mut self, mut items: &mut [Item<'_>]) -> u32 {
        let root = self.nodes.len() as u32;
        let mut previous = NONE;
        loop {
            let id = self.nodes.len() as u32;
            if previous != NONE {
                self.nodes[previous as usize].dont_care = id;
            }
            items.sort_by_key(|&(a, c)| (c.first().map_or((0, 0), |&(v, x)| (v + 1, x)), a));
            let done = items.iter().take_while(|(_, c)| c.is_empty()).count();
            let first = self.actions.len() as u32;
            self.actions.extend(items[..done].iter().map(|&(a, _)| a));
            self.nodes.push(Node {
                first,
                end: self.actions.len() as u32,
                var: NONE,
                base: 0,
                values: 0,
                dont_care: NONE,
            });
            let rest = std::mem::take(&mut items).split_at_mut(done).1;
            let Some(&(_, c)) = rest.first() else {
                return root;
            };
            let var = c[0].0;
            let tested = rest.iter().take_while(|(_, c)| c[0].0 == var).count();
            let (tested, untested) = rest.split_at_mut(tested);
            let values = tested.last().map_or(0, |(_, c)| c[0].1 as u32 + 1);
            let base = self.children.len() as u32;
            self.children
                .extend(std::iter::repeat_n(NONE, values as usize));
            let node = &mut self.nodes[id as usize];
            node.var = var;
            node.base = base;
            node.values = values;
            let mut start = 0;
            while start < tested.len() {
                let value = tested[start].1[0].1;
                let len = tested[start..]
                    .iter()
                    .take_while(|(_, c)| c[0].1 == value)
                    .count();
                let group = &mut tested[start..start + len];
                for (_, c) in group.iter_mut() {
                    *c = &c[1..];
                }
                let child = self.build(group);
                self.children[(base + value as u32) as usize] = child;
                start += len;
            }
            if untested.is_empty() {
                return root;
            }
            previous = id;
            items = untested;
        }
    }

    /// Calls `f` with every action whose conditions hold in a state whose variable `v` has
    /// the value `value(v)`.
    #[inline]
    pub fn for_each(&self, value: &impl Fn(u32) -> u64, f: &mut impl FnMut(ActionId)) {
        if !self.nodes.is_empty() {
            self.visit(0, value, f);
        }
    }

    fn visit(&self, mut id: u32, value: &impl Fn(u32) -> u64, f: &mut impl FnMut(ActionId)) {
        loop {
            let node = &self.nodes[id as usize];
            for &a in &self.actions[node.first as usize..node.end as usize] {
                f(a);
            }
            if node.var == NONE {
                return;
            }
            let v = value(node.var);
            if v < u64::from(node.values) {
                let child = self.children[(node.base as u64 + v) as usize];
                if child != NONE {
                    self.visit(child, value, f);
                }
            }
            if node.dont_care == NONE {
                return;
            }
            id = node.dont_care;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over every assignment of 4 variables with values 0..3, the tree yields exactly the
    /// actions whose conditions hold, each once.
    fn check(conditions: &[Vec<(u32, u64)>]) {
        let items: Vec<(ActionId, Vec<(u32, u64)>)> = conditions
            .iter()
            .enumerate()
            .map(|(a, c)| (a as ActionId, c.clone()))
            .collect();
        let tree = SuccessorTree::new(items.iter().map(|(a, c)| (*a, c.as_slice())).collect());
        for code in 0..4u64.pow(4) {
            let value = |v: u32| code / 4u64.pow(v) % 4;
            let mut found = Vec::new();
            tree.for_each(&value, &mut |a| found.push(a));
            found.sort();
            let expected: Vec<ActionId> = items
                .iter()
                .filter(|(_, c)| c.iter().all(|&(v, x)| value(v) == x))
                .map(|&(a, _)| a)
                .collect();
            assert_eq!(found, expected, "state {code}");
        }
    }

    #[test]
    fn the_tree_yields_exactly_the_actions_whose_conditions_hold() {
        check(&[]);
        check(&[vec![]]);
        check(&[
            vec![(0, 1)],
            vec![(0, 1)],
            vec![(0, 2)],
            vec![(1, 3)],
            vec![],
        ]);
        check(&[
            vec![(0, 1), (2, 3)],
            vec![(0, 1), (3, 0)],
            vec![(1, 2), (2, 3), (3, 1)],
            vec![(3, 2)],
            vec![(0, 3), (1, 0), (2, 0), (3, 0)],
            vec![(2, 1)],
        ]);
        let mut rng = 7u64;
        let mut next = |n: u64| {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 33) % n
        };
        for _ in 0..50 {
            let conditions: Vec<Vec<(u32, u64)>> = (0..next(12))
                .map(|_| {
                    let mut vars: Vec<u32> = (0..4).filter(|_| next(2) == 0).collect();
                    vars.dedup();
                    vars.into_iter().map(|v| (v, next(4))).collect()
                })
                .collect();
            check(&conditions);
        }
    }
}
