//! Planning with a trained policy, for `gasp plan`, `gasp eval` and `gasp demo`: reading a
//! checkpoint against a domain (from a file, or the one shipped in `models/` for the
//! domain's structure), and solving a problem with it, greedily ([`LearnedSearch::Policy`])
//! or by GBFS-GNN ([`LearnedSearch::GbfsGnn`]), reported like any search. Both evaluate each
//! state incrementally from the one evaluated before it ([`PolicyGuide`]).
//!
//! Rationale: the shipped checkpoints are compiled into the binary, so `gasp plan --search
//! gbfs-gnn` works wherever the binary is, with no path to find; `models/README.md` holds the
//! command that made each. One is found by the structure of the user's domain, which its
//! description records, so a copy of a shipped domain anywhere, under any name, with or
//! without its sidecar, uses it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gasp_compiler::analysis::fingerprint::Structure;
use gasp_compiler::{Domain, Problem};
use gasp_runtime::budget::Budget;
use gasp_runtime::graph::{ActionLayout, BatchSize, FeatureLayout, ProblemGraph, SpatialConfig};
use gasp_runtime::model::{
    Checkpoint, CheckpointError, CheckpointMeta, CheckpointPart, InputWidths, Policy, TrainedOn,
};
use gasp_runtime::rl::env::target_fluents;
use gasp_runtime::rl::rollout::Inputs;
use gasp_runtime::rl::{EnvConfig, Environment, RewardConfig};
use gasp_runtime::search::{
    self, gbfs_gnn, Collected, GbfsGnnConfig, GuideStats, Limits, NeighbourhoodConfig, PolicyGuide,
    ShortenConfig, Stats, Status,
};
use gasp_runtime::Task;

use crate::engine::Report;
use crate::error::within_budget;
use crate::files::Sidecar;
use crate::phase::{in_phase, Phase};
use crate::trace::{TraceStep, Tracer};
use crate::Error;

/// `(weights, description)` paths of the checkpoint named by `path`: its base name (without
/// extension), either file (ending in `.safetensors` or `.json`), or a folder holding its
/// `model.safetensors` and `model.json` (a training run's, or one of `models/`).
pub fn checkpoint_paths(path: &Path) -> (PathBuf, PathBuf) {
    let stem = match path.extension().and_then(|e| e.to_str()) {
        _ if path.is_dir() => path.join("model"),
        Some("safetensors" | "json") => path.with_extension(""),
        _ => path.to_path_buf(),
    };
    let with = |ext: &str| {
        let mut s = stem.clone().into_os_string();
        s.push(ext);
        PathBuf::from(s)
    };
    (with(".safetensors"), with(".json"))
}

/// `e`, about the file of the checkpoint named by `path` that it is about.
pub fn checkpoint_error(path: &Path, e: CheckpointError) -> Error {
    let (weights, description) = checkpoint_paths(path);
    Error::Checkpoint {
        path: match e.part() {
            CheckpointPart::Weights => weights,
            CheckpointPart::Description => description,
        },
        source: e,
    }
}

/// The weights and the description of the checkpoint named by `path`.
pub fn read(path: &Path) -> Result<(Vec<u8>, String), Error> {
    let (wpath, jpath) = checkpoint_paths(path);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| Error::Io { path, source }
    };
    let weights = std::fs::read(&wpath).map_err(io(&wpath))?;
    let json = std::fs::read_to_string(&jpath).map_err(io(&jpath))?;
    Ok((weights, json))
}

/// A checkpoint shipped in `models/`, compiled in.
pub struct Shipped {
    /// Where it lives in the repository.
    pub path: &'static str,
    pub weights: &'static [u8],
    pub json: &'static str,
}

macro_rules! shipped {
    ($dir:literal) => {
        Shipped {
            path: concat!("models/", $dir, "/model"),
            weights: include_bytes!(concat!("../models/", $dir, "/model.safetensors")),
            json: include_str!(concat!("../models/", $dir, "/model.json")),
        }
    };
}

/// The shipped checkpoints.
pub const SHIPPED: &[Shipped] = &[
    shipped!("droneworld_simple"),
    shipped!("droneworld_scan"),
    shipped!("blocksworld"),
];

impl Shipped {
    /// Its description.
    pub fn meta(&self) -> Result<CheckpointMeta, Error> {
        serde_json::from_str(self.json)
            .map_err(|e| checkpoint_error(Path::new(self.path), e.into()))
    }

