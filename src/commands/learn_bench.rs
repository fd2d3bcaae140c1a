//! `gasp bench memory` and `gasp bench forward`: the learning core's figures (the paper's
//! Table 1, and what GBFS-GNN pays per evaluated state).

use std::borrow::Cow;
use std::time::Instant;

use gasp_compiler::{Domain, GroundAtom, Problem, Source};
use gasp_runtime::graph::{
    ActionBatch, ActionLayout, ActionRef, Batch, BatchSize, FeatureLayout, GraphConfig, GraphMode,
    ProblemGraph,
};
use gasp_runtime::model::{Incremental, InputWidths, ModelConfig, Policy};
use gasp_runtime::nn::{NnError, SplitMix64, Tape, Workspace};
use gasp_runtime::rl::{gradient_chunks, gradient_with, Chunk, PpoConfig, PpoTargets};
use gasp_runtime::Task;
use serde_json::json;

use super::CommandOutcome;
use gasp_runtime::budget::Budget;

use crate::cli::{BenchForwardArgs, BenchMemoryArgs, RolloutDomain, GIB};
use gasp::files;
use gasp::generators::droneworld::{self, generate, DroneDomain, DroneworldConfig};
use gasp::Error;

/// One generated state: its problem, its true fluent atoms and its applicable actions.
struct Sample {
    problem: Problem,
    atoms: Vec<GroundAtom>,
    actions: Vec<ActionRef>,
}

/// The generated droneworld_simple problem of `width x width` and `seed`.
fn problem(width: usize, seed: u64) -> DroneworldConfig {
    DroneworldConfig {
        domain: DroneDomain::Simple,
        width,
        height: width,
        obstacles: 0.1,
        targets: 0,
        seed,
    }
}

/// The initial state of the generated problem of `config`.
fn sample(domain: &Domain, config: &DroneworldConfig) -> Result<Sample, Error> {
    let generated = generate(config)?;
    let source = Source::new(format!("{}.pddl", generated.name), generated.pddl);
    let problem = gasp_compiler::load_problem(domain, &source)?;
    let task = Task::ground(domain, &problem);
    let mut applicable = Vec::new();
    task.applicable(&task.init, &mut applicable);
    Ok(Sample {
        atoms: task.true_atoms(&task.init).cloned().collect(),
        actions: applicable
            .iter()
            .map(|&a| ActionRef::of_task(&task, a))
            .collect(),
        problem,
    })
}

/// Most moves applicable in a droneworld_simple state: one per direction.
const MOVES: usize = 4;

/// The size of a generated state of `config`, from the grid alone: its nodes are the cells
/// and the objects the domain adds (droneworld_simple's drone; droneworld_scan's drone,
/// headings and targets); a full graph has an edge per ordered pair, a sparse one at most an
/// edge per adjacency fact of the grid without obstacles plus the drone's position, its goal
/// and each target's cell; and at most [`MOVES`] actions apply in droneworld_simple, a move,
/// two turns and two scans per target in droneworld_scan. Grids [`generate`] would refuse
/// are refused here.
fn state_size(mode: GraphMode, config: &DroneworldConfig) -> Result<BatchSize, Error> {
    let cells = droneworld::validate(config)?;
    let (w, h) = (config.width, config.height);
    let (objects, located, actions) = match config.domain {
        DroneDomain::Simple => (1, 0, MOVES),
        DroneDomain::Scan => (5 + config.targets, config.targets, 3 + 2 * config.targets),
    };
    Ok(match mode {
        GraphMode::Full => BatchSize::full(cells + objects, actions)?,
        GraphMode::Sparse => BatchSize {
            graphs: 1,
            nodes: cells + objects,
            edges: 2 * (w * (h - 1) + h * (w - 1)) + 2 + located,
            actions,
        },
    })
}

/// A state size as the refusal describes it.
fn describe(mode: GraphMode, size: &BatchSize) -> String {
    let up_to = match mode {
        GraphMode::Full => "",
        GraphMode::Sparse => "up to ",
    };
    format!(
        "a {} graph of {} nodes and {up_to}{} edges",
        mode.name(),
        size.nodes,
        size.edges
    )
}

fn layout(domain: &Domain, which: DroneDomain, graph: GraphMode) -> Result<FeatureLayout, Error> {
    let spatial = gasp::builtin::sidecar(which, domain)?.config;
    Ok(gasp::engine::feature_layout(
        domain,
        Some(spatial),
        GraphConfig {
            mode: graph,
            ..GraphConfig::default()
        },
    ))
}

