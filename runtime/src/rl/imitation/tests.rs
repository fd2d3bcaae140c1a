use gasp_compiler::{load_domain, load_problem, Domain, Problem, Source};

use super::*;
use crate::graph::fixtures::{scan_grid, SCAN, SIMPLE, SIMPLE_3X2};
use crate::graph::{ActionBatch, ActionLayout, ActionRef, Batch, FeatureLayout, GraphConfig};
use crate::graph::{Graph, ProblemGraph};
use crate::model::{ModelConfig, Policy};
use crate::nn::{Adam, AdamConfig, Workspace};
use crate::rl::ppo::{gradient, step, Chunk, PpoConfig, PpoTargets};

fn ground(domain: &str, problem: &str) -> (Domain, Problem, Task) {
    let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
    let p = load_problem(&d, &Source::new("p.pddl", problem)).unwrap();
    let task = Task::ground(&d, &p);
    (d, p, task)
}

/// On the 3x2 grid with an obstacle the drone reaches 5 cells and is 2 moves east of its
/// goal: a limit of 5 states explores it, 4 do not, and of the initial state's actions only
/// the move east starts an optimal plan.
#[test]
fn distances_label_the_actions_that_start_an_optimal_plan() {
    let (_, _, task) = ground(SIMPLE, SIMPLE_3X2);
    assert!(GoalDistances::new(&task, 4).is_none());
    let distances = GoalDistances::new(&task, 5).unwrap();
    assert_eq!(distances.of(&task.init), Some(2));
    let mut actions = Vec::new();
    task.applicable(&task.init, &mut actions);
    let labels: Vec<(String, bool)> = distances
        .optimal(&task, &task.init, &actions)
        .into_iter()
        .zip(&actions)
        .map(|(o, &a)| (task.action_text(a), o))
        .collect();
    assert_eq!(
        labels,
        [
            ("(move-north drone p_0_0 p_0_1)".to_string(), false),
            ("(move-east drone p_0_0 p_1_0)".to_string(), true),
        ]
    );
}

/// Following only labelled actions, any of them, reaches the goal in exactly the initial
/// state's distance on a 5x5 droneworld_scan grid (a target to scan, then the far corner),
/// and every state on the way has at least one.
#[test]
fn labelled_actions_lead_to_the_goal_in_the_distance() {
    let (_, _, task) = ground(SCAN, &scan_grid(5));
    let distances = GoalDistances::new(&task, usize::MAX).unwrap();
    let d = distances.of(&task.init).unwrap();
    for pick in [0usize, 1, 7] {
        let (mut state, mut next, mut actions) = (task.init.clone(), task.init.clone(), Vec::new());
        let mut steps = 0;
        while !task.is_goal(&state) {
            actions.clear();
            task.applicable(&state, &mut actions);
            let optimal: Vec<ActionId> = distances
                .optimal(&task, &state, &actions)
                .into_iter()
                .zip(&actions)
                .filter_map(|(o, &a)| o.then_some(a))
                .collect();
            assert!(!optimal.is_empty(), "step {steps}");
            task.apply(&state, optimal[pick % optimal.len()], &mut next);
            std::mem::swap(&mut state, &mut next);
            steps += 1;
        }
        assert_eq!(steps, d, "pick {pick}");
    }
}

/// The chunk of the 5x5 scan problem's initial state and its first successors, with their
/// labels, for an untrained policy.
fn labelled_chunk(
    task: &Task,
    layout: &FeatureLayout,
    actions: &ActionLayout,
    problem: &ProblemGraph,
) -> Chunk {
    let distances = GoalDistances::new(task, usize::MAX).unwrap();
    let mut states = vec![task.init.clone()];
    let mut applicable = Vec::new();
    task.applicable(&task.init, &mut applicable);
    let mut next = task.init.clone();
    for &a in &applicable {
        task.apply(&task.init, a, &mut next);
        states.push(next.clone());
    }
    let graphs: Vec<Graph> = states
        .iter()
        .map(|s| problem.encode(layout, task.true_atoms(s)))
        .collect();
    let refs: Vec<&Graph> = graphs.iter().collect();
    let batch = Batch::new(&refs, layout.widths());
    let lists: Vec<Vec<ActionId>> = states
        .iter()
        .map(|s| {
            let mut a = Vec::new();
            task.applicable(s, &mut a);
            a
        })
        .collect();
    let refs: Vec<Vec<ActionRef>> = lists
        .iter()
        .map(|l| l.iter().map(|&a| ActionRef::of_task(task, a)).collect())
        .collect();
    let slices: Vec<&[ActionRef]> = refs.iter().map(Vec::as_slice).collect();
    let action_batch = ActionBatch::new(actions, &batch, &slices);
    let mut targets = PpoTargets::default();
    let mut first = 0;
    for (k, (s, l)) in states.iter().zip(&lists).enumerate() {
        targets.taken.push(first);
        targets.old_log_prob.push(0.0);
        targets.advantage.push(0.0);
        targets.returns.push(0.0);
        let labels = if k == 1 {
            vec![false; l.len()]
        } else {
            distances.optimal(task, s, l)
        };
        targets
            .optimal
            .extend(labels.iter().map(|&o| f32::from(u8::from(o))));
        first += l.len() as u32;
    }
    Chunk {
        batch,
        actions: action_batch,
        targets,
    }
}

