//! Choosing and running an engine: the compiled code of a domain in `domains/` when the input
//! domain has its structure (name and fingerprint), the interpreted grounder otherwise; the
//! validated [`SearchConfig`] every phase of a search receives; and the feature layout of a
//! domain, compiled or computed.

use std::time::Instant;

use serde::Serialize;

use gasp_compiler::analysis::fingerprint::fingerprint;
use gasp_compiler::{Domain, Problem};
use gasp_runtime::compiled::{CompiledDomain, CompiledTask, FluentView, Instance, Visitor};
use gasp_runtime::heuristics::{Heuristic, LandmarkCount, Relaxation, RelaxedHeuristic};
use gasp_runtime::search::{
    self, BfsConfig, Evaluation, EveryAction, GbfsConfig, Limits, NeighbourhoodConfig, Outcome,
    SearchTask, ShortenConfig, Stats, Status, TieBreak,
};
use gasp_runtime::task::{Packed, Unpacking};
use gasp_runtime::Task;

use crate::error::Error;
use crate::phase::{in_phase, set_phase, Phase};

/// The search algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algorithm {
    /// Breadth-first search (optimal for unit costs).
    Bfs,
    /// A* with h_max (optimal).
    AstarHmax,
    /// Greedy best-first search with h_add.
    GbfsHadd,
    /// Greedy best-first search with h_FF and preferred operators.
    GbfsFf,
}

impl Algorithm {
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Bfs => "bfs",
            Algorithm::AstarHmax => "astar-hmax",
            Algorithm::GbfsHadd => "gbfs-hadd",
            Algorithm::GbfsFf => "gbfs-ff",
        }
    }

    /// Its plans are shortest ones.
    pub fn is_optimal(self) -> bool {
        matches!(self, Algorithm::Bfs | Algorithm::AstarHmax)
    }
}

/// Which successor generator runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineChoice {
    /// Compiled when the domain matches a compiled one, else interpreted.
    Auto,
    /// The domain's compiled code; an error if there is none or the problem breaks its
    /// state packing.
    Compiled,
    /// The grounded task, interpreted, on packed states ([`Packed`]).
    Interpreted,
    /// The grounded task, interpreted, on states of one bit per fluent.
    Unpacked,
    /// The grounded task on states of one bit per fluent, testing every ground action in
    /// every state ([`gasp_runtime::search::EveryAction`]).
    Unindexed,
}

/// A validated search configuration: the algorithm, its limits and what follows it.
#[derive(Clone, Copy, Debug)]
pub struct SearchConfig {
    pub algorithm: Algorithm,
    pub engine: EngineChoice,
    pub limits: Limits,
    /// Plan shortening (depth 0 after an optimal search: its plan cannot get shorter).
    pub shorten: ShortenConfig,
    /// Plan neighbourhood graph search after shortening (no states after an optimal search).
    ///
    /// Rationale: greedy plans keep detours that shortcuts of 3 steps do not reach; measured
    /// with `gasp plan` (lazy, newest-first ties, 2026-12-19), 100,000 states: blocks 13-0
    /// 124 -> 96 steps (0.21 -> 0.28 s), grid prob03 100 -> 95, freecell 9-5 83 -> 73
    /// (0.9 -> 4.2 s), logistics00 12-0 47 -> 45. The budget bounds it and a plan found is
    /// kept, so it costs no coverage.
    pub neighbourhood: NeighbourhoodConfig,
    pub evaluation: Evaluation,
    pub ties: TieBreak,
    /// gbfs-ff only: alternate with the landmark-count heuristic, as LAMA does (lazy
    /// evaluation only).
    ///
    /// Rationale: on the IPC corpus (`gasp bench corpus`, 30 s a run), lazy oldest-first
    /// gbfs-ff solved 85/94 without landmarks and 87/94 with them (depot p12 in 1.9 s, tidybot
    /// p15, which lama-first does not solve), and its plans went from 0.50x-1.54x to
    /// 0.36x-1.58x lama-first's. Those were Zhu-Givan landmarks without orderings; with
    /// LAMA's (orderings, landmarks needed again; 2026-12-20, load 2.8-3.7) gbfs-ff solved
    /// 90/94 as before (lama-first 90/94 in the same run) but depots-typed instance-12 and
    /// thoughtful p13_7_86 in place of tidybot p11 and p15, with plans 0.98x (0.39x-1.58x)
    /// lama-first's instead of 1.00x (0.36x-3.00x).
    pub landmarks: bool,
    /// Lazy greedy searches: start over with the other tie-breaking after this many
    /// expansions without a plan ([`GbfsConfig::restart_after`]).
    pub restart_after: Option<u64>,
    /// Breadth-first search only: expand the whole reachable space.
    pub exhaust: bool,
}

