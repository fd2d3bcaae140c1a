//! Choosing and running an engine: the compiled code of a domain in `domains/` when the input
//! domain has its structure (name and fingerprint), the interpreted grounder otherwise.

use std::time::Instant;

use gasp_compiler::analysis::fingerprint::fingerprint;
use gasp_compiler::{Domain, Problem};
use gasp_runtime::compiled::{CompiledDomain, CompiledTask, FluentView, Instance, Visitor};
use gasp_runtime::heuristics::RelaxedHeuristic;
use gasp_runtime::search::{self, SearchTask, Stats, Status};
use gasp_runtime::Task;

use super::SearchConfig;
use crate::cli::{EngineArg, SearchKind};
use crate::error::CliError;
use crate::limits::{in_phase, set_phase, Phase};

/// What a search on either engine produced, in engine-independent terms.
pub struct Report {
    pub engine: &'static str,
    /// Why the interpreted engine ran when the compiled one was allowed.
    pub fallback: Option<String>,
    pub status: Status,
    /// The plan's steps as IPC text lines, after shortening.
    pub plan: Option<Vec<String>>,
    pub found_length: Option<usize>,
    pub stats: Stats,
    /// Grounding (interpreted) or instantiation (compiled, plus grounding for heuristics).
    pub ground_s: f64,
    pub shorten_s: f64,
    pub state_words: usize,
}

/// Shortens the plan found and names its steps: the engine-independent [`Report`].
struct Run<'a> {
    engine: &'static str,
    fallback: Option<String>,
    config: &'a SearchConfig,
    ground_s: f64,
}

impl Run<'_> {
    fn report<T: SearchTask>(
        self,
        task: &T,
        mut outcome: search::Outcome<T::Action>,
        text: impl Fn(T::Action) -> String,
    ) -> Report {
        let found_length = outcome.plan.as_ref().map(Vec::len);
        let t = Instant::now();
        if let Some(plan) = &mut outcome.plan {
            *plan = in_phase(Phase::Shortening, || {
                search::shorten(task, plan, &self.config.shorten)
            });
            outcome.stats.plan_length = Some(plan.len());
        }
        Report {
            engine: self.engine,
            fallback: self.fallback,
            status: outcome.status,
            plan: outcome.plan.map(|p| p.into_iter().map(&text).collect()),
            found_length,
            stats: outcome.stats,
            ground_s: self.ground_s,
            shorten_s: t.elapsed().as_secs_f64(),
            state_words: task.state_len(),
        }
    }
}

fn ground(domain: &Domain, problem: &Problem, config: &SearchConfig) -> Result<Task, CliError> {
    Ok(in_phase(Phase::Grounding, || {
        Task::ground_within(domain, problem, &config.limits.budget)
    })?)
}

fn interpreted(
    domain: &Domain,
    problem: &Problem,
    config: &SearchConfig,
    fallback: Option<String>,
) -> Result<Report, CliError> {
    let t = Instant::now();
    let task = ground(domain, problem, config)?;
    let ground_s = t.elapsed().as_secs_f64();
    let outcome = super::search(&task, |kind| RelaxedHeuristic::new(&task, kind), config);
    let run = Run {
        engine: "interpreted",
        fallback,
        config,
        ground_s,
    };
    Ok(run.report(&task, outcome, |a| task.action_text(a)))
}

struct Compiled<'a> {
    domain: &'a Domain,
    problem: &'a Problem,
    config: &'a SearchConfig,
}

impl Visitor for Compiled<'_> {
    type Output = Result<Result<Report, String>, CliError>;

    fn visit<D: CompiledDomain>(self) -> Self::Output {
        let t = Instant::now();
        set_phase(Phase::Grounding);
        let instance = match Instance::new(D::spec(), self.domain, self.problem) {
            Ok(i) => i,
            Err(e) => return Ok(Err(e.to_string())),
        };
        let task = CompiledTask::<D>::new(instance);
        set_phase(Phase::Working);
        self.config.limits.budget.check()?;
        let (outcome, ground_s) = if self.config.kind == SearchKind::Bfs {
            let ground_s = t.elapsed().as_secs_f64();
            let outcome = in_phase(Phase::Searching, || super::blind_search(&task, self.config));
            (outcome, ground_s)
        } else {
            let grounded = ground(self.domain, self.problem, self.config)?;
            let ground_s = t.elapsed().as_secs_f64();
            let h = |kind| {
                FluentView::new(
                    RelaxedHeuristic::new(&grounded, kind),
                    &grounded,
                    &task.instance,
                )
            };
            (super::search(&task, h, self.config), ground_s)
        };
        let run = Run {
            engine: "compiled",
            fallback: None,
            config: self.config,
            ground_s,
        };
        Ok(Ok(run.report(&task, outcome, |a| task.action_text(a))))
    }
}

/// Why no compiled domain applies to `domain`, or `None` if one has its fingerprint.
pub fn compiled_match(
    domain: &Domain,
) -> Result<&'static gasp_runtime::compiled::DomainSpec, String> {
    let fp = fingerprint(domain);
    if let Some(spec) = gasp_generated::DOMAINS.iter().find(|s| s.fingerprint == fp) {
        return Ok(spec);
    }
    Err(
        match gasp_generated::DOMAINS
            .iter()
            .find(|s| s.name == domain.name)
        {
            Some(_) => format!(
                "domain `{}` has the name of a compiled domain but not its structure",
                domain.name
            ),
            None => format!("no compiled domain has the structure of `{}`", domain.name),
        },
    )
}

pub fn solve(
    domain: &Domain,
    problem: &Problem,
    config: &SearchConfig,
) -> Result<Report, CliError> {
    if config.engine == EngineArg::Interpreted {
        return interpreted(domain, problem, config, None);
    }
    let reason = match compiled_match(domain) {
        Ok(spec) => {
            let visitor = Compiled {
                domain,
                problem,
                config,
            };
            match gasp_generated::visit(spec.fingerprint, visitor)
                .expect("a registered fingerprint")?
            {
                Ok(report) => return Ok(report),
                Err(why) => why,
            }
        }
        Err(why) => why,
    };
    if config.engine == EngineArg::Compiled {
        return Err(CliError::Usage(format!("--engine compiled: {reason}")));
    }
    interpreted(domain, problem, config, Some(reason))
}