    /// The checkpoint shipped for domains of the structure of `domain`, whatever their name;
    /// without one, an error naming the domains there are checkpoints of, or how `domain`
    /// differs from the domain of its name one was trained on.
    pub fn for_domain(domain: &Domain) -> Result<&'static Shipped, Error> {
        let structure = Structure::of(domain);
        let mut names = Vec::new();
        let mut namesake = None;
        for shipped in SHIPPED {
            let meta = shipped.meta()?;
            if let Some(trained) = &meta.trained_on {
                if trained.structure.fingerprint == structure.fingerprint {
                    return Ok(shipped);
                }
                if meta.domain == domain.name {
                    namesake = structure
                        .difference(&trained.structure)
                        .map(|d| (shipped.path, d));
                }
            }
            names.push(format!("`{}`", meta.domain));
        }
        let why = match namesake {
            Some((path, difference)) => format!(
                ": {path} was trained on a domain of that name and another structure ({})",
                difference.describe("its domain")
            ),
            None => format!(" (models/ has checkpoints of {})", names.join(", ")),
        };
        Err(Error::Usage(format!(
            "no checkpoint is shipped for the structure of domain `{}`{why}; give one with \
             --model CKPT",
            domain.name
        )))
    }
}

/// The spatial configuration a policy reads `domain` with, from the record `trained_on` of
/// its checkpoint (the file `checkpoint`) and the domain's sidecar
/// ([`TrainedOn::spatial_for`]); a checkpoint that records no domain reads it with the
/// sidecar, as it was trained.
pub fn spatial_for(
    checkpoint: &Path,
    trained_on: Option<&TrainedOn>,
    domain: &Domain,
    sidecar: Option<Sidecar>,
) -> Result<Option<SpatialConfig>, Error> {
    let Some(trained_on) = trained_on else {
        return Ok(sidecar.map(|s| s.config));
    };
    let (path, config) = match sidecar {
        Some(s) => (Some(s.path), Some(s.config)),
        None => (None, None),
    };
    trained_on
        .spatial_for(domain, config)
        .map_err(|e| match (e, path) {
            (CheckpointError::Sidecar(difference), Some(sidecar)) => Error::Sidecar {
                sidecar,
                checkpoint: checkpoint.to_path_buf(),
                difference,
            },
            (source, _) => Error::Checkpoint {
                path: checkpoint.to_path_buf(),
                source,
            },
        })
}

/// A policy read from a checkpoint, with the layouts it reads and the grid layout of the
/// domain.
pub struct Model {
    /// The checkpoint's path (a shipped one's path in the repository).
    pub origin: PathBuf,
    pub policy: Policy,
    pub layout: FeatureLayout,
    pub actions: ActionLayout,
    pub spatial: Option<SpatialConfig>,
    /// The rewards the policy was trained with (the paper's when the checkpoint does not
    /// say, as for an untrained policy).
    pub rewards: RewardConfig,
}

impl Model {
    /// The checkpoint `weights` and `json` (named `origin` in errors) checked against
    /// `domain` and its sidecar (see [`spatial_for`]): a checkpoint of another structure or
    /// layout is refused naming the first difference.
    pub fn from_bytes(
        origin: &Path,
        weights: &[u8],
        json: &str,
        domain: &Domain,
        sidecar: Option<Sidecar>,
    ) -> Result<Model, Error> {
        let meta: CheckpointMeta =
            serde_json::from_str(json).map_err(|e| checkpoint_error(origin, e.into()))?;
        let (_, description) = checkpoint_paths(origin);
        let spatial = spatial_for(&description, meta.trained_on.as_ref(), domain, sidecar)?;
        let layout = crate::engine::feature_layout(domain, spatial.clone(), meta.graph);
        let actions = ActionLayout::new(domain);
        let policy = Checkpoint::from_bytes(weights, json, &layout, &actions)
            .map_err(|e| checkpoint_error(origin, e))?;
        Ok(Model {
            origin: origin.to_path_buf(),
            policy,
            layout,
            actions,
            spatial,
            rewards: meta.rewards.unwrap_or_default(),
        })
    }

    /// This model with its initial weights: an untrained network of the same configuration
    /// and seed, reading the same layouts.
    pub fn untrained(&self) -> Result<Model, Error> {
        let policy = Policy::new(self.policy.config, &self.layout, &self.actions)?;
        Ok(Model {
            origin: PathBuf::from("untrained"),
            policy,
            layout: self.layout.clone(),
            actions: self.actions.clone(),
            spatial: self.spatial.clone(),
            rewards: self.rewards,
        })
    }

