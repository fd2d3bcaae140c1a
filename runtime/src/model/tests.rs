use gasp_compiler::{load_domain, load_problem, Domain, Problem, Source};

use super::*;
use crate::graph::{
    ActionBatch, ActionLayout, ActionRef, Batch, BatchSize, FeatureLayout, GraphConfig, GraphMode,
    ProblemGraph, SpatialConfig, SpatialScale,
};
use crate::nn::{Adam, AdamConfig};
use crate::nn::{Tape, Workspace};
use crate::rl::{chunk_ranges, gradient, gradient_chunks, step, Chunk, PpoConfig, PpoTargets};
use crate::{ActionId, Task};

use crate::graph::fixtures::{SIMPLE, SIMPLE_3X2, SIMPLE_SIDECAR};

struct Fixture {
    domain: Domain,
    problem: Problem,
    layout: FeatureLayout,
    actions: ActionLayout,
    trained_on: TrainedOn,
}

impl Fixture {
    /// The checkpoint of `policy`, which reads the fixture's layout, trained with `rewards`.
    fn save(&self, policy: &Policy, rewards: Option<crate::rl::RewardConfig>) -> (Vec<u8>, String) {
        let described = Description {
            layout: &self.layout,
            actions: &self.actions,
            trained_on: &self.trained_on,
            rewards,
        };
        Checkpoint::to_bytes(policy, &described).unwrap()
    }
}

fn fixture(config: GraphConfig) -> Fixture {
    fixture_of(SIMPLE, SIMPLE_3X2, SIMPLE_SIDECAR, config)
}

/// droneworld_scan (a domain with constants) on a 3x3 grid.
fn scan_fixture() -> Fixture {
    use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR};
    fixture_of(SCAN, &scan_grid(3), SCAN_SIDECAR, GraphConfig::default())
}

