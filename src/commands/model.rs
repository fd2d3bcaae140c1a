//! `gasp model`: policy checkpoints on disk (weights `.safetensors` + description `.json`,
//! both written atomically).

use std::path::{Path, PathBuf};

use gasp_compiler::Domain;
use gasp_runtime::graph::{ActionLayout, FeatureLayout, GraphConfig, SpatialScale};
use gasp_runtime::model::{Checkpoint, InputWidths, Policy};
use gasp_runtime::rl::RewardConfig;
use gasp_runtime::rl::DEFAULT_HORIZON;
use serde_json::json;

use gasp_runtime::budget::Budget;

use super::CommandOutcome;
use crate::cli::{GraphArgs, ModelCommand, ModelInfoArgs, ModelInitArgs, ScaleArg};
use gasp::files::{self, OutputFile};
use gasp::learned::{checkpoint_error, checkpoint_paths, read, Model};
use gasp::Error;

pub fn run(cmd: ModelCommand, budget: Budget) -> Result<CommandOutcome, Error> {
    match cmd {
        ModelCommand::Init(args) => init(args, budget),
        ModelCommand::Info(args) => info(args, budget),
    }
}

pub fn graph_config(args: &GraphArgs) -> Result<GraphConfig, Error> {
    let spatial = match (args.spatial, args.horizon) {
        (ScaleArg::Side, Some(_)) => {
            return Err(Error::Usage(
                "--horizon applies to --spatial cells only (the paper's scale divides by the \
                 grid's side)"
                    .into(),
            ))
        }
        (ScaleArg::Side, None) => SpatialScale::Side,
        (ScaleArg::Cells, horizon) => SpatialScale::Cells {
            horizon: horizon.unwrap_or(DEFAULT_HORIZON),
        },
    };
    Ok(GraphConfig {
        mode: args.mode.mode(),
        goal_aware: !args.no_goal_features,
        spatial,
    })
}

/// The layouts of the domain file at `path` under `graph`.
fn layouts(
    path: &Path,
    graph: GraphConfig,
    budget: Budget,
) -> Result<(Domain, FeatureLayout, ActionLayout), Error> {
    let domain = files::load_domain(path, &budget)?;
    let spatial = files::load_sidecar(path, &domain, &budget)?;
    let layout = gasp::engine::feature_layout(&domain, spatial, graph);
    let actions = ActionLayout::new(&domain);
    Ok((domain, layout, actions))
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

    pub fn save(
        &self,
        policy: &Policy,
        layout: &FeatureLayout,
        actions: &ActionLayout,
        rewards: Option<RewardConfig>,
    ) -> Result<(), Error> {
        let (weights, json) = Checkpoint::to_bytes(policy, layout, actions, rewards)
            .map_err(|e| checkpoint_error(&self.path, e))?;
        files::write_all(&[
            (&self.weights, &weights[..]),
            (&self.description, json.as_bytes()),
        ])
    }
}

/// Writes an untrained policy, refused before anything is allocated when the policy, the
/// row-major copy of its weights and the weights file would not fit `budget`.
fn init(args: ModelInitArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let sidecar = args.domain.with_extension("toml");
    let output = CheckpointOutput::prepare(
        &args.output,
        &[
            ("domain file", &args.domain),
            ("domain's sidecar", &sidecar),
        ],
    )?;
    let (domain, layout, actions) = layouts(&args.domain, graph_config(&args.graph)?, budget)?;
    let (layout, actions, config, rewards) = match &args.like {
        Some(like) => {
            let spatial = files::load_sidecar(&args.domain, &domain, &budget)?;
            let model = Model::load(Some(like), &domain, spatial)?;
            (
                model.layout,
                model.actions,
                model.policy.config,
                Some(model.rewards),
            )
        }
        None => (layout, actions, args.model.config(), None),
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
    output.save(&policy, &layout, &actions, rewards)?;
    let (w, j) = checkpoint_paths(&args.output);
    eprintln!(
        "wrote {} and {} ({} parameters)",
        w.display(),
        j.display(),
        policy.params.scalar_count()
    );
    Ok(CommandOutcome::Success)
}

fn info(args: ModelInfoArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let (weights, json) = read(&args.checkpoint)?;
    let summary =
        Checkpoint::inspect(&weights, &json).map_err(|e| checkpoint_error(&args.checkpoint, e))?;
    let meta = &summary.meta;
    let mut out = json!({
        "format": meta.format,
        "domain": meta.domain,
        "model": meta.model,
        "graph": meta.graph,
        "widths": meta.features.iter().map(|(k, v)| (k.clone(), v.len())).collect::<std::collections::BTreeMap<_, _>>(),
        "parameters": summary.parameters(),
        "tensors": summary.tensors.len(),
        "weights_bytes": weights.len(),
    });
    if let Some(path) = &args.domain {
        let domain = files::load_domain(path, &budget)?;
        let spatial = files::load_sidecar(path, &domain, &budget)?;
        Model::from_bytes(&args.checkpoint, &weights, &json, &domain, spatial)?;
        out["fits_domain"] = json!(path.display().to_string());
    }
    crate::report::print(&format!("{out}\n"))?;
    Ok(CommandOutcome::Success)
}
