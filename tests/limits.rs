//! The binary under hostile but realistic use: output paths that are not plain files, limits
//! that must hold for the whole command, and inputs that would exhaust time or memory.
//!
//! Exit codes: 0 solved, 1 no plan found (a search limit included), 2 an error or a limit
//! reached outside the search; never 101 (panic) or 134 (abort). Memory limits are checked
//! against the child's own peak resident set (see `common::run`).

mod common;

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::run::{domain_file as domain, gasp, gasp_to, p, GASP};
use tempfile::TempDir;

fn generated(dir: &TempDir, name: &str, args: &[&str]) -> PathBuf {
    let path = dir.path().join(name);
    let mut all = vec!["generate", "--seed", "1", "-o", p(&path)];
    all.extend_from_slice(args);
    let run = gasp(&all);
    assert_eq!(run.code, 0, "{all:?}\n{run:?}");
    path
}

/// A 5x5 droneworld_simple problem and its domain.
fn small(dir: &TempDir) -> (PathBuf, PathBuf) {
    let problem = generated(
        dir,
        "p.pddl",
        &["--domain", "droneworld_simple", "--width", "5"],
    );
    (domain("droneworld_simple.pddl"), problem)
}

/// A 100x100 droneworld_scan problem with `targets` targets and its domain.
fn scan_100(dir: &TempDir, targets: &str) -> (PathBuf, PathBuf) {
    let problem = generated(
        dir,
        "scan.pddl",
        &[
            "--domain",
            "droneworld_scan",
            "--width",
            "100",
            "--targets",
            targets,
        ],
    );
    (domain("droneworld_scan.pddl"), problem)
}

/// A domain whose one action has `params` parameters and no static precondition, over
/// `objects` objects: `objects^params` ground actions, less those `constraint` (a literal on
/// the parameters, or empty) excludes.
fn cross_product(
    dir: &TempDir,
    params: usize,
    objects: usize,
    constraint: &str,
) -> (PathBuf, PathBuf) {
    let vars: String = (0..params).map(|i| format!(" ?x{i}")).collect();
    let objs: String = (0..objects).map(|i| format!(" o{i}")).collect();
    let d = dir.path().join("wide.pddl");
    let pr = dir.path().join("wide-p.pddl");
    std::fs::write(
        &d,
        format!(
            "(define (domain wide) (:requirements :equality) (:predicates (p{vars}) (q))
               (:action spread :parameters ({vars}) :precondition (and (q) {constraint})
                :effect (p{vars})))"
        ),
    )
    .unwrap();
    std::fs::write(
        &pr,
        format!(
            "(define (problem w) (:domain wide) (:objects{objs}) (:init (q)) (:goal (p{})))",
            " o1".repeat(params)
        ),
    )
    .unwrap();
    (d, pr)
}

/// Asserts that `run` stopped at a time limit of `seconds`, in whichever phase it struck:
/// the watchdog's message or the phase's own, exit 1 in the search and 2 in any other phase.
///
/// Rationale: which phase a deadline falls in depends on the machine's speed and load; what
/// holds in every phase is that the command ends, says which limit it reached, and exits by
/// the phase.
fn assert_time_limit(run: &common::run::Run, seconds: &str) {
    let first = run.first_stderr_line();
    let watchdog = format!("error: time limit of {seconds} s reached while ");
    let polled = "error: time limit reached while ";
    let before_search = ["reading the input", "parsing", "grounding", "working"]
        .iter()
        .any(|phase| first == format!("{watchdog}{phase}") || first == format!("{polled}{phase}"))
        || first.starts_with("error: grounding stopped: time limit reached after ");
    let in_search = first == format!("{watchdog}searching")
        || run.stderr.contains(": no plan found: time limit reached");
    match run.code {
        2 => assert!(before_search, "{run:?}"),
        1 => assert!(in_search, "{run:?}"),
        _ => panic!("not a time limit's exit code: {run:?}"),
    }
    assert!(!run.stderr.contains("panicked"), "{run:?}");
}

