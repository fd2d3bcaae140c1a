use gasp_compiler::{load_domain, load_problem, Source};

use super::*;
use crate::graph::fixtures::{scan_grid, SCAN, SCAN_SIDECAR};
use crate::graph::GraphConfig;
use crate::rl::config::Preset;

/// Obstacle-free droneworld_scan grids of side `size` (one target in a corner), whatever the
/// seed.
struct Grids(Domain);

impl ProblemSource for Grids {
    type Error = gasp_compiler::Error;

    fn problem(&self, size: usize, _seed: u64) -> Result<Problem, Self::Error> {
        load_problem(&self.0, &Source::new("grid.pddl", scan_grid(size)))
    }

    fn max_size(&self) -> Option<usize> {
        None
    }
}

fn config(seed: u64) -> TrainConfig {
    let mut c = TrainConfig::preset(Preset::Fast);
    c.seed = seed;
    c.episodes = 16;
    c.model.hidden = 32;
    c.ppo.learning_rate = 1e-3;
    c.ppo.batch = 128;
    c.curriculum.base = 3;
    c.curriculum.max = 4;
    c.curriculum.threshold = 6;
    c.eval.larger_size = 4;
    c
}

/// The scan domain, its layouts and the grids source, owned for the tests' settings.
struct World {
    domain: Domain,
    spatial: SpatialConfig,
    layout: FeatureLayout,
    actions: ActionLayout,
    source: Grids,
}

impl World {
    fn new() -> World {
        let domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
        let spatial = SpatialConfig::parse(&Source::new("d.toml", SCAN_SIDECAR), &domain).unwrap();
        let layout =
            FeatureLayout::new(&domain, None, Some(spatial.clone()), GraphConfig::default());
        let actions = ActionLayout::new(&domain);
        let source = Grids(domain.clone());
        World {
            domain,
            spatial,
            layout,
            actions,
            source,
        }
    }

    fn setting(&self) -> Setting<'_, Grids> {
        Setting {
            source: &self.source,
            domain: &self.domain,
            spatial: Some(&self.spatial),
            layout: &self.layout,
            actions: &self.actions,
            budget: Budget::UNLIMITED,
        }
    }
}

fn run(iterations: usize, threads: usize) -> (Vec<IterationReport>, (usize, f64, f64), Schedule) {
    let world = World::new();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut trainer = Trainer::new(config(5), world.setting()).unwrap();
        let reports = (0..iterations)
            .map(|_| trainer.iteration().unwrap())
            .collect();
        let eval = trainer.evaluate(3, 4, 1000).unwrap();
        (reports, eval, trainer.schedule)
    })
}

/// Measured: 5 goals in the first 5 iterations of 16 episodes, 57 in the last 5, the size
/// grown from 3 to 4.
#[test]
fn training_learns_the_small_grid_and_climbs_the_curriculum() {
    let (reports, _, schedule) = run(60, 2);
    let first: usize = reports[..5].iter().map(|r| r.successes).sum();
    let last: usize = reports[55..].iter().map(|r| r.successes).sum();
    assert!(
        last >= first + 20,
        "goals: {first} in the first 5 iterations, {last} in the last 5"
    );
    assert!(matches!(
        schedule,
        Schedule::Curriculum {
            curriculum_step: 1,
            ..
        }
    ));
    assert!(reports.iter().all(|r| r.update.gradient_steps >= 1));
    assert_eq!(reports.iter().map(|r| r.episodes).sum::<usize>(), 60 * 16);
}

#[test]
fn iterations_do_not_depend_on_the_thread_count() {
    let (one, eval_one, _) = run(3, 1);
    let (two, eval_two, _) = run(3, 2);
    let strip = |r: &[IterationReport]| -> Vec<IterationReport> {
        r.iter()
            .map(|r| IterationReport {
                wall_s: 0.0,
                ..r.clone()
            })
            .collect()
    };
    assert_eq!(strip(&one), strip(&two));
    assert_eq!(eval_one, eval_two);
}

