//! `gasp eval` end to end: bad input refused before anything is written (exit 2), and a small
//! evaluation with the shipped checkpoint writing its problems, CSV files and plots, every
//! planner on every problem, every solved plan accepted by `gasp validate`.

mod common;

use common::run::{gasp, p, refused};
use tempfile::TempDir;

#[test]
fn bad_arguments_are_refused_before_anything_is_written() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("out");
    let base = ["eval", "--domain", "droneworld_simple", "--out", p(&out)];
    for (extra, expected) in [
        (
            &["--widths", "25", "--n", "0"][..],
            "error: --n must be between 1 and 10000, not 0",
        ),
        (
            &["--widths", "25,1"][..],
            "error: --widths: 1 is out of range; sizes must be between 2 and 3162",
        ),
        (
            &["--widths", "25,x"][..],
            "invalid value 'x' for '--widths <W,W,...>'",
        ),
        (
            &["--widths", "25", "--targets", "2"][..],
            "error: --targets applies to droneworld_scan only",
        ),
        (
            &["--widths", "25", "--model", "/nonexistent/m"][..],
            "/nonexistent/m.safetensors",
        ),
    ] {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        refused(&args, expected);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    for (args, expected) in [
        (
            &[
                "eval",
                "--domain",
                "droneworld_simple",
                "--widths",
                "6,8,6",
                "--out",
                p(&out),
            ][..],
            "error: --widths: 6 is given twice",
        ),
        (
            &["demo", "--n", "0", "-o", p(&out)][..],
            "error: --n must be between 1 and 10000, not 0",
        ),
        (
            &["demo", "--widths", "1", "-o", p(&out)][..],
            "error: --widths: 1 is out of range",
        ),
    ] {
        refused(args, expected);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    refused(
        &[
            "eval",
            "--domain",
            "droneworld_scan",
            "--widths",
            "6",
            "--targets",
            "0",
            "--out",
            p(&out),
        ],
        "error: droneworld_scan needs at least one target",
    );
}

/// The planners of an evaluation, in the table's order, the `gasp plan` flags that run each
/// alone, and whether it reads the untrained network (`gasp model init --like` the shipped
/// model, given with `--model`).
const PLANNERS: [(&str, &[&str], bool); 8] = [
    ("gbfs-gnn", &GBFS_GNN, false),
    ("gbfs-gnn-pure", &PURE, false),
    ("policy", &POLICY, false),
    ("gbfs-gnn-untrained", &GBFS_GNN, true),
    ("gbfs-gnn-pure-untrained", &PURE, true),
    ("policy-untrained", &POLICY, true),
    ("gbfs-ff", &["--search", "gbfs-ff"], false),
    ("bfs", &["--search", "bfs"], false),
];
const GBFS_GNN: [&str; 2] = ["--search", "gbfs-gnn"];
const POLICY: [&str; 2] = ["--search", "policy"];
const PURE: [&str; 7] = [
    "--search",
    "gbfs-gnn",
    "--no-descent",
    "--shorten",
    "0",
    "--neighbourhood",
    "0",
];

/// Every planner's plans are the ones `gasp plan` finds with the same configuration: the
/// untrained ones' are those of `gasp model init --like` the trained checkpoint.
#[test]
fn an_evaluation_runs_every_planner_on_every_problem_and_validates_the_plans() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("out");
    let run = gasp(&[
        "eval",
        "--domain",
        "droneworld_scan",
        "--widths",
        "6,8",
        "--n",
        "2",
        "--targets",
        "1..2",
        "--out",
        p(&out),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let table: Vec<&str> = run.stdout.lines().collect();
    assert_eq!(table.len(), 1 + 2 * PLANNERS.len(), "{run:?}");
    assert!(table[0].starts_with("size  planner "), "{run:?}");
    let named: Vec<&str> = table[1..=PLANNERS.len()]
        .iter()
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    assert_eq!(named, PLANNERS.map(|(name, _, _)| name), "{run:?}");
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let lines: Vec<Vec<&str>> = runs
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(lines.len(), 4 * PLANNERS.len());
    let domain = out.join("droneworld_scan.pddl");
    let untrained = dir.path().join("untrained");
    let init = gasp(&[
        "model",
        "init",
        p(&domain),
        "-o",
        p(&untrained),
        "--like",
        concat!(env!("CARGO_MANIFEST_DIR"), "/models/droneworld_scan/model"),
    ]);
    assert_eq!(init.code, 0, "{init:?}");
    for line in &lines {
        let (planner, problem, solved) = (line[0], line[3], line[5]);
        if planner == "bfs" {
            assert_eq!(solved, "true", "{line:?}");
        }
        assert!(std::path::Path::new(problem).is_file(), "{line:?}");
        if solved == "true" {
            let plan = dir.path().join("plan");
            let (_, flags, reads_untrained) = PLANNERS
                .iter()
                .find(|(name, _, _)| *name == planner)
                .unwrap();
            let mut args = vec!["plan", p(&domain), problem, "-o", p(&plan)];
            args.extend_from_slice(flags);
            if *reads_untrained {
                args.extend(["--model", p(&untrained)]);
            }
            let planned = gasp(&args);
            assert_eq!(planned.code, 0, "{line:?}: {planned:?}");
            let valid = gasp(&["validate", p(&domain), problem, p(&plan)]);
            assert_eq!(valid.code, 0, "{valid:?}");
            let length = std::fs::read_to_string(&plan)
                .unwrap()
                .lines()
                .filter(|l| l.starts_with('('))
                .count();
            assert_eq!(line[8], length.to_string(), "{line:?}");
        }
    }
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 1 + 2 * PLANNERS.len());
    for png in ["success-vs-time.png", "success-vs-expanded.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
    }
}

/// `gasp demo` trains (here two iterations) and evaluates what it trained; `--quick` evaluates
/// the shipped checkpoint and trains nothing.
#[test]
fn the_demo_trains_then_evaluates_and_quick_takes_the_shipped_checkpoint() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("demo");
    let args = [
        "demo",
        "--iterations",
        "2",
        "--n",
        "1",
        "--widths",
        "8",
        "-o",
        p(&out),
    ];
    let run = gasp(&args);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(out.join("train/model.safetensors").is_file(), "{run:?}");
    assert!(
        run.stderr
            .contains(&format!("evaluating {}", p(&out.join("train/model")))),
        "{run:?}"
    );
    assert_eq!(run.stdout.lines().count(), 1 + PLANNERS.len(), "{run:?}");
    let quick = dir.path().join("quick");
    let run = gasp(&[
        "demo",
        "--quick",
        "--n",
        "1",
        "--widths",
        "8",
        "-o",
        p(&quick),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(!quick.join("train").exists());
    assert!(
        run.stderr
            .contains("evaluating models/droneworld_simple/model"),
        "{run:?}"
    );
    assert!(quick.join("eval/summary.csv").is_file());
}

/// A run stopped by its time limit in any phase is a record (`time-limit`), not the end of the
/// evaluation; when the whole command's time limit runs out, the runs left are recorded as
/// `not-run`, the files are still written and the command exits 2 saying so.
#[test]
fn limits_stop_runs_and_the_evaluation_keeps_what_it_did() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("tiny");
    let run = gasp(&[
        "eval",
        "--domain",
        "droneworld_simple",
        "--widths",
        "40",
        "--n",
        "1",
        "--run-time-limit",
        "0.000001",
        "--out",
        p(&out),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(
        runs.lines()
            .skip(1)
            .filter(|l| l.contains(",time-limit,false,"))
            .count(),
        PLANNERS.len(),
        "{runs}"
    );
    // Rationale: the first problem's breadth-first search (droneworld_scan 100x100 with 12
    // targets, about 10^8 states) cannot end within the limit, so the deadline falls in the
    // runs of the first problem, whatever the machine's speed, and the second problem's are
    // never run.
    let out = dir.path().join("cut");
    let run = gasp(&[
        "--time-limit",
        "3",
        "eval",
        "--domain",
        "droneworld_scan",
        "--widths",
        "100",
        "--targets",
        "12",
        "--n",
        "2",
        "--out",
        p(&out),
    ]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr
            .contains("error: time limit reached while evaluating: "),
        "{run:?}"
    );
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let records: Vec<&str> = runs.lines().skip(1).collect();
    assert_eq!(records.len(), 2 * PLANNERS.len(), "{runs}");
    assert!(
        records[PLANNERS.len()..]
            .iter()
            .all(|r| r.contains(",not-run,")),
        "{runs}"
    );
    assert!(out.join("summary.csv").is_file());
}

/// A run that reaches the memory limit is recorded as `memory-limit` and the evaluation goes
/// on: on droneworld_simple 1000x1000 within 400 MiB every run is refused its parsing (40 MB
/// of PDDL), on 300x300 within 300 MiB the learned searches run out while breadth-first
/// search solves the problem.
#[test]
fn a_run_out_of_memory_is_a_record_and_the_evaluation_goes_on() {
    let dir = TempDir::new().unwrap();
    for (width, memory) in [("1000", "400M"), ("300", "300M")] {
        let out = dir.path().join(width);
        let run = gasp(&[
            "eval",
            "--domain",
            "droneworld_simple",
            "--widths",
            width,
            "--n",
            "1",
            "--max-memory",
            memory,
            "--out",
            p(&out),
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
        let status = |planner: &str| -> String {
            let record = runs
                .lines()
                .find(|l| l.starts_with(&format!("{planner},")))
                .unwrap_or_else(|| panic!("no {planner} record: {runs}"));
            record.split(',').nth(4).unwrap().to_string()
        };
        let statuses: Vec<String> = ["gbfs-gnn", "policy", "gbfs-ff", "bfs"]
            .into_iter()
            .map(status)
            .collect();
        assert!(
            statuses
                .iter()
                .all(|s| s == "solved" || s == "memory-limit"),
            "{runs}"
        );
        assert!(statuses.iter().any(|s| s == "memory-limit"), "{runs}");
        if width == "300" {
            assert_eq!(statuses[3], "solved", "{runs}");
        }
    }
}

/// An evaluation into the folder of an earlier one replaces the earlier problems it does not
/// evaluate again, and leaves every other file there as it was.
#[test]
fn an_evaluation_replaces_the_problems_of_an_earlier_one() {
    let dir = TempDir::new().unwrap();
    let out = dir.path().join("out");
    let eval = |width: &str| {
        let run = gasp(&[
            "eval",
            "--domain",
            "droneworld_simple",
            "--widths",
            width,
            "--n",
            "2",
            "--run-time-limit",
            "0.000001",
            "--out",
            p(&out),
        ]);
        assert_eq!(run.code, 0, "{run:?}");
        run
    };
    let listing = || -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(out.join("problems"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    eval("6");
    let mine = out.join("problems").join("notes-s13835058055282163712.txt");
    std::fs::write(&mine, "mine").unwrap();
    let run = eval("7");
    assert!(
        run.stderr.contains(&format!(
            "note: removed 2 problem(s) of an earlier evaluation from {}",
            p(&out.join("problems"))
        )),
        "{run:?}"
    );
    let seeds = ["13835058055282163712", "13835058055282163713"];
    let mut expected: Vec<String> = seeds
        .iter()
        .map(|s| format!("droneworld-simple-7x7-s{s}.pddl"))
        .collect();
    expected.push("notes-s13835058055282163712.txt".into());
    assert_eq!(listing(), expected);
}

/// With a `fast-downward` on PATH, lama-first is a column too: here a stand-in script that
/// takes Fast Downward's arguments, plans with gasp's gbfs-ff, writes the plan file and prints
/// Fast Downward's expansion line. Its plans go through the same validator. The output
/// directory is relative, as in `gasp demo`: Fast Downward runs in the problems' directory.
#[test]
fn a_fast_downward_on_path_adds_the_lama_first_column() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TempDir::new().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let script = bin.join("fast-downward");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\n\
             while [ $# -gt 2 ]; do\n\
               case \"$1\" in --plan-file) plan=$2; shift 2;; --alias|--overall-time-limit|--overall-memory-limit) shift 2;; *) shift;; esac\n\
             done\n\
             {} plan \"$1\" \"$2\" -o \"$plan\" 2>/dev/null || exit 12\n\
             echo '[t=0.01s, 1000 KB] Expanded 7 state(s).'\n",
            common::run::GASP
        ),
    )
    .unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.path().join("out");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let run = std::process::Command::new(common::run::GASP)
        .args([
            "eval",
            "--domain",
            "droneworld_simple",
            "--widths",
            "8",
            "--n",
            "2",
            "--out",
            "out",
        ])
        .current_dir(dir.path())
        .env("PATH", path)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(0), "{run:?}");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout
            .lines()
            .any(|l| l.split_whitespace().take(3).eq(["8", "lama-first", "2/2"])),
        "{stdout}"
    );
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let lama: Vec<&str> = runs
        .lines()
        .filter(|l| l.starts_with("lama-first,"))
        .collect();
    assert_eq!(lama.len(), 2, "{runs}");
    assert!(lama.iter().all(|l| l.contains(",solved,true,7,")), "{runs}");
}
