//! `gasp plot` end to end: two synthetic training runs (one on the curriculum, one on random
//! sizes) drawn as one SVG or PNG figure per metric next to them, the paths on standard
//! output, and bad runs and outputs refused with exit 2 and a message naming the file.
//!
//! The figures are checked as files (SVG text, the PNG signature), never as pixels.

mod common;

use std::path::{Path, PathBuf};

use common::run::{gasp, p, Run};
use gasp_runtime::budget::bytes_text;
use gasp_runtime::rl::{Preset, TrainConfig};
use serde_json::json;
use tempfile::TempDir;

/// The figures of a plot, by file stem.
const FIGURES: [&str; 12] = [
    "train_success",
    "eval_success",
    "eval_larger_success",
    "train_mean_reward",
    "eval_mean_reward",
    "eval_plan_length",
    "size",
    "policy_loss",
    "value_loss",
    "kl",
    "entropy",
    "steps_per_s",
];

/// The metrics line of iteration `i`, evaluated every third iteration.
fn line(i: u64) -> String {
    let eval = i % 3 == 2;
    let when = |v: serde_json::Value| if eval { v } else { serde_json::Value::Null };
    let success = (i as f64 / 10.0).min(1.0);
    json!({
        "iteration": i, "size": 5 + i / 2, "size_min": 5, "episodes": 32,
        "train_success": success, "train_mean_reward": -10.0 + 8.0 * success,
        "eval_size": when(json!(5 + i / 2)), "eval_success": when(json!(success / 2.0)),
        "eval_mean_reward": when(json!(-12.0 + 8.0 * success)),
        "eval_plan_length": when(json!(30.0 - 10.0 * success)),
        "eval_larger_size": when(json!(20)), "eval_larger_success": when(json!(success / 4.0)),
        "eval_larger_mean_reward": when(json!(-20.0)), "eval_larger_plan_length": null,
        "policy_loss": 0.1 / (i + 1) as f64, "value_loss": 3.0 / (i + 1) as f64,
        "kl": 0.01, "entropy": 1.5 - 0.05 * i as f64, "gradient_steps": 8,
        "env_steps": 600 + i, "steps_per_s": 300.0, "wall_s": 2.0,
        "elapsed_s": 2.0 * (i + 1) as f64,
    })
    .to_string()
}

/// The metrics file of `iterations` iterations.
fn metrics(iterations: u64) -> String {
    (0..iterations).map(|i| line(i) + "\n").collect()
}

/// A run directory `dir` (created with its parents): the fast preset's config, with random
/// sizes or not, and `metrics` as its metrics file.
fn run_dir(dir: &Path, random_sizes: bool, metrics: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let mut config = TrainConfig::preset(Preset::Fast);
    config.curriculum.random_sizes = random_sizes;
    std::fs::write(dir.join("config.toml"), config.to_toml().unwrap()).unwrap();
    std::fs::write(dir.join("metrics.jsonl"), metrics).unwrap();
    dir.to_path_buf()
}

fn assert_no_panic(run: &Run) {
    assert!(!run.stderr.contains("panicked"), "{run:?}");
}

