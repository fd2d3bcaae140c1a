use gasp_compiler::{load_domain, load_problem, Domain, Problem, Source};

use super::*;
use crate::budget::Budget;
use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR};
use crate::graph::{GraphConfig, SpatialConfig};
use crate::model::ModelConfig;
use crate::rl::env::EnvConfig;

struct Fixture {
    problem: Problem,
    task: Task,
    spatial: SpatialConfig,
    layout: FeatureLayout,
    actions: ActionLayout,
    graph: ProblemGraph,
    policy: Policy,
}

fn fixture(width: usize) -> Fixture {
    let domain: Domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", scan_grid(width))).unwrap();
    let spatial = SpatialConfig::parse(&Source::new("d.toml", SCAN_SIDECAR), &domain).unwrap();
    let layout = FeatureLayout::new(&domain, None, Some(spatial.clone()), GraphConfig::default());
    let actions = ActionLayout::new(&domain);
    let graph = ProblemGraph::new(&layout, &domain, &problem).unwrap();
    let config = ModelConfig {
        hidden: 16,
        ..ModelConfig::default()
    };
    let policy = Policy::new(config, &layout, &actions).unwrap();
    let task = Task::ground(&domain, &problem);
    Fixture {
        problem,
        task,
        spatial,
        layout,
        actions,
        graph,
        policy,
    }
}

impl Fixture {
    fn inputs(&self) -> Inputs<'_> {
        Inputs {
            task: &self.task,
            layout: &self.layout,
            actions: &self.actions,
            graph: &self.graph,
        }
    }

    fn env(&self) -> Environment<'_> {
        Environment::new(
            &self.task,
            &self.problem,
            Some(&self.spatial),
            EnvConfig::default(),
        )
        .unwrap()
    }
}

fn play(f: &Fixture, choice: Choice) -> Trajectory {
    let inputs = f.inputs();
    let env = f.env();
    rollout(&f.policy, &inputs, &env, choice, &Budget::UNLIMITED).unwrap()
}

/// Every step's action was applicable in its state, each state follows from the one before,
/// the recorded log-probability is the taken action's, and the return sums the rewards.
fn check(f: &Fixture, t: &Trajectory) {
    let inputs = f.inputs();
    let mut state = f.task.init.clone();
    let mut next = vec![0; state.len()];
    for step in &t.steps {
        assert_eq!(step.state, state);
        let mut applicable = Vec::new();
        f.task.applicable(&state, &mut applicable);
        assert_eq!(step.actions, applicable);
        let (log_probs, value) = evaluate(&f.policy, &inputs, &state, &applicable).unwrap();
        let total: f32 = log_probs.iter().map(|p| p.exp()).sum();
        assert!((total - 1.0).abs() < 1e-5, "probabilities sum to {total}");
        assert_eq!(log_probs[step.taken], step.log_prob);
        assert_eq!(value, step.value);
        f.task.apply(&state, step.actions[step.taken], &mut next);
        state.clone_from(&next);
    }
    let rewards: f32 = t.steps.iter().map(|s| s.reward).sum();
    assert!((rewards - t.total).abs() < 1e-4, "{rewards} vs {}", t.total);
    assert_eq!(t.bootstrap.is_some(), t.ending == Ending::StepLimit);
    assert_eq!(f.task.is_goal(&state), t.ending == Ending::Goal);
}

#[test]
fn an_episode_is_a_function_of_its_seed_and_its_steps_are_consistent() {
    let f = fixture(4);
    let a = play(&f, Choice::Sample { seed: 3 });
    check(&f, &a);
    assert_eq!(play(&f, Choice::Sample { seed: 3 }), a);
    let others: Vec<Trajectory> = (4..12)
        .map(|s| play(&f, Choice::Sample { seed: s }))
        .collect();
    assert!(
        others.iter().any(|t| t.steps != a.steps),
        "seeds draw apart"
    );
    for t in &others {
        check(&f, t);
    }
}

#[test]
fn greedy_episodes_take_the_most_probable_action() {
    let f = fixture(3);
    let t = play(&f, Choice::Greedy);
    check(&f, &t);
    assert_eq!(play(&f, Choice::Greedy), t);
    let inputs = f.inputs();
    for step in &t.steps {
        let (log_probs, _) = evaluate(&f.policy, &inputs, &step.state, &step.actions).unwrap();
        assert!(log_probs.iter().all(|&p| p <= log_probs[step.taken]));
    }
}

#[test]
fn drawing_follows_the_cumulative_probabilities() {
    let log = |ps: &[f32]| -> Vec<f32> { ps.iter().map(|p| p.ln()).collect() };
    let ps = log(&[0.2, 0.5, 0.3]);
    assert_eq!(draw(&ps, 0.0), 0);
    assert_eq!(draw(&ps, 0.19), 0);
    assert_eq!(draw(&ps, 0.21), 1);
    assert_eq!(draw(&ps, 0.69), 1);
    assert_eq!(draw(&ps, 0.71), 2);
    assert_eq!(draw(&ps, 0.99999), 2);
    assert_eq!(
        draw(&log(&[0.5, 0.49]), 0.995),
        1,
        "rounding short of 1 takes the last"
    );
    assert_eq!(
        most_probable(&log(&[0.3, 0.4, 0.4])),
        1,
        "the first of equals"
    );
}

#[test]
fn a_spent_budget_stops_the_episode() {
    let f = fixture(3);
    let inputs = f.inputs();
    let env = f.env();
    let spent = Budget::starting_now(Some(std::time::Duration::ZERO), None);
    let e = rollout(&f.policy, &inputs, &env, Choice::Greedy, &spent).unwrap_err();
    assert!(matches!(e, RolloutError::Budget { steps: 0, .. }), "{e}");
}
