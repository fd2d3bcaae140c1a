//! `gasp model` and the learning benchmarks end to end: checkpoints checked with and without
//! a domain, numeric arguments refused at parsing with a message naming the flag, and memory
//! budgets checked against estimates before anything large is built (exit 2 with the
//! estimate).
//!
//! Every test runs the real binary on small inputs written to temporary files.

mod common;

use std::path::{Path, PathBuf};

use common::run::{gasp, p, refused};
use tempfile::TempDir;

fn simple() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/droneworld_simple.pddl")
}

/// A checkpoint of droneworld_simple at hidden 4 in a fresh folder: the folder, and the
/// checkpoint's stem, weights and description paths.
fn checkpoint() -> (TempDir, PathBuf, PathBuf, PathBuf) {
    let dir = TempDir::new().unwrap();
    let stem = dir.path().join("policy");
    let run = gasp(&[
        "model",
        "init",
        p(&simple()),
        "-o",
        p(&stem),
        "--hidden",
        "4",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let weights = dir.path().join("policy.safetensors");
    let json = dir.path().join("policy.json");
    (dir, stem, weights, json)
}

// ---------------------------------------------------------------------------------------------
// model info

/// A bit flipped in a weight (still a finite number) or in the description is refused by
/// the checksum wherever a checkpoint is read: `model info`, with `--domain`, and `plan
/// --model`; the message names the description, where the checksum is.
#[test]
fn a_flipped_bit_in_a_checkpoint_is_refused_wherever_it_is_read() {
    let (dir, stem, weights, json) = checkpoint();
    let problem = dir.path().join("p.pddl");
    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_simple",
        "--width",
        "3",
        "--seed",
        "1",
        "-o",
        p(&problem),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let domain = simple();
    let reads: [&[&str]; 3] = [
        &["model", "info", p(&stem)],
        &["model", "info", p(&stem), "--domain", p(&domain)],
        &[
            "plan",
            p(&domain),
            p(&problem),
            "--search",
            "policy",
            "--model",
            p(&stem),
        ],
    ];
    let good = (
        std::fs::read(&weights).unwrap(),
        std::fs::read(&json).unwrap(),
    );
    let check = |file: &Path, flip: fn(&mut Vec<u8>)| {
        let mut bytes = std::fs::read(file).unwrap();
        flip(&mut bytes);
        std::fs::write(file, bytes).unwrap();
        for args in reads {
            refused(args, "policy.json: the checksum it records (");
        }
        std::fs::write(&weights, &good.0).unwrap();
        std::fs::write(&json, &good.1).unwrap();
    };
    check(&weights, |b| {
        let at = b.len() - 5;
        b[at] ^= 0x02;
    });
    check(&json, |b| {
        let text = String::from_utf8(b.clone()).unwrap();
        let at = text.find("\"seed\": 0").unwrap() + "\"seed\": ".len();
        b[at] ^= 0x01;
    });
    for args in reads {
        assert_ne!(gasp(args).code, 2, "{args:?}");
    }
}

#[test]
fn model_info_checks_the_weights_without_a_domain() {
    let (dir, stem, weights, json) = checkpoint();
    let run = gasp(&["model", "info", p(&stem)]);
    assert_eq!(run.code, 0, "{run:?}");
    let info: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
    assert_eq!(info["tensors"], 55);
    assert_eq!(info["parameters"], 706);
    assert_eq!(
        info["weights_bytes"],
        std::fs::metadata(&weights).unwrap().len()
    );

    let good = std::fs::read(&weights).unwrap();
    let name = "policy.safetensors: invalid weights file:";
    for (bytes, problem) in [
        (
            &b""[..],
            "it is shorter than the 8 bytes that give its header's length",
        ),
        (
            &good[..good.len() - 4],
            "its length does not match the tensors its header lists",
        ),
        (
            &good[..40],
            "its header runs past the end of the file (truncated?)",
        ),
        (
            &b"garbage, not weights"[..],
            "its first 8 bytes give a header length beyond the 100 MB",
        ),
    ] {
        std::fs::write(&weights, bytes).unwrap();
        let run = refused(&["model", "info", p(&stem)], &format!("{name} {problem}"));
        assert!(!run.stderr.contains("policy.json"), "{run:?}");
    }

    let other = dir.path().join("other");
    let run = gasp(&[
        "model",
        "init",
        p(&simple()),
        "-o",
        p(&other),
        "--hidden",
        "5",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    std::fs::copy(dir.path().join("other.safetensors"), &weights).unwrap();
    refused(
        &["model", "info", p(&stem)],
        "policy.safetensors: tensor `block0.edge.w_edge`: expected F32 [4, 6], found F32 [5, 6]",
    );

    std::fs::write(&weights, &good).unwrap();
    let description = std::fs::read_to_string(&json).unwrap();
    std::fs::write(&json, &description[..description.len() / 2]).unwrap();
    refused(
        &["model", "info", p(&stem)],
        "policy.json: invalid checkpoint description: EOF while parsing",
    );
    std::fs::write(&json, description.replace("\"hidden\": 4", "\"hidden\": 0")).unwrap();
    refused(
        &["model", "info", p(&stem), "--domain", p(&simple())],
        "policy.json: invalid model in the checkpoint description",
    );
}

/// A description that asks for the largest model over small weights is refused by the
/// shapes, before any such model is allocated.
#[test]
fn a_description_of_a_huge_model_is_refused_before_it_is_built() {
    let (_dir, stem, _, json) = checkpoint();
    let description = std::fs::read_to_string(&json).unwrap();
    let huge = description
        .replace("\"hidden\": 4", "\"hidden\": 65536")
        .replace("\"blocks\": 2", "\"blocks\": 64");
    std::fs::write(&json, huge).unwrap();
    for domain in [None, Some(simple())] {
        let mut args = vec!["model", "info", p(&stem)];
        if let Some(d) = &domain {
            args.extend(["--domain", p(d)]);
        }
        let run = refused(
            &args,
            "policy.safetensors: tensor `block0.edge.w_edge`: expected F32 [65536, 6]",
        );
        assert!(
            run.peak_rss < 64 << 20,
            "refused before allocating: {run:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Numeric arguments

/// `model init` refuses spatial and shape flags that would be dropped: a horizon or
/// `--no-headings` or `--no-paths` without the scale-free features, and shape flags beside `--like` (whose checkpoint gives the shape);
/// `--like` writes the checkpoint's untrained network, refused for another structure.
#[test]
fn model_init_refuses_flags_it_would_drop() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("x");
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/droneworld_simple/model"
    );
    let domain = simple();
    let init = |extra: &[&str]| {
        let mut args = vec!["model", "init", p(&domain), "-o", p(&out)];
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    for (args, expected) in [
        (
            init(&["--horizon", "4"]),
            "error: --horizon applies to --spatial cells only",
        ),
        (
            init(&["--no-headings"]),
            "error: --no-headings applies to --spatial cells only",
        ),
        (
            init(&["--no-paths"]),
            "error: --no-paths applies to --spatial cells only",
        ),
        (
            init(&["--like", shipped, "--no-paths"]),
            "the argument '--like <CKPT>' cannot be used with '--no-paths'",
        ),
        (
            init(&["--like", shipped, "--no-headings"]),
            "the argument '--like <CKPT>' cannot be used with '--no-headings'",
        ),
        (
            init(&["--like", shipped, "--hidden", "8"]),
            "the argument '--like <CKPT>' cannot be used with '--hidden <HIDDEN>'",
        ),
        (
            init(&["--like", shipped, "--spatial", "cells"]),
            "the argument '--like <CKPT>' cannot be used with '--spatial <SPATIAL>'",
        ),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&args, expected);
        assert!(!out.with_extension("json").exists(), "{args:?}");
    }
    let run = gasp(
        &init(&["--like", shipped])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(run.code, 0, "{run:?}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap())
            .unwrap();
    let like: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{shipped}.json")).unwrap()).unwrap();
    for key in ["model", "graph", "features", "rewards", "trained_on"] {
        assert_eq!(written[key], like[key], "{key}");
    }
    assert_ne!(
        std::fs::read(out.with_extension("safetensors")).unwrap(),
        std::fs::read(format!("{shipped}.safetensors")).unwrap()
    );
}

/// NaN, negative, zero where it means nothing, and out-of-range sizes are refused at parsing,
/// naming the flag, before anything runs.
#[test]
fn numeric_arguments_are_refused_naming_the_flag() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("x");
    let init = |flag: &'static str, value: &'static str| {
        vec!["model", "init", p(&simple()), "-o", p(&out), flag, value]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let bench = |which: &'static str, flag: &'static str, value: &'static str| {
        ["bench", which, flag, value].map(String::from).to_vec()
    };
    let budget = "for '--max-memory <SIZE>'";
    let mut cases = vec![
        (
            init("--hidden", "0"),
            "'--hidden <HIDDEN>': must be a whole number from 1 to 65536",
        ),
        (
            init("--hidden", "65537"),
            "'--hidden <HIDDEN>': must be a whole number from 1 to 65536",
        ),
        (
            init("--blocks", "0"),
            "'--blocks <BLOCKS>': must be a whole number from 1 to 64",
        ),
        (
            init("--mlp-layers", "-2"),
            "'--mlp-layers <MLP_LAYERS>': must be a whole number from 1 to 64",
        ),
        (init("--max-memory", "0"), budget),
        (init("--max-memory", "NaN"), budget),
        (
            bench("forward", "--repeats", "0"),
            "'--repeats <REPEATS>': must be a whole number from 1 to 1000000",
        ),
        (
            bench("forward", "--repeats", "1000001"),
            "'--repeats <REPEATS>': must be a whole number from 1 to 1000000",
        ),
        (
            bench("forward", "--width", "1"),
            "'--width <WIDTH>': must be a whole number of at least 2",
        ),
        (
            bench("memory", "--width", "0"),
            "'--width <WIDTH>': must be a whole number of at least 2",
        ),
        (
            bench("memory", "--batch", "0"),
            "'--batch <BATCH>': must be a whole number of at least 1",
        ),
        (
            bench("memory", "--chunk-edges", "0"),
            "'--chunk-edges <CHUNK_EDGES>': must be a whole number of at least 1",
        ),
        (
            bench("memory", "--chunk-states", "0"),
            "'--chunk-states <CHUNK_STATES>': must be a whole number of at least 1",
        ),
        (
            bench("memory", "--repeats", "0"),
            "'--repeats <REPEATS>': must be a whole number from 1 to 1000000",
        ),
        (
            bench("memory", "--repeats", "18446744073709551615"),
            "'--repeats <REPEATS>': must be a whole number from 1 to 1000000",
        ),
        (
            bench("memory", "--hidden", "1.5"),
            "'--hidden <HIDDEN>': must be a whole number from 1 to 65536",
        ),
    ];
    for which in ["memory", "forward"] {
        for value in ["NaN", "-1", "0", "-inf", "lots"] {
            cases.push((bench(which, "--max-memory", value), budget));
        }
    }
    for (args, expected) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = refused(&args, expected);
        assert!(run.stderr.contains("--"), "{run:?}");
        assert!(run.stdout.is_empty(), "{args:?} printed a result: {run:?}");
    }
    assert!(!out.with_extension("json").exists());
}

// ---------------------------------------------------------------------------------------------
// Memory budgets

/// The number after `before` in `text`, up to the next space.
fn number_after(text: &str, before: &str) -> f64 {
    let at = text
        .find(before)
        .unwrap_or_else(|| panic!("no `{before}` in {text}"))
        + before.len();
    text[at..].split(' ').next().unwrap().parse().unwrap()
}

/// `model init --hidden 65536` (the largest model width) would need over a TiB: refused at
/// once, the message giving the parameters and the estimate (three copies of 4 bytes each),
/// and nothing written.
#[test]
fn model_init_refuses_a_model_beyond_its_budget_before_building_it() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("huge");
    let run = refused(
        &[
            "model",
            "init",
            p(&simple()),
            "-o",
            p(&out),
            "--hidden",
            "65536",
            "--max-memory",
            "20G",
        ],
        "GiB, more than the memory limit of 20.0 GiB allows (--max-memory)",
    );
    assert!(
        run.peak_rss < 64 << 20,
        "refused before allocating: {run:?}"
    );
    let parameters = number_after(&run.stderr, "writing a policy of ");
    let needed = number_after(&run.stderr, "needs about ");
    let expected = 3.0 * 4.0 * parameters / (1u64 << 30) as f64;
    assert!(
        (needed - expected).abs() < 0.5,
        "{needed} GiB for {parameters} parameters"
    );
    assert!(needed > 1024.0, "{run:?}");
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());

    let domain = simple();
    let small = [
        "model",
        "init",
        p(&domain),
        "-o",
        p(&out),
        "--hidden",
        "512",
    ];
    let run = refused(
        &[&small[..], &["--max-memory", "64M"]].concat(),
        "writing a policy of 7112706 parameters",
    );
    assert!(run.stderr.contains("needs about 0.0795 GiB"), "{run:?}");
    for budget in ["256M", "inf"] {
        let run = gasp(&[&small[..], &["--max-memory", budget]].concat());
        assert_eq!(run.code, 0, "{run:?}");
    }
}

/// The benches estimate their peak from the grid width before generating anything: the
/// issue's configurations are refused at once with the estimate (a 3000x3000 grid takes
/// about a minute and tens of GiB to generate and parse); `bench memory` answers
/// `"fits": false` with exit 1.
#[test]
fn benches_refuse_what_exceeds_the_budget_before_generating() {
    for (args, expected) in [
        (
            &["bench", "memory", "--width", "3000", "--threads", "2"][..],
            "a batch of 200 states, each a sparse graph of 9000001 nodes and up to 35988002 \
             edges, in chunks of 1 run 2 at a time needs about",
        ),
        (
            &["bench", "memory", "--width", "3000", "--threads", "1"][..],
            "in chunks of 1 run 1 at a time needs about",
        ),
        (
            &["bench", "forward", "--width", "3000"][..],
            "a sparse graph of 9000001 nodes and up to 35988002 edges needs about",
        ),
        (
            &[
                "bench", "memory", "--mode", "full", "--width", "200", "--batch", "1",
            ][..],
            "a batch of 1 states, each a full graph of 40001 nodes and 1600080001 edges, in \
             chunks of 1 run 1 at a time needs about",
        ),
        (
            &[
                "bench", "memory", "--mode", "full", "--width", "1000", "--batch", "1",
            ][..],
            "a graph of 1000001 objects in full mode has 1000002000001 edges, more than 4294967295",
        ),
        (
            &["bench", "forward", "--width", "4000"][..],
            "grid 4000x4000 exceeds the limit of 10000000 cells",
        ),
    ] {
        let run = gasp(args);
        assert!(run.stderr.contains(expected), "{args:?}: {run:?}");
        assert!(
            run.peak_rss < 64 << 20,
            "refused before allocating: {run:?}"
        );
        if run.code == 1 {
            assert_eq!(args[1], "memory", "{run:?}");
            assert!(run.stdout.contains("\"fits\":false"), "{run:?}");
        } else {
            assert_eq!(run.code, 2, "{run:?}");
            assert!(run.stdout.is_empty(), "{run:?}");
        }
    }
    let run = refused(
        &["bench", "forward", "--width", "3000", "--max-memory", "20G"],
        "more than the memory limit of 20.0 GiB allows (--max-memory)",
    );
    assert!(number_after(&run.stderr, "needs about ") > 20.0, "{run:?}");
}

/// A bench within its budget reports the estimate it was checked against, which bounds the
/// tape the run measured.
#[test]
fn a_bench_within_its_budget_reports_its_estimate() {
    let run = gasp(&[
        "bench",
        "memory",
        "--width",
        "5",
        "--batch",
        "4",
        "--hidden",
        "16",
        "--threads",
        "1",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let line: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
    let estimated_mb = line["estimated_gb"].as_f64().unwrap() * 1024.0;
    let tape_mb = line["forward_tape_mb"].as_f64().unwrap();
    assert!(estimated_mb > 2.0 * tape_mb, "{line}");
    let run = gasp(&[
        "bench",
        "forward",
        "--width",
        "5",
        "--hidden",
        "8",
        "--repeats",
        "1",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let line: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
    assert!(line["estimated_gb"].as_f64().unwrap() > 0.0, "{line}");
}

/// `bench forward --walk` evaluates the successors along a walk in full and incrementally,
/// in both drone domains: the same outputs within float32 rounding, one full pass for the
/// first state, the times of both.
#[test]
fn bench_forward_walks_evaluate_incrementally_as_in_full() {
    for domain in ["droneworld_simple", "droneworld_scan"] {
        let run = gasp(&[
            "bench",
            "forward",
            "--domain",
            domain,
            "--width",
            "8",
            "--hidden",
            "8",
            "--repeats",
            "1",
            "--walk",
            "10",
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        let line: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
        let walk = &line["walk"];
        assert!(walk["states"].as_u64().unwrap() >= 10, "{line}");
        assert!(
            walk["max_relative_difference"].as_f64().unwrap() < 1e-5,
            "{line}"
        );
        assert_eq!(walk["fallbacks"]["first"], 1, "{line}");
        assert!(walk["incremental_ms"].as_f64().unwrap() > 0.0, "{line}");
        assert!(walk["full_ms"].as_f64().unwrap() > 0.0, "{line}");
    }
}

/// `bench rollout` plays the same episodes whatever the thread count, and reports their
/// steps and goals.
#[test]
fn bench_rollout_episodes_do_not_depend_on_the_threads() {
    let line = |threads: &str| -> serde_json::Value {
        let run = gasp(&[
            "bench",
            "rollout",
            "--width",
            "5",
            "--episodes",
            "6",
            "--hidden",
            "16",
            "--threads",
            threads,
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        serde_json::from_str(run.stdout.trim()).unwrap()
    };
    let (one, two) = (line("1"), line("2"));
    assert_eq!(one["env_steps"], two["env_steps"]);
    assert_eq!(one["goals"], two["goals"]);
    assert!(one["env_steps"].as_u64().unwrap() >= 6, "{one}");
    assert!(one["env_steps_per_sec"].as_f64().unwrap() > 0.0, "{one}");
    refused(
        &["bench", "rollout", "--episodes", "0"],
        "'--episodes <EPISODES>': must be a whole number of at least 1",
    );
    let run = gasp(&[
        "bench",
        "rollout",
        "--domain",
        "droneworld_scan",
        "--width",
        "5",
        "--targets",
        "2",
        "--episodes",
        "2",
        "--hidden",
        "8",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(
        run.stdout.contains("\"domain\":\"droneworld_scan\""),
        "{run:?}"
    );
}

/// `plan --search policy` follows a checkpoint's most probable action: its plan, when it
/// reaches the goal within the step limit, validates; otherwise it exits 1 with no plan. An
/// untrained policy is near uniform, so which of the two happens is not asserted.
#[test]
fn plan_with_a_policy_writes_a_valid_plan_or_none() {
    let dir = TempDir::new().unwrap();
    let domain = simple();
    let model = dir.path().join("m");
    let run = gasp(&[
        "model",
        "init",
        p(&domain),
        "-o",
        p(&model),
        "--hidden",
        "16",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    for seed in ["1", "2", "3"] {
        let problem = dir.path().join(format!("p{seed}.pddl"));
        let run = gasp(&[
            "generate",
            "--domain",
            "droneworld_simple",
            "--width",
            "3",
            "--seed",
            seed,
            "-o",
            p(&problem),
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        let plan = dir.path().join(format!("p{seed}.plan"));
        let run = gasp(&[
            "plan",
            p(&domain),
            p(&problem),
            "--search",
            "policy",
            "--model",
            p(&model),
            "-o",
            p(&plan),
            "--max-expansions",
            "30",
        ]);
        match run.code {
            0 => {
                assert!(run.stderr.starts_with("policy: solved"), "{run:?}");
                let valid = gasp(&["validate", p(&domain), p(&problem), p(&plan)]);
                assert_eq!(valid.code, 0, "{valid:?}");
            }
            1 => {
                assert!(
                    run.stderr
                        .starts_with("policy: no plan found: expansion limit reached; 30 expanded"),
                    "{run:?}"
                );
                assert!(!plan.exists());
            }
            _ => panic!("{run:?}"),
        }
    }
    let problem = dir.path().join("p1.pddl");
    let gripper = common::shared().join("pddl/ipc/gripper/domain.pddl");
    let balls = common::shared().join("pddl/ipc/gripper/prob01.pddl");
    let scan_model = dir.path().join("scan");
    let scan = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/droneworld_scan.pddl");
    assert_eq!(
        gasp(&[
            "model",
            "init",
            p(&scan),
            "-o",
            p(&scan_model),
            "--hidden",
            "8"
        ])
        .code,
        0
    );
    for (args, expected) in [
        (
            vec!["plan", p(&gripper), p(&balls), "--search", "gbfs-gnn"],
            "error: no checkpoint is shipped for the structure of domain `gripper-strips` \
             (models/ has checkpoints of `droneworld_simple_dir`, `droneworld_scan`, `blocks`); \
             give one with --model CKPT",
        ),
        (
            vec!["plan", p(&domain), p(&problem), "--model", p(&model)],
            "error: --model applies to --search policy and gbfs-gnn only",
        ),
        (
            vec![
                "plan",
                p(&domain),
                p(&problem),
                "--search",
                "gbfs-gnn",
                "--ties",
                "fifo",
            ],
            "error: --engine, --evaluation, --ties and --landmarks apply to the classical searches only",
        ),
        (
            vec![
                "plan",
                p(&domain),
                p(&problem),
                "--search",
                "policy",
                "--engine",
                "compiled",
            ],
            "error: --engine, --evaluation, --ties and --landmarks apply to the classical searches only",
        ),
        (
            vec![
                "bench",
                "search",
                p(&domain),
                p(&problem),
                "--search",
                "policy",
            ],
            "error: --search policy and gbfs-gnn run in gasp plan",
        ),
        (
            vec![
                "plan",
                p(&domain),
                p(&problem),
                "--search",
                "policy",
                "--neighbourhood",
                "10",
            ],
            "error: --neighbourhood applies to --search gbfs-ff, gbfs-hadd and gbfs-gnn only",
        ),
        (
            vec![
                "plan",
                p(&domain),
                p(&problem),
                "--search",
                "bfs",
                "--neighbourhood",
                "10",
            ],
            "error: --neighbourhood applies to --search gbfs-ff, gbfs-hadd and gbfs-gnn only",
        ),
        (
            vec!["plan", p(&domain), p(&problem), "--no-descent"],
            "error: --no-descent applies to --search gbfs-gnn only",
        ),
    ] {
        let run = refused(&args, expected);
        assert_eq!(run.stderr.lines().next(), Some(expected), "{run:?}");
    }
    refused(
        &[
            "plan",
            p(&domain),
            p(&problem),
            "--search",
            "policy",
            "--model",
            p(&scan_model),
        ],
        "scan.json: the checkpoint was trained on a domain of another structure: the \
         checkpoint's domain declares type `direction`, which this domain does not",
    );
}

/// The greedy policy's default step limit is the training environment's (8 steps a cell of
/// the side) once for each target and once for the goal: on a 3x3 droneworld_scan mission
/// with 2 targets whose goal cell cannot be reached, 8 x 3 x 3 = 72 steps.
#[test]
fn the_policy_takes_as_many_steps_again_for_each_target() {
    let dir = TempDir::new().unwrap();
    let problem = dir.path().join("p.pddl");
    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_scan",
        "--width",
        "3",
        "--targets",
        "2",
        "--seed",
        "1",
        "-o",
        p(&problem),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let text = std::fs::read_to_string(&problem).unwrap();
    let unreachable = text.replace("(at drone p_0_1))))", "(at drone p_0_0))))");
    assert_ne!(
        unreachable, text,
        "the goal cell p_0_1 moved to the unsafe p_0_0"
    );
    std::fs::write(&problem, unreachable).unwrap();
    let domain = Path::new(env!("CARGO_MANIFEST_DIR")).join("domains/droneworld_scan.pddl");
    let run = gasp(&["plan", p(&domain), p(&problem), "--search", "policy"]);
    assert_eq!(run.code, 1, "{run:?}");
    assert!(
        run.stderr
            .contains("policy: no plan found: expansion limit reached; 72 expanded"),
        "{run:?}"
    );
}

/// The checkpoints shipped in models/ load without `--model` and solve unseen problems larger
/// than their training grids, by GBFS-GNN and by the greedy policy; every plan validates.
#[test]
fn the_shipped_checkpoints_solve_unseen_problems() {
    let dir = TempDir::new().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (domain, width, extra, searches) in [
        ("droneworld_simple", "25", None, &["gbfs-gnn", "policy"][..]),
        ("droneworld_scan", "12", Some("2"), &["gbfs-gnn"][..]),
    ] {
        let pddl = root.join(format!("domains/{domain}.pddl"));
        for seed in ["900001", "900002"] {
            let problem = dir.path().join(format!("{domain}-{seed}.pddl"));
            let mut args = vec![
                "generate", "--domain", domain, "--width", width, "--seed", seed,
            ];
            if let Some(targets) = extra {
                args.extend(["--targets", targets]);
            }
            args.extend(["-o", p(&problem)]);
            let run = gasp(&args);
            assert_eq!(run.code, 0, "{run:?}");
            for search in searches {
                let plan = dir.path().join(format!("{domain}-{seed}-{search}.plan"));
                let run = gasp(&[
                    "plan",
                    p(&pddl),
                    p(&problem),
                    "--search",
                    search,
                    "-o",
                    p(&plan),
                ]);
                assert_eq!(run.code, 0, "{search} on {domain} seed {seed}: {run:?}");
                let shipped = format!(
                    "using models/{domain}/model, the checkpoint shipped for the structure of \
                     domain"
                );
                assert!(run.stderr.starts_with(&shipped), "{run:?}");
                let valid = gasp(&["validate", p(&pddl), p(&problem), p(&plan)]);
                assert_eq!(valid.code, 0, "{valid:?}");
            }
        }
    }
    let blocks = root.join("domains/blocksworld.pddl");
    let towers = dir.path().join("towers.pddl");
    let run = gasp(&[
        "generate",
        "--domain",
        "blocksworld",
        "--blocks",
        "12",
        "--seed",
        "900001",
        "-o",
        p(&towers),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let plan = dir.path().join("towers.plan");
    let run = gasp(&[
        "plan",
        p(&blocks),
        p(&towers),
        "--search",
        "gbfs-gnn",
        "-o",
        p(&plan),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(
        run.stderr.starts_with("using models/blocksworld/model"),
        "{run:?}"
    );
    let valid = gasp(&["validate", p(&blocks), p(&towers), p(&plan)]);
    assert_eq!(valid.code, 0, "{valid:?}");
}

/// A problem whose network evaluation would not fit the memory limit is refused before the
/// search starts (exit 2, naming the state's size), for GBFS-GNN and the greedy policy alike.
#[test]
fn a_problem_too_large_for_the_network_within_the_memory_limit_is_refused_before_the_search() {
    let dir = TempDir::new().unwrap();
    let problem = dir.path().join("p.pddl");
    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_simple",
        "--width",
        "200",
        "--seed",
        "1",
        "-o",
        p(&problem),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let domain = simple();
    for search in ["gbfs-gnn", "policy"] {
        let run = refused(
            &[
                "plan",
                p(&domain),
                p(&problem),
                "--search",
                search,
                "--max-memory",
                "300M",
            ],
            "evaluating the policy on a state of 40001 nodes and ",
        );
        assert!(
            run.stderr
                .contains("more than the memory limit of 0.293 GiB allows"),
            "{run:?}"
        );
        assert!(!run.stderr.contains("expanded"), "{run:?}");
    }
}

/// `plan --trace` writes one JSON line per policy step or GBFS-GNN expansion: the policy's
/// lines name the plan's actions in order; GBFS-GNN's first line is the initial state (no action), every other names the action that
/// led to its state. Every line's most probable actions come first and sum to at most 1.
/// A classical search refuses the flag.
#[test]
fn plan_writes_a_trace_of_every_step_or_expansion() {
    let dir = TempDir::new().unwrap();
    let problem = dir.path().join("s10.pddl");
    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_scan",
        "--width",
        "10",
        "--targets",
        "2",
        "--seed",
        "3",
        "-o",
        p(&problem),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let domain = common::run::domain_file("droneworld_scan.pddl");
    for search in ["policy", "gbfs-gnn"] {
        let (trace, stats, plan) = (
            dir.path().join(format!("{search}.jsonl")),
            dir.path().join(format!("{search}.json")),
            dir.path().join(format!("{search}.plan")),
        );
        let run = gasp(&[
            "plan",
            p(&domain),
            p(&problem),
            "--search",
            search,
            "--trace",
            p(&trace),
            "--stats-json",
            p(&stats),
            "-o",
            p(&plan),
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let lines: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(
            lines.len() as u64,
            stats["gnn_evaluations"].as_u64().unwrap(),
            "{search}"
        );
        for (i, line) in lines.iter().enumerate() {
            assert_eq!(line["step"], i, "{line}");
            let top: Vec<f64> = line["top"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| r["probability"].as_f64().unwrap())
                .collect();
            assert!(!top.is_empty() && top.len() <= 5, "{line}");
            assert!(top.windows(2).all(|w| w[0] >= w[1]), "{line}");
            assert!(top.iter().sum::<f64>() <= 1.0 + 1e-5, "{line}");
            assert!(line["entropy"].as_f64().unwrap() >= 0.0, "{line}");
            assert!(line["value"].as_f64().unwrap().is_finite(), "{line}");
            let first = search == "gbfs-gnn" && i == 0;
            assert_eq!(line["action"].is_null(), first, "{line}");
            if !first {
                let p = line["probability"].as_f64().unwrap();
                assert!(p > 0.0 && p <= 1.0, "{line}");
            }
        }
        if search == "policy" {
            let steps: Vec<String> = std::fs::read_to_string(&plan)
                .unwrap()
                .lines()
                .filter(|l| l.starts_with('('))
                .map(str::to_string)
                .collect();
            let traced: Vec<String> = lines
                .iter()
                .map(|l| l["action"].as_str().unwrap().to_string())
                .collect();
            assert_eq!(traced, steps);
        }
    }
    refused(
        &[
            "plan",
            p(&domain),
            p(&problem),
            "--trace",
            p(&dir.path().join("t")),
        ],
        "--trace applies to --search policy and gbfs-gnn only",
    );
    let same = dir.path().join("same");
    refused(
        &[
            "plan",
            p(&domain),
            p(&problem),
            "--search",
            "policy",
            "--trace",
            p(&same),
            "-o",
            p(&same),
        ],
        "-o and --trace are the same file",
    );
}

// ---------------------------------------------------------------------------------------------
// The layout travels with the model

/// A domain of `domains/` copied into a folder of its own under another file name and another
/// domain name, with no sidecar beside it, and a generated problem of the copy.
struct Copy {
    dir: TempDir,
    domain: PathBuf,
    problem: PathBuf,
}

/// `domains/FILE.pddl` (domain `name`) copied as `mine/that.pddl`, renamed `rename` (or kept
/// `name` when `None`) after `edit` (`(from, to)`: text replaced once), and a problem
/// generated by `generate`, of the copy's name.
fn copy_of(
    file: &str,
    name: &str,
    rename: Option<&str>,
    edit: Option<(&str, &str)>,
    generate: &[&str],
) -> Copy {
    let dir = TempDir::new().unwrap();
    let own = dir.path().join("mine");
    std::fs::create_dir(&own).unwrap();
    let mut original =
        std::fs::read_to_string(common::run::domain_file(&format!("{file}.pddl"))).unwrap();
    if let Some((from, to)) = edit {
        let edited = original.replacen(from, to, 1);
        assert_ne!(edited, original, "{from}");
        original = edited;
    }
    let new_name = rename.unwrap_or(name);
    let text = original.replacen(
        &format!("(domain {name})"),
        &format!("(domain {new_name})"),
        1,
    );
    let domain = own.join("that.pddl");
    std::fs::write(&domain, text).unwrap();
    let problem = dir.path().join("p.pddl");
    let mut args = vec!["generate"];
    args.extend(generate);
    args.extend(["-o", p(&problem)]);
    let run = gasp(&args);
    assert_eq!(run.code, 0, "{run:?}");
    let text = std::fs::read_to_string(&problem).unwrap();
    let renamed = text.replacen(
        &format!("(:domain {name})"),
        &format!("(:domain {new_name})"),
        1,
    );
    std::fs::write(&problem, renamed).unwrap();
    Copy {
        dir,
        domain,
        problem,
    }
}

const SCAN_8X8: &[&str] = &[
    "--domain",
    "droneworld_scan",
    "--width",
    "8",
    "--targets",
    "2",
    "--seed",
    "5",
];

/// The case: a copy of droneworld_scan (and of the other shipped domains) in a folder
/// of its own, under another file name and domain name, with no sidecar beside it, plans with
/// the shipped checkpoint by GBFS-GNN and the policy without `--model` and every plan
/// validates; `model info --domain` finds the same checkpoint and reads the copy with the grid
/// layout the checkpoint records.
#[test]
fn a_copy_of_a_shipped_domain_anywhere_under_any_name_uses_its_shipped_checkpoint() {
    let solves = |copy: &Copy, search: &str, shipped: &str| {
        let plan = copy.dir.path().join(format!("{search}.plan"));
        let args = [
            "plan",
            p(&copy.domain),
            p(&copy.problem),
            "--search",
            search,
            "-o",
            p(&plan),
        ];
        let run = gasp(&args);
        assert_eq!(run.code, 0, "{args:?}: {run:?}");
        let using = format!(
            "using {shipped}, the checkpoint shipped for the structure of domain `my-copy`"
        );
        assert!(run.stderr.starts_with(&using), "{run:?}");
        let valid = gasp(&["validate", p(&copy.domain), p(&copy.problem), p(&plan)]);
        assert_eq!(valid.code, 0, "{valid:?}");
    };
    let described = |copy: &Copy, shipped: &str, node_features: u64, gridded: bool| {
        let run = gasp(&["model", "info", "--domain", p(&copy.domain)]);
        assert_eq!(run.code, 0, "{run:?}");
        let info: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
        assert_eq!(info["checkpoint"], shipped);
        assert_eq!(info["fits_domain"], p(&copy.domain));
        assert_eq!(info["sidecar"], serde_json::Value::Null);
        assert_eq!(info["widths"]["node"], node_features);
        assert_eq!(info["spatial"].is_object(), gridded, "{info}");
        assert_eq!(info["structure"].as_str().map(str::len), Some(16));
    };
    let simple_12 = [
        "--domain",
        "droneworld_simple",
        "--width",
        "12",
        "--seed",
        "900003",
    ];
    let blocks_6 = [
        "--domain",
        "blocksworld",
        "--blocks",
        "6",
        "--seed",
        "900003",
    ];
    for (file, name, generate, searches, node_features, gridded) in [
        (
            "droneworld_scan",
            "droneworld_scan",
            SCAN_8X8,
            &["gbfs-gnn", "policy"][..],
            59,
            true,
        ),
        (
            "droneworld_simple",
            "droneworld_simple_dir",
            &simple_12[..],
            &["gbfs-gnn", "policy"][..],
            12,
            true,
        ),
        (
            "blocksworld",
            "blocks",
            &blocks_6[..],
            &["gbfs-gnn"][..],
            7,
            false,
        ),
    ] {
        let copy = copy_of(file, name, Some("my-copy"), None, generate);
        let shipped = format!("models/{file}/model");
        for search in searches {
            solves(&copy, search, &shipped);
        }
        described(&copy, &shipped, node_features, gridded);
    }
}

/// A sidecar beside the copied domain or given with `--sidecar` still applies, and one that
/// says otherwise than the checkpoint records is refused (exit 2) naming the difference, by
/// `plan` and `model info`; `--sidecar` comes before the one beside the domain.
#[test]
fn a_sidecar_that_disagrees_with_the_checkpoint_is_refused_naming_the_difference() {
    let copy = copy_of(
        "droneworld_scan",
        "droneworld_scan",
        Some("my-copy"),
        None,
        SCAN_8X8,
    );
    let original =
        std::fs::read_to_string(common::run::domain_file("droneworld_scan.toml")).unwrap();
    let flipped = original.replacen("dy = 1", "dy = -1", 1);
    let fewer = original.replace("slots = 4", "slots = 3");
    let beside = copy.domain.with_extension("toml");
    let given = copy.dir.path().join("given.toml");
    let checkpoint = "the checkpoint models/droneworld_scan/model.json";
    let north = "the sidecar says step `adjacent-north` from 0 to 1 is (0, -1); the checkpoint \
                 was trained with (0, 1)";
    let slots = "the sidecar says `[targets] slots = 3`; the checkpoint was trained with \
                 `slots = 4`";
    let check = |beside_text: Option<&str>, given_text: Option<&str>, refusal: Option<String>| {
        let _ = std::fs::remove_file(&beside);
        if let Some(text) = beside_text {
            std::fs::write(&beside, text).unwrap();
        }
        std::fs::write(&given, given_text.unwrap_or("")).unwrap();
        let flag: Vec<&str> = given_text.map_or(vec![], |_| vec!["--sidecar", p(&given)]);
        let plan = [
            "plan",
            p(&copy.domain),
            p(&copy.problem),
            "--search",
            "gbfs-gnn",
        ];
        let info = ["model", "info", "--domain", p(&copy.domain)];
        for command in [&plan[..], &info[..]] {
            let args: Vec<&str> = command
                .iter()
                .copied()
                .chain(flag.iter().copied())
                .collect();
            match &refusal {
                Some(expected) => {
                    let run = refused(&args, expected);
                    assert_eq!(
                        run.stderr.lines().next(),
                        Some(format!("error: {expected}").as_str()),
                        "{run:?}"
                    );
                }
                None => {
                    let run = gasp(&args);
                    assert_eq!(run.code, 0, "{args:?}: {run:?}");
                }
            }
        }
    };
    let named =
        |file: &Path, what: &str| Some(format!("{} disagrees with {checkpoint}: {what}", p(file)));
    check(Some(&original), None, None);
    check(None, Some(&original), None);
    check(Some(&flipped), None, named(&beside, north));
    check(None, Some(&fewer), named(&given, slots));
    check(Some(&original), Some(&flipped), named(&given, north));
    check(Some(&flipped), Some(&original), None);
    refused(
        &[
            "plan",
            p(&copy.domain),
            p(&copy.problem),
            "--sidecar",
            p(&given),
        ],
        "error: --sidecar applies to --search policy and gbfs-gnn only",
    );
    let missing = copy.dir.path().join("missing.toml");
    refused(
        &[
            "plan",
            p(&copy.domain),
            p(&copy.problem),
            "--search",
            "policy",
            "--sidecar",
            p(&missing),
        ],
        &format!("{}: No such file or directory", p(&missing)),
    );
    refused(
        &[
            "model",
            "info",
            "models/droneworld_scan/model",
            "--sidecar",
            p(&given),
        ],
        "--domain",
    );
    refused(
        &["model", "info"],
        "error: give a checkpoint, or --domain DOMAIN for the one shipped for its structure",
    );
}

/// A domain of another structure finds no shipped checkpoint and is refused by a given one,
/// naming the declaration that differs (exit 2), whatever its name.
#[test]
fn a_domain_of_another_structure_is_refused_naming_the_difference() {
    let extra = (
        "(scanned ?u - unit))",
        "(scanned ?u - unit) (visited ?p - position))",
    );
    let moved = ("(not (at drone ?from)) (at drone ?to)", "(at drone ?to)");
    let same_name = copy_of(
        "droneworld_scan",
        "droneworld_scan",
        None,
        Some(extra),
        SCAN_8X8,
    );
    let renamed = copy_of(
        "droneworld_scan",
        "droneworld_scan",
        Some("my-copy"),
        Some(moved),
        SCAN_8X8,
    );
    let gripper = common::shared().join("pddl/ipc/gripper/domain.pddl");
    let balls = common::shared().join("pddl/ipc/gripper/prob01.pddl");
    let shipped = "models/droneworld_scan/model";
    let check = |domain: &Path, problem: &Path, model: Option<&str>, expected: &str| {
        let mut plan = vec!["plan", p(domain), p(problem), "--search", "gbfs-gnn"];
        let mut info = vec!["model", "info", "--domain", p(domain)];
        if let Some(model) = model {
            plan.extend(["--model", model]);
            info.insert(2, model);
        }
        for args in [plan, info] {
            let run = refused(&args, expected);
            assert_eq!(run.stderr.lines().next(), Some(expected), "{run:?}");
        }
    };
    check(
        &gripper,
        &balls,
        None,
        "error: no checkpoint is shipped for the structure of domain `gripper-strips` (models/ \
         has checkpoints of `droneworld_simple_dir`, `droneworld_scan`, `blocks`); give one \
         with --model CKPT",
    );
    check(
        &same_name.domain,
        &same_name.problem,
        None,
        "error: no checkpoint is shipped for the structure of domain `droneworld_scan`: \
         models/droneworld_scan/model was trained on a domain of that name and another \
         structure (this domain declares predicate `visited`, which its domain does not); give \
         one with --model CKPT",
    );
    check(
        &same_name.domain,
        &same_name.problem,
        Some(shipped),
        "error: models/droneworld_scan/model.json: the checkpoint was trained on a domain of \
         another structure: this domain declares predicate `visited`, which the checkpoint's \
         domain does not",
    );
    check(
        &renamed.domain,
        &renamed.problem,
        Some(shipped),
        "error: models/droneworld_scan/model.json: the checkpoint was trained on a domain of \
         another structure: action `heading-north-forward` differs from that of the \
         checkpoint's domain in its parameters' types, its precondition or its effects",
    );
}

/// `--model` takes the folder that holds a checkpoint's `model.*` files (a training run's, or
/// one of `models/`) as well as its base name; a folder without them is refused naming the
/// file it looked for.
#[test]
fn a_model_is_named_by_its_folder() {
    let dir = TempDir::new().unwrap();
    let problem = dir.path().join("p.pddl");
    let generate = ["generate", "--domain", "droneworld_simple", "--width", "8"];
    let run = gasp(&[&generate[..], &["--seed", "3", "-o", p(&problem)]].concat());
    assert_eq!(run.code, 0, "{run:?}");
    let domain = simple();
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/models/droneworld_simple");
    let plan = |model: &str| {
        let args = [
            "plan",
            p(&domain),
            p(&problem),
            "--search",
            "policy",
            "--model",
            model,
        ];
        gasp(&args)
    };
    let by_folder = plan(shipped);
    assert_eq!(by_folder.code, 0, "{by_folder:?}");
    assert_eq!(by_folder.stdout, plan(&format!("{shipped}/model")).stdout);
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let refused_run = plan(p(&empty));
    assert_eq!(refused_run.code, 2, "{refused_run:?}");
    let missing = format!(
        "{}: No such file",
        empty.join("model.safetensors").display()
    );
    assert!(refused_run.stderr.contains(&missing), "{refused_run:?}");
}