/// Blocksworld (no sidecar, no constants, a nullary predicate) with four blocks.
fn blocks_fixture() -> Fixture {
    use crate::graph::fixtures::{BLOCKS, BLOCKS_4};
    let domain = load_domain(&Source::new("d.pddl", BLOCKS)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", BLOCKS_4)).unwrap();
    let layout = FeatureLayout::new(&domain, None, None, GraphConfig::default());
    let actions = ActionLayout::new(&domain);
    let trained_on = TrainedOn::new(&domain, None);
    Fixture {
        domain,
        problem,
        layout,
        actions,
        trained_on,
    }
}

fn fixture_of(pddl: &str, problem: &str, sidecar: &str, config: GraphConfig) -> Fixture {
    let domain = load_domain(&Source::new("d.pddl", pddl)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", problem)).unwrap();
    let spatial = SpatialConfig::parse(&Source::new("d.toml", sidecar), &domain).unwrap();
    let trained_on = TrainedOn::new(&domain, Some(&spatial));
    let layout = FeatureLayout::new(&domain, None, Some(spatial), config);
    let actions = ActionLayout::new(&domain);
    Fixture {
        domain,
        problem,
        layout,
        actions,
        trained_on,
    }
}

/// The states along a fixed walk from the initial state: each one's graph and applicable
/// actions.
fn states(f: &Fixture, count: usize) -> Vec<(crate::graph::Graph, Vec<ActionRef>)> {
    let task = Task::ground(&f.domain, &f.problem);
    let pg = ProblemGraph::new(&f.layout, &f.domain, &f.problem).unwrap();
    let mut state = task.init.clone();
    let mut next = state.clone();
    let mut out = Vec::new();
    for step in 0..count {
        let mut applicable = Vec::new();
        task.applicable(&state, &mut applicable);
        let refs = applicable
            .iter()
            .map(|&a| ActionRef::of_task(&task, a))
            .collect();
        out.push((pg.encode(&f.layout, task.true_atoms(&state)), refs));
        task.apply(&state, applicable[step % applicable.len()], &mut next);
        std::mem::swap(&mut state, &mut next);
    }
    out
}

fn small(activation: Activation) -> ModelConfig {
    ModelConfig {
        hidden: 6,
        blocks: 2,
        mlp_layers: 2,
        activation,
        global_aggregation: Aggregation::Mean,
        node_messages: NodeMessages::Both,
        heads: Heads::Global,
        seed: 7,
    }
}

/// Chunks of `per_chunk` states with fixed targets.
fn chunks(
    f: &Fixture,
    states: &[(crate::graph::Graph, Vec<ActionRef>)],
    per_chunk: usize,
) -> Vec<Chunk> {
    let widths = f.layout.widths();
    let edges: Vec<usize> = states.iter().map(|s| s.0.edges()).collect();
    let budget = edges.iter().take(per_chunk).sum();
    chunk_ranges(&edges, budget)
        .into_iter()
        .map(|range| {
            let part = &states[range.clone()];
            let graphs: Vec<_> = part.iter().map(|s| &s.0).collect();
            let lists: Vec<&[ActionRef]> = part.iter().map(|s| s.1.as_slice()).collect();
            let batch = Batch::new(&graphs, widths);
            let actions = ActionBatch::new(&f.actions, &batch, &lists);
            let mut targets = PpoTargets::default();
            let mut first = 0;
            for (k, (_, list)) in part.iter().enumerate() {
                let i = range.start + k;
                targets.taken.push(first + (i % list.len()) as u32);
                targets
                    .old_log_prob
                    .push(-(list.len() as f32).ln() + 0.05 * (i % 3) as f32);
                targets.advantage.push(if i % 2 == 0 { 1.0 } else { -0.5 });
                targets.returns.push(0.3 * i as f32);
                first += list.len() as u32;
            }
            Chunk {
                batch,
                actions,
                targets,
            }
        })
        .collect()
}

fn loss(policy: &Policy, chunks: &[Chunk]) -> f64 {
    gradient(policy, chunks, &PpoConfig::default())
        .unwrap()
        .1
        .loss
        / chunks.iter().map(|c| c.batch.graphs).sum::<usize>() as f64
}

#[test]
fn log_probabilities_are_a_distribution_per_state() {
    let f = fixture(GraphConfig::default());
    let s = states(&f, 3);
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let c = chunks(&f, &s, 3);
    let mut tape = Tape::new(&policy.params);
    let out = policy
        .forward(&mut tape, &c[0].batch, &c[0].actions)
        .unwrap();
    let lp = tape.value(out.log_probs);
    assert_eq!(lp.ncols(), s.iter().map(|x| x.1.len()).sum::<usize>());
    let mut first = 0;
    for (_, list) in &s {
        let total: f32 = (first..first + list.len()).map(|j| lp[(0, j)].exp()).sum();
        assert!((total - 1.0).abs() < 1e-5, "{total}");
        first += list.len();
    }
    assert_eq!(tape.shape(out.values), (1, 3));
}

/// The whole network and PPO loss against central finite differences, for a few entries of
/// every parameter (tanh, so the loss is smooth; float64 accumulation of float32 sums), on a
/// domain without constants and on one with.
#[test]
fn the_policy_gradient_matches_finite_differences() {
    let local = ModelConfig {
        heads: Heads::Local,
        ..small(Activation::Tanh)
    };
    for f in [fixture(GraphConfig::default()), scan_fixture()] {
        finite_differences(&f, small(Activation::Tanh));
        finite_differences(&f, local);
    }
}

fn finite_differences(f: &Fixture, config: ModelConfig) {
    let s = states(f, 4);
    let c = chunks(f, &s, 2);
    let mut policy = Policy::new(config, &f.layout, &f.actions).unwrap();
    let (grads, _) = gradient(&policy, &c, &PpoConfig::default()).unwrap();
    let ids: Vec<_> = policy.params.ids().collect();
    let mut checked = 0;
    for id in ids {
        let len = policy.params.value(id).len();
        for k in [0, len / 2, len.saturating_sub(1)] {
            if k >= len {
                continue;
            }
            let h = 1e-2f32;
            let orig = policy.params.value(id)[k];
            policy.params.value_mut(id)[k] = orig + h;
            let up = loss(&policy, &c);
            policy.params.value_mut(id)[k] = orig - h;
            let down = loss(&policy, &c);
            policy.params.value_mut(id)[k] = orig;
            let numeric = (up - down) / (2.0 * f64::from(h));
            let analytic = f64::from(grads.get(id)[k]);
            let tol = 2e-3 + 2e-2 * numeric.abs().max(analytic.abs());
            assert!(
                (numeric - analytic).abs() <= tol,
                "{}[{k}]: analytic {analytic}, numeric {numeric}",
                policy.params.name(id)
            );
            checked += 1;
        }
    }
    assert!(checked > 60, "{checked} entries checked");
    assert!(grads.global_norm() > 0.0);
}

/// The gradient is bit-identical whatever the number of threads.
#[test]
fn gradients_do_not_depend_on_the_thread_count() {
    let f = fixture(GraphConfig::default());
    let s = states(&f, 8);
    let c = chunks(&f, &s, 2);
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| gradient(&policy, &c, &PpoConfig::default()).unwrap())
    };
    let (one, r1) = run(1);
    for threads in [2, 3] {
        let (many, r) = run(threads);
        assert_eq!(r.loss.to_bits(), r1.loss.to_bits());
        for (a, b) in one.as_slice().iter().zip(many.as_slice()) {
            assert!(a
                .iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }
    let whole = chunks(&f, &s, 8);
    assert_eq!(whole.len(), 1);
    let (g, r) = gradient(&policy, &whole, &PpoConfig::default()).unwrap();
    assert!((r.loss - r1.loss).abs() < 1e-5 * r1.loss.abs().max(1.0));
    for (a, b) in one.as_slice().iter().zip(g.as_slice()) {
        assert!(a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() < 1e-5));
    }
}

#[test]
fn a_batch_of_another_width_is_refused() {
    let f = fixture(GraphConfig::default());
    let plain = fixture(GraphConfig {
        goal_aware: false,
        ..GraphConfig::default()
    });
    let s = states(&plain, 2);
    let c = chunks(&plain, &s, 2);
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let mut tape = Tape::new(&policy.params);
    let e = policy
        .forward(&mut tape, &c[0].batch, &c[0].actions)
        .err()
        .unwrap();
    assert!(
        e.to_string()
            .contains("policy input: expected feature widths (10, 6, 0, 14, 3)"),
        "{e}"
    );
}

/// A checkpoint records the training's rewards (none for an untrained policy), gives back the
/// same policy, and is refused by another layout.
#[test]
fn checkpoints_round_trip_and_refuse_another_layout() {
    let f = fixture(GraphConfig::default());
    let s = states(&f, 3);
    let c = chunks(&f, &s, 3);
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let rewards = crate::rl::RewardConfig {
        scan_bonus: 1.5,
        ..crate::rl::RewardConfig::default()
    };
    let (weights, json) = f.save(&policy, Some(rewards));
    let summary = Checkpoint::inspect(&weights, &json).unwrap();
    assert_eq!(summary.meta.rewards, Some(rewards));
    let (same, untrained) = f.save(&policy, None);
    assert!(!untrained.contains("rewards"));
    assert_eq!(
        Checkpoint::inspect(&same, &untrained).unwrap().meta.rewards,
        None
    );
    let loaded = Checkpoint::from_bytes(&weights, &json, &f.layout, &f.actions).unwrap();
    let run = |p: &Policy| {
        let mut tape = Tape::new(&p.params);
        let out = p.forward(&mut tape, &c[0].batch, &c[0].actions).unwrap();
        (
            tape.value(out.log_probs).clone(),
            tape.value(out.values).clone(),
        )
    };
    assert_eq!(run(&policy), run(&loaded));
    let meta: CheckpointMeta = serde_json::from_str(&json).unwrap();
    assert_eq!(meta.features["node"][3], "x");
    assert_eq!(meta.model, policy.config);

    let err = |weights: &[u8], json: &str, layout: &FeatureLayout| {
        Checkpoint::from_bytes(weights, json, layout, &f.actions)
            .err()
            .unwrap()
            .to_string()
    };
    let full = FeatureLayout::new(
        &f.domain,
        None,
        Some(SpatialConfig::parse(&Source::new("d.toml", SIMPLE_SIDECAR), &f.domain).unwrap()),
        GraphConfig {
            mode: GraphMode::Full,
            goal_aware: true,
            spatial: SpatialScale::Side,
        },
    );
    assert!(err(&weights, &json, &full).contains("trained on GraphConfig { mode: Sparse"));
    let no_spatial = FeatureLayout::new(&f.domain, None, None, GraphConfig::default());
    assert_eq!(
        err(&weights, &json, &no_spatial),
        "the checkpoint's node features differ from this domain's: 3 here, 10 in the checkpoint; \
         the first difference is at column 3: `(none)` here, `x` there"
    );
    let renamed = load_domain(&Source::new(
        "copy.pddl",
        &SIMPLE.replace("droneworld_simple_dir", "elsewhere"),
    ))
    .unwrap();
    let spatial = f.trained_on.spatial_for(&renamed, None).unwrap();
    let elsewhere = FeatureLayout::new(&renamed, None, spatial, GraphConfig::default());
    assert!(
        Checkpoint::from_bytes(&weights, &json, &elsewhere, &f.actions).is_ok(),
        "a domain of the same structure under another name"
    );
    assert!(err(&weights, "{", &f.layout).starts_with("invalid checkpoint description"));
    assert!(
        err(&weights[..weights.len() - 4], &json, &f.layout).starts_with("invalid weights file")
    );
    let mut bigger = small(Activation::Relu);
    bigger.hidden = 8;
    let wide = Policy::new(bigger, &f.layout, &f.actions).unwrap();
    let (wide_weights, _) = f.save(&wide, None);
    assert!(err(&wide_weights, &json, &f.layout)
        .contains("tensor `block0.edge.w_edge`: expected F32 [6, 6], found F32 [8, 6]"));
}

/// What a checkpoint records of its domain survives its description, and gives the spatial
/// configuration of a copy of the domain under another name with no sidecar; a sidecar that
/// agrees is taken, one that disagrees, a domain of another structure and a record that names
/// a predicate the domain lacks are refused naming the difference.
#[test]
fn a_checkpoint_reads_any_domain_of_its_structure_with_the_layout_it_records() {
    use crate::graph::fixtures::{SCAN, SCAN_SIDECAR};
    let f = scan_fixture();
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let (_, json) = f.save(&policy, None);
    let meta: CheckpointMeta = serde_json::from_str(&json).unwrap();
    let trained = meta.trained_on.expect("recorded");
    assert_eq!(trained, f.trained_on);
    let parse = |domain: &Domain, sidecar: &str| {
        SpatialConfig::parse(&Source::new("d.toml", sidecar), domain).unwrap()
    };
    let copy = load_domain(&Source::new(
        "copy.pddl",
        &SCAN.replace("(domain droneworld_scan)", "(domain my-scan)"),
    ))
    .unwrap();
    let expected = parse(&copy, SCAN_SIDECAR);
    assert_eq!(
        trained.spatial_for(&copy, None).unwrap(),
        Some(expected.clone())
    );
    assert_eq!(
        trained.spatial_for(&copy, Some(expected)).unwrap(),
        Some(parse(&copy, SCAN_SIDECAR))
    );
    let refused = |domain: &Domain, sidecar: Option<SpatialConfig>, record: &TrainedOn| {
        record.spatial_for(domain, sidecar).unwrap_err().to_string()
    };
    let flipped = SCAN_SIDECAR.replacen("dy = 1", "dy = -1", 1);
    assert_eq!(
        refused(&copy, Some(parse(&copy, &flipped)), &trained),
        "the sidecar says step `adjacent-north` from 0 to 1 is (0, -1); the checkpoint was \
         trained with (0, 1)"
    );
    let bare = TrainedOn::new(&copy, None);
    assert_eq!(bare.spatial_for(&copy, None).unwrap(), None);
    assert_eq!(
        refused(&copy, Some(parse(&copy, SCAN_SIDECAR)), &bare),
        "the sidecar lays the domain out on a grid; the checkpoint was trained without a sidecar"
    );
    let simple = load_domain(&Source::new("d.pddl", SIMPLE)).unwrap();
    assert_eq!(
        refused(&simple, None, &trained),
        "the checkpoint was trained on a domain of another structure: the checkpoint's domain \
         declares type `direction`, which this domain does not"
    );
    let mut renamed = trained.clone();
    renamed.spatial.as_mut().unwrap().step[0].predicate = "north-of".into();
    assert_eq!(
        refused(&copy, None, &renamed),
        "the checkpoint's spatial specification names predicate `north-of`, which domain \
         `my-scan` does not declare"
    );
}

#[test]
fn chunks_are_cut_by_the_edge_budget_alone() {
    assert_eq!(chunk_ranges(&[3, 3, 3, 3], 6), [0..2, 2..4]);
    assert_eq!(chunk_ranges(&[10, 1, 1], 5), [0..1, 1..3]);
    assert_eq!(chunk_ranges(&[], 5), Vec::<std::ops::Range<usize>>::new());
}

/// A gradient's chunks are as long as both budgets allow: runs of `max_states` where the
/// edges never bind, cut earlier where they would.
#[test]
fn gradient_chunks_are_cut_by_the_states_or_the_edges() {
    let check = |edges: &[usize],
                 max_edges: usize,
                 max_states: usize,
                 expected: &[std::ops::Range<usize>]| {
        assert_eq!(
            gradient_chunks(edges, max_edges, max_states),
            expected,
            "{edges:?}"
        );
    };
    check(&[1; 7], 100, 3, &[0..3, 3..6, 6..7]);
    check(&[4; 7], 10, 3, &[0..2, 2..4, 4..6, 6..7]);
    check(&[20, 1, 1, 1, 1], 10, 3, &[0..1, 1..4, 4..5]);
    check(&[1, 1], usize::MAX, 0, &[0..1, 1..2]);
    check(&[usize::MAX, 1], usize::MAX - 1, 2, &[0..1, 1..2]);
    check(&[], 10, 3, &[]);
}

#[test]
fn model_configs_are_validated() {
    let f = fixture(GraphConfig::default());
    for (change, expected) in [
        ((0, 2, 2), "hidden must be between 1 and 65536, found 0"),
        ((4, 0, 2), "blocks must be between 1 and 64, found 0"),
        ((4, 2, 0), "mlp_layers must be between 1 and 64, found 0"),
        (
            (1 << 20, 2, 2),
            "hidden must be between 1 and 65536, found 1048576",
        ),
    ] {
        let config = ModelConfig {
            hidden: change.0,
            blocks: change.1,
            mlp_layers: change.2,
            ..small(Activation::Relu)
        };
        let e = Policy::new(config, &f.layout, &f.actions).err().unwrap();
        assert!(e.to_string().contains(expected), "{e}");
    }
}

#[test]
fn incoming_only_messages_have_no_outgoing_weights() {
    let f = fixture(GraphConfig::default());
    let both = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let incoming = Policy::new(
        ModelConfig {
            node_messages: NodeMessages::Incoming,
            ..small(Activation::Relu)
        },
        &f.layout,
        &f.actions,
    )
    .unwrap();
    assert!(both.params.get("block1.node.w_outgoing").is_some());
    assert!(incoming.params.get("block1.node.w_outgoing").is_none());
    assert_eq!(both.params.len(), incoming.params.len() + 2);
}

#[test]
fn local_heads_have_no_weights_on_the_global() {
    let f = scan_fixture();
    let global = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let local = ModelConfig {
        heads: Heads::Local,
        ..small(Activation::Relu)
    };
    let local = Policy::new(local, &f.layout, &f.actions).unwrap();
    for head in ["action.w_global", "value.w_global"] {
        assert!(global.params.get(head).is_some(), "{head}");
        assert!(local.params.get(head).is_none(), "{head}");
    }
    assert!(local.params.get("value.w_actions").is_some());
    assert!(local.params.get("action.w_constants").is_some());
    assert_eq!(global.params.len(), local.params.len() + 2);
}

#[test]
fn a_taken_action_of_another_state_is_refused() {
    let f = fixture(GraphConfig::default());
    let s = states(&f, 2);
    let mut c = chunks(&f, &s, 2);
    c[0].targets.taken[0] = c[0].targets.taken[1];
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let e = gradient(&policy, &c, &PpoConfig::default()).err().unwrap();
    assert!(e.to_string().contains("state 0's taken action"), "{e}");
    let mut short = chunks(&f, &s, 2);
    short[0].targets.returns.pop();
    let e = gradient(&policy, &short, &PpoConfig::default())
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("returns has 1 entries for 2 states"),
        "{e}"
    );
}

