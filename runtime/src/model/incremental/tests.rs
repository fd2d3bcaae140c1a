use gasp_compiler::{load_domain, load_problem, Source};

use super::*;
use crate::graph::fixtures::{scan_grid, simple_grid, SCAN, SCAN_SIDECAR, SIMPLE, SIMPLE_SIDECAR};
use crate::graph::{
    ActionLayout, ActionRef, FeatureLayout, GraphConfig, GraphMode, SpatialConfig, SpatialScale,
};
use crate::model::{Activation, Heads, ModelConfig};
use crate::nn::SplitMix64;
use crate::{ActionId, Task};

/// A problem as the policy reads it.
struct Problem {
    task: Task,
    layout: FeatureLayout,
    actions: ActionLayout,
    graph: ProblemGraph,
}

fn problem(
    pddl: &str,
    sidecar: &str,
    text: &str,
    mode: GraphMode,
    spatial: SpatialScale,
) -> Problem {
    let domain = load_domain(&Source::new("d.pddl", pddl)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", text)).unwrap();
    let config = GraphConfig {
        mode,
        goal_aware: true,
        spatial,
    };
    let spatial = (!sidecar.is_empty())
        .then(|| SpatialConfig::parse(&Source::new("d.toml", sidecar), &domain).unwrap());
    let layout = FeatureLayout::new(&domain, None, spatial, config);
    Problem {
        task: Task::ground(&domain, &problem),
        actions: ActionLayout::new(&domain),
        graph: ProblemGraph::new(&layout, &domain, &problem).unwrap(),
        layout,
    }
}

/// droneworld_simple on a 7x7 grid, the goal a cell north of the drone's start (so a walk
/// crosses it: the goal's edge is one of the problem's, the drone's position there a feature
/// of it rather than an edge of its own).
fn simple_problem(mode: GraphMode) -> Problem {
    let text = simple_grid(7).replace("(at drone p_0_0))", "(at drone p_3_4))");
    problem(SIMPLE, SIMPLE_SIDECAR, &text, mode, SpatialScale::Side)
}

/// droneworld_scan on a `width x width` grid with a second target in the corner `p_W-1_0`
/// and the first moved next to the drone's start (west of it), so a walk scans both soon and
/// the target slots are re-chosen as the drone moves.
fn scan_problem(width: usize, spatial: SpatialScale) -> Problem {
    let c = width / 2;
    let text = scan_grid(width)
        .replace("(:objects t1", "(:objects t1 t2")
        .replace(
            "(at t1 p_0_0)",
            &format!("(at t1 p_{}_{c}) (at t2 p_{}_0)", c - 1, width - 1),
        )
        .replace("(scanned t1)", "(scanned t1) (scanned t2)");
    problem(SCAN, SCAN_SIDECAR, &text, GraphMode::Sparse, spatial)
}

impl Problem {
    fn applicable(&self, state: &[u64]) -> Vec<ActionId> {
        let mut out = Vec::new();
        self.task.applicable(state, &mut out);
        out
    }

    fn graph(&self, state: &[u64]) -> (Graph, ActionBatch) {
        let refs: Vec<ActionRef> = self
            .applicable(state)
            .iter()
            .map(|&a| ActionRef::of_task(&self.task, a))
            .collect();
        let g = self.graph.encode(&self.layout, self.task.true_atoms(state));
        (g, ActionBatch::single(&self.actions, &refs))
    }

    fn schema(&self, a: ActionId) -> &str {
        &self.task.names.schemas[self.task.actions.schema[a as usize] as usize]
    }

    fn policy(&self, config: ModelConfig) -> Policy {
        Policy::new(config, &self.layout, &self.actions).unwrap()
    }
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-5 * x.abs().max(y.abs()).max(1.0))
}

/// The outputs of [`Policy::infer`] on the one state of `graph`.
fn full(policy: &Policy, p: &Problem, graph: &Graph, actions: &ActionBatch) -> Vec<f32> {
    let batch = Batch::new(&[graph], p.layout.widths());
    let mut ws = Workspace::new();
    let out = policy.infer(&mut ws, &batch, actions).unwrap();
    [out.log_probs, out.values].concat()
}

fn config(seed: u64, hidden: usize) -> ModelConfig {
    ModelConfig {
        hidden,
        seed,
        ..ModelConfig::default()
    }
}

