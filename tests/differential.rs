//! Differential tests of the domain compiler: on random reachable states of many problems per
//! compiled domain, the compiled successor set (action names, arguments, successor states)
//! equals the interpreted one exactly, and so do goal tests. And every domain of the corpus
//! compiles to Rust that parses.

mod common;

use std::collections::BTreeSet;
use std::path::PathBuf;

use common::{corpus_dirs, load, shared};
use gasp_compiler::analysis::fingerprint::fingerprint;
use gasp_compiler::{Domain, GroundAtom, Problem};
use gasp_runtime::compiled::{CompiledDomain, CompiledTask, Instance, InstantiateError, Visitor};
use gasp_runtime::search::SearchTask;
use gasp_runtime::state::bitset;
use gasp_runtime::Task;

/// A small deterministic generator (SplitMix64): the walks are the same on every run.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

type Successors = BTreeSet<(String, Vec<GroundAtom>)>;

fn interpreted_atoms(task: &Task, state: &[u64]) -> Vec<GroundAtom> {
    let mut atoms: Vec<GroundAtom> = bitset::ones(state)
        .map(|f| task.fluents[f as usize].clone())
        .collect();
    atoms.sort();
    atoms
}

struct Check<'a> {
    domain: &'a Domain,
    problem: &'a Problem,
    name: String,
}

impl Visitor for Check<'_> {
    type Output = usize;

    /// Walks both engines in lockstep; returns the number of states compared.
    fn visit<D: CompiledDomain>(self) -> usize {
        let task = Task::ground(self.domain, self.problem);
        let instance = Instance::new(D::spec(), self.domain, self.problem)
            .unwrap_or_else(|e| panic!("{}: {e}", self.name));
        let compiled = CompiledTask::<D>::new(instance);
        let mut rng = Rng(fingerprint(self.domain) ^ self.problem.objects.len() as u64);
        let mut compared = 0;
        for _walk in 0..12 {
            let mut ours = task.initial_state();
            let mut theirs = compiled.initial_state();
            for _step in 0..40 {
                let name = &self.name;
                assert_eq!(
                    interpreted_atoms(&task, &ours),
                    compiled.instance.atoms(&theirs),
                    "{name}: states differ"
                );
                assert_eq!(
                    SearchTask::is_goal(&task, &ours),
                    compiled.is_goal(&theirs),
                    "{name}: goal tests differ"
                );
                let mut expected: Successors = BTreeSet::new();
                let mut scratch = vec![0; task.state_len()];
                task.for_each_successor(&ours, &mut scratch, |a, s| {
                    expected.insert((task.action_text(a), interpreted_atoms(&task, s)));
                });
                let mut found: Successors = BTreeSet::new();
                let mut labels = Vec::new();
                let mut scratch = vec![0; compiled.state_len()];
                compiled.for_each_successor(&theirs, &mut scratch, |label, s| {
                    found.insert((compiled.action_text(label), compiled.instance.atoms(s)));
                    labels.push(label);
                });
                assert_eq!(
                    found.len(),
                    labels.len(),
                    "{name}: a ground action is generated twice"
                );
                assert_eq!(found, expected, "{name}: successor sets differ");
                compared += 1;
                let mut actions = Vec::new();
                task.applicable(&ours, &mut actions);
                if actions.is_empty() {
                    break;
                }
                let a = actions[rng.below(actions.len())];
                let text = task.action_text(a);
                let label = *labels
                    .iter()
                    .find(|&&l| compiled.action_text(l) == text)
                    .expect("the same action");
                let mut next = vec![0; ours.len()];
                task.apply(&ours, a, &mut next);
                ours = next;
                let mut next = vec![0; theirs.len()];
                compiled.apply(&theirs, label, &mut next);
                theirs = next;
            }
        }
        compared
    }
}

fn check(domain_path: &PathBuf, problem: &Problem, domain: &Domain, name: String) -> usize {
    let fp = fingerprint(domain);
    gasp_generated::visit(
        fp,
        Check {
            domain,
            problem,
            name: name.clone(),
        },
    )
    .unwrap_or_else(|| panic!("{name}: {} is not a compiled domain", domain_path.display()))
}

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