/// gbfs-ff's default [`SearchConfig::restart_after`] with landmarks.
///
/// Rationale: on the IPC corpus (`gasp bench corpus`, 30 s a run, 2026-12-19, load 4-5 on 2
/// cores), lazy gbfs-ff with landmarks solved 87/94 with oldest-first ties and 85/94 with
/// newest-first ones; three problems oldest-first ran out of time on (quantum-layout p01,
/// snake p11, thoughtful p13_7_86: 0.78M-1.77M expansions in 30 s) newest-first solved in
/// 355-1,612 expansions, and oldest-first's solved problems took at most 270,261
/// expansions but snake p15 (842,029, which newest-first solves too).
pub const RESTART_AFTER: u64 = 500_000;

/// Runs the chosen search on `task`; `heuristic` makes the relaxation heuristics and
/// `landmarks` the landmark-count heuristic.
pub fn search<T: SearchTask, H: Heuristic<T::Action>, L: Heuristic<T::Action>>(
    task: &T,
    heuristic: impl Fn(Relaxation) -> H,
    landmarks: impl Fn() -> L,
    config: &SearchConfig,
) -> Outcome<T::Action> {
    in_phase(Phase::Searching, || match config.algorithm {
        Algorithm::Bfs => blind_search(task, config),
        _ => heuristic_search(task, heuristic, landmarks, config),
    })
}

/// Breadth-first search (the only search that needs no heuristic).
pub fn blind_search<T: SearchTask>(task: &T, config: &SearchConfig) -> Outcome<T::Action> {
    search::bfs(
        task,
        &BfsConfig {
            limits: config.limits,
            exhaust: config.exhaust,
        },
    )
}

pub fn heuristic_search<T: SearchTask, H: Heuristic<T::Action>, L: Heuristic<T::Action>>(
    task: &T,
    heuristic: impl Fn(Relaxation) -> H,
    landmarks: impl Fn() -> L,
    config: &SearchConfig,
) -> Outcome<T::Action> {
    let limits = config.limits;
    let greedy = |preferred_operators| GbfsConfig {
        limits,
        preferred_operators,
        evaluation: config.evaluation,
        ties: config.ties,
        restart_after: config.restart_after,
    };
    match config.algorithm {
        Algorithm::Bfs => blind_search(task, config),
        Algorithm::AstarHmax => search::astar(task, &mut heuristic(Relaxation::Max), limits),
        Algorithm::GbfsHadd => search::gbfs(task, &mut heuristic(Relaxation::Add), &greedy(false)),
        Algorithm::GbfsFf if config.landmarks => {
            let (mut ff, mut lm) = (heuristic(Relaxation::FF), landmarks());
            let both: [&mut dyn Heuristic<T::Action>; 2] = [&mut ff, &mut lm];
            search::lazy_alternating(task, &mut { both }, &greedy(true))
        }
        Algorithm::GbfsFf => search::gbfs(task, &mut heuristic(Relaxation::FF), &greedy(true)),
    }
}

/// The feature layout of `domain`: the compiled domain's column table when `domain` has the
/// structure of a compiled one, else the same table computed at run time.
pub fn feature_layout(
    domain: &gasp_compiler::Domain,
    spatial: Option<gasp_runtime::graph::SpatialConfig>,
    config: gasp_runtime::graph::GraphConfig,
) -> gasp_runtime::graph::FeatureLayout {
    let compiled = compiled_match(domain).ok().map(|spec| spec.layout);
    gasp_runtime::graph::FeatureLayout::new(domain, compiled, spatial, config)
}

/// What a search on either engine produced, in engine-independent terms.
pub struct Report {
    pub engine: &'static str,
    /// Why the interpreted engine ran when the compiled one was allowed.
    pub fallback: Option<String>,
    /// The interpreted engine's packed state layout.
    pub packing: Option<PackingReport>,
    pub status: Status,
    /// The plan's steps as IPC text lines, after shortening and improvement.
    pub plan: Option<Vec<String>>,
    pub found_length: Option<usize>,
    pub stats: Stats,
    /// Grounding (interpreted) or instantiation (compiled, plus grounding for heuristics).
    pub ground_s: f64,
    pub shorten_s: f64,
    pub state_words: usize,
}

/// How the interpreted engine packed its states.
#[derive(Clone, Debug, Serialize)]
pub struct PackingReport {
    /// Fields, one per packed mutex group.
    pub fields: usize,
    /// Fluents stored in fields rather than as bits.
    pub packed_fluents: usize,
    pub fluents: usize,
    /// Significant bits of a state.
    pub bits: usize,
    /// Mutex candidates that the initial state breaks, whose atoms stay bits, and why.
    pub unpacked: Vec<String>,
}