fn assert_plan(text: &str) {
    assert!(text.starts_with("(move-"), "{text:?}");
    assert!(text.ends_with("(unit cost)\n"), "{text:?}");
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(p(path)).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

// ---------------------------------------------------------------------------------------------
// Output files

#[test]
fn links_are_followed_and_devices_and_fifos_written_in_place() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let target = dir.path().join("real.plan");
    let link = dir.path().join("link.plan");
    std::os::unix::fs::symlink("real.plan", &link).unwrap();
    for round in 0..2 {
        let run = gasp(&["plan", p(&d), p(&pr), "-o", p(&link)]);
        assert_eq!(run.code, 0, "round {round}: {run:?}");
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_plan(&std::fs::read_to_string(&target).unwrap());
    }

    let run = gasp(&[
        "plan",
        p(&d),
        p(&pr),
        "-o",
        "/dev/null",
        "--stats-json",
        "/dev/stdout",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run.stdout.contains("\"solved\": true"), "{run:?}");
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    assert!(std::fs::symlink_metadata("/dev/stdout")
        .unwrap()
        .file_type()
        .is_symlink());

    let run = gasp(&["plan", p(&d), p(&pr), "-o", "/dev/stdout"]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_plan(&run.stdout);

    let fifo = dir.path().join("plan.fifo");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let run = gasp(&["plan", p(&d), p(&pr), "-o", p(&fifo)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_plan(&reader.join().unwrap());
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());

    let run = gasp(&[
        "generate",
        "--domain",
        "droneworld_simple",
        "--width",
        "3",
        "--seed",
        "1",
        "-o",
        "/dev/null",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
}

#[test]
fn a_replaced_file_keeps_its_permissions() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let out = dir.path().join("out.plan");
    std::fs::write(&out, "old").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o640)).unwrap();
    let run = gasp(&["plan", p(&d), p(&pr), "-o", p(&out)]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_plan(&std::fs::read_to_string(&out).unwrap());
    let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
}

#[test]
fn unwritable_outputs_are_refused_before_any_work() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let plan = dir.path().join("plan.txt");
    let missing = dir.path().join("missing").join("s.json");
    let under_file = plan.join("x");
    let cases: [(&[&str], String); 3] = [
        (
            &["--stats-json", p(&missing)],
            format!(
                "error: cannot write {}: the directory {} does not exist",
                p(&missing),
                p(missing.parent().unwrap())
            ),
        ),
        (
            &["--stats-json", p(dir.path())],
            format!("error: cannot write {}: it is a directory", p(dir.path())),
        ),
        (
            &["--stats-json", p(&under_file)],
            format!(
                "error: cannot write {}: the directory {} does not exist",
                p(&under_file),
                p(&plan)
            ),
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["plan", p(&d), p(&pr), "-o", p(&plan)];
        args.extend_from_slice(extra);
        let run = gasp(&args);
        assert_eq!(run.code, 2, "{extra:?}\n{run:?}");
        assert_eq!(
            run.stderr.lines().next(),
            Some(expected.as_str()),
            "{run:?}"
        );
        assert!(!run.stderr.contains("solved"), "searched first\n{run:?}");
        assert!(!plan.exists(), "the plan was written\n{run:?}");
    }
}

#[test]
fn one_file_for_two_outputs_or_an_output_over_an_input_is_refused() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let out = dir.path().join("out");
    let alias = dir.path().join("alias");
    std::fs::write(&out, "keep").unwrap();
    std::os::unix::fs::symlink(&out, &alias).unwrap();
    let problem_text = std::fs::read_to_string(&pr).unwrap();
    let cases: [(&[&str], String); 4] = [
        (
            &["-o", p(&out), "--stats-json", p(&out)],
            format!(
                "error: -o and --stats-json are the same file ({}): one would overwrite the other",
                p(&out)
            ),
        ),
        (
            &["-o", p(&out), "--stats-json", p(&alias)],
            format!(
                "error: -o and --stats-json are the same file ({}): one would overwrite the other",
                p(&alias)
            ),
        ),
        (
            &["-o", p(&pr)],
            format!(
                "error: -o {} is the problem file: writing it would destroy the input",
                p(&pr)
            ),
        ),
        (
            &["--stats-json", p(&d)],
            format!(
                "error: --stats-json {} is the domain file: writing it would destroy the input",
                p(&d)
            ),
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["plan", p(&d), p(&pr)];
        args.extend_from_slice(extra);
        let run = gasp(&args);
        assert_eq!(run.code, 2, "{extra:?}\n{run:?}");
        assert_eq!(
            run.stderr.lines().next(),
            Some(expected.as_str()),
            "{run:?}"
        );
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(&pr).unwrap(), problem_text);
    }
}

#[test]
fn a_full_device_is_a_write_error() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let run = gasp_to(&["plan", p(&d), p(&pr)], Some(full()));
    assert_eq!(run.code, 2, "{run:?}");
    assert_eq!(
        run.stderr.lines().next(),
        Some("error: standard output: No space left on device (os error 28)"),
        "{run:?}"
    );
    let run = gasp(&["plan", p(&d), p(&pr), "-o", "/dev/full"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert_eq!(
        run.stderr.lines().next(),
        Some("error: /dev/full: No space left on device (os error 28)"),
        "{run:?}"
    );
    let run = gasp_to(&["inspect", p(&d), p(&pr), "--json"], Some(full()));
    assert_eq!(run.code, 2, "{run:?}");
    let run = gasp_to(&["plan", "--help"], Some(full()));
    assert_eq!(run.code, 2, "{run:?}");
    assert!(run.stderr.contains("No space left on device"), "{run:?}");

    let code = |args: &[&str]| {
        Command::new(GASP)
            .args(args)
            .stdout(Stdio::null())
            .stderr(full())
            .status()
            .unwrap()
            .code()
    };
    assert_eq!(
        code(&["plan", p(&d), p(&pr)]),
        Some(0),
        "a full stderr is no panic"
    );
    assert_eq!(code(&["plan", p(&d), "missing.pddl"]), Some(2));
    assert_eq!(code(&["plan", "--no-such-flag"]), Some(2));
}

// ---------------------------------------------------------------------------------------------
// Limits

#[test]
fn time_limits_beyond_the_clock_mean_no_limit() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    for limit in ["1e20", "1e300", "inf"] {
        let run = gasp(&["plan", p(&d), p(&pr), "--time-limit", limit]);
        assert_eq!(run.code, 0, "{limit}: {run:?}");
        assert_plan(&run.stdout);
    }
}

#[test]
fn memory_limits_are_sizes() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    for ok in ["512M", "2G", "1024", "inf"] {
        let run = gasp(&["plan", p(&d), p(&pr), "--max-memory", ok]);
        assert_eq!(run.code, 0, "{ok}: {run:?}");
    }
    for (bad, why) in [
        ("NaN", "the unit must be K, M, G or T"),
        ("-1", "must be a positive size"),
        ("0", "must be a positive size"),
        ("1K", "is less than the 64.0 MiB GASP needs to run"),
        ("4X", "the unit must be K, M, G or T"),
    ] {
        let run = gasp(&["plan", p(&d), p(&pr), "--max-memory", bad]);
        assert_eq!(run.code, 2, "{bad}: {run:?}");
        let first = run.stderr.lines().next().unwrap_or("");
        assert!(
            first.contains("'--max-memory <SIZE>'") && first.contains(why),
            "{bad}: {run:?}"
        );
    }
}

/// Grounding a cross product stops at the time or the memory limit, for `plan` and
/// `inspect`, with the schema and the size it would reach, the process within the memory
/// limit; without a limit, a cross product that no literal constrains is refused at once by
/// its size against the default memory limit.
#[test]
fn grounding_a_cross_product_stops_at_the_limits_with_the_estimate() {
    let dirs = [(); 3].map(|()| TempDir::new().unwrap());
    let constrained = cross_product(&dirs[0], 8, 50, "(not (= ?x6 ?x7))");
    let memory = cross_product(&dirs[1], 5, 30, "");
    let unconstrained = cross_product(&dirs[2], 8, 50, "");
    let cases: [(_, &[&str], _, _); 3] = [
        (
            &constrained,
            &["--time-limit", "1"],
            "error: grounding stopped: time limit reached after ",
            "action `spread` has 8 parameter(s) over up to 50 object(s) each, up to 3.9e13 bindings",
        ),
        (
            &memory,
            &["--max-memory", "200M"],
            "error: grounding stopped: memory limit of 200 MiB reached (",
            "action `spread` has 5 parameter(s) over up to 30 object(s) each, up to 2.4e7 bindings",
        ),
        (
            &unconstrained,
            &[],
            "error: grounding stopped: memory limit of ",
            " after 0 join steps and 0 ground actions; action `spread` has 8 parameter(s) over \
             up to 50 object(s) each, up to 3.9e13 bindings (about 7.49 PiB as ground actions)",
        ),
    ];
    for ((d, pr), limit, starts, says) in cases {
        for command in ["plan", "inspect"] {
            let run = gasp(&[&[command, p(d), p(pr)][..], limit].concat());
            if limit.first() == Some(&"--time-limit") {
                assert_time_limit(&run, "1");
                if !run.stderr.starts_with(starts) {
                    // Rationale: one growth of the grounder's tables can outlast the
                    // watchdog's grace on a loaded machine, which then names the phase.
                    assert_eq!(
                        run.first_stderr_line(),
                        "error: time limit of 1 s reached while grounding",
                        "{run:?}"
                    );
                    continue;
                }
            }
            assert_eq!(run.code, 2, "{command} {limit:?}: {run:?}");
            assert!(
                run.stderr.starts_with(starts),
                "{command} {limit:?}: {run:?}"
            );
            assert!(run.stderr.contains(says), "{command} {limit:?}: {run:?}");
            assert!(
                run.peak_rss <= 200 << 20 || limit.is_empty() || limit[0] == "--time-limit",
                "{run:?}"
            );
        }
    }
}

/// Breadth-first search of droneworld_scan 100x100 with 4 targets on states of one bit per
/// fluent (1,128 bytes) runs out of 150 MiB; on the interpreted engine's packed states (8
/// bytes) the same search fits and solves the problem.
#[test]
fn a_search_stops_at_the_memory_limit_and_the_process_stays_below_it() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = scan_100(&dir, "4");
    let stats = dir.path().join("stats.json");
    let plan = |engine: &str| {
        gasp(&[
            "plan",
            p(&d),
            p(&pr),
            "--search",
            "bfs",
            "--engine",
            engine,
            "--max-memory",
            "150M",
            "--stats-json",
            p(&stats),
            "-o",
            p(&dir.path().join("plan")),
        ])
    };
    let packed = plan("interpreted");
    assert_eq!(packed.code, 0, "{packed:?}");
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap()
    };
    assert_eq!(
        (read()["state_bytes"].as_u64(), read()["status"].as_str()),
        (Some(8), Some("solved"))
    );
    let run = plan("unpacked");
    assert_eq!(run.code, 1, "{run:?}");
    assert!(
        run.stderr
            .contains("bfs: no plan found: memory limit reached"),
        "{run:?}"
    );
    assert!(run.peak_rss <= 150 << 20, "{run:?}");
    assert_eq!(read()["status"], "memory-limit");
}