/// The remaining refusals of a checkpoint: an unknown format, a model config out of range, a
/// non-finite weight, and a tensor the model does not have.
#[test]
fn checkpoints_with_bad_contents_are_refused() {
    let f = fixture(GraphConfig::default());
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let (weights, json) = f.save(&policy, None);
    let err = |weights: &[u8], json: &str| {
        Checkpoint::from_bytes(weights, json, &f.layout, &f.actions)
            .err()
            .unwrap()
            .to_string()
    };
    assert!(
        err(&weights, &json.replace("gasp-policy/2", "gasp-policy/9"))
            .contains("unknown checkpoint format `gasp-policy/9`")
    );
    assert!(
        err(&weights, &json.replace("\"hidden\": 6", "\"hidden\": 0"))
            .contains("invalid model in the checkpoint description: model config: hidden must be")
    );

    let mut poisoned = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let id = poisoned.params.get("value.b_1").unwrap();
    poisoned.params.value_mut(id)[0] = f32::NAN;
    let (bad, _) = f.save(&poisoned, None);
    assert_eq!(
        err(&bad, &json),
        "tensor `value.b_1`: holds a NaN or an infinity"
    );

    let mut extra = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    extra
        .params
        .add("stray", crate::nn::Matrix::zeros(1, 1))
        .unwrap();
    let (more, _) = f.save(&extra, None);
    assert_eq!(
        err(&more, &json),
        "tensor `stray`: is not a parameter of this model"
    );
}

