//! Solving the corpus: the grounder against a naive reference, gbfs-ff on the small corpus
//! problems with every plan validated on the lifted domain, and the optimal searches agreeing.

mod common;

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Duration;

use common::{load, shared};
use gasp_compiler::{Domain, GroundAtom, Literal, Problem, Term};
use gasp_runtime::budget::Budget;
use gasp_runtime::heuristics::{Relaxation, RelaxedHeuristic};
use gasp_runtime::plan::{validate, Step};
use gasp_runtime::search::{
    self, BfsConfig, EveryAction, GbfsConfig, Limits, Outcome, Status, TieBreak,
};
use gasp_runtime::Task;

/// `(dir, problem file, naive_ground_bound)` of the `ipc/` problems in the MANIFEST.
fn manifest_problems() -> Vec<(String, String, f64)> {
    let text = std::fs::read_to_string(shared().join("pddl/MANIFEST.tsv")).unwrap();
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let cols: Vec<&str> = line.split('\t').collect();
            let bound = cols.get(10)?.parse::<f64>().ok()?;
            cols[0]
                .starts_with("ipc/")
                .then(|| (cols[0].to_string(), cols[6].to_string(), bound))
        })
        .collect()
}

fn small_problems() -> Vec<(PathBuf, PathBuf)> {
    manifest_problems()
        .into_iter()
        .filter(|(_, _, bound)| *bound <= 1e5)
        .map(|(dir, file, _)| {
            let dir = shared().join("pddl").join(dir);
            (dir.join("domain.pddl"), dir.join(file))
        })
        .collect()
}

fn loaded(domain: &PathBuf, problem: &PathBuf) -> (Domain, Problem) {
    let d = load::domain(domain).unwrap();
    let p = load::problem(&d, problem).unwrap();
    (d, p)
}

fn steps(task: &Task, plan: &[u32]) -> Vec<Step> {
    plan.iter()
        .map(|&a| Step {
            schema: task.actions.schema[a as usize] as usize,
            args: task
                .actions
                .args
                .row(a as usize)
                .iter()
                .map(|&o| o as usize)
                .collect(),
            span: Default::default(),
        })
        .collect()
}

fn assert_valid(name: &str, domain: &Domain, problem: &Problem, task: &Task, outcome: &Outcome) {
    assert_eq!(outcome.status, Status::Solved, "{name}");
    let plan = outcome.plan.as_ref().unwrap();
    let result = validate(domain, problem, &steps(task, plan));
    assert!(result.is_valid(), "{name}: {:?}", result.failure);
    assert_eq!(outcome.stats.plan_length, Some(plan.len()));
}