#[test]
fn compiled_successors_equal_interpreted_ones_on_generated_droneworld_problems() {
    let gasp = env!("CARGO_BIN_EXE_gasp");
    let dir = tempfile::TempDir::new().unwrap();
    let mut compared = 0;
    for (domain_file, flag, sizes) in [
        (
            "domains/droneworld_simple.pddl",
            "droneworld_simple",
            &[(3, 0), (6, 0), (10, 0), (17, 0)][..],
        ),
        (
            "domains/droneworld_scan.pddl",
            "droneworld_scan",
            &[(3, 1), (5, 2), (8, 3), (12, 4)][..],
        ),
    ] {
        let domain_path = repo(domain_file);
        let domain = load::domain(&domain_path).unwrap();
        for &(width, targets) in sizes {
            for seed in 1..=3 {
                let path = dir.path().join(format!("{flag}-{width}-{seed}.pddl"));
                let mut args = vec!["generate", "--domain", flag]
                    .into_iter()
                    .map(String::from)
                    .collect::<Vec<_>>();
                args.extend(
                    [
                        "--width",
                        &width.to_string(),
                        "--seed",
                        &seed.to_string(),
                        "-o",
                        path.to_str().unwrap(),
                    ]
                    .map(String::from),
                );
                if targets > 0 {
                    args.extend(["--targets".to_string(), targets.to_string()]);
                }
                let status = std::process::Command::new(gasp)
                    .args(&args)
                    .status()
                    .unwrap();
                assert!(status.success(), "{args:?}");
                let problem = load::problem(&domain, &path).unwrap();
                compared += check(
                    &domain_path,
                    &problem,
                    &domain,
                    format!("{flag} {width}x{width} seed {seed}"),
                );
            }
        }
    }
    assert!(compared > 1000, "{compared} states compared");
}

#[test]
fn compiled_successors_equal_interpreted_ones_on_corpus_problems() {
    let mut compared = 0;
    for (dir, compiled_file) in [
        ("blocks", "domains/blocksworld.pddl"),
        ("gripper", "domains/gripper.pddl"),
        ("logistics00", "domains/logistics.pddl"),
        ("visitall-opt11-strips", "domains/visitall.pddl"),
    ] {
        let corpus = shared().join("pddl/ipc").join(dir);
        let ours = load::domain(&repo(compiled_file)).unwrap();
        let theirs = load::domain(&corpus.join("domain.pddl")).unwrap();
        assert_eq!(
            fingerprint(&ours),
            fingerprint(&theirs),
            "{compiled_file} has the structure of the corpus' {dir}"
        );
        for problem in corpus_dirs("ipc")
            .into_iter()
            .find(|d| d.domain.starts_with(&corpus))
            .unwrap()
            .problems
        {
            let p = load::problem(&theirs, &problem).unwrap();
            compared += check(
                &corpus.join("domain.pddl"),
                &p,
                &theirs,
                format!("{}", problem.display()),
            );
        }
    }
    assert!(compared > 400, "{compared} states compared");
}

#[test]
fn every_corpus_domain_compiles_to_rust_that_parses() {
    let mut compiled = 0;
    for dir in corpus_dirs("ipc") {
        let domain = load::domain(&dir.domain).unwrap();
        let source =
            gasp_compiler::codegen::compile_domain(&domain, &dir.domain.display().to_string());
        syn::parse_file(&source).unwrap_or_else(|e| panic!("{}: {e}", dir.domain.display()));
        compiled += 1;
    }
    assert_eq!(compiled, 33);
}

#[test]
fn instantiation_refuses_another_domain_and_a_broken_packing() {
    let simple = load::domain(&repo("domains/droneworld_simple.pddl")).unwrap();
    let scan = load::domain(&repo("domains/droneworld_scan.pddl")).unwrap();
    let text = "(define (problem p) (:domain droneworld_simple_dir)
      (:objects drone - unit p_0_0 p_1_0 - position)
      (:init (east-of p_1_0 p_0_0))
      (:goal (at drone p_1_0)))";
    let problem =
        gasp_compiler::load_problem(&simple, &gasp_compiler::Source::new("p.pddl", text)).unwrap();
    let spec = &gasp_generated::droneworld_scan::SPEC;
    match Instance::new(spec, &simple, &problem) {
        Err(InstantiateError::Mismatch {
            domain, compiled, ..
        }) => {
            assert_eq!(
                (domain.as_str(), compiled.as_str()),
                ("droneworld_simple_dir", "droneworld_scan")
            )
        }
        other => panic!("{:?}", other.err()),
    }
    assert_ne!(fingerprint(&simple), fingerprint(&scan));
    let err = Instance::new(&gasp_generated::droneworld_simple::SPEC, &simple, &problem)
        .err()
        .expect("no `at` atom");
    assert_eq!(
        err.to_string(),
        "the compiled state packing assumes exactly one `at` atom per group, but the group of (drone) has no atom in :init"
    );
}

