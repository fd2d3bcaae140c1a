//! Choosing and running an engine: the compiled code of a domain in `domains/` when the input
//! domain has its structure (name and fingerprint), the interpreted grounder otherwise.

use std::time::Instant;

use gasp_compiler::analysis::fingerprint::fingerprint;
use gasp_compiler::{Domain, Problem};
use gasp_runtime::compiled::{CompiledDomain, CompiledTask, FluentView, Instance, Visitor};
use gasp_runtime::heuristics::RelaxedHeuristic;
use gasp_runtime::search::{self, SearchTask, Stats, Status};
use gasp_runtime::Task;

use crate::cli::{EngineArg, SearchArgs, SearchKind};
use crate::error::CliError;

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
    args: &'a SearchArgs,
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
            *plan = search::shorten(task, plan, self.args.shorten);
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

fn interpreted(
    domain: &Domain,
    problem: &Problem,
    args: &SearchArgs,
    exhaust: bool,
    fallback: Option<String>,
) -> Result<Report, CliError> {
    let t = Instant::now();
    let task = Task::ground(domain, problem);
    let ground_s = t.elapsed().as_secs_f64();
    let outcome = super::search(
        &task,
        |kind| RelaxedHeuristic::new(&task, kind),
        args,
        exhaust,
    )?;
    let run = Run {
        engine: "interpreted",
        fallback,
        args,
        ground_s,
    };
    Ok(run.report(&task, outcome, |a| task.action_text(a)))
}

struct Compiled<'a> {
    domain: &'a Domain,
    problem: &'a Problem,
    args: &'a SearchArgs,
    exhaust: bool,
}

impl Visitor for Compiled<'_> {
    type Output = Result<Result<Report, String>, CliError>;

    fn visit<D: CompiledDomain>(self) -> Self::Output {
        let t = Instant::now();
        let instance = match Instance::new(D::spec(), self.domain, self.problem) {
            Ok(i) => i,
            Err(e) => return Ok(Err(e.to_string())),
        };
        let task = CompiledTask::<D>::new(instance);
        let (outcome, ground_s) = if self.args.search == SearchKind::Bfs {
            let ground_s = t.elapsed().as_secs_f64();
            (
                super::blind_search(&task, self.args, self.exhaust)?,
                ground_s,
            )
        } else if self.exhaust {
            return Err(CliError::Usage(
                "--exhaust applies to --search bfs only".into(),
            ));
        } else {
            let grounded = Task::ground(self.domain, self.problem);
            let ground_s = t.elapsed().as_secs_f64();
            let h = |kind| {
                FluentView::new(
                    RelaxedHeuristic::new(&grounded, kind),
                    &grounded,
                    &task.instance,
                )
            };
            (super::heuristic_search(&task, h, self.args)?, ground_s)
        };
        let run = Run {
            engine: "compiled",
            fallback: None,
            args: self.args,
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
    args: &SearchArgs,
    exhaust: bool,
) -> Result<Report, CliError> {
    if args.engine == EngineArg::Interpreted {
        return interpreted(domain, problem, args, exhaust, None);
    }
    let reason = match compiled_match(domain) {
        Ok(spec) => {
            let visitor = Compiled {
                domain,
                problem,
                args,
                exhaust,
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
    if args.engine == EngineArg::Compiled {
        return Err(CliError::Usage(format!("--engine compiled: {reason}")));
    }
    interpreted(domain, problem, args, exhaust, Some(reason))
}
