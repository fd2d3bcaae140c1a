//! `gasp bench memory` and `gasp bench forward`: the learning core's figures (the paper's
//! Table 1, and what GBFS-GNN pays per evaluated state).

use std::borrow::Cow;
use std::time::Instant;

use gasp_compiler::{Domain, GroundAtom, Problem, Source};
use gasp_runtime::graph::{
    ActionBatch, ActionLayout, ActionRef, Batch, FeatureLayout, GraphConfig, GraphMode,
    ProblemGraph,
};
use gasp_runtime::model::{ModelConfig, Policy};
use gasp_runtime::nn::{NnError, Tape};
use gasp_runtime::rl::{chunk_ranges, gradient_with, Chunk, PpoConfig, PpoTargets};
use gasp_runtime::Task;
use serde_json::json;

use super::CommandOutcome;
use crate::cli::{BenchForwardArgs, BenchMemoryArgs, GIB};
use crate::error::CliError;
use crate::files;
use crate::generators::droneworld::{generate, DroneDomain, DroneworldConfig};

/// One generated state: its problem, its true fluent atoms and its applicable actions.
struct Sample {
    problem: Problem,
    atoms: Vec<GroundAtom>,
    actions: Vec<ActionRef>,
}

/// The initial state of a generated droneworld_simple problem of `width x width`.
fn sample(domain: &Domain, width: usize, seed: u64) -> Result<Sample, CliError> {
    let generated = generate(&DroneworldConfig {
        domain: DroneDomain::Simple,
        width,
        height: width,
        obstacles: 0.1,
        targets: 0,
        seed,
    })?;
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

fn layout(domain: &Domain, graph: GraphMode) -> Result<FeatureLayout, CliError> {
    let spatial = crate::builtin::sidecar(DroneDomain::Simple, domain)?;
    Ok(super::feature_layout(
        domain,
        Some(spatial),
        GraphConfig {
            mode: graph,
            goal_aware: true,
        },
    ))
}

pub fn memory(args: BenchMemoryArgs) -> Result<CommandOutcome, CliError> {
    let setup = Instant::now();
    let domain = crate::builtin::domain(DroneDomain::Simple)?;
    let layout = layout(&domain, args.mode.mode())?;
    let action_layout = ActionLayout::new(&domain);
    let samples = (0..args.batch as u64)
        .map(|i| sample(&domain, args.width, args.seed + i))
        .collect::<Result<Vec<_>, _>>()?;
    let sizes = samples
        .iter()
        .map(|s| graph_size(&layout, &domain, s))
        .collect::<Result<Vec<(usize, usize)>, CliError>>()?;
    let nodes: usize = sizes.iter().map(|s| s.0).sum();
    let edges: usize = sizes.iter().map(|s| s.1).sum();
    let ranges = chunk_ranges(
        &sizes.iter().map(|s| s.1).collect::<Vec<_>>(),
        args.chunk_edges,
    );
    let config = args.model.config();
    let threads = if args.threads == 0 {
        rayon::current_num_threads()
    } else {
        args.threads
    };
    let largest = ranges
        .iter()
        .map(|r| {
            let (n, e) = sizes[r.clone()]
                .iter()
                .fold((0, 0), |acc, s| (acc.0 + s.0, acc.1 + s.1));
            estimate_bytes(&config, &layout, n, e)
        })
        .max()
        .unwrap_or(0);
    let estimated = (largest * threads.min(ranges.len())) as u64;
    let estimated_gb = estimated as f64 / GIB as f64;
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
        "estimated_gb": estimated_gb,
    });
    if estimated > args.max_bytes {
        line["fits"] = json!(false);
        line["peak_rss_mb"] = json!(files::peak_rss_mb());
        println!("{line}");
        return Ok(CommandOutcome::Failure);
    }
    let policy = Policy::new(config, &layout, &action_layout)?;
    let setup_s = setup.elapsed().as_secs_f64();
    let widths = layout.widths();
    let encode = |range: &std::ops::Range<usize>| -> Result<Cow<Chunk>, NnError> {
        let part = &samples[range.clone()];
        let graphs: Vec<_> = part
            .iter()
            .map(|s| {
                ProblemGraph::new(&layout, &domain, &s.problem)
                    .map(|pg| pg.encode(&layout, &s.atoms))
                    .map_err(|e| NnError::Argument {
                        op: "encode",
                        detail: e.to_string(),
                    })
            })
            .collect::<Result<_, _>>()?;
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
        .map_err(|e| CliError::Usage(format!("--threads: {e}")))?;
    let t = Instant::now();
    let (grads, report) =
        pool.install(|| gradient_with(&policy, &ranges, encode, &PpoConfig::default()))?;
    let wall_s = t.elapsed().as_secs_f64();
    line["fits"] = json!(true);
    line["wall_s"] = json!(wall_s);
    line["setup_s"] = json!(setup_s);
    line["loss"] = json!(report.loss / args.batch as f64);
    line["grad_norm"] = json!(grads.global_norm());
    line["params"] = json!(policy.params.scalar_count());
    line["forward_tape_mb"] = json!(report.peak_tape_bytes as f64 / f64::from(1u32 << 20));
    line["peak_rss_mb"] = json!(files::peak_rss_mb());
    println!("{line}");
    Ok(CommandOutcome::Success)
}

