//! `gasp train` end to end: bad input refused before any training (exit 2, nothing written),
//! run directories never overwritten, and a run killed with SIGKILL and resumed ending with
//! the same metrics (wall-clock fields aside) and the same model bytes as an uninterrupted
//! run on another thread count.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::run::{gasp, p, refused, GASP};
use serde_json::Value;
use tempfile::TempDir;

/// A run small enough for a test: 3x3 and 4x4 grids, hidden 8.
const TINY: &str = "preset = \"fast\"
iterations = 10
episodes = 6
checkpoint_every = 3
[model]
hidden = 8
[ppo]
max_gradient_steps = 3
batch = 16
[curriculum]
base = 3
max = 4
threshold = 4
[eval]
every = 2
problems = 3
larger_size = 5
";

fn tiny(dir: &Path) -> String {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, TINY).unwrap();
    path.to_str().unwrap().to_string()
}

/// The metrics of a run without their wall-clock fields.
fn metrics(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            for key in ["steps_per_s", "wall_s", "elapsed_s"] {
                v.as_object_mut().unwrap().remove(key);
            }
            v
        })
        .collect()
}

#[test]
fn bad_input_is_refused_before_any_training() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("run");
    let config = tiny(tmp.path());
    let bad_key = tmp.path().join("bad_key.toml");
    std::fs::write(&bad_key, "iterations = 2\nepisodez = 4\n").unwrap();
    let bad_type = tmp.path().join("bad_type.toml");
    std::fs::write(&bad_type, "[ppo]\nclip = \"wide\"\n").unwrap();
    let o = p(&out);
    let cases: &[(&[&str], &str)] = &[
        (
            &["--domain", "nowhere"],
            "unknown domain `nowhere`: expected one of",
        ),
        (&["--preset", "slow"], "invalid value 'slow' for '--preset"),
        (&["--curriculum", "15..5"], "the range 15..5 is inverted"),
        (&["--curriculum", "0..3"], "the size range 0..3 starts at 0"),
        (
            &["--curriculum", "5-15"],
            "expected A..B with whole numbers",
        ),
        (
            &["--targets", "1..3"],
            "a number of targets is for droneworld_scan",
        ),
        (
            &["--domain", "droneworld_scan", "--targets", "0..3"],
            "problems.min_targets must be at least 1",
        ),
        (
            &["--iterations", "0"],
            "must be a whole number of at least 1",
        ),
        (&["--config", p(&bad_key)], "bad_key.toml:2:1"),
        (&["--config", p(&bad_type)], "bad_type.toml:2:8"),
        (
            &["--config", &config, "--preset", "paper"],
            "--preset conflicts with",
        ),
        (&["--curriculum", "5..99999"], "beyond the largest problem"),
        (
            &["--domain", "blocksworld", "--problems", "/nonexistent"],
            "/nonexistent",
        ),
    ];
    for (flags, expected) in cases {
        let mut args = vec!["train", "--out", o];
        args.extend_from_slice(flags);
        refused(&args, expected);
        assert!(!out.exists(), "{flags:?} created the run directory");
    }
    refused(&["train"], "--out <RUN_DIR>");
    refused(
        &["train", "--out", p(&tmp.path().join("no/such/dir"))],
        "no/such/dir",
    );
    refused(
        &["train", "--resume", p(&tmp.path().join("missing"))],
        "holds no run to resume",
    );
}

#[test]
fn a_run_directory_is_never_overwritten() {
    let tmp = TempDir::new().unwrap();
    let config = tiny(tmp.path());
    let dir = tmp.path().join("run");
    let d = p(&dir);
    let train = [
        "train",
        "--config",
        &config,
        "--out",
        d,
        "--iterations",
        "2",
    ];
    let first = gasp(&train);
    assert_eq!(first.code, 0, "{first:?}");
    assert!(first.stdout.contains("model       "), "{first:?}");
    let model = std::fs::read(dir.join("model.safetensors")).unwrap();
    let again = gasp(&train);
    assert_eq!(again.code, 0, "{again:?}");
    assert!(again.stderr.contains("is a complete run"), "{again:?}");
    assert_eq!(std::fs::read(dir.join("model.safetensors")).unwrap(), model);
    let other = refused(
        &[
            "train",
            "--config",
            &config,
            "--out",
            d,
            "--iterations",
            "2",
            "--seed",
            "9",
        ],
        "holds a run of another configuration",
    );
    assert!(other.stderr.contains("`seed = 9` here"), "{other:?}");
    refused(
        &["train", "--resume", d, "--domain", "droneworld_scan"],
        "`domain = \"droneworld_scan\"` here",
    );
    let busy = tmp.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("notes.txt"), "mine").unwrap();
    refused(
        &["train", "--out", p(&busy)],
        "is not empty and holds no run",
    );
    assert_eq!(
        std::fs::read_to_string(busy.join("notes.txt")).unwrap(),
        "mine"
    );
    std::fs::remove_file(busy.join("notes.txt")).unwrap();
    std::fs::write(
        busy.join("config.toml"),
        std::fs::read(dir.join("config.toml")).unwrap(),
    )
    .unwrap();
    refused(&["train", "--resume", p(&busy)], "holds no checkpoint");
    std::fs::write(busy.join("checkpoint.safetensors"), b"half a checkpoint").unwrap();
    refused(
        &["train", "--resume", p(&busy)],
        "not a training checkpoint",
    );
}

#[test]
fn a_killed_run_resumes_to_the_same_model() {
    let tmp = TempDir::new().unwrap();
    let config = tiny(tmp.path());
    let whole = tmp.path().join("whole");
    let run = gasp(&[
        "train",
        "--config",
        &config,
        "--out",
        p(&whole),
        "--threads",
        "1",
    ]);
    assert_eq!(run.code, 0, "{run:?}");

    let killed = tmp.path().join("killed");
    let mut child = Command::new(GASP)
        .args([
            "train",
            "--config",
            &config,
            "--out",
            p(&killed),
            "--threads",
            "2",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let lines = |dir: &Path| {
        std::fs::read_to_string(dir.join("metrics.jsonl")).map_or(0, |t| t.lines().count())
    };
    while lines(&killed) < 4 {
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !killed.join("model.safetensors").exists(),
        "killed before the end"
    );
    let resumed = gasp(&["train", "--resume", p(&killed)]);
    assert_eq!(resumed.code, 0, "{resumed:?}");
    assert_eq!(metrics(&killed), metrics(&whole));
    assert_eq!(metrics(&whole).len(), 10);
    for file in ["model.safetensors", "model.json", "checkpoint.safetensors"] {
        assert_eq!(
            std::fs::read(killed.join(file)).unwrap(),
            std::fs::read(whole.join(file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn a_time_limit_stops_training_with_a_checkpoint_to_resume() {
    let tmp = TempDir::new().unwrap();
    let config = tiny(tmp.path());
    let dir = tmp.path().join("run");
    let d = p(&dir);
    let args = |limit: &'static str| {
        vec![
            "--time-limit",
            limit,
            "train",
            "--config",
            &config,
            "--iterations",
            "100000",
            "--out",
            d,
        ]
    };
    let first = refused(
        &args("2"),
        "the run is checkpointed: continue it with `gasp train --resume",
    );
    assert!(first.elapsed < Duration::from_secs(10), "{first:?}");
    let done = metrics(&dir).len();
    assert!(done >= 1, "{first:?}");
    let again = refused(&args("2"), "while training, after");
    assert!(metrics(&dir).len() > done, "{again:?}");
    assert!(!dir.join("model.safetensors").exists());
}