/// Bytes of a sparse problem graph's map from an edge's endpoints to its index, per edge: a
/// hash map entry of three `u32`s with its control byte and spare room.
const PAIR_BYTES: u64 = 16;

/// Forward + backward passes of the PPO loss on a generated batch, each as an update's
/// gradient step runs it ([`gradient_with`]): the batch cut into chunks of consecutive states
/// (at most `--chunk-states` states and `--chunk-edges` edges, training's by default), each chunk
/// encoded from its problems' graphs, its forward and backward pass run on one worker. The
/// problems' graphs are built before the timer, as training builds a problem's graph once for
/// all its states. The figures are the median pass's (`wall_s`, `states_per_s`) and the
/// first's (`first_s`, which also fills the allocator's and the page cache's pools).
///
/// When its estimated peak does not fit `budget` a line with `"fits": false` and exit 1,
/// before anything is generated. The estimate: the policy, the summed gradient and one
/// gradient per worker, the batch's problem graphs, and per worker a chunk's graphs, batch
/// and tape (forward values and their gradients), every state taken at the size
/// [`state_size`] bounds.
pub fn memory(args: BenchMemoryArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let setup = Instant::now();
    let domain = gasp::builtin::domain(DroneDomain::Simple)?;
    let layout = layout(&domain, DroneDomain::Simple, args.mode.mode())?;
    let action_layout = ActionLayout::new(&domain);
    let config = args.model.config();
    let inputs = InputWidths::of(&layout, &action_layout);
    let state = state_size(layout.config.mode, &problem(args.width, args.seed))?;
    let by_edges = args.chunk_edges / state.edges.max(1);
    let per_chunk = args.chunk_states.min(by_edges).clamp(1, args.batch);
    let threads = crate::limits::worker_threads(args.threads);
    let workers = threads.min(args.batch.div_ceil(per_chunk)) as u64;
    let chunk = state.times(per_chunk);
    let per_worker = chunk
        .graph_bytes(&layout)
        .saturating_add(chunk.batch_bytes(&layout, &action_layout))
        .saturating_add(config.forward_bytes(inputs, chunk).saturating_mul(2));
    let problem_graphs = state
        .graph_bytes(&layout)
        .saturating_add((state.edges as u64).saturating_mul(PAIR_BYTES))
        .saturating_mul(args.batch as u64);
    let estimated = config
        .parameter_bytes(inputs)?
        .saturating_mul(workers + 2)
        .saturating_add(problem_graphs)
        .saturating_add(per_worker.saturating_mul(workers));
    let fits = super::within_budget(estimated, &budget, || {
        format!(
            "a batch of {} states, each {}, in chunks of {per_chunk} run {workers} at a time",
            args.batch,
            describe(layout.config.mode, &state)
        )
    });
    if let Err(refusal) = fits {
        let line = json!({
            "mode": layout.config.mode.name(),
            "width": args.width,
            "batch": args.batch,
            "hidden": args.model.hidden,
            "blocks": args.model.blocks,
            "fits": false,
            "estimated_gb": estimated as f64 / GIB as f64,
        });
        crate::report::print(&format!("{line}\n"))?;
        eprintln!("bench memory: {refusal}");
        return Ok(CommandOutcome::Failure);
    }
    let samples = (0..args.batch as u64)
        .map(|i| sample(&domain, &problem(args.width, args.seed.wrapping_add(i))))
        .collect::<Result<Vec<_>, _>>()?;
    let graphs = samples
        .iter()
        .map(|s| ProblemGraph::new(&layout, &domain, &s.problem))
        .collect::<Result<Vec<_>, _>>()?;
    let sizes: Vec<(usize, usize)> = samples
        .iter()
        .zip(&graphs)
        .map(|(s, pg)| graph_size(&layout, s, pg))
        .collect();
    let nodes: usize = sizes.iter().map(|s| s.0).sum();
    let edges: usize = sizes.iter().map(|s| s.1).sum();
    let edges_of: Vec<usize> = sizes.iter().map(|s| s.1).collect();
    let ranges = gradient_chunks(&edges_of, args.chunk_edges, args.chunk_states);
    let threads = threads.min(ranges.len());
    let mut line = json!({
        "mode": layout.config.mode.name(),
        "width": args.width,
        "batch": args.batch,
        "hidden": args.model.hidden,
        "blocks": args.model.blocks,
        "nodes": nodes,
        "edges": edges,
        "chunks": ranges.len(),
        "threads": threads,
        "repeats": args.repeats,
        "fits": true,
        "estimated_gb": estimated as f64 / GIB as f64,
    });
    let policy = Policy::new(config, &layout, &action_layout)?;
    let setup_s = setup.elapsed().as_secs_f64();
    let widths = layout.widths();
    let encode = |range: &std::ops::Range<usize>| -> Result<Cow<Chunk>, NnError> {
        let part = &samples[range.clone()];
        let graphs: Vec<_> = part
            .iter()
            .zip(&graphs[range.clone()])
            .map(|(s, pg)| pg.encode(&layout, &s.atoms))
            .collect();
        let refs: Vec<&_> = graphs.iter().collect();
        let batch = Batch::new(&refs, widths);
        let lists: Vec<&[ActionRef]> = part.iter().map(|s| s.actions.as_slice()).collect();
        let actions = ActionBatch::new(&action_layout, &batch, &lists);
        let mut targets = PpoTargets::default();
        let mut first = 0u32;
        for (k, s) in part.iter().enumerate() {
            let n = s.actions.len().max(1);
            targets.taken.push(first);
            targets.old_log_prob.push(-(n as f32).ln());
            targets.advantage.push(if (range.start + k) % 2 == 0 {
                1.0
            } else {
                -1.0
            });
            targets.returns.push(0.5);
            first += s.actions.len() as u32;
        }
        Ok(Cow::Owned(Chunk {
            batch,
            actions,
            targets,
        }))
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Usage(format!("--threads: {e}")))?;
    let mut passes = Vec::with_capacity(args.repeats);
    let mut result = None;
    for _ in 0..args.repeats {
        let t = Instant::now();
        let pass =
            pool.install(|| gradient_with(&policy, &ranges, encode, &PpoConfig::default()))?;
        passes.push(t.elapsed().as_secs_f64());
        result = Some(pass);
    }
    let (grads, report) = result.expect("at least one pass");
    let first_s = passes[0];
    passes.sort_by(f64::total_cmp);
    let wall_s = passes[passes.len() / 2];
    line["wall_s"] = json!(wall_s);
    line["first_s"] = json!(first_s);
    line["states_per_s"] = json!(args.batch as f64 / wall_s);
    line["setup_s"] = json!(setup_s);
    line["loss"] = json!(report.loss / args.batch as f64);
    line["grad_norm"] = json!(grads.global_norm());
    line["params"] = json!(policy.params.scalar_count());
    line["forward_tape_mb"] = json!(report.peak_tape_bytes as f64 / f64::from(1u32 << 20));
    line["peak_rss_mb"] = json!(files::peak_rss_mb());
    crate::report::print(&format!("{line}\n"))?;
    Ok(CommandOutcome::Success)
}