/// The layouts of the drone domains the shape tests run on: droneworld_simple with and
/// without its sidecar and without goal features, and droneworld_scan (whose actions have
/// other arities).
fn layouts() -> Vec<(FeatureLayout, ActionLayout)> {
    use crate::graph::fixtures::{SCAN, SCAN_SIDECAR};
    let mut out = Vec::new();
    for (pddl, sidecar) in [(SIMPLE, SIMPLE_SIDECAR), (SCAN, SCAN_SIDECAR)] {
        let domain = load_domain(&Source::new("d.pddl", pddl)).unwrap();
        let spatial = SpatialConfig::parse(&Source::new("d.toml", sidecar), &domain).unwrap();
        let actions = ActionLayout::new(&domain);
        for (spatial, goal_aware) in [(Some(spatial.clone()), true), (Some(spatial), false)] {
            let config = GraphConfig {
                mode: GraphMode::Sparse,
                goal_aware,
                spatial: SpatialScale::Side,
            };
            out.push((
                FeatureLayout::new(&domain, None, spatial, config),
                actions.clone(),
            ));
        }
        out.push((
            FeatureLayout::new(&domain, None, None, GraphConfig::default()),
            actions,
        ));
    }
    out
}

#[test]
fn parameter_shapes_and_bytes_are_the_policys() {
    let configs = [
        small(Activation::Relu),
        small(Activation::Tanh),
        ModelConfig {
            node_messages: NodeMessages::Incoming,
            global_aggregation: Aggregation::Sum,
            ..small(Activation::Relu)
        },
        ModelConfig {
            hidden: 3,
            blocks: 1,
            mlp_layers: 1,
            ..small(Activation::Relu)
        },
        ModelConfig {
            hidden: 5,
            blocks: 3,
            mlp_layers: 4,
            ..small(Activation::Tanh)
        },
    ];
    for (layout, actions) in layouts() {
        let widths = InputWidths::of(&layout, &actions);
        for config in configs {
            let policy = Policy::new(config, &layout, &actions).unwrap();
            let real: Vec<ParamShape> = policy
                .params
                .ids()
                .map(|id| {
                    let (rows, cols) = policy.params.value(id).shape();
                    ParamShape {
                        name: policy.params.name(id).to_string(),
                        rows,
                        cols,
                    }
                })
                .collect();
            assert_eq!(config.parameter_shapes(widths).unwrap(), real);
            assert_eq!(
                config.parameter_bytes(widths).unwrap(),
                policy.params.bytes() as u64
            );
        }
    }
}