/// A state's node and edge count; in full mode without building its graph (`n^2` edges).
fn graph_size(
    layout: &FeatureLayout,
    domain: &Domain,
    s: &Sample,
) -> Result<(usize, usize), CliError> {
    let n = s.problem.objects.len();
    if layout.config.mode == GraphMode::Full {
        return Ok((n, n * n));
    }
    let pg = ProblemGraph::new(layout, domain, &s.problem)?;
    Ok((n, pg.encode(layout, &s.atoms).edges()))
}

/// A rough estimate of one chunk's peak: the input features, and per block and MLP layer an
/// edge-sized and a node-sized latent plus the first layers' projections, in `f32`, doubled
/// for the backward pass's gradients.
fn estimate_bytes(
    config: &ModelConfig,
    layout: &FeatureLayout,
    nodes: usize,
    edges: usize,
) -> usize {
    let inputs = edges * (layout.edge_width + 3) + nodes * (layout.node_width + 1);
    let per_block = (config.mlp_layers + 1) * (edges + 2 * nodes);
    4 * inputs + 2 * (config.blocks * per_block + 2 * nodes) * config.hidden * 4
}

pub fn forward(args: BenchForwardArgs) -> Result<CommandOutcome, CliError> {
    let domain = crate::builtin::domain(DroneDomain::Simple)?;
    let layout = layout(&domain, args.mode.mode())?;
    let action_layout = ActionLayout::new(&domain);
    let s = sample(&domain, args.width, args.seed)?;
    let config = ModelConfig {
        hidden: args.hidden,
        blocks: args.blocks,
        mlp_layers: args.mlp_layers,
        ..ModelConfig::default()
    };
    let (nodes, edges) = graph_size(&layout, &domain, &s)?;
    let estimated = estimate_bytes(&config, &layout, nodes, edges) as u64;
    if estimated > args.max_bytes {
        return Err(CliError::Usage(format!(
            "a {} graph of {nodes} nodes and {edges} edges needs about {:.1} GiB, more than --max-gb {}",
            layout.config.mode.name(),
            estimated as f64 / GIB as f64,
            args.max_bytes as f64 / GIB as f64
        )));
    }
    let policy = Policy::new(config, &layout, &action_layout)?;
    let t = Instant::now();
    let pg = ProblemGraph::new(&layout, &domain, &s.problem)?;
    let problem_ms = t.elapsed().as_secs_f64() * 1e3;
    let widths = layout.widths();
    let mut encode_ms = Vec::new();
    let mut forward_ms = Vec::new();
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
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let line = json!({
        "mode": layout.config.mode.name(),
        "width": args.width,
        "hidden": args.hidden,
        "nodes": nodes_edges.0,
        "edges": nodes_edges.1,
        "actions": s.actions.len(),
        "repeats": args.repeats,
        "problem_graph_ms": problem_ms,
        "encode_ms": median(&mut encode_ms),
        "forward_ms": median(&mut forward_ms),
        "peak_rss_mb": files::peak_rss_mb(),
    });
    println!("{line}");
    Ok(CommandOutcome::Success)
}