    /// The checkpoint at `path`, or without one the checkpoint shipped for the structure of
    /// `domain` ([`Shipped::for_domain`]).
    pub fn load(
        path: Option<&Path>,
        domain: &Domain,
        sidecar: Option<Sidecar>,
    ) -> Result<Model, Error> {
        match path {
            Some(path) => {
                let (weights, json) = read(path)?;
                Model::from_bytes(path, &weights, &json, domain, sidecar)
            }
            None => {
                let shipped = Shipped::for_domain(domain)?;
                Model::from_bytes(
                    Path::new(shipped.path),
                    shipped.weights,
                    shipped.json,
                    domain,
                    sidecar,
                )
            }
        }
    }
}

/// How a policy plans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LearnedSearch {
    /// Its most probable action into a state not yet visited, at most a step limit of steps
    /// ([`Choice::Fresh`]).
    Policy,
    /// GBFS-GNN ([`gbfs_gnn`]).
    GbfsGnn,
}

impl LearnedSearch {
    pub fn name(self) -> &'static str {
        match self {
            LearnedSearch::Policy => "policy",
            LearnedSearch::GbfsGnn => "gbfs-gnn",
        }
    }
}

#[derive(Clone, Debug)]
pub struct LearnedConfig {
    pub search: LearnedSearch,
    /// The budget, and for GBFS-GNN the most expansions; for the policy the most steps
    /// (default: the training environment's step limit once for each target and once for
    /// the goal).
    pub limits: Limits,
    /// GBFS-GNN's plan is shortened as a classical greedy search's is, then improved by
    /// plan neighbourhood graph search.
    pub shorten: ShortenConfig,
    pub neighbourhood: NeighbourhoodConfig,
    /// GBFS-GNN's greedy descent ([`GbfsGnnConfig::descent`]).
    pub descent: bool,
    /// Record every policy step or GBFS-GNN expansion ([`crate::trace`]).
    pub trace: bool,
}

/// What a policy run reports beside the search's [`Report`].
pub struct LearnedReport {
    pub report: Report,
    pub guide: GuideStats,
    /// The records of the steps or expansions, when [`LearnedConfig::trace`] asked for them.
    pub trace: Vec<TraceStep>,
}

/// Solves `problem` with `model`.
pub fn solve(
    model: &Model,
    domain: &Domain,
    problem: &Problem,
    config: &LearnedConfig,
) -> Result<LearnedReport, Error> {
    let budget: Budget = config.limits.budget;
    let t = Instant::now();
    let task = in_phase(Phase::Grounding, || {
        Task::ground_within(domain, problem, &budget)
    })?;
    let ground_s = t.elapsed().as_secs_f64();
    let graph = ProblemGraph::new(&model.layout, domain, problem)?;
    check_memory(model, &task, &graph, &budget)?;
    let inputs = Inputs {
        task: &task,
        layout: &model.layout,
        actions: &model.actions,
        graph: &graph,
    };
    let ((status, plan, mut stats, guide), trace) = match config.search {
        LearnedSearch::Policy => greedy(model, &inputs, problem, config)?,
        LearnedSearch::GbfsGnn => {
            let guide = PolicyGuide::new(&model.policy, &inputs);
            let gbfs = GbfsGnnConfig {
                limits: config.limits,
                collected: Collected {
                    bonus: model.rewards.scan_bonus,
                    fluents: target_fluents(&task, problem, model.spatial.as_ref()),
                },
                descent: config.descent,
            };
            let solved = |(outcome, guided): (search::Outcome<_>, GuideStats)| {
                (outcome.status, outcome.plan, outcome.stats, guided)
            };
            if config.trace {
                let mut tracer = Tracer::new(guide, &task);
                let found = in_phase(Phase::Searching, || gbfs_gnn(&task, &mut tracer, &gbfs))?;
                (solved(found), tracer.steps)
            } else {
                let mut guide = guide;
                let found = in_phase(Phase::Searching, || gbfs_gnn(&task, &mut guide, &gbfs))?;
                (solved(found), Vec::new())
            }
        }
    };
    let found_length = plan.as_ref().map(Vec::len);
    let t = Instant::now();
    let plan = plan.map(|p| match config.search {
        LearnedSearch::GbfsGnn => in_phase(Phase::Shortening, || {
            let shorter = search::shorten(&task, &p, &config.shorten);
            search::improve(&task, &shorter, &config.neighbourhood)
        }),
        LearnedSearch::Policy => p,
    });
    stats.plan_length = plan.as_ref().map(Vec::len);
    Ok(LearnedReport {
        report: Report {
            engine: "unpacked",
            fallback: None,
            packing: None,
            status,
            plan: plan.map(|p| p.into_iter().map(|a| task.action_text(a)).collect()),
            found_length,
            stats,
            ground_s,
            shorten_s: t.elapsed().as_secs_f64(),
            state_words: task.state_words(),
        },
        guide,
        trace,
    })
}

