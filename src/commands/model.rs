//! `gasp model`: policy checkpoints on disk (weights `.safetensors` + description `.json`,
//! both written atomically).

use std::path::{Path, PathBuf};

use gasp_runtime::graph::{ActionLayout, FeatureLayout, GraphConfig, SpatialScale};
use gasp_runtime::model::{Checkpoint, Description, InputWidths, Policy, TrainedOn};
use gasp_runtime::rl::DEFAULT_HORIZON;
use serde_json::json;

use gasp_runtime::budget::Budget;

use super::CommandOutcome;
use crate::cli::{GraphArgs, ModelCommand, ModelInfoArgs, ModelInitArgs, ScaleArg};
use gasp::files::{self, OutputFile};
use gasp::learned::{checkpoint_error, checkpoint_paths, read, Model, Shipped};
use gasp::Error;

pub fn run(cmd: ModelCommand, budget: Budget) -> Result<CommandOutcome, Error> {
    match cmd {
        ModelCommand::Init(args) => init(args, budget),
        ModelCommand::Info(args) => info(args, budget),
    }
}

pub fn graph_config(args: &GraphArgs) -> Result<GraphConfig, Error> {
    let spatial = match args.spatial {
        ScaleArg::Side => {
            let cells_only = [
                (
                    args.horizon.is_some(),
                    "--horizon",
                    "divides by the grid's side",
                ),
                (args.no_headings, "--no-headings", "has no step feature"),
                (args.no_paths, "--no-paths", "has no step feature"),
            ];
            if let Some((_, flag, why)) = cells_only.iter().find(|c| c.0) {
                return Err(Error::Usage(format!(
                    "{flag} applies to --spatial cells only (the paper's scale {why})"
                )));
            }
            SpatialScale::Side
        }
        ScaleArg::Cells => SpatialScale::Cells {
            horizon: args.horizon.unwrap_or(DEFAULT_HORIZON),
            headings: !args.no_headings,
            paths: !args.no_paths,
        },
    };
    Ok(GraphConfig {
        mode: args.mode.mode(),
        goal_aware: !args.no_goal_features,
        spatial,
    })
}

/// The layouts of the domain file at `path` with the sidecar `sidecar` (default: the one
/// beside it) under `graph`, and what a checkpoint records of the domain.
fn layouts(
    path: &Path,
    sidecar: Option<&Path>,
    graph: GraphConfig,
    budget: Budget,
) -> Result<(TrainedOn, FeatureLayout, ActionLayout), Error> {
    let domain = files::load_domain(path, &budget)?;
    let spatial = files::load_sidecar(path, sidecar, &domain, &budget)?.map(|s| s.config);
    let trained_on = TrainedOn::new(&domain, spatial.as_ref());
    let layout = gasp::engine::feature_layout(&domain, spatial, graph);
    let actions = ActionLayout::new(&domain);
    Ok((trained_on, layout, actions))
}

/// The two files of a checkpoint, checked as outputs before the work.
pub struct CheckpointOutput {
    path: PathBuf,
    weights: OutputFile,
    description: OutputFile,
}

impl CheckpointOutput {
    /// Checks both paths, and that neither is one of `inputs` (what the command reads).
    pub fn prepare(path: &Path, inputs: &[(&str, &Path)]) -> Result<CheckpointOutput, Error> {
        let (wpath, jpath) = checkpoint_paths(path);
        let output = CheckpointOutput {
            path: path.to_path_buf(),
            weights: OutputFile::prepare(&wpath)?,
            description: OutputFile::prepare(&jpath)?,
        };
        files::check_distinct(
            &[("-o", &output.weights), ("-o", &output.description)],
            inputs,
        )?;
        Ok(output)
    }

    /// Writes the untrained `policy` as `described`.
    pub fn save(&self, policy: &Policy, described: &Description<'_>) -> Result<(), Error> {
        let (weights, json) =
            Checkpoint::to_bytes(policy, described).map_err(|e| checkpoint_error(&self.path, e))?;
        files::write_all(&[
            (&self.weights, &weights[..]),
            (&self.description, json.as_bytes()),
        ])
    }
}