/// The feature layout the graph encoder reads from a compiled domain is the one it computes
/// at run time for the same domain interpreted, for every compiled domain.
#[test]
fn compiled_feature_layouts_equal_run_time_ones() {
    use gasp_runtime::graph::{FeatureLayout, GraphConfig};
    let mut seen = 0;
    for entry in std::fs::read_dir(repo("domains")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "pddl") {
            continue;
        }
        let domain = load::domain(&path).unwrap();
        let spec = gasp_generated::DOMAINS
            .iter()
            .find(|s| s.fingerprint == fingerprint(&domain))
            .unwrap_or_else(|| panic!("{} is compiled", path.display()));
        let config = GraphConfig::default();
        let compiled = FeatureLayout::new(&domain, Some(spec.layout), None, config);
        let run_time = FeatureLayout::new(&domain, None, None, config);
        assert_eq!(
            compiled.feature_names(),
            run_time.feature_names(),
            "{}",
            path.display()
        );
        seen += 1;
    }
    assert_eq!(seen, gasp_generated::DOMAINS.len());
}

/// On random walks through every corpus problem, the interpreted engine on packed states
/// ([`Packed`]) has the applicable actions, successors and goal tests of the task on fluent
/// bitsets: each packed state unpacks to the bitset state the same actions reach.
#[test]
fn packed_successors_equal_unpacked_ones_on_every_corpus_problem() {
    use gasp_runtime::task::Packed;
    let mut compared = 0;
    let mut packed_problems = 0;
    let mut problems = 0;
    for dir in corpus_dirs("ipc") {
        let domain = load::domain(&dir.domain).unwrap();
        for path in &dir.problems {
            let name = path.display().to_string();
            let problem = load::problem(&domain, path).unwrap();
            let task = Task::ground(&domain, &problem);
            let packed = Packed::new(&task);
            problems += 1;
            packed_problems += usize::from(packed.packing.fields() > 0);
            assert!(packed.state_len() <= task.state_len(), "{name}");
            let mut rng = Rng(fingerprint(&domain) ^ problem.objects.len() as u64);
            let mut bits = vec![0; task.state_len()];
            for _walk in 0..6 {
                let mut ours = packed.initial_state();
                let mut theirs = task.initial_state();
                for _step in 0..30 {
                    packed.packing.unpack(&ours, &mut bits);
                    assert_eq!(bits, theirs, "{name}: states differ");
                    assert_eq!(
                        packed.is_goal(&ours),
                        SearchTask::is_goal(&task, &theirs),
                        "{name}: goal tests differ"
                    );
                    let mut expected = Vec::new();
                    let mut scratch = vec![0; task.state_len()];
                    task.for_each_successor(&theirs, &mut scratch, |a, s| {
                        expected.push((a, s.to_vec()))
                    });
                    let mut found = Vec::new();
                    let mut scratch = vec![0; packed.state_len()];
                    packed.for_each_successor(&ours, &mut scratch, |a, s| {
                        let mut unpacked = vec![0; task.state_len()];
                        packed.packing.unpack(s, &mut unpacked);
                        found.push((a, unpacked))
                    });
                    expected.sort();
                    found.sort();
                    assert_eq!(found, expected, "{name}: successor sets differ");
                    compared += 1;
                    if found.is_empty() {
                        break;
                    }
                    let a = found[rng.below(found.len())].0;
                    let mut next = vec![0; ours.len()];
                    packed.apply(&ours, a, &mut next);
                    ours = next;
                    let mut next = vec![0; theirs.len()];
                    task.apply(&theirs, a, &mut next);
                    theirs = next;
                }
            }
        }
    }
    assert!(compared > 5000, "{compared} states compared");
    assert!(
        packed_problems * 10 > problems * 7,
        "{packed_problems} of {problems} problems have a packed field"
    );
}