/// Exhaustive breadth-first search of droneworld_scan 100x100 with 12 targets (about 10^8
/// states) cannot end within the time limit; the command stops at it, in the search on any
/// machine that reads and grounds the problem within the limit.
#[test]
fn a_search_stops_at_the_time_limit_of_the_whole_command() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = scan_100(&dir, "12");
    let run = gasp(&[
        "plan",
        p(&d),
        p(&pr),
        "--search",
        "bfs",
        "--time-limit",
        "2",
    ]);
    assert_time_limit(&run, "2");
}

/// The watchdog ends a phase that cannot poll its deadline and names it: reading a FIFO
/// whose writer never writes; parsing a 41 MB problem within 0.5 s, wherever that limit
/// falls. A problem too large to parse within the memory limit is refused before it is
/// read.
/// Under `ulimit -v` the default memory limit is three quarters of it, not of the machine's
/// memory, and a larger `--max-memory` is lowered to that with a warning: grounding refuses
/// a cross product by that limit instead of aborting when an allocation fails.
#[test]
fn the_default_memory_limit_respects_the_address_space_limit() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = cross_product(&dir, 6, 200, "");
    let refused = "error: grounding stopped: memory limit of 1.50 GiB reached (";
    for given in [&[][..], &["--max-memory", "20G"][..]] {
        let run = common::run::gasp_within_address_space(
            &[&["plan", p(&d), p(&pr)][..], given].concat(),
            2 << 30,
        );
        assert_eq!(run.code, 2, "{given:?}: {run:?}");
        let warning = "warning: --max-memory 20.0 GiB is more than the address-space limit \
                       (ulimit -v) allows (2.00 GiB): using 1.50 GiB\n";
        let expected = if given.is_empty() { "" } else { warning };
        assert!(
            run.stderr.starts_with(&format!("{expected}{refused}")),
            "{run:?}"
        );
        assert!(
            run.stderr
                .contains("6 parameter(s) over up to 200 object(s)"),
            "{run:?}"
        );
    }
}

