use gasp_compiler::{load_domain, load_problem, Source};

use super::*;
use crate::graph::fixtures::SCAN_SIDECAR;
use crate::graph::{
    ActionBatch, ActionLayout, ActionRef, Batch, FeatureLayout, GraphConfig, ProblemGraph,
    SpatialConfig,
};
use crate::model::{ModelConfig, Policy};
use crate::nn::Workspace;
use crate::rl::rollout::Inputs;
use crate::search::oracle::{log_softmax, scan_task, valid, Oracle};
use crate::search::PolicyGuide;

/// A guide whose score of an action is `score(action text)`, softmaxed, and whose value is 0.
struct Scores<'a, F> {
    task: &'a Task,
    score: F,
}

impl<F: Fn(&str) -> f32> Guide for Scores<'_, F> {
    type Error = std::convert::Infallible;

    fn guide(
        &mut self,
        _: &[u64],
        actions: &[ActionId],
        log_probs: &mut Vec<f32>,
    ) -> Result<f32, Self::Error> {
        let scores: Vec<f32> = actions
            .iter()
            .map(|&a| (self.score)(&self.task.action_text(a)))
            .collect();
        log_softmax(&scores, log_probs);
        Ok(0.0)
    }

    fn bytes(&self) -> usize {
        0
    }
}

/// What [`follow_policy`] did: its outcome and every step it observed, as `(state, taken
/// action)`.
fn follow<G: Guide>(
    task: &Task,
    guide: &mut G,
    limits: Limits,
) -> (Outcome, GuideStats, Vec<(Vec<u64>, ActionId)>)
where
    G::Error: std::fmt::Debug,
{
    let mut seen = Vec::new();
    let (outcome, guided) = follow_policy(task, guide, limits, |step| {
        seen.push((step.state.to_vec(), step.actions[step.taken]))
    })
    .unwrap();
    (outcome, guided, seen)
}

#[test]
fn a_guide_that_knows_the_distances_walks_a_shortest_path() {
    for width in [3, 4, 5] {
        let (_, _, task) = scan_task(width);
        let mut oracle = Oracle::new(&task);
        let optimal = oracle.distance(&task.init) as usize;
        let (outcome, guided, seen) = follow(&task, &mut oracle, Limits::default());
        assert_eq!(outcome.status, Status::Solved, "width {width}");
        let plan = outcome.plan.unwrap();
        assert!(valid(&task, &plan));
        assert_eq!(plan.len(), optimal, "width {width}");
        assert_eq!(seen.iter().map(|s| s.1).collect::<Vec<_>>(), plan);
        assert_eq!(seen[0].0, task.init);
        assert_eq!(guided.gnn_evaluations, plan.len() as u64);
        assert_eq!(outcome.stats.expanded, plan.len() as u64);
        assert_eq!(outcome.stats.plan_length, Some(plan.len()));
        assert_eq!(outcome.stats.states, plan.len() as u64 + 1);
    }
}

/// A policy that prefers no action takes the first of its actions into a new state: on
/// droneworld_scan that turns the drone round and round at first, and it never stands in a
/// state twice while a step to a new one exists.
#[test]
fn an_indifferent_policy_never_returns_while_a_new_state_is_one_step_away() {
    let (_, _, task) = scan_task(4);
    let mut guide = Scores {
        task: &task,
        score: |_: &str| 0.0,
    };
    let limits = Limits {
        max_expansions: Some(200),
        ..Limits::default()
    };
    let (outcome, _, seen) = follow(&task, &mut guide, limits);
    let mut next = vec![0; task.state_words()];
    let mut visited = std::collections::HashSet::new();
    for (i, (state, taken)) in seen.iter().enumerate() {
        visited.insert(state.clone());
        let mut actions = Vec::new();
        task.applicable(state, &mut actions);
        actions.retain(|&a| task.changes(state, a));
        let fresh: Vec<ActionId> = actions
            .iter()
            .copied()
            .filter(|&a| {
                task.apply(state, a, &mut next);
                !visited.contains(&next)
            })
            .collect();
        match fresh.first() {
            Some(&first) => assert_eq!(*taken, first, "step {i}"),
            None => assert_eq!(*taken, actions[0], "step {i}"),
        }
    }
    assert!(matches!(outcome.status, Status::Solved | Status::NodeLimit));
}

