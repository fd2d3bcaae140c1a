//! `gasp plan --search policy`: the plan a trained policy makes by following its most
//! probable action from the initial state, never back into a state it has been in while an
//! action leads somewhere new ([`Choice::Fresh`]), at most a step limit of steps, reported
//! like any search (a step is an expansion and a network evaluation).

use std::path::Path;
use std::time::Instant;

use gasp::engine::Report;
use gasp::files;
use gasp::phase::{in_phase, Phase};
use gasp::Error;
use gasp_compiler::{Domain, Problem};
use gasp_runtime::budget::Budget;
use gasp_runtime::graph::ProblemGraph;
use gasp_runtime::rl::rollout::{rollout, Choice, Inputs, RolloutError};
use gasp_runtime::rl::{Ending, EnvConfig, Environment, StepLimit};
use gasp_runtime::search::{Stats, Status};
use gasp_runtime::Task;

use crate::cli::PlanArgs;

/// Follows the policy of `model` on `problem`.
pub fn solve(
    args: &PlanArgs,
    model: &Path,
    domain: &Domain,
    problem: &Problem,
    budget: Budget,
) -> Result<Report, Error> {
    let (weights, json) = super::model::read(model)?;
    let (policy, layout, actions) =
        super::model::policy(model, &weights, &json, &args.domain, budget)?;
    let t = Instant::now();
    let task = in_phase(Phase::Grounding, || {
        Task::ground_within(domain, problem, &budget)
    })?;
    let graph = ProblemGraph::new(&layout, domain, problem)?;
    let ground_s = t.elapsed().as_secs_f64();
    let spatial = files::load_sidecar(&args.domain, domain, &budget)?;
    let mut config = EnvConfig::default();
    if let Some(steps) = args.search.max_expansions {
        config.step_limit = StepLimit {
            per_size: 0.0,
            min: usize::try_from(steps).unwrap_or(usize::MAX),
        };
    }
    let env = Environment::new(&task, problem, spatial.as_ref(), config)?;
    let inputs = Inputs {
        task: &task,
        layout: &layout,
        actions: &actions,
        graph: &graph,
    };
    let t = Instant::now();
    let played = in_phase(Phase::Searching, || {
        rollout(&policy, &inputs, &env, Choice::Fresh, &budget)
    });
    let wall_s = t.elapsed().as_secs_f64();
    let (status, steps) = match played {
        Ok(trajectory) => (
            match trajectory.ending {
                Ending::Goal => Status::Solved,
                Ending::DeadEnd => Status::Unsolvable,
                Ending::StepLimit => Status::NodeLimit,
            },
            trajectory.steps,
        ),
        Err(RolloutError::Budget { exhausted, .. }) => (Status::from(exhausted), Vec::new()),
        Err(e) => return Err(e.into()),
    };
    if std::env::var("GASP_TRACE").is_ok() {
        for s in steps.iter().take(40) {
            eprintln!(
                "{} of {}",
                task.action_text(s.actions[s.taken]),
                s.actions.len()
            );
        }
    }
    let plan = (status == Status::Solved).then(|| {
        steps
            .iter()
            .map(|s| task.action_text(s.actions[s.taken]))
            .collect::<Vec<_>>()
    });
    let stats = Stats {
        expanded: steps.len() as u64,
        generated: steps.iter().map(|s| s.actions.len() as u64).sum(),
        evaluated: steps.len() as u64,
        states: steps.len() as u64 + 1,
        plan_length: plan.as_ref().map(Vec::len),
        wall_s,
        search_bytes: 0,
    };
    Ok(Report {
        engine: "policy",
        fallback: None,
        status,
        found_length: plan.as_ref().map(Vec::len),
        plan,
        stats,
        ground_s,
        shorten_s: 0.0,
        state_words: task.state_words(),
    })
}