/// The ground actions reachable in the delete relaxation, by enumerating every type-correct
/// binding of every schema and iterating to a fixpoint; mutex-violating actions dropped as the
/// grounder does, using the task's proved mutexes.
fn naive_ground(domain: &Domain, problem: &Problem, task: &Task) -> BTreeSet<(usize, Vec<usize>)> {
    let mut reached: BTreeSet<GroundAtom> = problem
        .init
        .iter()
        .map(gasp_compiler::GroundAtomRef::to_owned)
        .collect();
    let init = reached.clone();
    let is_static = |p: usize| task.static_predicates[p];
    let mut bindings = Vec::new();
    for (s, schema) in domain.schemas.iter().enumerate() {
        let mut partial: Vec<Vec<usize>> = vec![Vec::new()];
        for param in &schema.params {
            let objs: Vec<usize> = (0..problem.objects.len())
                .filter(|&o| domain.is_of(&problem.objects[o].types, &param.types))
                .collect();
            partial = partial
                .into_iter()
                .flat_map(|b| objs.iter().map(move |&o| [b.clone(), vec![o]].concat()))
                .collect();
        }
        bindings.extend(partial.into_iter().map(|b| (s, b)));
    }
    let mut accepted = BTreeSet::new();
    loop {
        let before = accepted.len();
        for (s, b) in &bindings {
            if accepted.contains(&(*s, b.clone())) {
                continue;
            }
            let schema = &domain.schemas[*s];
            let value = |t: &Term| match *t {
                Term::Param(i) => b[i],
                Term::Object(o) => o,
            };
            let ground = |a: &gasp_compiler::Atom| GroundAtom {
                predicate: a.predicate,
                args: a.args.iter().map(value).collect(),
            };
            let ok = schema.precondition.iter().all(|l| match l {
                Literal::Atom {
                    atom,
                    positive: true,
                } => reached.contains(&ground(atom)),
                Literal::Atom {
                    atom,
                    positive: false,
                } => !is_static(atom.predicate) || !init.contains(&ground(atom)),
                Literal::Equal {
                    left,
                    right,
                    positive,
                } => (value(left) == value(right)) == *positive,
            });
            let positives: Vec<GroundAtom> = schema
                .precondition
                .iter()
                .filter_map(|l| match l {
                    Literal::Atom {
                        atom,
                        positive: true,
                    } => Some(ground(atom)),
                    _ => None,
                })
                .collect();
            let mutex = task.mutexes.iter().any(|m| {
                positives.iter().enumerate().any(|(i, x)| {
                    positives[i + 1..].iter().any(|y| {
                        x.predicate == m.predicate
                            && y.predicate == m.predicate
                            && x != y
                            && m.fixed.iter().all(|&k| x.args[k] == y.args[k])
                    })
                })
            });
            if ok && !mutex {
                accepted.insert((*s, b.clone()));
                reached.extend(schema.add.iter().map(ground));
            }
        }
        if accepted.len() == before {
            return accepted;
        }
    }
}

#[test]
fn grounding_matches_the_naive_reference_on_small_problems() {
    let mut checked = 0;
    for (d, p) in small_problems() {
        let (domain, problem) = loaded(&d, &p);
        let task = Task::ground(&domain, &problem);
        let ours: BTreeSet<(usize, Vec<usize>)> = (0..task.actions.len())
            .map(|a| {
                (
                    task.actions.schema[a] as usize,
                    task.actions
                        .args
                        .row(a)
                        .iter()
                        .map(|&o| o as usize)
                        .collect(),
                )
            })
            .collect();
        assert_eq!(
            ours.len(),
            task.actions.len(),
            "{p:?}: duplicate ground actions"
        );
        assert_eq!(ours, naive_ground(&domain, &problem, &task), "{p:?}");
        checked += 1;
    }
    assert_eq!(
        checked, 51,
        "the corpus README lists 51 problems with naive_ground_bound <= 1e5"
    );
}

/// Solvable problems that GBFS with h_FF, lazy and newest first (the default before the
/// corpus chose oldest first), does not solve within 20 s here: floortile's dead ends,
/// depots' and hiking's plateaus.
const HARD_FOR_GBFS_FF: [&str; 5] = [
    "floortile-ipc23-learning/p15.pddl",
    "floortile-ipc23-learning/p30.pddl",
    "depots-typed-ipc02/instance-12.pddl",
    "hiking-opt14-strips/ptesting-2-2-8.pddl",
    "hiking-opt14-strips/ptesting-2-3-7.pddl",
];

#[test]
fn gbfs_ff_solves_the_small_corpus_problems_and_the_plans_validate() {
    let mut solved = 0;
    for (d, p) in small_problems() {
        let name = format!(
            "{}",
            p.strip_prefix(shared().join("pddl/ipc")).unwrap().display()
        );
        let (domain, problem) = loaded(&d, &p);
        let task = Task::ground(&domain, &problem);
        let mut h = RelaxedHeuristic::new(&task, Relaxation::FF);
        let hard = HARD_FOR_GBFS_FF.contains(&name.as_str());
        let limits = if hard {
            Limits {
                max_expansions: Some(2000),
                ..Limits::default()
            }
        } else {
            Limits {
                budget: Budget::starting_now(Some(Duration::from_secs(120)), None),
                max_expansions: None,
            }
        };
        let outcome = search::gbfs(
            &task,
            &mut h,
            &GbfsConfig {
                limits,
                preferred_operators: true,
                ties: TieBreak::Lifo,
                ..GbfsConfig::default()
            },
        );
        if hard {
            assert_eq!(outcome.status, Status::NodeLimit, "{name}");
            continue;
        }
        assert_valid(&name, &domain, &problem, &task, &outcome);
        solved += 1;
    }
    assert_eq!(solved, 46);
}