/// Checks that `run` wrote every figure into `dir` with extension `ext`, printing their
/// paths; returns the figures' bytes.
fn figures(run: &Run, dir: &Path, ext: &str) -> Vec<Vec<u8>> {
    assert_eq!(run.code, 0, "{run:?}");
    let dir = std::fs::canonicalize(dir).unwrap();
    let expected: Vec<PathBuf> = FIGURES
        .iter()
        .map(|stem| dir.join(format!("plot-{stem}.{ext}")))
        .collect();
    let printed: Vec<PathBuf> = run.stdout.lines().map(PathBuf::from).collect();
    assert_eq!(printed, expected, "{run:?}");
    expected.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

#[test]
fn draws_one_svg_per_metric_with_a_curve_per_run_next_to_the_runs() {
    let tmp = TempDir::new().unwrap();
    let curriculum = run_dir(&tmp.path().join("curriculum-run"), false, &metrics(12));
    let random = run_dir(&tmp.path().join("random-run"), true, &metrics(7));
    for x in ["iteration", "env-steps", "seconds"] {
        let run = gasp(&["plot", p(&curriculum), p(&random), "--x", x]);
        for svg in figures(&run, tmp.path(), "svg") {
            let svg = String::from_utf8(svg).unwrap();
            assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
            assert!(svg.trim_end().ends_with("</svg>"));
            assert!(svg.contains("curriculum-run (curriculum)"));
            assert!(svg.contains("random-run (random sizes)"));
        }
        assert!(run.stderr.is_empty(), "{run:?}");
    }
}

#[test]
fn draws_png_figures_into_the_out_directory() {
    let tmp = TempDir::new().unwrap();
    let a = run_dir(&tmp.path().join("runs/a"), false, &metrics(5));
    let b = run_dir(&tmp.path().join("runs/b"), true, &metrics(1));
    let out = tmp.path().join("figures");
    std::fs::create_dir(&out).unwrap();
    let run = gasp(&["plot", p(&a), p(&b), "--out", p(&out), "--format", "png"]);
    for png in figures(&run, &out, "png") {
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
    }
}

#[test]
fn runs_of_one_name_are_told_apart_by_their_parents() {
    let tmp = TempDir::new().unwrap();
    let first = run_dir(&tmp.path().join("seed1/run"), false, &metrics(4));
    let second = run_dir(&tmp.path().join("seed2/run"), true, &metrics(4));
    let run = gasp(&["plot", p(&first), p(&second)]);
    let svg = String::from_utf8(figures(&run, tmp.path(), "svg").remove(0)).unwrap();
    assert!(svg.contains("seed1/run (curriculum)"), "{svg}");
    assert!(svg.contains("seed2/run (random sizes)"), "{svg}");
}

#[test]
fn a_last_line_being_written_is_skipped_with_a_warning() {
    let tmp = TempDir::new().unwrap();
    let cut = &line(3)[..30];
    let live = run_dir(&tmp.path().join("live"), false, &(metrics(3) + cut));
    let run = gasp(&["plot", p(&live)]);
    figures(&run, tmp.path(), "svg");
    let expected = format!(
        "warning: {}:4: skipped: the last line is cut short",
        live.join("metrics.jsonl").display()
    );
    assert!(run.stderr.starts_with(&expected), "{run:?}");
}

/// A metrics file is read by the memory JSON lines need, not PDDL's: 10 MB of metrics is
/// drawn within 64 MiB (as PDDL it would need 160 MiB).
#[test]
fn metrics_are_read_within_a_memory_limit_their_size_allows() {
    let tmp = TempDir::new().unwrap();
    let run = run_dir(&tmp.path().join("run"), false, &metrics(40_000));
    let bytes = std::fs::metadata(run.join("metrics.jsonl")).unwrap().len();
    assert!(bytes > 10 << 20, "{bytes}");
    let out = gasp(&["plot", p(&run), "--max-memory", "64M"]);
    figures(&out, tmp.path(), "svg");
}

#[test]
fn bad_runs_and_outputs_are_refused_naming_the_file() {
    let tmp = TempDir::new().unwrap();
    let root = tmp.path();
    let good = run_dir(&root.join("good"), false, &metrics(3));
    let empty = run_dir(&root.join("empty"), false, "");
    let malformed = run_dir(
        &root.join("malformed"),
        false,
        &(metrics(2) + "{\"iteration\": 2, \"size\": \"five\"}\n"),
    );
    let missing_field = run_dir(
        &root.join("missing"),
        false,
        &metrics(2).replace("\"kl\":0.01,", ""),
    );
    let no_metrics = root.join("no-metrics");
    std::fs::create_dir(&no_metrics).unwrap();
    let no_config = root.join("no-config");
    std::fs::create_dir(&no_config).unwrap();
    std::fs::write(no_config.join("metrics.jsonl"), metrics(1)).unwrap();
    let fifo = run_dir(&root.join("fifo"), false, "");
    std::fs::remove_file(fifo.join("metrics.jsonl")).unwrap();
    let c = std::ffi::CString::new(fifo.join("metrics.jsonl").to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let device = run_dir(&root.join("device"), false, "");
    std::fs::remove_file(device.join("metrics.jsonl")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", device.join("metrics.jsonl")).unwrap();
    let large = run_dir(&root.join("large"), false, &metrics(100_000));
    let large_bytes = std::fs::metadata(large.join("metrics.jsonl"))
        .unwrap()
        .len();
    let file = good.join("config.toml");
    let show = |path: &Path| path.display().to_string();
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            vec![show(&root.join("nowhere"))],
            format!("{}: no such run directory", show(&root.join("nowhere"))),
        ),
        (
            vec![show(&file)],
            format!("{}: not a directory", show(&file)),
        ),
        (
            vec![show(&no_metrics)],
            format!(
                "{}: not a training run: it has no metrics.jsonl",
                show(&no_metrics)
            ),
        ),
        (
            vec![show(&no_config)],
            format!(
                "{}: not a training run: it has no config.toml",
                show(&no_config)
            ),
        ),
        (
            vec![show(&fifo)],
            format!(
                "{}: its metrics.jsonl is not a regular file (a FIFO, a device or a socket): \
                 gasp plot reads the files gasp train writes",
                show(&fifo)
            ),
        ),
        (
            vec![show(&device)],
            format!(
                "{}: its metrics.jsonl is not a regular file (a FIFO, a device or a socket): \
                 gasp plot reads the files gasp train writes",
                show(&device)
            ),
        ),
        (
            vec![show(&large), "--max-memory".into(), "64M".into()],
            format!(
                "{}: parsing {} of training metrics needs about {} (2 bytes a byte), more than \
                 the memory limit of 64.0 MiB leaves (--max-memory)",
                show(&large.join("metrics.jsonl")),
                bytes_text(large_bytes),
                bytes_text(2 * large_bytes),
            ),
        ),
        (
            vec![show(&good), show(&empty)],
            format!("{}: no iterations", show(&empty.join("metrics.jsonl"))),
        ),
        (
            vec![show(&malformed)],
            format!(
                "{}:3: field `size`: expected a whole number (0 or more), found a string",
                show(&malformed.join("metrics.jsonl"))
            ),
        ),
        (
            vec![show(&missing_field)],
            format!(
                "{}:1: missing field `kl`",
                show(&missing_field.join("metrics.jsonl"))
            ),
        ),
        (
            vec![show(&good), format!("{}/", show(&good))],
            format!("{} and {}/ are the same run", show(&good), show(&good)),
        ),
        (
            vec![show(&good), "--out".into(), show(&file)],
            format!(
                "cannot write the figures to {}: not a directory",
                show(&file)
            ),
        ),
        (
            vec![show(&good), "--out".into(), show(&root.join("nowhere"))],
            format!(
                "cannot write the figures to {}: no such directory",
                show(&root.join("nowhere"))
            ),
        ),
    ];
    for (args, expected) in cases {
        let run = gasp(&[&["plot".to_string()], &args[..]].concat());
        assert_eq!(run.code, 2, "{args:?}: {run:?}");
        assert_eq!(
            run.first_stderr_line(),
            format!("error: {expected}"),
            "{run:?}"
        );
        assert!(run.stdout.is_empty(), "{run:?}");
        assert_no_panic(&run);
    }
    let leftovers: Vec<_> = std::fs::read_dir(root)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|name| name.to_string_lossy().starts_with("plot-"))
        .collect();
    assert!(leftovers.is_empty(), "a refused plot wrote {leftovers:?}");
}
