//! The trace of a learned search (`gasp plan --trace`): one record per greedy policy step or
//! GBFS-GNN expansion, with what the network said of the state (its value, the entropy of
//! its policy, its most probable actions) and the action that led there with its
//! probability, so that a researcher can see where the network goes wrong.
//!
//! For GBFS-GNN the action of a record is the one by which the search first generated the
//! expanded state (its parent in the search), with its probability under the parent's
//! policy; for the policy it is the action taken from the state, with its probability.
//!
//! Rationale: the records are what the searches saw, taken as they go (the policy's from
//! each step it observes, GBFS-GNN's from a guide wrapping its own), so tracing changes
//! neither search.

use std::collections::HashMap;

use gasp_runtime::search::{Guide, PolicyStep};
use gasp_runtime::{ActionId, Task};

/// The most probable actions a record lists.
pub const TOP: usize = 5;

/// One policy step or GBFS-GNN expansion.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TraceStep {
    /// `V(s)`, the network's value of the state.
    pub value: f32,
    /// The action taken from the state (policy) or that first generated it (GBFS-GNN; none
    /// for the initial state), and its probability.
    pub action: Option<String>,
    pub probability: Option<f32>,
    /// `H(pi(.|s))` in nats.
    pub entropy: f32,
    /// The [`TOP`] most probable actions, most probable first (ties in the task's order).
    pub top: Vec<Ranked>,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Ranked {
    pub action: String,
    pub probability: f32,
}

/// A record of a state whose applicable `actions` got `log_probs`.
fn record(
    task: &Task,
    value: f32,
    actions: &[ActionId],
    log_probs: &[f32],
    action: Option<(ActionId, f32)>,
) -> TraceStep {
    let entropy = -log_probs
        .iter()
        .map(|&lp| f64::from(lp.exp()) * f64::from(lp))
        .filter(|x| x.is_finite())
        .sum::<f64>() as f32;
    let mut order: Vec<usize> = (0..actions.len()).collect();
    order.sort_by(|&a, &b| log_probs[b].total_cmp(&log_probs[a]).then(a.cmp(&b)));
    TraceStep {
        value,
        action: action.map(|(a, _)| task.action_text(a)),
        probability: action.map(|(_, p)| p),
        entropy,
        top: order
            .into_iter()
            .take(TOP)
            .map(|i| Ranked {
                action: task.action_text(actions[i]),
                probability: log_probs[i].exp(),
            })
            .collect(),
    }
}

/// The record of a step of the greedy policy.
pub fn policy_step(task: &Task, step: &PolicyStep<'_>) -> TraceStep {
    let taken = step.actions[step.taken];
    let p = step.log_probs[step.taken].exp();
    record(
        task,
        step.value,
        step.actions,
        step.log_probs,
        Some((taken, p)),
    )
}

/// A guide that records each state the search asks it about.
pub struct Tracer<'t, G> {
    pub inner: G,
    task: &'t Task,
    /// Per state generated: the action that first generated it and its probability.
    reached: HashMap<Vec<u64>, (ActionId, f32)>,
    successor: Vec<u64>,
    pub steps: Vec<TraceStep>,
}

impl<'t, G: Guide> Tracer<'t, G> {
    pub fn new(inner: G, task: &'t Task) -> Tracer<'t, G> {
        Tracer {
            inner,
            task,
            reached: HashMap::new(),
            successor: Vec::new(),
            steps: Vec::new(),
        }
    }
}

impl<G: Guide> Guide for Tracer<'_, G> {
    type Error = G::Error;

    fn guide(
        &mut self,
        state: &[u64],
        actions: &[ActionId],
        log_probs: &mut Vec<f32>,
    ) -> Result<f32, G::Error> {
        let value = self.inner.guide(state, actions, log_probs)?;
        let action = self.reached.get(state).copied();
        self.steps
            .push(record(self.task, value, actions, log_probs, action));
        for (&a, &lp) in actions.iter().zip(log_probs.iter()) {
            self.successor.resize(state.len(), 0);
            self.task.apply(state, a, &mut self.successor);
            if !self.reached.contains_key(&self.successor) {
                self.reached.insert(self.successor.clone(), (a, lp.exp()));
            }
        }
        Ok(value)
    }

    fn bytes(&self) -> usize {
        let state = self.successor.len() * 8 + 48;
        self.inner.bytes()
            + self.reached.len() * (state + 16)
            + self.steps.len() * (std::mem::size_of::<TraceStep>() + TOP * 64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gasp_compiler::{load_domain, load_problem, Source};

    /// A record's entropy is `-sum p ln p` over the state's actions, its top actions the
    /// most probable first, ties in the task's order, at most [`TOP`].
    #[test]
    fn a_record_ranks_the_actions_and_measures_the_entropy() {
        let domain = load_domain(&Source::new(
            "d.pddl",
            "(define (domain d) (:predicates (p ?x)) \
             (:action a :parameters (?x) :precondition () :effect (p ?x)))",
        ))
        .unwrap();
        let objects: String = (0..7).map(|i| format!(" o{i}")).collect();
        let problem = load_problem(
            &domain,
            &Source::new(
                "p.pddl",
                format!(
                    "(define (problem q) (:domain d) (:objects{objects}) (:init) (:goal (p o0)))"
                ),
            ),
        )
        .unwrap();
        let task = Task::ground(&domain, &problem);
        let actions: Vec<ActionId> = (0..task.actions.len()).map(|a| a as ActionId).collect();
        let check = |probabilities: &[f32], top: &[usize], entropy: f32| {
            let log_probs: Vec<f32> = probabilities.iter().map(|p| p.ln()).collect();
            let n = probabilities.len();
            let r = record(
                &task,
                1.5,
                &actions[..n],
                &log_probs,
                Some((actions[0], 0.5)),
            );
            let ranked: Vec<String> = r.top.iter().map(|t| t.action.clone()).collect();
            let expected: Vec<String> = top.iter().map(|&i| task.action_text(actions[i])).collect();
            assert_eq!(ranked, expected, "{probabilities:?}");
            assert!(
                (r.entropy - entropy).abs() < 1e-6,
                "{} {entropy}",
                r.entropy
            );
            assert_eq!((r.value, r.probability), (1.5, Some(0.5)));
            assert_eq!(r.action, Some(task.action_text(actions[0])));
        };
        check(&[1.0], &[0], 0.0);
        check(&[0.5, 0.5], &[0, 1], 2f32.ln());
        check(&[0.1, 0.6, 0.3], &[1, 2, 0], 0.897_945_5);
        check(&[1.0 / 7.0; 7], &[0, 1, 2, 3, 4], 7f32.ln());
        check(&[0.0, 1.0], &[1, 0], 0.0);
    }
}