const CHAIN: &str = "(define (domain chain) (:predicates (at ?x) (link ?x ?y))
  (:action go :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y))
   :effect (and (not (at ?x)) (at ?y))))";

fn chain(init: &str) -> Task {
    let domain = load_domain(&Source::new("d.pddl", CHAIN)).unwrap();
    let problem = format!(
        "(define (problem p) (:domain chain) (:objects a b c d)
           (:init {init} (link a b) (link a c) (link c d)) (:goal (at d)))"
    );
    let problem = load_problem(&domain, &Source::new("p.pddl", &problem)).unwrap();
    Task::ground(&domain, &problem)
}

#[test]
fn the_outcome_says_why_the_path_ended() {
    let check = |init: &str, prefers: &'static str, limits: Limits, expected: Status, steps| {
        let task = chain(init);
        let mut guide = Scores {
            task: &task,
            score: move |text: &str| if text.contains(prefers) { 5.0 } else { 0.0 },
        };
        let (outcome, _, seen) = follow(&task, &mut guide, limits);
        assert_eq!(outcome.status, expected, "from {init} preferring {prefers}");
        assert_eq!(seen.len(), steps, "from {init} preferring {prefers}");
        assert_eq!(outcome.plan.is_some(), expected == Status::Solved);
    };
    let at_most = |steps| Limits {
        max_expansions: Some(steps),
        ..Limits::default()
    };
    check("(at a)", "c)", Limits::default(), Status::Solved, 2);
    check("(at a)", "b)", Limits::default(), Status::DeadEnd, 1);
    check("(at b)", "b)", Limits::default(), Status::Unsolvable, 0);
    check("(at d)", "b)", Limits::default(), Status::Solved, 0);
    check("(at a)", "c)", at_most(1), Status::NodeLimit, 1);
    check("(at a)", "c)", at_most(2), Status::Solved, 2);
}

/// Evaluated incrementally, a network's policy is its full inference pass's within float32
/// rounding at every step of the path.
#[test]
fn an_incremental_policy_reads_as_its_full_pass() {
    let (domain, problem, task) = scan_task(5);
    let spatial = SpatialConfig::parse(&Source::new("d.toml", SCAN_SIDECAR), &domain).unwrap();
    let layout = FeatureLayout::new(&domain, None, Some(spatial), GraphConfig::default());
    let actions = ActionLayout::new(&domain);
    let graph = ProblemGraph::new(&layout, &domain, &problem).unwrap();
    let policy = Policy::new(
        ModelConfig {
            hidden: 16,
            ..ModelConfig::default()
        },
        &layout,
        &actions,
    )
    .unwrap();
    let inputs = Inputs {
        task: &task,
        layout: &layout,
        actions: &actions,
        graph: &graph,
    };
    let mut guide = PolicyGuide::new(&policy, &inputs);
    let mut workspace = Workspace::new();
    let mut steps = 0;
    let limits = Limits {
        max_expansions: Some(40),
        ..Limits::default()
    };
    follow_policy(&task, &mut guide, limits, |step| {
        let state = graph.encode(&layout, task.true_atoms(step.state));
        let batch = Batch::new(&[&state], layout.widths());
        let refs: Vec<ActionRef> = step
            .actions
            .iter()
            .map(|&a| ActionRef::of_task(&task, a))
            .collect();
        let full = ActionBatch::new(&actions, &batch, &[refs.as_slice()]);
        let out = policy.infer(&mut workspace, &batch, &full).unwrap();
        for (a, b) in out.log_probs.iter().zip(step.log_probs) {
            assert!((a - b).abs() <= 1e-5, "step {steps}: {a} against {b}");
        }
        assert!((out.values[0] - step.value).abs() <= 1e-5);
        steps += 1;
    })
    .unwrap();
    assert!(steps > 0);
    assert!(guide.evaluator.stats().fallbacks.total() < steps);
}