/// A state's node and edge count; in full mode without encoding it (`n^2` edges).
fn graph_size(layout: &FeatureLayout, s: &Sample, pg: &ProblemGraph) -> (usize, usize) {
    let n = s.problem.objects.len();
    if layout.config.mode == GraphMode::Full {
        return (n, n * n);
    }
    (n, pg.encode(layout, &s.atoms).edges())
}

/// One state's encoding, forward pass and inference pass, timed (the inference pass's
/// median is of a warm workspace: the first repetition fills it); then the successors of the
/// states of a random walk of `--walk` steps (every applicable action's, as a best-first
/// search evaluates the children of the state it expands), each evaluated by an inference
/// pass and, in a second run over the same states, by an [`Incremental`] evaluator moved from
/// the state before it, timed per state and compared. Refused before anything is generated
/// when its estimated peak does not fit `budget`: the policy, the problem's graph and the
/// state's, their batch, the forward pass's tape, the inference pass's workspace (at most
/// [`ModelConfig::infer_bytes`]), and the incremental evaluator's latents, workspace and graph
/// (as large again), the state taken at the size [`state_size`] bounds.
pub fn forward(args: BenchForwardArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let which = match args.domain {
        RolloutDomain::DroneworldSimple => DroneDomain::Simple,
        RolloutDomain::DroneworldScan => DroneDomain::Scan,
    };
    let domain = gasp::builtin::domain(which)?;
    let layout = layout(&domain, which, args.mode.mode())?;
    let action_layout = ActionLayout::new(&domain);
    let config = ModelConfig {
        hidden: args.hidden,
        blocks: args.blocks,
        mlp_layers: args.mlp_layers,
        ..ModelConfig::default()
    };
    let inputs = InputWidths::of(&layout, &action_layout);
    let generated = DroneworldConfig {
        domain: which,
        targets: match which {
            DroneDomain::Simple => 0,
            DroneDomain::Scan => args.targets,
        },
        ..problem(args.width, args.seed)
    };
    let state = state_size(layout.config.mode, &generated)?;
    let estimated = config
        .parameter_bytes(inputs)?
        .saturating_add(state.graph_bytes(&layout).saturating_mul(3))
        .saturating_add(state.batch_bytes(&layout, &action_layout))
        .saturating_add(config.forward_bytes(inputs, state))
        .saturating_add(config.infer_bytes(inputs, state).saturating_mul(3));
    super::within_budget(estimated, &budget, || describe(layout.config.mode, &state))?;
    let s = sample(&domain, &generated)?;
    let policy = Policy::new(config, &layout, &action_layout)?;
    let t = Instant::now();
    let pg = ProblemGraph::new(&layout, &domain, &s.problem)?;
    let problem_ms = t.elapsed().as_secs_f64() * 1e3;
    let widths = layout.widths();
    let mut encode_ms = Vec::new();
    let mut forward_ms = Vec::new();
    let mut infer_ms = Vec::new();
    let mut workspace = Workspace::new();
    let mut nodes_edges = (0, 0);
    for _ in 0..args.repeats {
        let t = Instant::now();
        let g = pg.encode(&layout, &s.atoms);
        let batch = Batch::new(&[&g], widths);
        let actions = ActionBatch::new(&action_layout, &batch, &[s.actions.as_slice()]);
        encode_ms.push(t.elapsed().as_secs_f64() * 1e3);
        nodes_edges = (g.nodes, g.edges());
        let t = Instant::now();
        let mut tape = Tape::new(&policy.params);
        let out = policy.forward(&mut tape, &batch, &actions)?;
        std::hint::black_box(tape.value(out.log_probs));
        forward_ms.push(t.elapsed().as_secs_f64() * 1e3);
        drop(tape);
        let t = Instant::now();
        let out = policy.infer(&mut workspace, &batch, &actions)?;
        std::hint::black_box(out.log_probs);
        infer_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let mut line = json!({
        "domain": domain.name,
        "mode": layout.config.mode.name(),
        "width": args.width,
        "hidden": args.hidden,
        "nodes": nodes_edges.0,
        "edges": nodes_edges.1,
        "actions": s.actions.len(),
        "repeats": args.repeats,
        "estimated_gb": estimated as f64 / GIB as f64,
        "problem_graph_ms": problem_ms,
        "encode_ms": median(&mut encode_ms),
        "forward_ms": median(&mut forward_ms),
        "infer_ms": median(&mut infer_ms),
        "workspace_mb": workspace.bytes() as f64 / MIB,
    });
    if args.walk > 0 {
        let walk = walk(&domain, &s.problem, args.walk, args.seed);
        let graph = |state: &[u64]| pg.encode(&layout, walk.task.true_atoms(state));
        let refs = |state: &[u64]| {
            let mut applicable = Vec::new();
            walk.task.applicable(state, &mut applicable);
            applicable
                .iter()
                .map(|&a| ActionRef::of_task(&walk.task, a))
                .collect::<Vec<_>>()
        };
        let (mut encode_ms, mut full_ms, mut incremental_ms) = (Vec::new(), Vec::new(), Vec::new());
        let mut expected = Vec::with_capacity(walk.states.len());
        for state in &walk.states {
            let refs = refs(state);
            let t = Instant::now();
            let g = graph(state);
            encode_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let batch = Batch::new(&[&g], widths);
            let actions = ActionBatch::new(&action_layout, &batch, &[refs.as_slice()]);
            let out = policy.infer(&mut workspace, &batch, &actions)?;
            expected.push([out.log_probs, out.values].concat());
            full_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let mut incremental = Incremental::new(&policy, &pg);
        let mut difference = 0f32;
        for (state, expected) in walk.states.iter().zip(&expected) {
            let refs = refs(state);
            let g = graph(state);
            let t = Instant::now();
            let actions = ActionBatch::single(&action_layout, &refs);
            let out = incremental.evaluate(g, &actions)?;
            incremental_ms.push(t.elapsed().as_secs_f64() * 1e3);
            for (a, b) in out.log_probs.iter().chain(out.values).zip(expected) {
                difference = difference.max((a - b).abs() / a.abs().max(b.abs()).max(1.0));
            }
        }
        let stats = incremental.stats();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        line["walk"] = json!({
            "steps": args.walk,
            "states": walk.states.len(),
            "encode_ms": median(&mut encode_ms),
            "full_ms": median(&mut full_ms),
            "full_mean_ms": mean(&full_ms),
            "incremental_ms": median(&mut incremental_ms),
            "incremental_mean_ms": mean(&incremental_ms),
            "fallbacks": {
                "first": stats.fallbacks.first,
                "global": stats.fallbacks.global,
                "wide": stats.fallbacks.wide,
            },
            "recomputed_nodes": stats.nodes,
            "recomputed_edges": stats.edges,
            "max_relative_difference": difference,
            "incremental_mb": incremental.bytes() as f64 / MIB,
        });
    }
    line["peak_rss_mb"] = json!(files::peak_rss_mb());
    crate::report::print(&format!("{line}\n"))?;
    Ok(CommandOutcome::Success)
}

const MIB: f64 = (1u64 << 20) as f64;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// A problem's grounded task and the states a best-first search would evaluate along a walk:
/// the successors of each state of the walk, each state of the walk one of its predecessor's
/// successors, drawn from the stream of `seed`.
struct Walk {
    task: Task,
    states: Vec<Vec<u64>>,
}

fn walk(domain: &Domain, problem: &Problem, steps: usize, seed: u64) -> Walk {
    let task = Task::ground(domain, problem);
    let mut rng = SplitMix64::new(seed);
    let mut state = task.init.clone();
    let mut states = Vec::new();
    let mut applicable = Vec::new();
    for _ in 0..steps {
        applicable.clear();
        task.applicable(&state, &mut applicable);
        if applicable.is_empty() {
            break;
        }
        let first = states.len();
        for &a in &applicable {
            let mut next = state.clone();
            task.apply(&state, a, &mut next);
            states.push(next);
        }
        let pick = rng.next_u64() % applicable.len() as u64;
        state = states[first + pick as usize].clone();
    }
    Walk { task, states }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Generated states of both drone domains and both modes are within [`state_size`]
    /// ([`bound_the_generated_states`]); grids `generate` refuses are refused.
    #[test]
    fn state_sizes_bound_the_generated_states() {
        for (which, targets) in [(DroneDomain::Simple, 0), (DroneDomain::Scan, 2)] {
            let domain = gasp::builtin::domain(which).unwrap();
            for mode in [GraphMode::Sparse, GraphMode::Full] {
                bound_the_generated_states(&domain, which, targets, mode);
            }
        }
        let e = state_size(GraphMode::Sparse, &problem(4000, 1)).unwrap_err();
        assert!(e.to_string().contains("exceeds the limit"), "{e}");
    }

    /// A generated state of `which` without obstacles has exactly the size [`state_size`]
    /// gives, one with obstacles at most that (droneworld_simple's fewer edges: its obstacles
    /// are in no adjacency fact), and the same nodes.
    fn bound_the_generated_states(
        domain: &Domain,
        which: DroneDomain,
        targets: usize,
        mode: GraphMode,
    ) {
        let layout = layout(domain, which, mode).unwrap();
        for (width, obstacles) in [(2, 0.0), (3, 0.0), (6, 0.0), (6, 0.1), (9, 0.3)] {
            let config = DroneworldConfig {
                obstacles,
                domain: which,
                targets,
                ..problem(width, 7)
            };
            let bound = state_size(mode, &config).unwrap();
            let s = sample(domain, &config).unwrap();
            let g = ProblemGraph::new(&layout, domain, &s.problem)
                .unwrap()
                .encode(&layout, &s.atoms);
            let case = format!("{which:?} {mode:?} {width} {obstacles}");
            assert_eq!(g.nodes, bound.nodes, "{case}");
            if obstacles == 0.0 || mode == GraphMode::Full {
                assert_eq!(g.edges(), bound.edges, "{case}");
            } else if which == DroneDomain::Simple {
                assert!(g.edges() < bound.edges, "{case}");
            } else {
                assert!(g.edges() <= bound.edges, "{case}");
            }
            assert!(s.actions.len() <= bound.actions, "{case}");
        }
    }
}