/// Writes an untrained policy, refused before anything is allocated when the policy, the
/// row-major copy of its weights and the weights file would not fit `budget`.
fn init(args: ModelInitArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let sidecar = match &args.sidecar {
        Some(file) => ("--sidecar", file.clone()),
        None => ("domain's sidecar", args.domain.with_extension("toml")),
    };
    let output = CheckpointOutput::prepare(
        &args.output,
        &[("domain file", &args.domain), (sidecar.0, &sidecar.1)],
    )?;
    let (trained_on, layout, actions, config, rewards) = match &args.like {
        Some(like) => {
            let domain = files::load_domain(&args.domain, &budget)?;
            let sidecar =
                files::load_sidecar(&args.domain, args.sidecar.as_deref(), &domain, &budget)?;
            let model = Model::load(Some(like), &domain, sidecar)?;
            let trained_on = TrainedOn::new(&domain, model.spatial.as_ref());
            let config = model.policy.config;
            (
                trained_on,
                model.layout,
                model.actions,
                config,
                Some(model.rewards),
            )
        }
        None => {
            let (trained_on, layout, actions) = layouts(
                &args.domain,
                args.sidecar.as_deref(),
                graph_config(&args.graph)?,
                budget,
            )?;
            (trained_on, layout, actions, args.model.config(), None)
        }
    };
    let parameters = config.parameter_bytes(InputWidths::of(&layout, &actions))?;
    super::within_budget(parameters.saturating_mul(3), &budget, || {
        format!(
            "writing a policy of {} parameters (the weights, their row-major copy and the \
             weights file)",
            parameters / 4
        )
    })?;
    let policy = Policy::new(config, &layout, &actions)?;
    let described = Description {
        layout: &layout,
        actions: &actions,
        trained_on: &trained_on,
        rewards,
    };
    output.save(&policy, &described)?;
    let (w, j) = checkpoint_paths(&args.output);
    eprintln!(
        "wrote {} and {} ({} parameters)",
        w.display(),
        j.display(),
        policy.params.scalar_count()
    );
    Ok(CommandOutcome::Success)
}

/// Describes a checkpoint (given, or the one shipped for `--domain`'s structure) and, with
/// `--domain`, checks that it reads that domain.
fn info(args: ModelInfoArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let domain = args
        .domain
        .as_deref()
        .map(|path| files::load_domain(path, &budget))
        .transpose()?;
    let (origin, weights, json) = match (&args.checkpoint, &domain) {
        (Some(path), _) => {
            let (weights, json) = read(path)?;
            (path.clone(), weights, json)
        }
        (None, Some(domain)) => {
            let shipped = Shipped::for_domain(domain)?;
            let (weights, json) = (shipped.weights.to_vec(), shipped.json.to_string());
            (PathBuf::from(shipped.path), weights, json)
        }
        (None, None) => {
            return Err(Error::Usage(
                "give a checkpoint, or --domain DOMAIN for the one shipped for its structure"
                    .into(),
            ))
        }
    };
    let summary = Checkpoint::inspect(&weights, &json).map_err(|e| checkpoint_error(&origin, e))?;
    let meta = &summary.meta;
    let mut out = json!({
        "checkpoint": origin.display().to_string(),
        "format": meta.format,
        "domain": meta.domain,
        "model": meta.model,
        "graph": meta.graph,
        "widths": meta.features.iter().map(|(k, v)| (k.clone(), v.len())).collect::<std::collections::BTreeMap<_, _>>(),
        "parameters": summary.parameters(),
        "tensors": summary.tensors.len(),
        "weights_bytes": weights.len(),
        "structure": meta.trained_on.as_ref().map(|t| &t.structure.fingerprint),
        "spatial": meta.trained_on.as_ref().map(|t| &t.spatial),
    });
    if let (Some(path), Some(domain)) = (&args.domain, &domain) {
        let sidecar = files::load_sidecar(path, args.sidecar.as_deref(), domain, &budget)?;
        let sidecar_path = sidecar.as_ref().map(|s| s.path.display().to_string());
        Model::from_bytes(&origin, &weights, &json, domain, sidecar)?;
        out["fits_domain"] = json!(path.display().to_string());
        out["sidecar"] = json!(sidecar_path);
    }
    crate::report::print(&format!("{out}\n"))?;
    Ok(CommandOutcome::Success)
}
