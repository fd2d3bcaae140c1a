use gasp_compiler::{load_domain, load_problem, Source};

use super::*;
use crate::budget::Budget;
use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR};
use crate::graph::{ActionLayout, FeatureLayout, GraphConfig, ProblemGraph, SpatialConfig};
use crate::model::ModelConfig;
use crate::nn::AdamConfig;
use crate::rl::env::{Ending, EnvConfig, Environment};
use crate::rl::rollout::{rollout, Choice};
use crate::task::Task;

/// Sampled episodes on a 3x3 droneworld_scan grid (scan the target, then reach the corner)
/// reach the goal far more often after 40 updates of 16 episodes than before (measured: 1
/// and 40 of 40).
#[test]
fn updates_from_the_episodes_make_the_goal_more_likely() {
    let domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", scan_grid(3))).unwrap();
    let spatial = SpatialConfig::parse(&Source::new("d.toml", SCAN_SIDECAR), &domain).unwrap();
    let layout = FeatureLayout::new(&domain, None, Some(spatial.clone()), GraphConfig::default());
    let action_layout = ActionLayout::new(&domain);
    let graph = ProblemGraph::new(&layout, &domain, &problem).unwrap();
    let task = Task::ground(&domain, &problem);
    let inputs = Inputs {
        task: &task,
        layout: &layout,
        actions: &action_layout,
        graph: &graph,
    };
    let env = Environment::new(&task, &problem, Some(&spatial), EnvConfig::default()).unwrap();
    let config = ModelConfig {
        hidden: 32,
        ..ModelConfig::default()
    };
    let mut policy = Policy::new(config, &layout, &action_layout).unwrap();
    let mut adam = Adam::new(
        AdamConfig {
            lr: 3e-3,
            ..AdamConfig::default()
        },
        &policy.params,
    );
    let success = |policy: &Policy, seeds: std::ops::Range<u64>| -> usize {
        seeds
            .filter(|&seed| {
                rollout(
                    policy,
                    &inputs,
                    &env,
                    Choice::Sample { seed },
                    &Budget::UNLIMITED,
                )
                .unwrap()
                .ending
                    == Ending::Goal
            })
            .count()
    };
    let before = success(&policy, 1000..1040);
    let update_config = UpdateConfig {
        batch: usize::MAX,
        ..UpdateConfig::default()
    };
    let mut last = UpdateReport::default();
    for iteration in 0..40u64 {
        let episodes: Vec<Trajectory> = (0..16)
            .map(|e| {
                rollout(
                    &policy,
                    &inputs,
                    &env,
                    Choice::Sample {
                        seed: iteration * 100 + e,
                    },
                    &Budget::UNLIMITED,
                )
                .unwrap()
            })
            .collect();
        let pairs: Vec<(&Inputs<'_>, &Trajectory)> =
            episodes.iter().map(|t| (&inputs, t)).collect();
        last = update(&mut policy, &mut adam, &pairs, &update_config).unwrap();
        assert!(
            last.gradient_steps >= 1 && last.gradient_steps <= 20,
            "{last:?}"
        );
    }
    let after = success(&policy, 1000..1040);
    assert!(
        after >= before + 10,
        "before {before}/40, after {after}/40, last update {last:?}"
    );
}

#[test]
fn no_episodes_change_nothing() {
    let domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let layout = FeatureLayout::new(&domain, None, None, GraphConfig::default());
    let action_layout = ActionLayout::new(&domain);
    let mut policy = Policy::new(
        ModelConfig {
            hidden: 8,
            ..ModelConfig::default()
        },
        &layout,
        &action_layout,
    )
    .unwrap();
    let before = policy.params.clone();
    let mut adam = Adam::new(AdamConfig::default(), &policy.params);
    let report = update(&mut policy, &mut adam, &[], &UpdateConfig::default()).unwrap();
    assert_eq!(report.states, 0);
    assert_eq!(report.gradient_steps, 0);
    assert!(policy
        .params
        .ids()
        .all(|id| policy.params.value(id) == before.value(id)));
}