#[test]
fn the_largest_model_is_measured_without_being_built() {
    let f = fixture(GraphConfig::default());
    let widths = InputWidths::of(&f.layout, &f.actions);
    let largest = ModelConfig {
        hidden: ModelConfig::MAX_HIDDEN,
        blocks: ModelConfig::MAX_DEPTH,
        mlp_layers: ModelConfig::MAX_DEPTH,
        ..ModelConfig::default()
    };
    let h = ModelConfig::MAX_HIDDEN as u64;
    let square_layers = largest
        .parameter_shapes(widths)
        .unwrap()
        .iter()
        .filter(|s| (s.rows, s.cols) == (h as usize, h as usize))
        .count() as u64;
    assert!(square_layers > 64 * 63 * 3, "{square_layers}");
    assert!(largest.parameter_bytes(widths).unwrap() > square_layers * h * h * 4);
    let e = ModelConfig {
        hidden: 0,
        ..largest
    }
    .parameter_bytes(widths)
    .unwrap_err();
    assert!(e.to_string().contains("hidden must be between 1"), "{e}");
}

/// Without a domain a checkpoint's weights are still checked against its description, and
/// each error says which of the two files it is about.
#[test]
fn a_checkpoint_is_checked_without_its_domain() {
    let f = fixture(GraphConfig::default());
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let (weights, json) = f.save(&policy, None);
    let summary = Checkpoint::inspect(&weights, &json).unwrap();
    assert_eq!(summary.meta.model, policy.config);
    assert_eq!(summary.tensors.len(), policy.params.len());
    assert_eq!(summary.parameters(), policy.params.scalar_count() as u64);

    let err = |weights: &[u8], json: &str| {
        let e = Checkpoint::inspect(weights, json).unwrap_err();
        (e.part(), e.to_string())
    };
    use CheckpointPart::{Description, Weights};
    let truncated = err(&weights[..weights.len() / 2], &json);
    assert_eq!(
        truncated,
        (
            Weights,
            "invalid weights file: its length does not match the tensors its header lists \
             (truncated, or bytes added at the end)"
                .to_string()
        )
    );
    assert_eq!(
        err(&[], &json).1,
        "invalid weights file: it is shorter than the 8 bytes that give its header's length"
    );
    assert!(err(b"not a safetensors file", &json)
        .1
        .contains("header length beyond the 100 MB"));
    assert!(err(&weights[..20], &json)
        .1
        .contains("its header runs past the end of the file"));

    let wider = json.replace("\"hidden\": 6", "\"hidden\": 65536");
    assert_eq!(
        err(&weights, &wider),
        (
            Weights,
            "tensor `block0.edge.w_edge`: expected F32 [65536, 6], found F32 [6, 6]".to_string()
        )
    );
    let mut names: serde_json::Value = serde_json::from_str(&json).unwrap();
    names["features"]["edge"].as_array_mut().unwrap().pop();
    assert_eq!(
        err(&weights, &names.to_string()),
        (
            Weights,
            "tensor `block0.edge.w_edge`: expected F32 [6, 5], found F32 [6, 6]".to_string()
        )
    );
    let (part, message) = err(&weights, &json[..json.len() / 2]);
    assert_eq!(part, Description);
    assert!(
        message.starts_with("invalid checkpoint description: EOF"),
        "{message}"
    );
    let zero = json.replace("\"blocks\": 2", "\"blocks\": 0");
    assert_eq!(err(&weights, &zero).0, Description);

    let mut extra = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    extra
        .params
        .add("action.w_arg4", crate::nn::Matrix::zeros(6, 6))
        .unwrap();
    let (more, _) = f.save(&extra, None);
    assert_eq!(
        err(&more, &json),
        (
            Weights,
            "tensor `action.w_arg4`: is not a parameter of this model".to_string()
        )
    );
    let mut poisoned = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let id = poisoned.params.get("block1.node.b_0").unwrap();
    poisoned.params.value_mut(id)[2] = f32::INFINITY;
    let (bad, _) = f.save(&poisoned, None);
    assert_eq!(
        err(&bad, &json).1,
        "tensor `block1.node.b_0`: holds a NaN or an infinity"
    );
}

/// The size of a chunk's batch, as the estimates read it.
fn size_of(chunk: &Chunk) -> BatchSize {
    BatchSize {
        graphs: chunk.batch.graphs,
        nodes: chunk.batch.nodes,
        edges: chunk.batch.edges,
        actions: chunk.actions.actions,
    }
}

/// The estimates are exact on droneworld_simple, whose actions all have the largest arity:
/// the bytes of a batch and its actions, and of a forward pass's tape, sparse and full, for
/// every activation, kind of node message and aggregation, and several depths. An inference
/// pass's workspace holds no more than the tape.
#[test]
fn batch_and_forward_bytes_are_the_allocated_ones() {
    let configs = [
        small(Activation::Relu),
        small(Activation::Tanh),
        ModelConfig {
            node_messages: NodeMessages::Incoming,
            global_aggregation: Aggregation::Sum,
            ..small(Activation::Tanh)
        },
        ModelConfig {
            hidden: 3,
            blocks: 1,
            mlp_layers: 1,
            ..small(Activation::Relu)
        },
        ModelConfig {
            hidden: 5,
            blocks: 3,
            mlp_layers: 4,
            node_messages: NodeMessages::Incoming,
            ..small(Activation::Relu)
        },
    ];
    for mode in [GraphMode::Sparse, GraphMode::Full] {
        let f = fixture(GraphConfig {
            mode,
            goal_aware: true,
            spatial: SpatialScale::Side,
        });
        let widths = InputWidths::of(&f.layout, &f.actions);
        let s = states(&f, 3);
        let chunk = chunks(&f, &s, 3).remove(0);
        let (b, a) = (&chunk.batch, &chunk.actions);
        let words = b.node_x.len()
            + b.edge_x.len()
            + b.global_x.len()
            + b.src.len()
            + b.dst.len()
            + b.node_graph.len()
            + b.edge_graph.len()
            + b.node_offsets.capacity()
            + a.state.len()
            + a.x.len()
            + a.args.iter().map(|(k, n)| k.len() + n.len()).sum::<usize>();
        let size = size_of(&chunk);
        assert_eq!(size.graphs, 3);
        assert_eq!(
            size.batch_bytes(&f.layout, &f.actions),
            4 * words as u64,
            "{mode:?}"
        );
        for config in configs {
            let policy = Policy::new(config, &f.layout, &f.actions).unwrap();
            let mut tape = Tape::new(&policy.params);
            policy.forward(&mut tape, b, a).unwrap();
            assert_eq!(
                config.forward_bytes(widths, size),
                tape.bytes() as u64,
                "{mode:?} {config:?}"
            );
            let mut ws = Workspace::new();
            policy.infer(&mut ws, b, a).unwrap();
            assert!(
                ws.bytes() as u64 <= config.infer_bytes(widths, size),
                "{mode:?} {config:?}"
            );
        }
    }
}