/// The labelled chunk of droneworld_scan 5x5 ([`labelled_chunk`]) and an untrained policy of
/// latents `hidden` for it.
fn labelled_scan(hidden: usize) -> (Chunk, Policy) {
    let (d, p, task) = ground(SCAN, &scan_grid(5));
    let layout = FeatureLayout::new(&d, None, None, GraphConfig::default());
    let actions = ActionLayout::new(&d);
    let graph = ProblemGraph::new(&layout, &d, &p).unwrap();
    let chunk = labelled_chunk(&task, &layout, &actions, &graph);
    let config = ModelConfig {
        hidden,
        ..ModelConfig::default()
    };
    (chunk, Policy::new(config, &layout, &actions).unwrap())
}

/// With no advantage, value or entropy weight, the loss is the imitation term: the sum over
/// the labelled states of `-log` of their optimal actions' probability, as the inference
/// pass gives them (one state left unlabelled adds nothing); and thirty Adam steps on it
/// alone make those actions far more probable.
#[test]
fn the_imitation_term_is_the_optimal_actions_log_probability_and_descends() {
    let (chunk, mut policy) = labelled_scan(16);
    let config = PpoConfig {
        value_coef: 0.0,
        entropy_coef: 0.0,
        imitation: 1.0,
        ..PpoConfig::default()
    };
    let expected = |policy: &Policy| -> f64 {
        let mut workspace = Workspace::new();
        let out = policy
            .infer(&mut workspace, &chunk.batch, &chunk.actions)
            .unwrap();
        let mut per_state = vec![0.0f64; chunk.batch.graphs];
        let mut labelled = vec![false; chunk.batch.graphs];
        for ((&lp, &o), &s) in out
            .log_probs
            .iter()
            .zip(&chunk.targets.optimal)
            .zip(chunk.actions.state.iter())
        {
            if o > 0.0 {
                per_state[s as usize] += f64::from(lp).exp();
                labelled[s as usize] = true;
            }
        }
        per_state
            .iter()
            .zip(&labelled)
            .filter(|(_, &l)| l)
            .map(|(p, _)| -p.ln())
            .sum()
    };
    let before = expected(&policy);
    let (_, report) = gradient(&policy, std::slice::from_ref(&chunk), &config).unwrap();
    assert!(
        (report.imitation - before).abs() < 1e-4 * before,
        "{report:?} {before}"
    );
    assert!(
        (report.loss - before).abs() < 1e-4 * before,
        "{report:?} {before}"
    );
    assert_eq!(report.policy_loss, 0.0);
    let mut adam = Adam::new(
        AdamConfig {
            lr: 1e-2,
            ..AdamConfig::default()
        },
        &policy.params,
    );
    for _ in 0..30 {
        let (grads, _) = gradient(&policy, std::slice::from_ref(&chunk), &config).unwrap();
        step(&mut policy, &mut adam, grads, &config).unwrap();
    }
    let after = expected(&policy);
    assert!(after < 0.2 * before, "before {before}, after {after}");
}

/// Labels that are not one per action of the chunk are refused, naming both counts, before
/// any pass; with no weight on the term they are not read.
#[test]
fn labels_of_another_length_are_refused() {
    let (mut chunk, policy) = labelled_scan(8);
    let count = chunk.actions.actions;
    chunk.targets.optimal.pop();
    let weighted = PpoConfig {
        imitation: 1.0,
        ..PpoConfig::default()
    };
    let error = gradient(&policy, std::slice::from_ref(&chunk), &weighted)
        .err()
        .unwrap()
        .to_string();
    let expected = format!("optimal has {} entries for {count} actions", count - 1);
    assert!(error.contains(&expected), "{error}");
    assert!(gradient(&policy, std::slice::from_ref(&chunk), &PpoConfig::default()).is_ok());
}