/// An allocation the system refuses before the memory limit is reached (under `ulimit -v`,
/// mappings the heap does not count, such as the allocator's arenas, take address space
/// too) ends the command with a message naming the phase, not an abort.
#[test]
fn an_allocation_the_system_refuses_is_reported_not_an_abort() {
    let dir = TempDir::new().unwrap();
    let pr = generated(
        &dir,
        "p300.pddl",
        &["--domain", "droneworld_simple", "--width", "300"],
    );
    let d = domain("droneworld_simple.pddl");
    let run = common::run::gasp_within_address_space(
        &["plan", p(&d), p(&pr), "--search", "gbfs-gnn"],
        400 << 20,
    );
    let error = run
        .stderr
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or("");
    assert!(
        error.starts_with("error: out of memory while ") && error.contains(": the system refused "),
        "{run:?}"
    );
    let in_search = error.starts_with("error: out of memory while searching");
    assert_eq!(run.code, if in_search { 1 } else { 2 }, "{run:?}");
}

#[test]
fn parsing_is_bounded_by_the_time_limit_and_refused_beyond_the_memory_limit() {
    let dir = TempDir::new().unwrap();
    let d = domain("droneworld_simple.pddl");
    let fifo = dir.path().join("fifo.pddl");
    mkfifo(&fifo);
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let held = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
            std::thread::sleep(common::run::HANG);
            drop(held);
        })
    };
    let run = gasp(&["plan", p(&d), p(&fifo), "--time-limit", "0.5"]);
    assert_eq!(
        (run.code, run.first_stderr_line()),
        (
            2,
            "error: time limit of 0.5 s reached while reading the input"
        ),
        "{run:?}"
    );
    drop(writer);

    let pr = generated(
        &dir,
        "big.pddl",
        &["--domain", "droneworld_simple", "--width", "600"],
    );
    let run = gasp(&["plan", p(&d), p(&pr), "--time-limit", "0.5"]);
    assert_time_limit(&run, "0.5");

    let run = gasp(&["plan", p(&d), p(&pr), "--max-memory", "256M"]);
    assert_eq!(run.code, 2, "{run:?}");
    let first = run.stderr.lines().next().unwrap_or("");
    assert!(
        first.starts_with(&format!("error: {}: parsing 40.8 MiB of PDDL", p(&pr)))
            && first.contains(" needs about 653 MiB (16 bytes a byte)")
            && first.ends_with("more than the memory limit of 256 MiB leaves (--max-memory)"),
        "{run:?}"
    );
    assert!(run.peak_rss < 64 << 20, "{run:?}");
}

