use gasp_compiler::Source;

use super::*;
use crate::graph::fixtures::SCAN_SIDECAR;
use crate::graph::{ActionLayout, FeatureLayout, GraphConfig, ProblemGraph, SpatialConfig};
use crate::model::ModelConfig;
use crate::search::oracle::{scan_task, valid, Oracle};

#[test]
fn with_a_negative_value_the_most_probable_successor_comes_first() {
    let h = entropy(&[0.6f32.ln(), 0.3f32.ln(), 0.1f32.ln()]);
    for value in [-50.0, -5.0, -0.5, 0.0, 3.0, 40.0] {
        let ranked = [0.6f32, 0.3, 0.1].map(|p| priority(p.ln(), value, h));
        assert!(
            ranked[0] > ranked[1] && ranked[1] > ranked[2],
            "V = {value}: {ranked:?}"
        );
        assert!(
            ranked.iter().all(|&g| g > 0.0 && g.is_finite()),
            "V = {value}"
        );
    }
    assert!(priority(0.5f32.ln(), -2.0, h) < priority(0.5f32.ln(), -1.0, h));
    assert!((priority(0.5f32.ln(), 40.0, 0.0) - 20.0).abs() < 1e-5);
    assert!((entropy(&[0.5f32.ln(), 0.5f32.ln()]) - std::f64::consts::LN_2).abs() < 1e-6);
    assert_eq!(entropy(&[0.0, f32::NEG_INFINITY]), 0.0);
}

/// Guided by goal distances with negative values, the search walks an optimal plan and
/// expands only the states on it.
#[test]
fn a_perfect_guide_with_negative_values_walks_straight_to_the_goal() {
    for width in [3, 4, 5] {
        let (_, _, task) = scan_task(width);
        let mut oracle = Oracle::new(&task);
        let optimal = oracle.distance(&task.init) as usize;
        let (outcome, guided) = gbfs_gnn(&task, &mut oracle, &GbfsGnnConfig::default()).unwrap();
        assert_eq!(outcome.status, Status::Solved);
        let plan = outcome.plan.unwrap();
        assert!(valid(&task, &plan));
        assert_eq!(plan.len(), optimal, "width {width}");
        assert_eq!(outcome.stats.expanded as usize, optimal, "width {width}");
        assert_eq!(guided.gnn_evaluations as usize, optimal);
        assert_eq!(oracle.evaluated.len(), optimal);
    }
}

/// GBFS-GNN on `task` guided by the oracle as `guide` sets it: (expanded, plan length, optimal
/// length), the plan checked valid.
fn walk(task: &Task, guide: impl FnOnce(&mut Oracle), config: GbfsGnnConfig) -> (u64, u64, u64) {
    let mut oracle = Oracle::new(task);
    guide(&mut oracle);
    let optimal = oracle.distance(&task.init) as u64;
    let (outcome, _) = gbfs_gnn(task, &mut oracle, &config).unwrap();
    assert_eq!(outcome.status, Status::Solved);
    let plan = outcome.plan.unwrap();
    assert!(valid(task, &plan));
    (outcome.stats.expanded, plan.len() as u64, optimal)
}

/// A value that counts a bonus still to come drops when it is paid; with the bonus added
/// back ([`Collected`]) the priorities alone (no descent) walk an optimal plan straight to
/// the goal; without it the search turns back to the states short of the scan (89
/// expansions for a plan of 15).
#[test]
fn collected_bonuses_keep_the_search_going_past_a_scan() {
    let (domain, _, task) = scan_task(5);
    let scanned = task
        .fluents
        .iter()
        .position(|a| domain.predicates[a.predicate].name == "scanned")
        .unwrap() as FluentId;
    let pending = |o: &mut Oracle| {
        o.bonus = 10.0;
        o.pending = Some(scanned);
    };
    let priorities = |collected| GbfsGnnConfig {
        collected,
        descent: false,
        ..GbfsGnnConfig::default()
    };
    let collected = Collected {
        bonus: 10.0,
        fluents: vec![scanned],
    };
    let (expanded, length, optimal) = walk(&task, pending, priorities(collected));
    assert_eq!((expanded, length), (optimal, optimal));
    let (expanded, _, optimal) = walk(&task, pending, priorities(Collected::default()));
    assert!(
        expanded > 2 * optimal,
        "{expanded} expanded, {optimal} optimal"
    );
}

/// A policy unsure of its way (nearly uniform, its most probable action still the right one)
/// and a value that grows away from the goal: the priorities alone take the search to the
/// far states first; greedy descent walks the policy's way straight to the goal.
#[test]
fn greedy_descent_follows_an_unsure_policy_past_a_misleading_value() {
    let (_, _, task) = scan_task(5);
    let unsure = |o: &mut Oracle| {
        o.temperature = 50.0;
        o.misleading = true;
    };
    let descent = |descent| GbfsGnnConfig {
        descent,
        ..GbfsGnnConfig::default()
    };
    let (expanded, _, optimal) = walk(&task, unsure, descent(true));
    assert_eq!(expanded, optimal);
    let (expanded, _, optimal) = walk(&task, unsure, descent(false));
    assert!(
        expanded > 2 * optimal,
        "{expanded} expanded, {optimal} optimal"
    );
}

/// An untrained policy still finds a valid plan (the space is finite and duplicates are
/// never expanded twice), evaluating each expanded state once; a limit of expansions stops
/// it.
#[test]
fn an_untrained_policy_guides_a_complete_search() {
    let (domain, problem, task) = scan_task(4);
    let spatial = SpatialConfig::parse(&Source::new("d.toml", SCAN_SIDECAR), &domain).unwrap();
    let layout = FeatureLayout::new(&domain, None, Some(spatial), GraphConfig::default());
    let actions = ActionLayout::new(&domain);
    let graph = ProblemGraph::new(&layout, &domain, &problem).unwrap();
    let config = ModelConfig {
        hidden: 16,
        ..ModelConfig::default()
    };
    let policy = Policy::new(config, &layout, &actions).unwrap();
    let inputs = Inputs {
        task: &task,
        layout: &layout,
        actions: &actions,
        graph: &graph,
    };
    let mut guide = PolicyGuide::new(&policy, &inputs);
    let (outcome, guided) = gbfs_gnn(&task, &mut guide, &GbfsGnnConfig::default()).unwrap();
    assert_eq!(outcome.status, Status::Solved);
    assert!(valid(&task, outcome.plan.as_ref().unwrap()));
    assert_eq!(guided.gnn_evaluations, outcome.stats.evaluated);
    assert!(outcome.stats.expanded <= outcome.stats.states);
    assert!(guide.bytes() > 0 && outcome.stats.search_bytes > guide.bytes());
    let limited = GbfsGnnConfig {
        limits: Limits {
            max_expansions: Some(2),
            ..Limits::default()
        },
        ..GbfsGnnConfig::default()
    };
    let (stopped, _) = gbfs_gnn(&task, &mut guide, &limited).unwrap();
    assert_eq!(stopped.status, Status::NodeLimit);
    assert_eq!(stopped.stats.expanded, 2);
    assert!(stopped.plan.is_none());
}