/// Hiking's plateaus are walked better breadth-first: oldest-first ties (the default) solve
/// one of the problems above that newest-first ties do not.
#[test]
fn oldest_first_ties_solve_hiking() {
    let dir = shared().join("pddl/ipc/hiking-opt14-strips");
    let (domain, problem) = loaded(&dir.join("domain.pddl"), &dir.join("ptesting-2-3-7.pddl"));
    let task = Task::ground(&domain, &problem);
    let config = GbfsConfig {
        preferred_operators: true,
        ties: TieBreak::Fifo,
        ..GbfsConfig::default()
    };
    let outcome = search::gbfs(
        &task,
        &mut RelaxedHeuristic::new(&task, Relaxation::FF),
        &config,
    );
    assert_valid("ptesting-2-3-7", &domain, &problem, &task, &outcome);
}

#[test]
fn breadth_first_and_astar_hmax_agree_on_optimal_plan_lengths() {
    let cases = [
        ("blocks", "probBLOCKS-4-0.pddl", 6),
        ("gripper", "prob01.pddl", 11),
        ("logistics00", "probLOGISTICS-4-0.pddl", 20),
        ("miconic", "s1-0.pddl", 4),
        ("visitall-opt11-strips", "problem02-full.pddl", 3),
        ("storage", "p01.pddl", 3),
        ("tpp", "p01.pddl", 5),
        ("movie", "prob01.pddl", 7),
        ("driverlog", "p01.pddl", 7),
        ("zenotravel-typed-ipc02", "instance-1.pddl", 1),
        ("hiking-opt14-strips", "ptesting-1-2-3.pddl", 11),
    ];
    for (dir, file, optimal) in cases {
        let dir = shared().join("pddl/ipc").join(dir);
        let (domain, problem) = loaded(&dir.join("domain.pddl"), &dir.join(file));
        let task = Task::ground(&domain, &problem);
        let bfs = search::bfs(&task, &BfsConfig::default());
        let unindexed = search::bfs(&EveryAction(&task), &BfsConfig::default());
        let astar = search::astar(
            &task,
            &mut RelaxedHeuristic::new(&task, Relaxation::Max),
            Limits::default(),
        );
        for outcome in [&bfs, &unindexed, &astar] {
            assert_valid(file, &domain, &problem, &task, outcome);
            assert_eq!(outcome.stats.plan_length, Some(optimal), "{file}");
        }
    }
}

#[test]
fn unsolvable_tasks_are_reported_as_such_by_every_search() {
    let domain_path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/droneworld_simple.pddl");
    let domain = load::domain(&domain_path).unwrap();
    let text = "(define (problem cut) (:domain droneworld_simple_dir)
      (:objects drone - unit p_0_0 p_1_0 p_2_0 - position)
      (:init (at drone p_0_0) (east-of p_1_0 p_0_0) (west-of p_0_0 p_1_0))
      (:goal (at drone p_2_0)))";
    let problem =
        gasp_compiler::load_problem(&domain, &gasp_compiler::Source::new("cut.pddl", text))
            .unwrap();
    let task = Task::ground(&domain, &problem);
    assert!(task.goal_unreachable);
    let limits = Limits::default();
    let gbfs = |kind, preferred_operators| {
        search::gbfs(
            &task,
            &mut RelaxedHeuristic::new(&task, kind),
            &GbfsConfig {
                limits,
                preferred_operators,
                ..GbfsConfig::default()
            },
        )
    };
    let outcomes = [
        search::bfs(&task, &BfsConfig::default()),
        search::astar(
            &task,
            &mut RelaxedHeuristic::new(&task, Relaxation::Max),
            limits,
        ),
        gbfs(Relaxation::Add, false),
        gbfs(Relaxation::FF, true),
    ];
    for o in outcomes {
        assert_eq!((o.status, o.plan.is_none()), (Status::Unsolvable, true));
    }
}