/// Two iterations, a snapshot, and two more from the snapshot in a new trainer end exactly
/// where four uninterrupted iterations end: the state is the whole of the run.
#[test]
fn a_run_resumed_from_its_state_continues_exactly() {
    let world = World::new();
    let setting = || world.setting();
    let strip = |r: IterationReport| IterationReport { wall_s: 0.0, ..r };
    let mut whole = Trainer::new(config(8), setting()).unwrap();
    let all: Vec<_> = (0..4).map(|_| strip(whole.iteration().unwrap())).collect();
    let mut first = Trainer::new(config(8), setting()).unwrap();
    let mut parts: Vec<_> = (0..2).map(|_| strip(first.iteration().unwrap())).collect();
    let state = first.state();
    drop(first);
    let mut second = Trainer::resume(config(8), setting(), state).unwrap();
    parts.extend((0..2).map(|_| strip(second.iteration().unwrap())));
    assert_eq!(parts, all);
    let end = (whole.state(), second.state());
    assert!(end
        .0
        .params
        .ids()
        .all(|id| end.0.params.value(id) == end.1.params.value(id)));
    assert_eq!(end.0.schedule, end.1.schedule);
    assert_eq!(end.0.iteration, 4);

    let mut small = config(8);
    small.model.hidden = 8;
    assert!(matches!(
        Trainer::resume(small, setting(), whole.state()),
        Err(TrainError::Config(_))
    ));
}

/// A model or a number of episodes that cannot fit the memory limit is refused before
/// anything is allocated, naming the value and the size; a count beyond 64 bits of bytes too.
#[test]
fn a_run_beyond_the_memory_limit_is_refused_naming_the_value() {
    let widths = InputWidths {
        node: 10,
        edge: 6,
        global: 0,
        action: 14,
        arity: 2,
        constants: 0,
    };
    let budget = Budget {
        deadline: None,
        max_bytes: Some(1 << 30),
    };
    let check = |set: fn(&mut TrainConfig), expected: Option<&str>| {
        let mut c = config(0);
        set(&mut c);
        let result = check_memory(&c, &c.model(false), widths, &budget).map_err(|e| e.to_string());
        match expected {
            None => assert_eq!(result, Ok(())),
            Some(expected) => {
                let message = result.unwrap_err();
                assert!(message.starts_with(expected), "{message}");
                assert!(
                    message.ends_with("more than the memory limit of 1.00 GiB leaves"),
                    "{message}"
                );
            }
        }
    };
    check(|_| {}, None);
    check(|c| c.episodes = 10_000, None);
    check(
        |c| c.episodes = 1_000_000_000,
        Some("episodes = 1000000000: an iteration's episodes,"),
    );
    check(
        |c| c.eval.problems = 1_000_000_000,
        Some("eval.problems = 1000000000: an evaluation's episodes,"),
    );
    check(
        |c| c.episodes = usize::MAX,
        Some("episodes = 18446744073709551615: an iteration's episodes,"),
    );
    check(
        |c| c.model.hidden = 1 << 16,
        Some("model.hidden = 65536 (2 blocks of 2 layers): its "),
    );
    let mut huge = config(0);
    huge.episodes = usize::MAX;
    let message = check_memory(&huge, &huge.model(false), widths, &budget)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("need more bytes than 64 bits count"),
        "{message}"
    );
    let mut wide = config(0);
    wide.model.hidden = 1 << 16;
    let message = check_memory(&wide, &wide.model(false), widths, &budget)
        .unwrap_err()
        .to_string();
    let parameters = wide.model(false).parameter_bytes(widths).unwrap();
    assert!(
        message.contains(&format!("need at least {}", bytes_text(parameters * 12))),
        "{message}"
    );
    assert!(check_memory(&huge, &huge.model(false), widths, &Budget::UNLIMITED).is_ok());
}
