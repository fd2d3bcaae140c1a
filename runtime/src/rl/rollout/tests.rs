use gasp_compiler::{load_domain, load_problem, Domain, Problem, Source};

use super::*;
use crate::budget::Budget;
use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR};
use crate::graph::{GraphConfig, SpatialConfig};
use crate::model::ModelConfig;
use crate::nn::{Matrix, Tape};
use crate::rl::env::{EnvConfig, StepLimit};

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

/// The log-probabilities of `actions` in `state` and the state's value, by the policy's
/// forward pass on the tape: the reference the rollouts' inference passes are checked
/// against.
fn reference(f: &Fixture, state: &[u64], actions: &[ActionId]) -> (Vec<f32>, f32) {
    let graph = f.graph.encode(&f.layout, f.task.true_atoms(state));
    let batch = Batch::new(&[&graph], f.layout.widths());
    let refs: Vec<ActionRef> = actions
        .iter()
        .map(|&a| ActionRef::of_task(&f.task, a))
        .collect();
    let action_batch = ActionBatch::new(&f.actions, &batch, &[refs.as_slice()]);
    let mut tape = Tape::new(&f.policy.params);
    let out = f.policy.forward(&mut tape, &batch, &action_batch).unwrap();
    let log_probs = tape.value(out.log_probs).iter().copied().collect();
    (log_probs, tape.value(out.values)[0])
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * a.abs().max(b.abs()).max(1.0)
}

/// The trajectory is the one-at-a-time episode of the tape's forward pass: every step's
/// actions were those applicable in its state that change it, each state follows from the one before, the action
/// taken is the one `choice` takes on the tape's log-probabilities, the recorded
/// log-probability and value are the tape's within rounding, the return sums the rewards and
/// a cut-off episode is bootstrapped by the tape's value of its last state.
fn check(f: &Fixture, t: &Trajectory, choice: Choice) {
    let mut state = f.task.init.clone();
    let mut next = vec![0; state.len()];
    for (i, step) in t.steps.iter().enumerate() {
        assert_eq!(step.state, state);
        let mut applicable = Vec::new();
        f.task.applicable(&state, &mut applicable);
        applicable.retain(|&a| f.task.changes(&state, a));
        assert_eq!(step.actions, applicable);
        let (log_probs, value) = reference(f, &state, &applicable);
        let total: f32 = log_probs.iter().map(|p| p.exp()).sum();
        assert!((total - 1.0).abs() < 1e-5, "probabilities sum to {total}");
        assert_eq!(choose(choice, i, &log_probs), step.taken, "step {i}");
        assert!(close(log_probs[step.taken], step.log_prob), "step {i}");
        assert!(close(value, step.value), "step {i}: {value} {}", step.value);
        f.task.apply(&state, step.actions[step.taken], &mut next);
        state.clone_from(&next);
    }
    let rewards: f32 = t.steps.iter().map(|s| s.reward).sum();
    assert!((rewards - t.total).abs() < 1e-4, "{rewards} vs {}", t.total);
    assert_eq!(t.bootstrap.is_some(), t.ending == Ending::StepLimit);
    if let Some(bootstrap) = t.bootstrap {
        let mut applicable = Vec::new();
        f.task.applicable(&state, &mut applicable);
        assert!(close(reference(f, &state, &applicable).1, bootstrap));
    }
    assert_eq!(f.task.is_goal(&state), t.ending == Ending::Goal);
}

#[test]
fn an_episode_is_a_function_of_its_seed_and_its_steps_are_consistent() {
    let f = fixture(4);
    let a = play(&f, Choice::Sample { seed: 3 });
    check(&f, &a, Choice::Sample { seed: 3 });
    assert_eq!(play(&f, Choice::Sample { seed: 3 }), a);
    let others: Vec<Trajectory> = (4..12)
        .map(|s| play(&f, Choice::Sample { seed: s }))
        .collect();
    assert!(
        others.iter().any(|t| t.steps != a.steps),
        "seeds draw apart"
    );
    for (t, seed) in others.iter().zip(4..) {
        check(&f, t, Choice::Sample { seed });
    }
}

