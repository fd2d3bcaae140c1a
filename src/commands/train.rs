//! `gasp train`: the configuration resolved from its preset, file and flags (in that order,
//! each over the last), the run directory opened or resumed, its iterations played under a
//! progress bar, and a summary on stdout.

use std::path::{Path, PathBuf};

use gasp::files::read_source;
use gasp::phase::{in_phase, Phase};
use gasp::sources::Folder;
use gasp::training::{check_run_folder, recorded, Metrics, Open, Run, Subject};
use gasp::Error;
use gasp_runtime::budget::Budget;
use gasp_runtime::rl::train::TrainError;
use gasp_runtime::rl::{Preset, ProblemsSection, TrainConfig};

use super::CommandOutcome;
use crate::cli::{PresetArg, TrainArgs};

pub fn run(args: TrainArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let (dir, how) = match (&args.out, &args.resume) {
        (_, Some(dir)) => (dir.clone(), Open::Resume),
        (Some(dir), None) => (dir.clone(), Open::Out),
        (None, None) => {
            return Err(Error::Usage(
                "give --out RUN_DIR or --resume RUN_DIR".into(),
            ))
        }
    };
    let config = resolve(&args, &dir, how, &budget)?;
    let threads = crate::limits::worker_threads(args.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Usage(format!("--threads: {e}")))?;
    let recorded = recorded(&dir, &config)?;
    let subject = Subject::new(&config, &budget, recorded.as_ref())?;
    let mut run = Run::open(&dir, config, &subject, budget, how)?;
    if let Some(before) = run.moved_from() {
        eprintln!(
            "note: the run goes on with {} (it was trained with {}); its config.toml names them",
            files_of(&run.config().problems),
            files_of(before)
        );
    }
    pool.install(|| in_phase(Phase::Training, || train(&mut run, &dir, budget)))?;
    crate::report::print(&summary(&run))?;
    Ok(CommandOutcome::Success)
}

/// The share of episodes a run on a folder of problems replays at earlier sizes by default
/// ([`gasp_runtime::rl::Replay`]).
const FOLDER_REPLAY: f32 = 0.5;

/// The run's configuration: a `--resume` without `--config` or `--preset` starts from the
/// run's own, anything else from the file or the preset (fast by default); then the flags. A
/// new run on a folder of problems without `--config` trains on the whole folder but the
/// problems it holds out ([`Folder`]): the curriculum from its smallest training problem to
/// its largest, half of the episodes replaying the sizes before the current one, and the
/// evaluations on the held-out problems (as many as there are, up to `eval.problems`), the
/// larger one at the largest size.
fn resolve(args: &TrainArgs, dir: &Path, how: Open, budget: &Budget) -> Result<TrainConfig, Error> {
    let preset = args.preset.map(|p| match p {
        PresetArg::Paper => Preset::Paper,
        PresetArg::Fast => Preset::Fast,
    });
    if how == Open::Resume {
        check_run_folder(dir)?;
    }
    let mut c = match (&args.config, preset) {
        (Some(path), preset) => {
            let c = TrainConfig::parse(&read_source(path, budget)?)?;
            if preset.is_some_and(|p| p != c.preset) {
                return Err(Error::Usage(format!(
                    "--preset conflicts with {}, which builds on the {:?} preset",
                    path.display(),
                    c.preset
                )));
            }
            c
        }
        (None, None) if how == Open::Resume => Run::saved_config(dir)?.ok_or_else(|| {
            Error::Usage(format!(
                "{}: holds no run to resume (no config.toml)",
                dir.display()
            ))
        })?,
        (None, preset) => TrainConfig::preset(preset.unwrap_or(Preset::Fast)),
    };
    if let Some(domain) = &args.domain {
        c.problems.domain = if domain.ends_with(".pddl") {
            absolute(Path::new(domain))?
        } else {
            domain.clone()
        };
        c.problems.sidecar.clear();
    }
    if let Some(sidecar) = &args.sidecar {
        c.problems.sidecar = absolute(sidecar)?;
    }
    if let Some(folder) = &args.problems {
        c.problems.folder = absolute(folder)?;
        if args.config.is_none() && how != Open::Resume {
            let (train, held) = Folder::split(Folder::files_of(folder)?.len());
            (c.curriculum.base, c.curriculum.max) = (1, train);
            c.curriculum.replay = FOLDER_REPLAY;
            c.eval.larger_size = train;
            c.eval.problems = held.clamp(1, c.eval.problems);
        }
    }
    if let Some(r) = args.curriculum {
        (c.curriculum.base, c.curriculum.max) = (r.0, r.1);
    }
    if let Some(r) = args.targets {
        (c.problems.min_targets, c.problems.max_targets) = (r.0, r.1);
    }
    if args.random_sizes {
        c.curriculum.random_sizes = true;
    }
    if let Some(n) = args.iterations {
        c.iterations = n;
    }
    if let Some(n) = args.episodes {
        c.episodes = n;
    }
    if let Some(s) = args.seed {
        c.seed = s;
    }
    if let Some(k) = args.checkpoint_every {
        c.checkpoint_every = k;
    }
    c.validate().map_err(Error::Usage)?;
    Ok(c)
}

