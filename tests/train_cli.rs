//! `gasp train` end to end: bad input refused before any training (exit 2, nothing written),
//! run directories never overwritten nor trained by two processes at once, a damaged run
//! refused naming the damage, and a run killed with SIGKILL and resumed keeping its metrics
//! lines byte for byte and ending with the same metrics (wall-clock fields aside) and the same
//! model bytes as an uninterrupted run on another thread count.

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

/// Six droneworld_simple problems of 3x3 to 5x5 in the folder `problems`.
fn six_grids(problems: &Path) {
    for (k, width) in ["3", "3", "4", "4", "5", "5"].into_iter().enumerate() {
        let seed = (k + 1).to_string();
        let out = problems.join(format!("p{k}.pddl"));
        let generate = [
            "generate",
            "--domain",
            "droneworld_simple",
            "--width",
            width,
        ];
        let run = gasp(&[&generate[..], &["--seed", &seed, "-o", p(&out)]].concat());
        assert_eq!(run.code, 0, "{run:?}");
    }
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

/// The iteration the checkpoint of the run in `dir` holds, read from its safetensors header.
fn checkpoint_iteration(dir: &Path) -> u64 {
    let bytes = std::fs::read(dir.join("checkpoint.safetensors")).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let gasp: Value =
        serde_json::from_str(header["__metadata__"]["gasp"].as_str().unwrap()).unwrap();
    gasp["iteration"].as_u64().unwrap()
}

/// Starts `gasp train ARGS` in the background, its output discarded.
fn spawn(args: &[&str]) -> std::process::Child {
    Command::new(GASP)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Waits until the run in `dir` of `child` has logged `lines` iterations.
fn wait_for_lines(child: &mut std::process::Child, dir: &Path, lines: usize) {
    let started = Instant::now();
    let logged =
        || std::fs::read_to_string(dir.join("metrics.jsonl")).map_or(0, |t| t.lines().count());
    while logged() < lines {
        assert!(started.elapsed() < common::run::HANG, "no progress");
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(1));
    }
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
    let wide = tmp.path().join("wide.toml");
    std::fs::write(&wide, "preset = \"fast\"\n[model]\nhidden = 65536\n").unwrap();
    let o = p(&out);
    let toml_counts = "must be a whole number from 1 to 9223372036854775807";
    let cases: &[(&[&str], &str)] = &[
        (&["--episodes", "18446744073709551615"], toml_counts),
        (&["--episodes", "9223372036854775808"], toml_counts),
        (&["--iterations", "9223372036854775808"], toml_counts),
        (&["--checkpoint-every", "18446744073709551615"], toml_counts),
        (
            &["--seed", "9223372036854775808"],
            "must be a whole number from 0 to 9223372036854775807",
        ),
        (
            &["--max-memory", "1G", "--episodes", "1000000000"],
            "episodes = 1000000000: an iteration's episodes,",
        ),
        (
            &["--max-memory", "1G", "--episodes", "9223372036854775807"],
            "need more bytes than 64 bits count, more than the memory limit of 1.00 GiB leaves",
        ),
        (
            &["--max-memory", "1G", "--config", p(&wide)],
            "model.hidden = 65536 (2 blocks of 2 layers): its ",
        ),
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
        (&["--iterations", "0"], toml_counts),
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
        "missing: does not exist: --resume continues a run folder",
    );
    refused(
        &["train", "--resume", &config],
        "tiny.toml: is a file, not a run folder",
    );
    std::fs::create_dir(&out).unwrap();
    refused(
        &["train", "--resume", o],
        "holds no run to resume (no config.toml)",
    );
}

/// A run's folder damaged in each way a resume can meet is refused, saying what is wrong with
/// which file: exit 2, no panic.
#[test]
fn a_damaged_run_is_refused_saying_what_is_damaged() {
    let tmp = TempDir::new().unwrap();
    let config = tiny(tmp.path());
    let whole = tmp.path().join("whole");
    let run = gasp(&[
        "train",
        "--config",
        &config,
        "--out",
        p(&whole),
        "--iterations",
        "2",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    let check = |name: &str, damage: &dyn Fn(&Path), expected: &str| {
        let dir = tmp.path().join(name);
        std::fs::create_dir(&dir).unwrap();
        for file in ["config.toml", "metrics.jsonl", "checkpoint.safetensors"] {
            std::fs::copy(whole.join(file), dir.join(file)).unwrap();
        }
        damage(&dir);
        let run = refused(&["train", "--resume", p(&dir)], expected);
        assert!(!run.stderr.contains("tensor `"), "{run:?}");
    };
    let write = |file: &'static str, bytes: &'static [u8]| {
        move |dir: &Path| std::fs::write(dir.join(file), bytes).unwrap()
    };
    let checkpoint = |edit: fn(&mut Vec<u8>)| {
        move |dir: &Path| {
            let path = dir.join("checkpoint.safetensors");
            let mut bytes = std::fs::read(&path).unwrap();
            edit(&mut bytes);
            std::fs::write(&path, bytes).unwrap();
        }
    };
    check(
        "empty_config",
        &write("config.toml", b""),
        "config.toml: is empty: a run's config.toml holds its whole configuration",
    );
    check(
        "broken_config",
        &write("config.toml", b"[eval\n"),
        "config.toml:1:6",
    );
    check(
        "other_config",
        &write("config.toml", b"preset = \"paper\"\n"),
        "checkpoint.safetensors: the checkpoint is of another configuration than config.toml \
         (`preset = \"fast\"` there, `preset = \"paper\"` here)",
    );
    check(
        "truncated",
        &checkpoint(|b| b.truncate(b.len() - 100)),
        "checkpoint.safetensors: not a readable training checkpoint: its length does not match \
         the tensors its header lists (truncated, or bytes added at the end)",
    );
    check(
        "random",
        &write(
            "checkpoint.safetensors",
            b"\xd3\x91\x07\xaa\x5c\x3e\x81\x62 and more",
        ),
        "checkpoint.safetensors: not a readable training checkpoint: its first 8 bytes give a \
         header length beyond the 100 MB safetensors allows",
    );
    check(
        "flipped",
        &checkpoint(|b| {
            let at = b.len() - 100;
            b[at] ^= 0x10;
        }),
        "checkpoint.safetensors: the checksum it records (",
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
    let longer = ["--iterations", "4"];
    refused(
        &[&train[..5], &longer[..]].concat(),
        "holds a run of 2 iterations, not 4: go on with another count with `gasp train --resume",
    );
    let resumed = gasp(&[&["train", "--resume", d][..], &longer[..]].concat());
    assert_eq!(resumed.code, 0, "{resumed:?}");
    assert_eq!(metrics(&dir).len(), 4, "{resumed:?}");
    let config_text = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(config_text.contains("\niterations = 4\n"), "{config_text}");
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
        "not a readable training checkpoint",
    );
}

/// A time limit reached while the evaluation after an iteration runs stops the run with the
/// checkpoint of every iteration logged before it (though checkpoints are due only every
/// 1,000), and the message says how many that is.
#[test]
fn a_time_limit_says_what_the_checkpoint_holds() {
    let tmp = TempDir::new().unwrap();
    let config = tmp.path().join("slow_eval.toml");
    std::fs::write(
        &config,
        TINY.replace("episodes = 6", "episodes = 1")
            .replace("checkpoint_every = 3", "checkpoint_every = 1000")
            .replace(
                "every = 2\nproblems = 3\nlarger_size = 5",
                "every = 1\nproblems = 400\nlarger_size = 12",
            ),
    )
    .unwrap();
    let dir = tmp.path().join("run");
    let run = refused(
        &[
            "--time-limit",
            "3",
            "train",
            "--config",
            p(&config),
            "--iterations",
            "9223372036854775807",
            "--out",
            p(&dir),
        ],
        "time limit reached while training, after ",
    );
    let kept = checkpoint_iteration(&dir);
    let logged = metrics(&dir).len();
    assert_eq!(kept, logged as u64, "{run:?}");
    let best = metrics(&dir)
        .iter()
        .enumerate()
        .filter_map(|(k, m)| {
            let success = m["eval_larger_success"].as_f64()?;
            let length = m["eval_larger_plan_length"]
                .as_f64()
                .unwrap_or(f64::INFINITY);
            Some((k, (success, -length)))
        })
        .fold(
            None,
            |best: Option<(usize, (f64, f64))>, (k, s)| match best {
                Some((_, b)) if s < b => best,
                _ => Some((k, s)),
            },
        );
    let model = match best {
        Some((k, _)) => format!(
            "its model is the best evaluated policy, of iteration {}",
            k + 1
        ),
        None => format!("its model is the policy after iteration {logged} (none was evaluated)"),
    };
    assert!(
        run.stderr.contains(&format!(
            "after {logged} of 9223372036854775807 iterations; {model}; its checkpoint holds \
             the first {kept}: continue the run from there with `gasp train --resume {}`",
            p(&dir)
        )),
        "{run:?}"
    );
    assert!(dir.join("model.safetensors").is_file(), "{run:?}");
    refused(
        &["--time-limit", "1", "train", "--resume", p(&dir)],
        "its checkpoint holds the first",
    );
}

/// Two trainings started at once into one folder that does not exist yet: one trains, the
/// other is refused (exit 2) naming the folder, whichever created it.
#[test]
fn of_two_trainings_into_one_folder_one_is_refused() {
    let tmp = TempDir::new().unwrap();
    let config = tiny(tmp.path());
    for round in 0..5 {
        let dir = tmp.path().join(format!("race{round}"));
        let args = [
            "train",
            "--config",
            &config,
            "--iterations",
            "9223372036854775807",
            "--out",
            p(&dir),
        ];
        let mut both: Vec<std::process::Child> = (0..2)
            .map(|_| {
                Command::new(GASP)
                    .args(args)
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let started = Instant::now();
        let loser = loop {
            if let Some(k) = (0..2).find(|&k| both[k].try_wait().unwrap().is_some()) {
                break k;
            }
            assert!(started.elapsed() < common::run::HANG, "both train");
            std::thread::sleep(Duration::from_millis(5));
        };
        let winner = &mut both[1 - loser];
        assert!(winner.try_wait().unwrap().is_none(), "both ended");
        if round == 0 {
            let busy = format!(
                "{}: another training is running in this run folder",
                p(&dir)
            );
            refused(&args, &busy);
            refused(&["train", "--resume", p(&dir)], &busy);
        }
        winner.kill().unwrap();
        winner.wait().unwrap();
        let out = both.swap_remove(loser).wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(&format!(
                "{}: another training is running in this run folder",
                p(&dir)
            )),
            "{stderr}"
        );
    }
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
    let k = p(&killed);
    let mut child = spawn(&["train", "--config", &config, "--out", k, "--threads", "2"]);
    wait_for_lines(&mut child, &killed, 4);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(metrics(&killed).len() < 10, "killed before the end");
    let logged = std::fs::read_to_string(killed.join("metrics.jsonl")).unwrap();
    let kept = checkpoint_iteration(&killed) as usize;
    assert!(kept >= 3, "{kept}");
    let stale = [".checkpoint.safetensors.tmp4194304", ".metrics.jsonl.tmp1"];
    let foreign = [
        ".notes.txt.tmp12",
        ".checkpoint.safetensors.tmp12x",
        "model.json.tmp12",
    ];
    for name in stale.iter().chain(&foreign) {
        std::fs::write(killed.join(name), "left over").unwrap();
    }
    let resumed = gasp(&["train", "--resume", k]);
    assert_eq!(resumed.code, 0, "{resumed:?}");
    let rewritten = std::fs::read_to_string(killed.join("metrics.jsonl")).unwrap();
    let first = |text: &str| -> Vec<String> {
        text.split_inclusive('\n')
            .take(kept)
            .map(String::from)
            .collect()
    };
    assert_eq!(first(&rewritten), first(&logged));
    for name in stale {
        assert!(!killed.join(name).exists(), "{name}");
    }
    for name in foreign {
        assert!(killed.join(name).exists(), "{name}");
    }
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
        "continue the run from there with `gasp train --resume",
    );
    let done = metrics(&dir).len();
    assert!(done >= 1, "{first:?}");
    let logged = std::fs::read_to_string(dir.join("metrics.jsonl")).unwrap();
    let kept = checkpoint_iteration(&dir) as usize;
    let again = refused(&args("2"), "while training, after");
    assert!(metrics(&dir).len() > done, "{again:?}");
    let rewritten = std::fs::read_to_string(dir.join("metrics.jsonl")).unwrap();
    let first = |text: &str| -> Vec<String> {
        text.split_inclusive('\n')
            .take(kept)
            .map(String::from)
            .collect()
    };
    assert_eq!(first(&rewritten), first(&logged));
    assert!(
        dir.join("model.safetensors").is_file(),
        "a stopped run leaves its best model, or its policy if none was evaluated"
    );
}

/// Rewrites the training checkpoint at `path` as one written before checkpoints recorded
/// their domain: without its `trained_on` and `checksum` entries.
fn strip_record(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let text = header["__metadata__"]["gasp"].as_str().unwrap();
    let mut gasp: Value = serde_json::from_str(text).unwrap();
    for key in ["trained_on", "checksum"] {
        assert!(gasp.as_object_mut().unwrap().remove(key).is_some(), "{key}");
    }
    header["__metadata__"]["gasp"] = Value::String(gasp.to_string());
    let header = header.to_string().into_bytes();
    let mut old = (header.len() as u64).to_le_bytes().to_vec();
    old.extend(header);
    old.extend(&bytes[8 + n..]);
    std::fs::write(path, old).unwrap();
}

/// A run on a domain file goes on with a copy of its domain in another folder, under another
/// file name and domain name, with no sidecar beside it (`--resume RUN --domain NEW`): it
/// trains on with the grid layout its checkpoint records, says so, and its `config.toml` then
/// names the new file. A sidecar beside the new file or given with `--sidecar` that says
/// otherwise than the checkpoint, and a domain of another structure, are refused naming the
/// difference; a checkpoint that predates the record goes on only with its own domain file.
#[test]
fn a_run_goes_on_with_its_domain_file_moved() {
    let tmp = TempDir::new().unwrap();
    let root = std::fs::canonicalize(tmp.path()).unwrap();
    let config = tiny(&root);
    let folder = |name: &str| {
        let dir = root.join(name);
        std::fs::create_dir(&dir).unwrap();
        dir
    };
    let simple =
        std::fs::read_to_string(common::run::domain_file("droneworld_simple.pddl")).unwrap();
    let sidecar =
        std::fs::read_to_string(common::run::domain_file("droneworld_simple.toml")).unwrap();
    let first = folder("first").join("dw.pddl");
    std::fs::write(&first, &simple).unwrap();
    std::fs::write(first.with_extension("toml"), &sidecar).unwrap();
    let problems = folder("problems");
    six_grids(&problems);
    let dir = root.join("run");
    let d = p(&dir);
    let stopped = "continue the run from there with `gasp train --resume";
    refused(
        &[
            "--time-limit",
            "3",
            "train",
            "--config",
            &config,
            "--iterations",
            "100000",
            "--domain",
            p(&first),
            "--problems",
            p(&problems),
            "--out",
            d,
        ],
        stopped,
    );
    let before = metrics(&dir).len();
    assert!(
        dir.join("model.safetensors").is_file() && dir.join("model.json").is_file(),
        "a run stopped by its time limit leaves a model"
    );

    let rename = |text: &str, from: &str, to: &str| {
        let renamed = text.replacen(from, to, 1);
        assert_ne!(renamed, text, "{from}");
        renamed
    };
    let moved = folder("second").join("other.pddl");
    let copy = rename(&simple, "(domain droneworld_simple_dir)", "(domain my-dw)");
    std::fs::write(&moved, copy).unwrap();
    for entry in std::fs::read_dir(&problems).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let renamed = rename(&text, "(:domain droneworld_simple_dir)", "(:domain my-dw)");
        std::fs::write(&path, renamed).unwrap();
    }
    std::fs::remove_dir_all(root.join("first")).unwrap();
    let resumed = refused(
        &[
            "--time-limit",
            "3",
            "train",
            "--resume",
            d,
            "--domain",
            p(&moved),
        ],
        stopped,
    );
    assert!(
        resumed.stderr.contains(&format!(
            "note: the run goes on with the domain file {} (it was trained with the domain \
             file {}); its config.toml names them",
            p(&moved),
            p(&first)
        )),
        "{resumed:?}"
    );
    assert!(metrics(&dir).len() > before, "{resumed:?}");
    let saved = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(
        saved.contains(&format!("domain = \"{}\"", p(&moved))),
        "{saved}"
    );

    let checkpoint = format!("the checkpoint {}/checkpoint.safetensors", d);
    let beside = moved.with_extension("toml");
    let flipped = rename(&sidecar, "dy = 1", "dy = -1");
    std::fs::write(&beside, &flipped).unwrap();
    refused(
        &["train", "--resume", d],
        &format!(
            "{} disagrees with {checkpoint}: the sidecar says step `north-of` from 1 to 0 is \
             (0, -1); the checkpoint was trained with (0, 1)",
            p(&beside)
        ),
    );
    std::fs::remove_file(&beside).unwrap();
    let given = root.join("given.toml");
    std::fs::write(&given, rename(&sidecar, "cell = 1", "cell = 0")).unwrap();
    refused(
        &["train", "--resume", d, "--sidecar", p(&given)],
        &format!(
            "{} disagrees with {checkpoint}: the sidecar says `[goal] cell = 0`; the checkpoint \
             was trained with `cell = 1`",
            p(&given)
        ),
    );
    let scan = folder("third").join("scan.pddl");
    std::fs::copy(common::run::domain_file("droneworld_scan.pddl"), &scan).unwrap();
    refused(
        &["train", "--resume", d, "--domain", p(&scan)],
        &format!(
            "{d}/checkpoint.safetensors: the checkpoint was trained on a domain of another \
             structure: this domain declares type `direction`, which the checkpoint's domain \
             does not"
        ),
    );
    refused(
        &[
            "train",
            "--resume",
            d,
            "--domain",
            "blocksworld",
            "--sidecar",
            p(&given),
        ],
        "a sidecar (--sidecar, problems.sidecar) is for a domain file, not the built-in \
         blocksworld",
    );

    strip_record(&dir.join("checkpoint.safetensors"));
    let again = folder("fourth").join("again.pddl");
    std::fs::copy(&moved, &again).unwrap();
    refused(
        &["train", "--resume", d, "--domain", p(&again)],
        &format!(
            "{d}/checkpoint.safetensors: the checkpoint predates recording its domain's \
             structure, so the run goes on only with the domain file it was trained on ({})",
            p(&moved)
        ),
    );
}

/// A new run on a folder of problems without `--config` trains on the whole folder but the
/// problem it holds out (the 5th smallest of 6): the curriculum from its smallest training
/// problem (size 1) to its largest (size 5), half of the episodes replaying sizes before the
/// current one, the evaluations on the one held-out problem, the larger one at size 5; a
/// `--curriculum` still sets the range, and `--config` keeps the file's sections.
#[test]
fn a_folder_of_problems_is_trained_whole_by_default() {
    let tmp = TempDir::new().unwrap();
    let root = std::fs::canonicalize(tmp.path()).unwrap();
    let domain = root.join("dw.pddl");
    std::fs::copy(common::run::domain_file("droneworld_simple.pddl"), &domain).unwrap();
    std::fs::copy(
        common::run::domain_file("droneworld_simple.toml"),
        domain.with_extension("toml"),
    )
    .unwrap();
    let problems = root.join("problems");
    std::fs::create_dir(&problems).unwrap();
    six_grids(&problems);
    let config = tiny(&root);
    let check = |name: &str, extra: &[&str], expected: (i64, i64, f64, i64, i64)| {
        let dir = root.join(name);
        let mut args = vec!["train", "--domain", p(&domain), "--problems", p(&problems)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--iterations", "1", "--episodes", "4", "--out", p(&dir)]);
        let run = gasp(&args);
        assert_eq!(run.code, 0, "{run:?}");
        let text = std::fs::read_to_string(dir.join("config.toml")).unwrap();
        let c: toml::Value = toml::from_str(&text).unwrap();
        let read = (
            c["curriculum"]["base"].as_integer().unwrap(),
            c["curriculum"]["max"].as_integer().unwrap(),
            c["curriculum"]["replay"].as_float().unwrap(),
            c["eval"]["larger_size"].as_integer().unwrap(),
            c["eval"]["problems"].as_integer().unwrap(),
        );
        assert_eq!(read, expected, "{name}");
    };
    check("whole", &[], (1, 5, 0.5, 5, 1));
    check("range", &["--curriculum", "2..3"], (2, 3, 0.5, 5, 1));
    check("config", &["--config", &config], (3, 4, 0.0, 5, 3));
}