/// droneworld_scan on a grid of [`scan_grid`]: its layout, task and problem graph.
struct Scan {
    layout: FeatureLayout,
    actions: ActionLayout,
    task: Task,
    graph: ProblemGraph,
}

fn scan(width: usize) -> Scan {
    use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR};
    let domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", scan_grid(width))).unwrap();
    let spatial = SpatialConfig::parse(&Source::new("d.toml", SCAN_SIDECAR), &domain).unwrap();
    let layout = FeatureLayout::new(&domain, None, Some(spatial), GraphConfig::default());
    let graph = ProblemGraph::new(&layout, &domain, &problem).unwrap();
    Scan {
        actions: ActionLayout::new(&domain),
        task: Task::ground(&domain, &problem),
        layout,
        graph,
    }
}

impl Scan {
    fn applicable(&self, state: &[u64]) -> Vec<ActionId> {
        let mut out = Vec::new();
        self.task.applicable(state, &mut out);
        out
    }

    /// The successor by the applicable action whose schema's name ends with `suffix`.
    fn successor(&self, state: &[u64], suffix: &str) -> Vec<u64> {
        let names = &self.task.names.schemas;
        let schemas = &self.task.actions.schema;
        let a = *self
            .applicable(state)
            .iter()
            .find(|&&a| names[schemas[a as usize] as usize].ends_with(suffix))
            .unwrap();
        let mut next = state.to_vec();
        self.task.apply(state, a, &mut next);
        next
    }

    /// The state's value and its policy over its applicable actions (in their order).
    fn evaluate(&self, policy: &Policy, state: &[u64]) -> (f32, Vec<f32>) {
        let g = self.graph.encode(&self.layout, self.task.true_atoms(state));
        let refs: Vec<ActionRef> = self
            .applicable(state)
            .iter()
            .map(|&a| ActionRef::of_task(&self.task, a))
            .collect();
        let batch = Batch::new(&[&g], self.layout.widths());
        let actions = ActionBatch::new(&self.actions, &batch, &[&refs]);
        let mut tape = Tape::new(&policy.params);
        let out = policy.forward(&mut tape, &batch, &actions).unwrap();
        let pi = tape.value(out.log_probs).iter().map(|x| x.exp()).collect();
        (tape.value(out.values)[(0, 0)], pi)
    }
}

/// On a 100x100 grid an untrained policy's value and probabilities change with a one-cell
/// move of the drone and with its heading, by a thousand float32 roundings of their size or
/// more (reading only the mean global they changed by a few roundings for a move and not at
/// all for a turn).
#[test]
fn value_and_policy_respond_to_a_move_and_a_turn_at_100x100() {
    let s = scan(100);
    let start = s.task.init.clone();
    let moved = s.successor(&start, "forward");
    let left = s.successor(&start, "turn-left");
    let right = s.successor(&start, "turn-right");
    let floor = |a: f32, b: f32| 1e3 * f32::EPSILON * a.abs().max(b.abs());
    let pairs = [
        ("a move", &start, &moved),
        ("a turn", &start, &right),
        ("the other turn", &left, &right),
    ];
    for seed in 0..3 {
        let policy = Policy::new(
            ModelConfig {
                hidden: 16,
                seed,
                ..small(Activation::Relu)
            },
            &s.layout,
            &s.actions,
        )
        .unwrap();
        for (what, a, b) in pairs {
            let ((va, pa), (vb, pb)) = (s.evaluate(&policy, a), s.evaluate(&policy, b));
            assert!(
                (va - vb).abs() > floor(va, vb),
                "{seed} {what}: V {va} and {vb}"
            );
            assert_eq!(pa.len(), pb.len(), "{what}");
            let (dpi, pmax) = pa.iter().zip(&pb).fold((0f32, 0f32), |(d, m), (x, y)| {
                ((x - y).abs().max(d), x.max(*y).max(m))
            });
            assert!(
                dpi > floor(pmax, pmax),
                "{seed} {what}: pi {pa:?} and {pb:?}"
            );
        }
    }
}

/// A batch whose graph has fewer nodes than the domain has constants is refused.
#[test]
fn a_graph_without_the_constants_is_refused() {
    let s = scan(3);
    let policy = Policy::new(small(Activation::Relu), &s.layout, &s.actions).unwrap();
    let mut g = s.graph.encode(&s.layout, s.task.true_atoms(&s.task.init));
    g.nodes = 4;
    g.node_x.truncate(4 * s.layout.node_width);
    g.src.clear();
    g.dst.clear();
    g.edge_x.clear();
    let batch = Batch::new(&[&g], s.layout.widths());
    let actions = ActionBatch::new(&s.actions, &batch, &[&[]]);
    let mut tape = Tape::new(&policy.params);
    let e = policy.forward(&mut tape, &batch, &actions).err().unwrap();
    assert_eq!(
        e.to_string(),
        "policy input: graph 0 has 4 nodes, fewer than the domain's 5 constants"
    );
}

/// The untrained policy is near uniform over the actions of every state, and the PPO
/// gradient at initialization is moderate.
#[test]
fn the_untrained_policy_is_near_uniform() {
    let s = scan(5);
    let start = s.task.init.clone();
    let moved = s.successor(&start, "forward");
    let turned = s.successor(&start, "turn-left");
    let f = fixture(GraphConfig::default());
    let walk = states(&f, 6);
    for seed in 0..3 {
        let config = ModelConfig {
            hidden: 64,
            seed,
            ..ModelConfig::default()
        };
        let policy = Policy::new(config, &s.layout, &s.actions).unwrap();
        for state in [&start, &moved, &turned] {
            let (_, pi) = s.evaluate(&policy, state);
            let uniform = 1.0 / pi.len() as f32;
            assert!(pi.iter().all(|p| (p - uniform).abs() < 0.01), "{pi:?}");
        }
        let policy = Policy::new(config, &f.layout, &f.actions).unwrap();
        let (grads, _) = gradient(&policy, &chunks(&f, &walk, 3), &PpoConfig::default()).unwrap();
        assert!(grads.global_norm() < 20.0, "{}", grads.global_norm());
    }
}