#[test]
fn greedy_episodes_take_the_most_probable_action() {
    let f = fixture(3);
    let t = play(&f, Choice::Greedy);
    check(&f, &t, Choice::Greedy);
    assert_eq!(play(&f, Choice::Greedy), t);
    for step in &t.steps {
        let (log_probs, _) = reference(&f, &step.state, &step.actions);
        assert!(log_probs.iter().all(|&p| p <= log_probs[step.taken]));
    }
}

/// The states an episode was in, its first and its last included.
fn states(f: &Fixture, t: &Trajectory) -> Vec<Vec<u64>> {
    let mut out: Vec<Vec<u64>> = t.steps.iter().map(|s| s.state.clone()).collect();
    let mut last = f.task.init.clone();
    if let Some(step) = t.steps.last() {
        f.task
            .apply(&step.state, step.actions[step.taken], &mut last);
    }
    out.push(last);
    out
}

/// A fresh-greedy episode takes the greedy episode's steps until the greedy one returns to a
/// state; it never returns to one itself while an action leads somewhere new, and where one
/// does, it takes the most probable such action. Untrained policies of eight seeds, of which
/// some loop greedily.
#[test]
fn fresh_greedy_episodes_take_the_most_probable_new_state() {
    let mut loops = 0;
    for seed in 0..8 {
        let mut f = fixture(4);
        let config = ModelConfig {
            hidden: 16,
            seed,
            ..ModelConfig::default()
        };
        f.policy = Policy::new(config, &f.layout, &f.actions).unwrap();
        let greedy = play(&f, Choice::Greedy);
        let fresh = play(&f, Choice::Fresh);
        let seen = states(&f, &greedy);
        let revisit = (1..seen.len()).find(|&i| seen[..i].contains(&seen[i]));
        let agree = revisit.map_or(greedy.steps.len(), |i| i - 1);
        assert_eq!(fresh.steps[..agree], greedy.steps[..agree], "seed {seed}");
        loops += usize::from(revisit.is_some());
        let visited = states(&f, &fresh);
        let mut next = vec![0; f.task.init.len()];
        for (i, step) in fresh.steps.iter().enumerate() {
            let (log_probs, _) = reference(&f, &step.state, &step.actions);
            let new: Vec<usize> = (0..step.actions.len())
                .filter(|&a| {
                    f.task.apply(&step.state, step.actions[a], &mut next);
                    !visited[..=i].contains(&next)
                })
                .collect();
            match new
                .iter()
                .copied()
                .reduce(|b, a| if log_probs[a] > log_probs[b] { a } else { b })
            {
                Some(best) => assert_eq!(step.taken, best, "seed {seed} step {i}"),
                None => assert_eq!(
                    step.taken,
                    most_probable(&log_probs),
                    "seed {seed} step {i}"
                ),
            }
        }
    }
    assert!(loops > 0, "no untrained greedy episode returned to a state");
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

/// An episode to play: its fixture's index, its choice and its step limit.
type Spec = (usize, Choice, usize);

/// Sampled and greedy episodes on a 3x3 and a 4x4 grid, cut off after 4 to 32 steps, more
/// than two chunks of them.
fn mixed() -> Vec<Spec> {
    (0..2 * LOCKSTEP_EPISODES as u64 + 3)
        .map(|k| {
            let choice = if k % 5 == 4 {
                Choice::Greedy
            } else {
                Choice::Sample { seed: k }
            };
            (k as usize % 2, choice, 4 + 4 * (k as usize % 8))
        })
        .collect()
}

fn environment(f: &Fixture, steps: usize) -> Environment<'_> {
    let config = EnvConfig {
        step_limit: StepLimit {
            per_size: 0.0,
            min: steps,
        },
        ..EnvConfig::default()
    };
    Environment::new(&f.task, &f.problem, Some(&f.spatial), config).unwrap()
}