impl PackingReport {
    fn new(packed: &Packed<'_>, domain: &Domain, problem: &Problem) -> PackingReport {
        let task = packed.task;
        let p = &packed.packing;
        PackingReport {
            fields: p.fields(),
            packed_fluents: p.packed_fluents(),
            fluents: task.num_fluents(),
            bits: p.bits(),
            unpacked: p
                .unpacked()
                .iter()
                .map(|b| {
                    let predicate = &task.names.predicates[b.candidate.predicate];
                    let by = if b.candidate.fixed.is_empty() {
                        "as one group".to_string()
                    } else {
                        let positions: Vec<String> = b
                            .candidate
                            .fixed
                            .iter()
                            .map(|i| (i + 1).to_string())
                            .collect();
                        format!("grouped by argument {}", positions.join(", "))
                    };
                    format!(
                        "`{predicate}` {by} is not an invariant: :init holds {} and {}",
                        problem.atom_text(domain, &b.atoms[0]),
                        problem.atom_text(domain, &b.atoms[1])
                    )
                })
                .collect(),
        }
    }
}

/// Shortens the plan found and names its steps: the engine-independent [`Report`].
struct Run<'a> {
    engine: &'static str,
    fallback: Option<String>,
    packing: Option<PackingReport>,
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
                let shorter = search::shorten(task, plan, &self.config.shorten);
                search::improve(task, &shorter, &self.config.neighbourhood)
            });
            outcome.stats.plan_length = Some(plan.len());
        }
        Report {
            engine: self.engine,
            fallback: self.fallback,
            packing: self.packing,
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

fn ground(domain: &Domain, problem: &Problem, config: &SearchConfig) -> Result<Task, Error> {
    Ok(in_phase(Phase::Grounding, || {
        Task::ground_within(domain, problem, &config.limits.budget)
    })?)
}

fn interpreted(
    domain: &Domain,
    problem: &Problem,
    config: &SearchConfig,
    fallback: Option<String>,
) -> Result<Report, Error> {
    let t = Instant::now();
    let task = ground(domain, problem, config)?;
    let ground_s = t.elapsed().as_secs_f64();
    let h = |kind| RelaxedHeuristic::new(&task, kind);
    let lm = || LandmarkCount::new(&task, &config.limits.budget);
    let text = |a| task.action_text(a);
    let run = |engine, packing| Run {
        engine,
        fallback: fallback.clone(),
        packing,
        config,
        ground_s,
    };
    Ok(match config.engine {
        EngineChoice::Unindexed => {
            let every = EveryAction(&task);
            let outcome = search(&every, h, lm, config);
            run("unindexed", None).report(&every, outcome, text)
        }
        EngineChoice::Unpacked => {
            run("unpacked", None).report(&task, search(&task, h, lm, config), text)
        }
        EngineChoice::Auto | EngineChoice::Compiled | EngineChoice::Interpreted => {
            let packed = in_phase(Phase::Grounding, || Packed::new(&task));
            let ground_s = t.elapsed().as_secs_f64();
            let outcome = search(
                &packed,
                |kind| Unpacking::new(h(kind), &packed),
                || Unpacking::new(lm(), &packed),
                config,
            );
            Run {
                ground_s,
                ..run(
                    "interpreted",
                    Some(PackingReport::new(&packed, domain, problem)),
                )
            }
            .report(&packed, outcome, text)
        }
    })
}

struct Compiled<'a> {
    domain: &'a Domain,
    problem: &'a Problem,
    config: &'a SearchConfig,
}

impl Visitor for Compiled<'_> {
    type Output = Result<Result<Report, String>, Error>;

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
        let (outcome, ground_s) = if self.config.algorithm == Algorithm::Bfs {
            let ground_s = t.elapsed().as_secs_f64();
            let outcome = in_phase(Phase::Searching, || blind_search(&task, self.config));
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
            let lm = || {
                FluentView::new(
                    LandmarkCount::new(&grounded, &self.config.limits.budget),
                    &grounded,
                    &task.instance,
                )
            };
            (search(&task, h, lm, self.config), ground_s)
        };
        let run = Run {
            engine: "compiled",
            fallback: None,
            packing: None,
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

pub fn solve(domain: &Domain, problem: &Problem, config: &SearchConfig) -> Result<Report, Error> {
    if matches!(
        config.engine,
        EngineChoice::Interpreted | EngineChoice::Unpacked | EngineChoice::Unindexed
    ) {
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
    if config.engine == EngineChoice::Compiled {
        return Err(Error::Usage(format!("--engine compiled: {reason}")));
    }
    interpreted(domain, problem, config, Some(reason))
}