#[test]
fn threads_beyond_the_cores_are_capped_with_a_warning() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let run = gasp(&[
        "bench",
        "memory",
        "--width",
        "3",
        "--batch",
        "8",
        "--chunk-edges",
        "1",
        "--hidden",
        "8",
        "--threads",
        "100000",
    ]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(
        run.stderr.contains(&format!(
            "warning: --threads 100000 is more than the {cores} core(s) here; using {cores}"
        )),
        "{run:?}"
    );
    let line: serde_json::Value = serde_json::from_str(run.stdout.trim()).unwrap();
    assert_eq!(line["threads"], cores);
}

// ---------------------------------------------------------------------------------------------
// Found by review

/// An old `-o` file is removed on every path that writes no plan, and the run says so: a
/// search that found none (exit 1, in its summary), and an error or a limit outside the
/// search (exit 2, in a note after the error).
#[test]
fn an_old_result_is_removed_on_every_path_that_writes_none() {
    let dir = TempDir::new().unwrap();
    let (wide, wide_problem) = cross_product(&dir, 8, 50, "(not (= ?x6 ?x7))");
    let (d, pr) = small(&dir);
    let bigger = generated(
        &dir,
        "p20.pddl",
        &["--domain", "droneworld_simple", "--width", "20"],
    );
    let missing_goal = dir.path().join("nogoal.pddl");
    std::fs::write(
        &missing_goal,
        std::fs::read_to_string(&pr)
            .unwrap()
            .replace("(:goal", "(:foo"),
    )
    .unwrap();
    let out = dir.path().join("out.plan");
    let note = format!(
        "note: removed the old {}: this command wrote no result\n",
        p(&out)
    );
    let summary = format!(
        "no plan found: expansion limit reached (removed the old {})",
        p(&out)
    );
    let cases: [(&[&str], i32, &str); 4] = [
        (
            &["plan", p(&d), p(&bigger), "--max-expansions", "1"],
            1,
            &summary,
        ),
        (
            &["plan", p(&wide), p(&wide_problem), "--time-limit", "0.5"],
            2,
            &note,
        ),
        (&["plan", p(&d), p(&missing_goal)], 2, &note),
        (
            &["plan", p(&d), p(&pr), "--stats-json", "/dev/full"],
            2,
            &note,
        ),
    ];
    for (args, code, says) in cases {
        std::fs::write(&out, "(stale plan)\n").unwrap();
        let run = gasp(&[args, &["-o", p(&out)]].concat());
        assert_eq!(run.code, code, "{args:?}: {run:?}");
        assert!(!out.exists(), "{args:?}: {run:?}");
        assert!(run.stderr.contains(says), "{args:?}: {run:?}");
    }
}