/// The episodes of `specs` played together by the first fixture's policy.
fn together(
    fixtures: &[Fixture; 2],
    specs: &[Spec],
    budget: &Budget,
) -> Result<Vec<Trajectory>, RolloutError> {
    let inputs = [fixtures[0].inputs(), fixtures[1].inputs()];
    let envs: Vec<Environment<'_>> = specs
        .iter()
        .map(|&(f, _, steps)| environment(&fixtures[f], steps))
        .collect();
    let games: Vec<Game<'_>> = specs
        .iter()
        .zip(&envs)
        .map(|(&(f, choice, _), env)| Game {
            inputs: &inputs[f],
            env,
            choice,
        })
        .collect();
    rollouts(&fixtures[0].policy, &games, budget)
}

/// Episodes played together in lock-step batches are the episodes played one at a time, bit
/// for bit, and the one-at-a-time episodes of the tape's forward pass (the same actions, the
/// log-probabilities and values within rounding, the bootstraps too), episodes of two grids
/// and many lengths mixed (the untrained policy reaches no goal: every episode is cut off).
#[test]
fn episodes_played_together_are_the_episodes_played_alone() {
    let fixtures = [fixture(3), fixture(4)];
    let params = |f: &Fixture| -> Vec<Matrix> {
        let p = &f.policy.params;
        p.ids().map(|id| p.value(id).clone()).collect()
    };
    assert_eq!(params(&fixtures[0]), params(&fixtures[1]), "one policy");
    let specs = mixed();
    let played = together(&fixtures, &specs, &Budget::UNLIMITED).unwrap();
    assert_eq!(played.len(), specs.len());
    for (t, &(f, choice, steps)) in played.iter().zip(&specs) {
        let f = &fixtures[f];
        let env = environment(f, steps);
        let alone = rollout(&f.policy, &f.inputs(), &env, choice, &Budget::UNLIMITED).unwrap();
        assert_eq!(*t, alone);
        check(f, t, choice);
    }
    let lengths: std::collections::BTreeSet<usize> = played.iter().map(|t| t.steps.len()).collect();
    assert!(lengths.len() > 4, "{lengths:?}");
    assert!(played.iter().all(|t| t.ending == Ending::StepLimit));
}

#[test]
fn episodes_played_together_do_not_depend_on_the_thread_count() {
    let fixtures = [fixture(3), fixture(4)];
    let games = mixed();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| together(&fixtures, &games, &Budget::UNLIMITED).unwrap())
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn a_spent_budget_stops_the_episodes_played_together() {
    let fixtures = [fixture(3), fixture(4)];
    let spent = Budget::starting_now(Some(std::time::Duration::ZERO), None);
    let e = together(&fixtures, &mixed(), &spent).unwrap_err();
    assert!(matches!(e, RolloutError::Budget { steps: 0, .. }), "{e}");
    assert_eq!(together(&fixtures, &[], &spent).unwrap(), []);
}

/// Chunks hold at most [`LOCKSTEP_EPISODES`] episodes and, past their first, at most
/// [`LOCKSTEP_NODES`] nodes.
#[test]
fn chunks_are_cut_by_the_episodes_and_their_sizes() {
    assert_eq!(chunks(&[30; 20]), [0..8, 8..16, 16..20]);
    assert_eq!(chunks(&[226; 9]), [0..8, 8..9]);
    assert_eq!(chunks(&[401; 6]), [0..5, 5..6]);
    assert_eq!(
        chunks(&[1025, 1025, 10, 10_001, 5]),
        [0..1, 1..3, 3..4, 4..5]
    );
    assert_eq!(chunks(&[]), Vec::<Range<usize>>::new());
}