/// A PPO step clips the gradient to its global norm before Adam applies it, and refuses a
/// norm bound that is not a positive number before changing anything.
#[test]
fn a_ppo_step_clips_the_gradient_to_its_global_norm() {
    let f = fixture(GraphConfig::default());
    let s = states(&f, 4);
    let c = chunks(&f, &s, 2);
    let config = PpoConfig {
        max_grad_norm: Some(0.05),
        ..PpoConfig::default()
    };
    let new = || Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let run = |config: &PpoConfig, manual: bool| {
        let mut policy = new();
        let mut adam = Adam::new(AdamConfig::default(), &policy.params);
        let mut norms = Vec::new();
        for _ in 0..3 {
            let (mut grads, _) = gradient(&policy, &c, config).unwrap();
            if manual {
                norms.push(grads.clip_global_norm(0.05));
                adam.step(&mut policy.params, &grads).unwrap();
            } else {
                norms.push(step(&mut policy, &mut adam, grads, config).unwrap());
            }
        }
        (policy, norms)
    };
    let (stepped, norms) = run(&config, false);
    let (manual, manual_norms) = run(&config, true);
    assert_eq!(norms, manual_norms);
    assert!(norms.iter().all(|&n| n > 0.5), "{norms:?}");
    let (unclipped, _) = run(
        &PpoConfig {
            max_grad_norm: None,
            ..config
        },
        false,
    );
    let bits = |p: &Policy| -> Vec<u32> {
        p.params
            .ids()
            .flat_map(|id| {
                p.params
                    .value(id)
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    assert_eq!(bits(&stepped), bits(&manual));
    assert_ne!(bits(&stepped), bits(&unclipped));

    let mut policy = new();
    let before = bits(&policy);
    let mut adam = Adam::new(AdamConfig::default(), &policy.params);
    for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let (grads, _) = gradient(&policy, &c, &config).unwrap();
        let e = step(
            &mut policy,
            &mut adam,
            grads,
            &PpoConfig {
                max_grad_norm: Some(bad),
                ..config
            },
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("max_grad_norm must be a positive number"),
            "{e}"
        );
    }
    assert_eq!(bits(&policy), before);
    assert_eq!(adam.state().0, 0);
}

/// Only the first block's edge and node updates read the global.
#[test]
fn only_the_first_block_reads_the_global_in_its_edges_and_nodes() {
    let f = fixture(GraphConfig::default());
    let policy = Policy::new(
        ModelConfig {
            blocks: 3,
            ..small(Activation::Relu)
        },
        &f.layout,
        &f.actions,
    )
    .unwrap();
    let has = |name: &str| policy.params.get(name).is_some();
    for part in ["edge", "node"] {
        assert!(has(&format!("block0.{part}.w_global")));
        for block in [1, 2] {
            assert!(
                !has(&format!("block{block}.{part}.w_global")),
                "{block} {part}"
            );
        }
    }
    assert!((0..3).all(|b| has(&format!("block{b}.global.w_global"))));
}

/// The estimate is exact for a domain with constants too, when every action has the largest
/// arity.
#[test]
fn forward_bytes_count_the_constants_readout() {
    let s = scan(3);
    let widths = InputWidths::of(&s.layout, &s.actions);
    assert_eq!(widths.constants, 5);
    let g = s.graph.encode(&s.layout, s.task.true_atoms(&s.task.init));
    let batch = Batch::new(&[&g, &g], s.layout.widths());
    let scan_schema = s
        .task
        .names
        .schemas
        .iter()
        .position(|n| n.starts_with("scan"))
        .unwrap();
    let a = [ActionRef {
        schema: scan_schema,
        args: vec![5, 6, 7],
    }];
    let actions = ActionBatch::new(&s.actions, &batch, &[&a, &a[..0]]);
    let size = BatchSize {
        graphs: 2,
        nodes: batch.nodes,
        edges: batch.edges,
        actions: 1,
    };
    for config in [small(Activation::Relu), small(Activation::Tanh)] {
        let policy = Policy::new(config, &s.layout, &s.actions).unwrap();
        let mut tape = Tape::new(&policy.params);
        policy.forward(&mut tape, &batch, &actions).unwrap();
        assert_eq!(config.forward_bytes(widths, size), tape.bytes() as u64);
    }
}

/// The batch of `states` and their actions.
fn batch_of(f: &Fixture, states: &[(crate::graph::Graph, Vec<ActionRef>)]) -> (Batch, ActionBatch) {
    let graphs: Vec<_> = states.iter().map(|s| &s.0).collect();
    let lists: Vec<&[ActionRef]> = states.iter().map(|s| s.1.as_slice()).collect();
    let batch = Batch::new(&graphs, f.layout.widths());
    let actions = ActionBatch::new(&f.actions, &batch, &lists);
    (batch, actions)
}

/// The log-probabilities and values of an inference pass, copied out of its workspace.
fn infer(
    policy: &Policy,
    ws: &mut Workspace,
    (batch, actions): &(Batch, ActionBatch),
) -> (Vec<f32>, Vec<f32>) {
    let out = policy.infer(ws, batch, actions).unwrap();
    (out.log_probs.to_vec(), out.values.to_vec())
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The inference pass computes the tape's forward pass within float32 rounding: on batches of
/// several states of both drone domains and of blocksworld, for both activations, both kinds
/// of node messages, both aggregations and several depths. A workspace reused across batches
/// of other shapes (the largest first, then smaller, then larger again) gives what a fresh
/// one gives, bit for bit.
#[test]
fn inference_computes_the_forward_pass() {
    let configs = [
        small(Activation::Relu),
        small(Activation::Tanh),
        ModelConfig {
            node_messages: NodeMessages::Incoming,
            global_aggregation: Aggregation::Sum,
            ..small(Activation::Tanh)
        },
        ModelConfig {
            hidden: 3,
            blocks: 1,
            mlp_layers: 1,
            ..small(Activation::Relu)
        },
        ModelConfig {
            hidden: 16,
            blocks: 3,
            mlp_layers: 3,
            ..small(Activation::Relu)
        },
        ModelConfig {
            heads: Heads::Local,
            ..small(Activation::Relu)
        },
    ];
    let close = |a: &[f32], b: &[f32]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= 1e-5 * x.abs().max(y.abs()).max(1.0))
    };
    for f in [
        fixture(GraphConfig::default()),
        scan_fixture(),
        blocks_fixture(),
    ] {
        let s = states(&f, 7);
        let batches = [
            batch_of(&f, &s),
            batch_of(&f, &s[2..4]),
            batch_of(&f, &s[5..6]),
            batch_of(&f, &s[1..6]),
        ];
        for config in configs {
            let policy = Policy::new(config, &f.layout, &f.actions).unwrap();
            let mut reused = Workspace::new();
            for b in &batches {
                let mut tape = Tape::new(&policy.params);
                let out = policy.forward(&mut tape, &b.0, &b.1).unwrap();
                let (log_probs, values) = (tape.value(out.log_probs), tape.value(out.values));
                let fresh = infer(&policy, &mut Workspace::new(), b);
                let again = infer(&policy, &mut reused, b);
                let case = format!("{} {config:?} {} graphs", f.domain.name, b.0.graphs);
                assert!(close(&fresh.0, log_probs.as_slice()), "{case}: log-probs");
                assert!(close(&fresh.1, values.as_slice()), "{case}: values");
                assert_eq!(bits(&fresh.0), bits(&again.0), "{case}");
                assert_eq!(bits(&fresh.1), bits(&again.1), "{case}");
            }
        }
    }
}

/// A state's log-probabilities and value are the same, bit for bit, whether it is inferred
/// alone or in a batch of other states.
#[test]
fn a_state_infers_the_same_alone_and_in_a_batch() {
    for f in [
        fixture(GraphConfig::default()),
        scan_fixture(),
        blocks_fixture(),
    ] {
        let s = states(&f, 6);
        let config = ModelConfig {
            hidden: 32,
            ..small(Activation::Relu)
        };
        let policy = Policy::new(config, &f.layout, &f.actions).unwrap();
        let (log_probs, values) = infer(&policy, &mut Workspace::new(), &batch_of(&f, &s));
        let mut first = 0;
        for (i, state) in s.iter().enumerate() {
            let alone = infer(&policy, &mut Workspace::new(), &batch_of(&f, &s[i..=i]));
            let n = state.1.len();
            assert_eq!(
                bits(&alone.0),
                bits(&log_probs[first..first + n]),
                "state {i}"
            );
            assert_eq!(bits(&alone.1), bits(&values[i..=i]), "state {i}");
            first += n;
        }
    }
}

/// Inference refuses what the tape's forward pass refuses, with the same errors, and an index
/// out of range in the batch.
#[test]
fn inference_refuses_inconsistent_batches() {
    let f = fixture(GraphConfig::default());
    let plain = fixture(GraphConfig {
        goal_aware: false,
        ..GraphConfig::default()
    });
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let mut ws = Workspace::new();
    let other = batch_of(&plain, &states(&plain, 2));
    let e = policy.infer(&mut ws, &other.0, &other.1).err().unwrap();
    let mut tape = Tape::new(&policy.params);
    let tape_error = policy.forward(&mut tape, &other.0, &other.1).err().unwrap();
    assert_eq!(e, tape_error);

    let (mut batch, actions) = batch_of(&f, &states(&f, 2));
    let mut src = batch.src.to_vec();
    src[1] = batch.nodes as u32;
    batch.src = src.into();
    let e = policy.infer(&mut ws, &batch, &actions).err().unwrap();
    assert_eq!(
        e.to_string(),
        format!("policy input: index {0} out of range 0..{0}", batch.nodes)
    );

    let s = scan(3);
    let policy = Policy::new(small(Activation::Relu), &s.layout, &s.actions).unwrap();
    let mut g = s.graph.encode(&s.layout, s.task.true_atoms(&s.task.init));
    g.nodes = 4;
    g.node_x.truncate(4 * s.layout.node_width);
    g.src.clear();
    g.dst.clear();
    g.edge_x.clear();
    let batch = Batch::new(&[&g], s.layout.widths());
    let actions = ActionBatch::new(&s.actions, &batch, &[&[]]);
    let e = policy.infer(&mut ws, &batch, &actions).err().unwrap();
    assert_eq!(
        e.to_string(),
        "policy input: graph 0 has 4 nodes, fewer than the domain's 5 constants"
    );
}

/// A bit flipped anywhere in either file of a policy checkpoint is refused by `inspect` and
/// `from_bytes`; a description without a checksum (the shipped checkpoints') reads unchecked.
#[test]
fn a_flipped_bit_in_either_file_is_refused() {
    let f = fixture(GraphConfig::default());
    let policy = Policy::new(small(Activation::Relu), &f.layout, &f.actions).unwrap();
    let (weights, json) = f.save(&policy, None);
    let refused = |weights: &[u8], json: &str| {
        Checkpoint::inspect(weights, json).is_err()
            && Checkpoint::from_bytes(weights, json, &f.layout, &f.actions).is_err()
    };
    for at in 0..weights.len() * 8 {
        let mut damaged = weights.clone();
        damaged[at / 8] ^= 1 << (at % 8);
        assert!(refused(&damaged, &json), "bit {at} of the weights");
    }
    for at in 0..json.len() * 8 {
        let mut damaged = json.clone().into_bytes();
        damaged[at / 8] ^= 1 << (at % 8);
        if let Ok(damaged) = String::from_utf8(damaged) {
            assert!(refused(&weights, &damaged), "bit {at} of the description");
        }
    }
    let meta: CheckpointMeta = serde_json::from_str(&json).unwrap();
    let recorded = meta.checksum.unwrap();
    let unchecked = super::checksum::unsealed(&json, &recorded).unwrap();
    assert!(Checkpoint::inspect(&weights, &unchecked).is_ok());
    let mut damaged = weights.clone();
    let last = damaged.len() - 1;
    damaged[last] ^= 1;
    assert!(Checkpoint::inspect(&damaged, &unchecked).is_ok());
    assert_eq!(
        Checkpoint::inspect(&damaged, &json)
            .unwrap_err()
            .to_string(),
        format!(
            "the checksum it records ({recorded}) is not that of it and its weights file ({}): \
             one of the two is damaged, or was changed after it was written",
            super::checksum::crc32([&damaged[..], unchecked.as_bytes()])
        )
    );
}