/// Only a regular file holding what GASP writes there is removed as a stale result: a
/// symbolic link (and the file it points to) and a file that is not a plan stay as they
/// were, and the message says so, naming the path given.
#[test]
fn a_stale_result_is_removed_only_if_it_is_a_regular_file_gasp_wrote() {
    let dir = TempDir::new().unwrap();
    let d = domain("droneworld_simple.pddl");
    let pr = generated(
        &dir,
        "p20.pddl",
        &["--domain", "droneworld_simple", "--width", "20"],
    );
    let target = dir.path().join("target.plan");
    let link = dir.path().join("link.plan");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let notes = dir.path().join("notes.txt");
    let check = |output: &[&str], file: &Path, old: &str, says: String, removed: bool| {
        std::fs::write(file, old).unwrap();
        let run = gasp(
            &[
                &["plan", p(&d), p(&pr), "--max-expansions", "1"][..],
                output,
            ]
            .concat(),
        );
        assert_eq!(run.code, 1, "{run:?}");
        assert!(run.stderr.contains(&says), "{run:?}");
        match removed {
            true => assert!(!file.exists(), "{run:?}"),
            false => assert_eq!(std::fs::read_to_string(file).unwrap(), old, "{run:?}"),
        }
        assert!(link.is_symlink());
    };
    check(
        &["-o", p(&link)],
        &target,
        "(move-north drone p_0_2 p_0_3)\n",
        format!("(left {} as it was: it is a symbolic link)", p(&link)),
        false,
    );
    check(
        &["-o", p(&notes)],
        &notes,
        "my notes\n",
        format!(
            "(left {} as it was: it is not a plan GASP wrote)",
            p(&notes)
        ),
        false,
    );
    check(
        &["-o", p(&notes)],
        &notes,
        "(move-north drone p_0_2 p_0_3)\n; cost = 1 (unit cost)\n",
        format!("(removed the old {})", p(&notes)),
        true,
    );
}

