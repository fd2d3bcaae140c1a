//! `gasp eval`: a trained policy against the classical planners on unseen problems
//! ([`gasp::eval`]), with a progress bar; the table on standard output, the files in the
//! output directory.

use std::path::{Path, PathBuf};

use gasp_compiler::Domain;
use gasp_runtime::budget::Budget;

use super::CommandOutcome;
use crate::cli::{EvalArgs, GenerateDomain};
use crate::report::print;
use gasp::eval::{self, EvalConfig, EvalDomain, Planners, RunRecord, Summary};
use gasp::files::{self, OutputFile, Sidecar};
use gasp::generators::droneworld::DroneDomain;
use gasp::learned::Model;
use gasp::Error;

/// The domain of `which`, its sidecar and its file name in the output directory.
pub fn builtin(which: EvalDomain) -> Result<(Domain, Option<Sidecar>, &'static str), Error> {
    Ok(match which {
        EvalDomain::Drones(d) => {
            let domain = gasp::builtin::domain(d)?;
            let sidecar = gasp::builtin::sidecar(d, &domain)?;
            let name = match d {
                DroneDomain::Simple => "droneworld_simple.pddl",
                DroneDomain::Scan => "droneworld_scan.pddl",
            };
            (domain, Some(sidecar), name)
        }
        EvalDomain::Blocksworld => (gasp::builtin::blocksworld()?, None, "blocksworld.pddl"),
    })
}

/// The domain text of `which` and its sidecar's, as built in.
fn builtin_texts(which: EvalDomain) -> (&'static str, Option<&'static str>) {
    match which {
        EvalDomain::Drones(d) => {
            let (_, pddl, toml) = gasp::builtin::texts(d);
            (pddl, Some(toml))
        }
        EvalDomain::Blocksworld => (gasp::builtin::BLOCKSWORLD, None),
    }
}

/// A `fast-downward` executable on PATH.
pub fn fast_downward() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join("fast-downward"))
        .find(|exe| exe.is_file())
}

/// The evaluation `args` ask for, checked (sizes, counts, targets) before anything is
/// written or trained.
pub fn config(args: &EvalArgs, budget: Budget) -> Result<EvalConfig, Error> {
    let which = match args.domain {
        GenerateDomain::DroneworldSimple => EvalDomain::Drones(DroneDomain::Simple),
        GenerateDomain::DroneworldScan => EvalDomain::Drones(DroneDomain::Scan),
        GenerateDomain::Blocksworld => EvalDomain::Blocksworld,
    };
    let targets = match (which, args.targets) {
        (EvalDomain::Drones(DroneDomain::Scan), None) => (1, 3),
        (EvalDomain::Drones(DroneDomain::Scan), Some(r)) => (r.0, r.1),
        (_, Some(_)) => {
            return Err(Error::Usage(
                "--targets applies to droneworld_scan only".into(),
            ))
        }
        (_, None) => (0, 0),
    };
    let config = EvalConfig {
        domain: which,
        sizes: args.widths.clone(),
        n: args.n,
        targets,
        obstacles: args.obstacles,
        time_limit: args.run_time_limit.0,
        fast_downward: fast_downward(),
        budget,
    };
    config.check()?;
    Ok(config)
}