/// Walks `steps` random steps from the initial state (a scan whenever one scans a target
/// not yet scanned, on odd seeds), evaluating every state incrementally and in full; the
/// schemas of the actions taken, and the number of goal states visited.
fn walk(
    p: &Problem,
    policy: &Policy,
    seed: u64,
    steps: usize,
) -> (Vec<String>, IncrementalStats, usize) {
    let mut inc = Incremental::new(policy, &p.graph);
    let mut rng = SplitMix64::new(seed);
    let mut state = p.task.init.clone();
    let mut next = state.clone();
    let mut taken = Vec::new();
    let mut goals = 0;
    for step in 0..steps {
        goals += usize::from(p.task.is_goal(&state));
        let (graph, actions) = p.graph(&state);
        let expected = full(policy, p, &graph, &actions);
        let out = inc.evaluate(graph, &actions).unwrap();
        let found = [out.log_probs, out.values].concat();
        assert!(
            close(&found, &expected),
            "seed {seed} step {step} after {taken:?}: {found:?} vs {expected:?}"
        );
        let applicable = p.applicable(&state);
        let scan = applicable.iter().find(|&&a| {
            p.task.apply(&state, a, &mut next);
            p.schema(a).starts_with("scan") && next != state
        });
        let a = match scan {
            Some(&a) if seed % 2 == 1 => a,
            _ => applicable[(rng.next_u64() % applicable.len() as u64) as usize],
        };
        taken.push(p.schema(a).to_string());
        p.task.apply(&state, a, &mut next);
        std::mem::swap(&mut state, &mut next);
    }
    (taken, inc.stats(), goals)
}

/// Along random walks of both drone domains (droneworld_scan's with moves, turns and both
/// targets scanned; droneworld_simple's in both graph modes, across its goal cell), under untrained policies of
/// several seeds, widths and configurations, every incremental evaluation gives the full
/// pass's log-probabilities and value within float32 rounding, most of them without a full
/// pass in sparse mode (in full mode every node is an edge away from every other, so a
/// change reaches all of them).
#[test]
fn incremental_evaluation_is_the_full_one_along_random_walks() {
    let configs = [
        config(1, 16),
        config(2, 32),
        ModelConfig {
            activation: Activation::Tanh,
            global_aggregation: Aggregation::Sum,
            node_messages: NodeMessages::Incoming,
            blocks: 3,
            ..config(3, 16)
        },
        ModelConfig {
            heads: Heads::Local,
            ..config(4, 16)
        },
    ];
    let problems = [
        ("scan", scan_problem(7, SpatialScale::Side)),
        (
            "scan cells",
            scan_problem(
                11,
                SpatialScale::Cells {
                    horizon: 3,
                    headings: true,
                    paths: true,
                },
            ),
        ),
        ("simple", simple_problem(GraphMode::Sparse)),
        ("simple full", simple_problem(GraphMode::Full)),
    ];
    for (name, p) in &problems {
        let mut goals_visited = 0;
        for c in configs {
            let policy = p.policy(c);
            for seed in [1, 2, 3, 4] {
                let (taken, stats, goals) = walk(p, &policy, seed, 40);
                let case = format!("{name} {c:?} seed {seed}: {stats:?}");
                assert_eq!(stats.evaluations, 40, "{case}");
                assert_eq!(stats.fallbacks.first, 1, "{case}");
                if *name != "simple full" {
                    assert!(stats.fallbacks.total() <= 10, "{case}");
                }
                goals_visited += goals;
                if name.starts_with("scan") {
                    for kind in ["forward", "turn"] {
                        assert!(taken.iter().any(|s| s.contains(kind)), "{case} {kind}");
                    }
                    if seed % 2 == 1 {
                        let scans = taken.iter().filter(|s| s.starts_with("scan")).count();
                        assert!(scans >= 2, "{case} {taken:?}");
                        assert!(stats.fallbacks.wide >= 1, "{case}");
                    }
                }
            }
        }
        if name.starts_with("simple") {
            assert!(goals_visited > 0, "{name}");
        }
    }
}

/// On a 12x12 droneworld_simple grid a move of the drone recomputes a few nodes and edges
/// around its two cells, far fewer than the two blocks' 290 nodes and 1,058 edges of a full
/// pass, and no full pass.
#[test]
fn a_move_recomputes_only_what_it_reaches() {
    let p = problem(
        SIMPLE,
        SIMPLE_SIDECAR,
        &simple_grid(12),
        GraphMode::Sparse,
        SpatialScale::Side,
    );
    let policy = p.policy(config(5, 16));
    let mut inc = Incremental::new(&policy, &p.graph);
    let state = p.task.init.clone();
    let (graph, actions) = p.graph(&state);
    let (nodes, edges) = (graph.nodes, graph.edges());
    inc.evaluate(graph, &actions).unwrap();
    let before = inc.stats();
    let mut next = state.clone();
    let a = p.applicable(&state)[0];
    assert!(p.schema(a).starts_with("move"));
    p.task.apply(&state, a, &mut next);
    let (graph, actions) = p.graph(&next);
    let expected = full(&policy, &p, &graph, &actions);
    let out = inc.evaluate(graph, &actions).unwrap();
    assert!(close(&[out.log_probs, out.values].concat(), &expected));
    let after = inc.stats();
    assert_eq!(after.fallbacks, before.fallbacks);
    let (n, e) = (after.nodes - before.nodes, after.edges - before.edges);
    assert!(n > 0 && e > 0);
    assert!(20 * n < 2 * nodes, "{n} of {}", 2 * nodes);
    assert!(20 * e < 2 * edges, "{e} of {}", 2 * edges);
}

