//! `gasp bench corpus` end to end on a small part of the IPC corpus (without Fast Downward:
//! the test runner strips it from PATH), and the classical greedy plans' improvement by plan
//! neighbourhood graph search that the benchmark measures.

mod common;

use common::run::{gasp, p, refused};
use common::shared;

fn ipc() -> std::path::PathBuf {
    shared().join("pddl/ipc")
}

#[test]
fn the_benchmark_prints_coverage_and_lengths_per_family_and_writes_the_runs() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("runs.csv");
    let run = gasp(&[
        "bench",
        "corpus",
        p(&ipc()),
        "--families",
        "blocks,gripper",
        "--planners",
        "gbfs-ff:neighbourhood=0,gbfs-ff",
        "--run-time-limit",
        "20",
        "--csv",
        p(&csv),
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let lines: Vec<&str> = run.stdout.lines().collect();
    assert_eq!(lines.len(), 6, "{run:?}");
    let cells = |line: &str| -> Vec<String> {
        line.split("  ")
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .map(String::from)
            .collect()
    };
    assert_eq!(
        cells(lines[0]),
        [
            "family",
            "problems",
            "gbfs-ff:neighbourhood=0",
            "gbfs-ff",
            "len/gbfs-ff:neighbourhood=0"
        ]
    );
    for (line, family) in lines[1..4].iter().zip(["blocks", "gripper", "total"]) {
        let c = cells(line);
        let problems = if family == "total" { "6" } else { "3" };
        assert_eq!(c[..4], [family, problems, problems, problems], "{run:?}");
        let median: f64 = c[4].split(' ').next().unwrap().parse().unwrap();
        assert!(median <= 1.0, "{run:?}");
    }
    assert!(
        lines[4].starts_with("gbfs-ff:neighbourhood=0: 6/6 solved in "),
        "{run:?}"
    );
    assert!(lines[5].starts_with("gbfs-ff: 6/6 solved in "), "{run:?}");
    assert!(
        lines[5].contains("plan length over gbfs-ff:neighbourhood=0's "),
        "{run:?}"
    );
    assert_eq!(run.stderr.lines().count(), 12, "a line a run: {run:?}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(
        rows[0],
        "planner,family,problem,status,solved,expanded,wall_s,plan_length"
    );
    assert_eq!(rows.len(), 13);
    assert!(rows[1].starts_with("gbfs-ff:neighbourhood=0,blocks,probBLOCKS-13-0,solved,true,"));
    assert!(rows[2].starts_with("gbfs-ff,blocks,probBLOCKS-13-0,solved,true,"));
}

#[test]
fn the_benchmark_refuses_what_it_cannot_run() {
    let root = ipc();
    refused(
        &["bench", "corpus", p(&root), "--planners", "lama-first"],
        "error: --planners: lama-first needs a `fast-downward` executable on PATH",
    );
    refused(
        &["bench", "corpus", p(&root), "--planners", "gbfs-ff:slow"],
        "error: --planners: `slow` in `gbfs-ff:slow` is not an option of gbfs-ff",
    );
    refused(
        &["bench", "corpus", p(&root), "--families", "nonesuch"],
        "has no family `nonesuch`",
    );
    let missing = root.join("nonesuch");
    let run = gasp(&["bench", "corpus", p(&missing)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(!run.stderr.contains("panicked"), "{run:?}");
}

/// The plan of greedy search with h_FF (newest-first ties, no landmarks) on the 13-block
/// problem, shortened (124 steps), is 96 steps once plan neighbourhood graph search improves
/// it, as it does by default.
#[test]
fn classical_greedy_plans_are_improved_by_default() {
    let domain = ipc().join("blocks/domain.pddl");
    let problem = ipc().join("blocks/probBLOCKS-13-0.pddl");
    let length = |extra: &[&str]| {
        let mut args = vec![
            "plan",
            p(&domain),
            p(&problem),
            "--ties",
            "lifo",
            "--landmarks",
            "off",
        ];
        args.extend_from_slice(extra);
        let run = gasp(&args);
        assert_eq!(run.code, 0, "{run:?}");
        run.stdout.lines().filter(|l| l.starts_with('(')).count()
    };
    assert_eq!(length(&["--neighbourhood", "0"]), 124);
    assert_eq!(length(&[]), 96);
}