/// The domain file of `problems`, and its sidecar if it names one.
fn files_of(problems: &ProblemsSection) -> String {
    match problems.sidecar.as_str() {
        "" => format!("the domain file {}", problems.domain),
        sidecar => format!(
            "the domain file {} and the sidecar {sidecar}",
            problems.domain
        ),
    }
}

/// `path` made absolute, so the run's configuration names it from any directory.
fn absolute(path: &Path) -> Result<String, Error> {
    let full = std::fs::canonicalize(path).map_err(|source| Error::Io {
        path: path.into(),
        source,
    })?;
    Ok(full.to_string_lossy().into_owned())
}

pub fn train(run: &mut Run<'_>, dir: &Path, budget: Budget) -> Result<(), Error> {
    let total = run.config().iterations as u64;
    let bar = super::progress_bar(total, "training")?;
    bar.set_position(run.iteration());
    bar.set_message(format!("size {}", run.size()));
    if run.done() {
        bar.finish_and_clear();
        eprintln!("note: {} is a complete run", dir.display());
        return Ok(());
    }
    let mut shown = Shown::default();
    while !run.done() {
        let stopped = budget.check().map_err(TrainError::Budget).err();
        let result = match stopped {
            Some(e) => Err(Error::Train(e)),
            None => run.step().map(Metrics::clone),
        };
        let m = match result {
            Ok(m) => m,
            Err(Error::Train(TrainError::Budget(exhausted))) => {
                bar.abandon();
                run.checkpoint()?;
                let model = match run.model_iteration() {
                    Some(i) => format!(
                        "its model is the best evaluated policy, of iteration {}",
                        i + 1
                    ),
                    None => {
                        run.write_model()?;
                        format!(
                            "its model is the policy after iteration {} (none was evaluated)",
                            run.metrics().len()
                        )
                    }
                };
                return Err(Error::Limit(format!(
                    "{exhausted} while training, after {} of {total} iterations; {model}; its \
                     checkpoint holds the first {}: continue the run from there with `gasp \
                     train --resume {}`",
                    run.metrics().len(),
                    run.checkpointed(),
                    dir.display()
                )));
            }
            Err(e) => {
                bar.abandon();
                return Err(e);
            }
        };
        shown.update(&m);
        bar.set_position(run.iteration());
        bar.set_message(shown.message(run.size()));
        if bar.is_hidden() && m.eval_success.is_some() {
            eprintln!(
                "iteration {}/{total} · {} · {:.0} s",
                m.iteration + 1,
                shown.message(run.size()),
                m.elapsed_s
            );
        }
    }
    bar.finish_and_clear();
    Ok(())
}

/// The latest figures the progress bar shows.
#[derive(Default)]
struct Shown {
    train: f64,
    reward: f64,
    eval: Option<(usize, f64, usize, f64)>,
}

impl Shown {
    fn update(&mut self, m: &Metrics) {
        self.train = m.train_success;
        self.reward = m.train_mean_reward;
        if let (Some(s), Some(e), Some(ls), Some(le)) = (
            m.eval_size,
            m.eval_success,
            m.eval_larger_size,
            m.eval_larger_success,
        ) {
            self.eval = Some((s, e, ls, le));
        }
    }

    fn message(&self, size: usize) -> String {
        let mut text = format!(
            "size {size} · train {:.0}% · reward {:.2}",
            self.train * 100.0,
            self.reward
        );
        if let Some((s, e, ls, le)) = self.eval {
            text.push_str(&format!(
                " · eval {s}: {:.0}%, {ls}: {:.0}%",
                e * 100.0,
                le * 100.0
            ));
        }
        text
    }
}

fn summary(run: &Run<'_>) -> String {
    let c = run.config();
    let mut text = format!("run         {}\n", run.dir().display());
    let sizes = if c.curriculum.random_sizes {
        "random sizes"
    } else {
        "curriculum"
    };
    text.push_str(&format!(
        "domain      {}\niterations  {} of {} ({sizes} {}..{})\n",
        c.problems.domain,
        run.iteration(),
        c.iterations,
        c.curriculum.base,
        c.curriculum.max
    ));
    let evaluated = run
        .metrics()
        .iter()
        .rev()
        .find(|m| m.eval_success.is_some());
    if let Some(m) = evaluated {
        for (size, success, reward, length) in [
            (
                m.eval_size,
                m.eval_success,
                m.eval_mean_reward,
                m.eval_plan_length,
            ),
            (
                m.eval_larger_size,
                m.eval_larger_success,
                m.eval_larger_mean_reward,
                m.eval_larger_plan_length,
            ),
        ] {
            if let (Some(size), Some(success), Some(reward)) = (size, success, reward) {
                let length = length.map_or("none solved".into(), |l| format!("plan length {l:.1}"));
                text.push_str(&format!(
                    "eval        size {size}: {:.0}% of {} solved greedily, mean reward {reward:.2}, \
                     {length}\n",
                    success * 100.0,
                    c.eval.problems
                ));
            }
        }
    }
    if let Some(m) = run.metrics().last() {
        text.push_str(&format!("wall        {:.1} s\n", m.elapsed_s));
    }
    if run.done() {
        let model: PathBuf = run.dir().join("model.safetensors");
        let of = run.model_iteration().map_or(String::new(), |i| {
            format!(" (iteration {}, the best evaluated)", i + 1)
        });
        text.push_str(&format!("model       {}{of}\n", model.display()));
    }
    text
}