/// The same state evaluated twice recomputes nothing and gives the same outputs.
#[test]
fn an_unchanged_state_recomputes_nothing() {
    let p = scan_problem(5, SpatialScale::Side);
    let policy = p.policy(config(4, 16));
    let mut inc = Incremental::new(&policy, &p.graph);
    let (graph, actions) = p.graph(&p.task.init);
    let first = {
        let out = inc.evaluate(graph.clone(), &actions).unwrap();
        [out.log_probs, out.values].concat()
    };
    let out = inc.evaluate(graph, &actions).unwrap();
    assert!(close(&[out.log_probs, out.values].concat(), &first));
    let stats = inc.stats();
    assert_eq!(
        (stats.nodes, stats.edges, stats.fallbacks.total()),
        (0, 0, 1)
    );
}

/// Graphs of another problem or of other widths and actions beyond the graph's nodes are
/// refused as errors, and the evaluator still evaluates the next state incrementally from the
/// state it held before them.
#[test]
fn inconsistent_inputs_are_refused() {
    let p = scan_problem(5, SpatialScale::Side);
    let other = scan_problem(7, SpatialScale::Side);
    let policy = p.policy(config(4, 16));
    let mut inc = Incremental::new(&policy, &p.graph);
    let (graph, actions) = p.graph(&p.task.init);
    inc.evaluate(graph.clone(), &actions).unwrap();
    let (big, big_actions) = other.graph(&other.task.init);
    assert!(inc.evaluate(big, &big_actions).is_err());
    let mut narrow = graph.clone();
    narrow.node_x.pop();
    assert!(inc.evaluate(narrow, &actions).is_err());
    let mut reordered = graph.clone();
    reordered.src[0] = (reordered.src[0] + 1) % reordered.nodes as u32;
    assert!(inc.evaluate(reordered, &actions).is_err());
    let mut beyond = actions.clone();
    let (which, _) = beyond.args[0].clone();
    beyond.args[0] = (which.clone(), which.iter().map(|_| 10_000).collect());
    assert!(inc.evaluate(graph.clone(), &beyond).is_err());
    let mut next = p.task.init.clone();
    let a = p.applicable(&p.task.init)[0];
    p.task.apply(&p.task.init, a, &mut next);
    let (graph, actions) = p.graph(&next);
    let out = inc.evaluate(graph.clone(), &actions).unwrap();
    let found = [out.log_probs, out.values].concat();
    assert!(close(&found, &full(&policy, &p, &graph, &actions)));
    assert_eq!(inc.stats().fallbacks.total(), 1);
}

/// Blocksworld's nullary `handempty` changes the input global, which every edge and node of
/// the first block reads: such a state is evaluated by a full pass, counted, with the same
/// outputs.
#[test]
fn a_changed_input_global_falls_back_to_a_full_pass() {
    use crate::graph::fixtures::{BLOCKS, BLOCKS_4};
    let p = problem(BLOCKS, "", BLOCKS_4, GraphMode::Sparse, SpatialScale::Side);
    let policy = p.policy(config(6, 16));
    let (_, stats, _) = walk(&p, &policy, 2, 20);
    assert!(stats.fallbacks.global >= 5, "{stats:?}");
}

/// The items that differ bit for bit, found block by block: at a block's edges, across
/// blocks, in a last partial block, and a negative zero against a zero.
#[test]
fn differing_items_are_found_in_every_block() {
    let check = |items: usize, rows: usize, changed: &[(usize, f32)], expected: &[u32]| {
        let a: Vec<f32> = (0..items * rows).map(|k| k as f32).collect();
        let mut b = a.clone();
        for &(k, v) in changed {
            b[k] = v;
        }
        assert_eq!(
            super::differing(&a, &b, rows, items),
            expected,
            "{items} items of {rows}: {changed:?}"
        );
    };
    check(200, 3, &[], &[]);
    check(200, 3, &[(0, -1.0)], &[0]);
    check(200, 3, &[(63 * 3 + 2, -1.0), (64 * 3, -1.0)], &[63, 64]);
    check(200, 3, &[(199 * 3 + 1, 0.5)], &[199]);
    check(130, 1, &[(0, -0.0), (129, f32::NAN)], &[0, 129]);
    check(130, 1, &[(5, 5.0)], &[]);
    check(0, 4, &[], &[]);
}