#[test]
fn hard_links_are_one_file_and_devices_may_take_both_outputs() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let f = dir.path().join("f");
    let hard = dir.path().join("hard");
    std::fs::write(&f, "keep").unwrap();
    std::fs::hard_link(&f, &hard).unwrap();
    let run = gasp(&["plan", p(&d), p(&pr), "-o", p(&f), "--stats-json", p(&hard)]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(run.stderr.contains("are the same file"), "{run:?}");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "keep");
    for device in ["/dev/null", "/dev/stdout"] {
        let run = gasp(&["plan", p(&d), p(&pr), "-o", device, "--stats-json", device]);
        assert_eq!(run.code, 0, "{device}: {run:?}");
    }
}

#[test]
fn model_init_never_writes_over_its_domain_or_sidecar() {
    let dir = TempDir::new().unwrap();
    let domain = dir.path().join("d.json");
    let text = std::fs::read_to_string(domain_file_path("droneworld_scan.pddl")).unwrap();
    std::fs::write(&domain, &text).unwrap();
    let out = dir.path().join("d");
    let run = gasp(&["model", "init", p(&domain), "-o", p(&out), "--hidden", "8"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(
        run.stderr
            .contains("is the domain file: writing it would destroy the input"),
        "{run:?}"
    );
    assert_eq!(std::fs::read_to_string(&domain).unwrap(), text);
    assert!(!dir.path().join("d.safetensors").exists());

    let taken = dir.path().join("x.json");
    std::fs::create_dir(&taken).unwrap();
    let domain = domain_file_path("droneworld_simple.pddl");
    let out = dir.path().join("x");
    let run = gasp(&["model", "init", p(&domain), "-o", p(&out), "--hidden", "8"]);
    assert_eq!(run.code, 2, "{run:?}");
    assert!(!dir.path().join("x.safetensors").exists(), "{run:?}");
}

fn domain_file_path(name: &str) -> PathBuf {
    domain(name)
}

#[test]
fn an_unbounded_shortening_depth_still_returns_the_plan() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let run = gasp(&["plan", p(&d), p(&pr), "--shorten", "2147483647"]);
    assert_eq!(run.code, 0, "{run:?}");
    assert_plan(&run.stdout);
}

#[test]
fn an_exhaustive_bench_that_did_not_finish_fails() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = scan_100(&dir, "8");
    let run = gasp(&[
        "bench",
        "search",
        p(&d),
        p(&pr),
        "--search",
        "bfs",
        "--exhaust",
        "--time-limit",
        "1",
    ]);
    assert_eq!(run.code, 1, "{run:?}");
    assert!(run.stdout.contains("\"status\":\"time-limit\""), "{run:?}");
}

