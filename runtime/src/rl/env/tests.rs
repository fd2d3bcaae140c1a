use gasp_compiler::{load_domain, load_problem, Domain, Source};

use super::*;
use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR, SIMPLE, SIMPLE_3X2, SIMPLE_SIDECAR};
use crate::search::{bfs, BfsConfig};

fn load(domain: &str, problem: &str, sidecar: &str) -> (Domain, Problem, Task, SpatialConfig) {
    let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
    let p = load_problem(&d, &Source::new("p.pddl", problem)).unwrap();
    let t = Task::ground(&d, &p);
    let s = SpatialConfig::parse(&Source::new("d.toml", sidecar), &d).unwrap();
    (d, p, t, s)
}

fn action(task: &Task, text: &str) -> ActionId {
    (0..task.actions.len() as ActionId)
        .find(|&a| task.action_text(a) == text)
        .unwrap_or_else(|| panic!("no action {text}"))
}

/// Replays an optimal plan of the task; returns the rewards and the last transition.
fn replay(env: &Environment<'_>, task: &Task) -> (Vec<f32>, Episode) {
    let plan = bfs(task, &BfsConfig::default()).plan.expect("solvable");
    let mut episode = env.reset();
    let rewards = plan
        .iter()
        .map(|&a| env.step(&mut episode, a).unwrap().reward)
        .collect();
    (rewards, episode)
}

#[test]
fn a_move_costs_its_distance_over_the_side_and_the_goal_pays_once() {
    let (_, p, task, spatial) = load(SIMPLE, SIMPLE_3X2, SIMPLE_SIDECAR);
    let env = Environment::new(&task, &p, Some(&spatial), EnvConfig::default()).unwrap();
    let mut episode = env.reset();
    assert_eq!(episode.ending, None);
    let first = env
        .step(&mut episode, action(&task, "(move-east drone p_0_0 p_1_0)"))
        .unwrap();
    assert!((first.reward - (-0.1 / 3.0)).abs() < 1e-6, "{first:?}");
    assert_eq!(first.ending, None);
    let second = env
        .step(&mut episode, action(&task, "(move-east drone p_1_0 p_2_0)"))
        .unwrap();
    assert!(
        (second.reward - (10.0 - 0.1 / 3.0)).abs() < 1e-6,
        "{second:?}"
    );
    assert_eq!(second.ending, Some(Ending::Goal));
    assert!((episode.total - (10.0 - 0.2 / 3.0)).abs() < 1e-6);
    assert_eq!(episode.steps, 2);
    assert_eq!(
        env.step(&mut episode, 0),
        Err(EnvError::Ended(Ending::Goal))
    );
}

#[test]
fn an_inapplicable_action_is_an_error_and_the_step_limit_ends_an_episode() {
    let (_, p, task, spatial) = load(SIMPLE, SIMPLE_3X2, SIMPLE_SIDECAR);
    let config = EnvConfig {
        step_limit: StepLimit {
            per_size: 0.0,
            min: 1,
        },
        ..EnvConfig::default()
    };
    let env = Environment::new(&task, &p, Some(&spatial), config).unwrap();
    assert_eq!(env.step_limit(), 1);
    let mut episode = env.reset();
    let far = action(&task, "(move-east drone p_1_0 p_2_0)");
    assert_eq!(
        env.step(&mut episode, far),
        Err(EnvError::NotApplicable { action: far })
    );
    assert_eq!(episode, env.reset(), "a refused action changes nothing");
    let step = env
        .step(
            &mut episode,
            action(&task, "(move-north drone p_0_0 p_0_1)"),
        )
        .unwrap();
    assert_eq!(step.ending, Some(Ending::StepLimit));
    assert_eq!(
        Environment::new(&task, &p, Some(&spatial), EnvConfig::default())
            .unwrap()
            .step_limit(),
        24,
        "8 steps a cell of the side"
    );
    let two = Environment::new(&task, &p, Some(&spatial), EnvConfig::default())
        .unwrap()
        .with_step_limit(2);
    assert_eq!(two.step_limit(), 2);
    let mut episode = two.reset();
    for expected in [None, Some(Ending::StepLimit)] {
        let a = episode.actions[0];
        assert_eq!(two.step(&mut episode, a).unwrap().ending, expected);
    }
}

#[test]
fn scanning_a_target_pays_the_bonus_and_every_move_its_penalty() {
    let (_, p, task, spatial) = load(SCAN, &scan_grid(4), SCAN_SIDECAR);
    let env = Environment::new(&task, &p, Some(&spatial), EnvConfig::default()).unwrap();
    assert_eq!(env.targets().count(), 1);
    assert_eq!(
        env.targets().collect::<Vec<_>>(),
        target_fluents(&task, &p, Some(&spatial))
    );
    assert!(target_fluents(&task, &p, None).is_empty());
    let plan = bfs(&task, &BfsConfig::default()).plan.unwrap();
    let moves = plan
        .iter()
        .filter(|&&a| task.action_text(a).contains("-forward"))
        .count();
    let (rewards, episode) = replay(&env, &task);
    assert_eq!(episode.ending, Some(Ending::Goal));
    let scans: Vec<usize> = (0..plan.len())
        .filter(|&i| task.action_text(plan[i]).starts_with("(scan"))
        .collect();
    assert_eq!(scans.len(), 1);
    assert!((rewards[scans[0]] - 10.0).abs() < 1e-6, "{rewards:?}");
    let expected = 10.0 + 10.0 - 0.1 * moves as f32 / 4.0;
    assert!(
        (episode.total - expected).abs() < 1e-5,
        "{} vs {expected}",
        episode.total
    );
    assert!(moves > 0);
}

#[test]
fn without_a_sidecar_only_the_goal_pays_and_the_limit_scales_with_the_objects() {
    let d = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let p = load_problem(&d, &Source::new("p.pddl", scan_grid(4))).unwrap();
    let task = Task::ground(&d, &p);
    let env = Environment::new(&task, &p, None, EnvConfig::default()).unwrap();
    assert_eq!(env.step_limit(), 8 * p.objects.len());
    assert_eq!(env.targets().count(), 0);
    let (rewards, episode) = replay(&env, &task);
    assert_eq!(episode.total, 10.0);
    assert_eq!(rewards.iter().filter(|&&r| r != 0.0).count(), 1);
}

#[test]
fn an_action_that_changes_nothing_is_not_offered() {
    let (_, p, task, spatial) = load(SCAN, &scan_grid(4), SCAN_SIDECAR);
    let env = Environment::new(&task, &p, Some(&spatial), EnvConfig::default()).unwrap();
    let plan = bfs(&task, &BfsConfig::default()).plan.unwrap();
    let scan = plan
        .iter()
        .position(|&a| task.action_text(a).starts_with("(scan"))
        .unwrap();
    let mut episode = env.reset();
    for &a in &plan[..scan] {
        env.step(&mut episode, a).unwrap();
    }
    assert!(episode.actions.contains(&plan[scan]));
    env.step(&mut episode, plan[scan]).unwrap();
    assert!(task.is_applicable(&episode.state, plan[scan]));
    assert!(!episode.actions.contains(&plan[scan]), "the scan again");
    let mut all = Vec::new();
    task.applicable(&episode.state, &mut all);
    assert_eq!(all.len(), episode.actions.len() + 1);
}
