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