#[test]
fn a_limit_given_before_and_after_the_subcommand_is_refused() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    for flag in ["--time-limit", "--max-memory"] {
        let run = gasp(&[flag, "100", "plan", p(&d), p(&pr), flag, "200"]);
        assert_eq!(run.code, 2, "{run:?}");
        assert_eq!(
            run.stderr.lines().next(),
            Some(
                format!(
                    "error: {flag} is given 2 times (before and after the subcommand?): give it once"
                )
                .as_str()
            ),
            "{run:?}"
        );
    }
}

#[test]
fn huge_paths_and_arguments_give_bounded_messages() {
    let dir = TempDir::new().unwrap();
    let (d, pr) = small(&dir);
    let long = "a".repeat(100_000);
    let missing = format!("/nonexistent/{long}");
    let cases: [Vec<&str>; 5] = [
        vec!["plan", p(&d), p(&pr), "-o", &missing],
        vec!["plan", &missing, p(&pr)],
        vec!["plan", p(&d), p(&pr), "--time-limit", &long],
        vec!["plan", p(&d), p(&pr), "--max-memory", &long],
        vec![&long],
    ];
    for args in cases {
        let run = gasp(&args);
        assert_eq!(run.code, 2, "{run:?}");
        assert!(run.stderr.len() < 2000, "{} bytes", run.stderr.len());
        assert!(
            run.stderr.contains(" bytes)"),
            "the length is given: {run:?}"
        );
    }
}

#[test]
fn code_generation_takes_large_schemas_and_refuses_huge_ones() {
    let dir = TempDir::new().unwrap();
    let schema = |params: usize| {
        let vars: String = (0..params).map(|i| format!(" ?x{i}")).collect();
        let path = dir.path().join(format!("p{params}.pddl"));
        std::fs::write(
            &path,
            format!(
                "(define (domain big) (:predicates (p ?x) (q))
                   (:action go :parameters ({vars}) :precondition (and (p ?x0) (q)) :effect (not (q))))"
            ),
        )
        .unwrap();
        path
    };
    let run = gasp(&["compile", p(&schema(3000))]);
    assert_eq!(run.code, 0, "{run:?}");
    assert!(run.stdout.contains("@generated"), "{:?}", &run.stderr);
    let run = gasp(&["compile", p(&schema(20_000))]);
    assert_eq!(run.code, 2, "{run:?}");
    assert_eq!(
        run.stderr.lines().next(),
        Some(
            "error: action `go` has 20003 parameters, literals and effects; the code generator \
             takes at most 10000 (`gasp plan` runs the domain on the interpreted engine)"
        ),
        "{run:?}"
    );
}

/// Artifacts are not answers: a refused `generate` or `model init` leaves the files it would
/// have replaced as they were.
#[test]
fn a_refused_generate_or_model_init_keeps_the_old_files() {
    let dir = TempDir::new().unwrap();
    let problem = dir.path().join("p.pddl");
    std::fs::write(&problem, "keep").unwrap();
    let run = gasp(&[
        "generate",
        "--domain",
        "blocksworld",
        "--blocks",
        "1",
        "--seed",
        "1",
        "-o",
        p(&problem),
    ]);
    assert_eq!(run.code, 2, "{run:?}");
    assert_eq!(std::fs::read_to_string(&problem).unwrap(), "keep");
    let model = dir.path().join("m");
    let d = domain("droneworld_simple.pddl");
    let init = |hidden: &str| gasp(&["model", "init", p(&d), "-o", p(&model), "--hidden", hidden]);
    assert_eq!(init("8").code, 0);
    let weights = std::fs::read(dir.path().join("m.safetensors")).unwrap();
    let run = init("65536");
    assert_eq!(run.code, 2, "{run:?}");
    assert_eq!(
        std::fs::read(dir.path().join("m.safetensors")).unwrap(),
        weights
    );
    assert!(dir.path().join("m.json").exists());
}