pub fn run(args: EvalArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let config = config(&args, budget)?;
    let which = config.domain;
    let problems = eval::problems(&config, &args.out.join("problems"))?;
    let (domain, sidecar, domain_file) = builtin(which)?;
    let model = Model::load(args.model.as_deref(), &domain, sidecar)?;
    let written = Written::prepare(&args.out)?;
    let domain_path = args.out.join(domain_file);
    let (pddl, toml) = builtin_texts(which);
    let mut inputs: Vec<(PathBuf, &[u8])> = vec![(domain_path.clone(), pddl.as_bytes())];
    inputs.extend(toml.map(|t| (domain_path.with_extension("toml"), t.as_bytes())));
    inputs.extend(
        problems
            .iter()
            .map(|p| (p.path.clone(), p.text.text().as_bytes())),
    );
    let outputs: Vec<OutputFile> = inputs
        .iter()
        .map(|(path, _)| OutputFile::prepare(path))
        .collect::<Result<_, _>>()?;
    let pairs: Vec<(&OutputFile, &[u8])> = outputs
        .iter()
        .zip(&inputs)
        .map(|(o, (_, bytes))| (o, *bytes))
        .collect();
    let earlier = eval::remove_earlier_problems(&args.out.join("problems"), &problems)?;
    if earlier > 0 {
        eprintln!(
            "note: removed {earlier} problem(s) of an earlier evaluation from {}",
            args.out.join("problems").display()
        );
    }
    files::write_all(&pairs)?;
    eprintln!(
        "evaluating {} on {} problems ({} a size) with {}{}",
        model.origin.display(),
        problems.len(),
        config.n,
        config
            .planners()
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", "),
        match &config.fast_downward {
            Some(exe) => format!(" ({})", exe.display()),
            None => String::new(),
        }
    );
    let untrained = model.untrained()?;
    let planners = Planners {
        domain: &domain,
        domain_path: &domain_path,
        model: &model,
        untrained: &untrained,
        config: &config,
    };
    let records = with_progress(&planners, &problems)?;
    let rows = eval::summarize(&records, &config.planners(), &config.sizes);
    print(&eval::summary_table(&rows))?;
    written.write(&records, &rows, &config)?;
    let not_run = records.iter().filter(|r| r.status == "not-run").count();
    if not_run > 0 {
        return Err(Error::Limit(format!(
            "time limit reached while evaluating: {not_run} of {} runs not run (recorded as \
             not-run in {})",
            records.len(),
            args.out.join("runs.csv").display()
        )));
    }
    Ok(CommandOutcome::Success)
}

fn with_progress(
    planners: &Planners,
    problems: &[eval::EvalProblem],
) -> Result<Vec<RunRecord>, Error> {
    let total = (problems.len() * planners.config.planners().len()) as u64;
    let bar = super::progress_bar(total, "evaluating")?;
    let result = eval::evaluate(planners, problems, |r| {
        bar.set_message(format!(
            "size {} · {} {}",
            r.size,
            r.planner.name(),
            if r.solved {
                "solved"
            } else {
                r.status.as_str()
            }
        ));
        bar.inc(1);
    });
    bar.finish_and_clear();
    result
}

/// The result files, checked before the work.
struct Written {
    dir: PathBuf,
    runs: OutputFile,
    summary: OutputFile,
    figures: Vec<OutputFile>,
}

impl Written {
    fn prepare(dir: &Path) -> Result<Written, Error> {
        std::fs::create_dir_all(dir.join("problems")).map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let file = |name: &str| OutputFile::prepare(&dir.join(name));
        Ok(Written {
            dir: dir.to_path_buf(),
            runs: file("runs.csv")?,
            summary: file("summary.csv")?,
            figures: eval::FIGURES
                .iter()
                .map(|n| file(n))
                .collect::<Result<_, Error>>()?,
        })
    }

    fn write(
        &self,
        records: &[RunRecord],
        rows: &[Summary],
        config: &EvalConfig,
    ) -> Result<(), Error> {
        let runs = eval::runs_csv(records);
        let summary = eval::summary_csv(rows);
        let figures = eval::figures(records, &config.planners())?;
        let mut writes: Vec<(&OutputFile, &[u8])> = vec![
            (&self.runs, runs.as_bytes()),
            (&self.summary, summary.as_bytes()),
        ];
        for (out, bytes) in self.figures.iter().zip(&figures) {
            writes.push((out, bytes));
        }
        files::write_all(&writes)?;
        eprintln!(
            "wrote {0}/summary.csv, {0}/runs.csv, {0}/success-vs-time.png and \
             {0}/success-vs-expanded.png (problems in {0}/problems)",
            self.dir.display()
        );
        Ok(())
    }
}