/// Refuses a problem whose network evaluation would not fit `budget`, before the search: one
/// state's graph (the initial state's), its batch and the inference pass's workspace, with
/// the headroom the search keeps for its tables' growth (half of what is in use then, see
/// [`Budget::check_with_growth`]), so a problem that passes does not stop the search at its
/// first expansion.
fn check_memory(
    model: &Model,
    task: &Task,
    graph: &ProblemGraph,
    budget: &Budget,
) -> Result<(), Error> {
    let state = graph.encode(&model.layout, task.true_atoms(&task.init));
    let mut applicable = Vec::new();
    task.applicable(&task.init, &mut applicable);
    let size = BatchSize {
        graphs: 1,
        nodes: state.nodes,
        edges: state.edges(),
        actions: applicable.len().max(1),
    };
    let widths = InputWidths::of(&model.layout, &model.actions);
    let needed = size
        .graph_bytes(&model.layout)
        .saturating_add(size.batch_bytes(&model.layout, &model.actions))
        .saturating_add(model.policy.config.infer_bytes(widths, size));
    let used = Budget::used_bytes();
    let headroom = used.saturating_add(needed) / 2;
    within_budget(needed.saturating_add(headroom), budget, || {
        format!(
            "on top of the {:.3} GiB in use, evaluating the policy on a state of {} nodes and \
             {} edges (its graph, batch and inference workspace, and the search's room to grow)",
            used as f64 / f64::from(1u32 << 30),
            size.nodes,
            size.edges
        )
    })
}

type Solved = (
    Status,
    Option<Vec<gasp_runtime::ActionId>>,
    Stats,
    GuideStats,
);

/// The greedy policy's path ([`search::follow_policy`]), each state evaluated incrementally
/// from the one before it: a step is an expansion and a network evaluation.
fn greedy(
    model: &Model,
    inputs: &Inputs<'_>,
    problem: &Problem,
    config: &LearnedConfig,
) -> Result<(Solved, Vec<TraceStep>), Error> {
    let env = Environment::new(
        inputs.task,
        problem,
        model.spatial.as_ref(),
        EnvConfig::default(),
    )?;
    let steps = config.limits.max_expansions.unwrap_or_else(|| {
        let steps = env.step_limit().saturating_mul(1 + env.targets().count());
        u64::try_from(steps).unwrap_or(u64::MAX)
    });
    let limits = Limits {
        max_expansions: Some(steps),
        ..config.limits
    };
    let mut guide = PolicyGuide::new(&model.policy, inputs);
    let mut trace = Vec::new();
    let (outcome, guided) = in_phase(Phase::Searching, || {
        search::follow_policy(inputs.task, &mut guide, limits, |step| {
            if config.trace {
                trace.push(crate::trace::policy_step(inputs.task, &step));
            }
        })
    })?;
    Ok(((outcome.status, outcome.plan, outcome.stats, guided), trace))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint is named by its base name, either of its files, or the folder that holds
    /// its `model.*` files.
    #[test]
    fn a_checkpoint_is_named_by_base_name_file_or_folder() {
        let dir = tempfile::TempDir::new().unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir(&run).unwrap();
        let check = |given: PathBuf, stem: PathBuf| {
            let expected = (
                stem.with_extension("safetensors"),
                stem.with_extension("json"),
            );
            assert_eq!(checkpoint_paths(&given), expected, "{}", given.display());
        };
        let base = dir.path().join("ckpt");
        check(base.clone(), base.clone());
        check(base.with_extension("safetensors"), base.clone());
        check(base.with_extension("json"), base.clone());
        check(run.clone(), run.join("model"));
        check(run.join("model"), run.join("model"));
    }
}
