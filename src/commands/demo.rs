//! `gasp demo`: the main job on a built-in default. Generates a droneworld_scan problem,
//! plans it with gbfs-ff, validates the plan on the lifted domain and draws the flight.

use std::sync::Arc;
use std::time::Instant;

use gasp_compiler::Source;
use gasp_runtime::budget::Budget;
use gasp_runtime::heuristics::{Relaxation, RelaxedHeuristic};
use gasp_runtime::plan::{format_plan, read_plan, validate};
use gasp_runtime::search::{self, GbfsConfig, Limits, ShortenConfig, Status};
use gasp_runtime::Task;

use super::CommandOutcome;
use crate::cli::DemoArgs;
use crate::report::print;
use gasp::generators::droneworld::{generate, DroneDomain, DroneworldConfig};
use gasp::phase::{in_phase, Phase};
use gasp::Error;

pub fn run(args: DemoArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let start = Instant::now();
    let config = DroneworldConfig {
        domain: DroneDomain::Scan,
        width: args.width,
        height: args.width,
        obstacles: args.obstacles,
        targets: args.targets,
        seed: args.seed,
    };
    let generated = in_phase(Phase::Generating, || generate(&config))?;
    let domain = gasp::builtin::domain(DroneDomain::Scan)?;
    let problem_source: Arc<Source> =
        Source::new(format!("{}.pddl", generated.name), generated.pddl.clone());
    let problem = gasp_compiler::load_problem(&domain, &problem_source)?;
    let task = in_phase(Phase::Grounding, || {
        Task::ground_within(&domain, &problem, &budget)
    })?;
    let outcome = in_phase(Phase::Searching, || {
        let mut h = RelaxedHeuristic::new(&task, Relaxation::FF);
        search::gbfs(
            &task,
            &mut h,
            &GbfsConfig {
                preferred_operators: true,
                limits: Limits {
                    budget,
                    max_expansions: None,
                },
                ..GbfsConfig::default()
            },
        )
    });
    print(&format!(
        "droneworld_scan {w}x{w}, {} targets, {:.0}% obstacles, seed {}: {} fluents, {} ground actions\n",
        args.targets,
        args.obstacles * 100.0,
        args.seed,
        task.num_fluents(),
        task.actions.len(),
        w = args.width
    ))?;
    let Some(plan) = outcome.plan.filter(|_| outcome.status == Status::Solved) else {
        print(&format!("no plan found ({:?})\n", outcome.status))?;
        return Ok(CommandOutcome::Failure);
    };
    let found = plan.len();
    let shorten = ShortenConfig {
        budget,
        ..ShortenConfig::default()
    };
    let plan = in_phase(Phase::Shortening, || {
        search::shorten(&task, &plan, &shorten)
    });
    let steps: Vec<String> = plan.iter().map(|&a| task.action_text(a)).collect();
    let text = format_plan(&steps);
    let steps = read_plan(&domain, &problem, &Source::new("plan", text.clone()))?;
    let validation = validate(&domain, &problem, &steps);
    print(&format!(
        "gbfs-ff: plan of {} steps ({found} as found), {} states expanded; validated: {}; {:.3} s in all\n",
        plan.len(),
        outcome.stats.expanded,
        if validation.is_valid() { "yes" } else { "NO" },
        start.elapsed().as_secs_f64()
    ))?;
    let visited: Vec<(usize, usize)> = text
        .lines()
        .filter(|l| l.contains("-forward"))
        .filter_map(|l| {
            l.trim_end_matches(')')
                .split_whitespace()
                .last()
                .and_then(cell)
        })
        .collect();
    print(&format!("{}\n", draw(args.width, &generated, &visited)))?;
    if args.print_plan {
        print(&text)?;
    }
    Ok(if validation.is_valid() {
        CommandOutcome::Success
    } else {
        CommandOutcome::Failure
    })
}

fn cell(name: &str) -> Option<(usize, usize)> {
    let mut parts = name.strip_prefix("p_")?.split('_');
    Some((parts.next()?.parse().ok()?, parts.next()?.parse().ok()?))
}

/// The grid, north up: `#` obstacle, `T` target, `S` start, `G` goal, `*` the flight path.
fn draw(
    width: usize,
    p: &gasp::generators::droneworld::DroneworldProblem,
    path: &[(usize, usize)],
) -> String {
    let mut grid = vec![vec!['.'; width]; width];
    for &(x, y) in &p.obstacles {
        grid[y][x] = '#';
    }
    for &(x, y) in path {
        grid[y][x] = '*';
    }
    for &(x, y) in &p.targets {
        grid[y][x] = 'T';
    }
    grid[p.start.1][p.start.0] = 'S';
    grid[p.goal.1][p.goal.0] = 'G';
    grid.iter()
        .rev()
        .map(|row| row.iter().collect::<String>())
        .collect::<Vec<_>>()
        .join("\n")
}
