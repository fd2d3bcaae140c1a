//! Running the `gasp` binary from a test: exit code, standard output and error, wall time and
//! the process's own peak memory.
//!
//! The peak is `VmHWM`, sampled every millisecond while the process runs: `wait4`'s figure
//! would include the test process's own memory, folded in at `exec`.
//!
//! Rationale: no test compares a wall time, which depends on the machine and its load; a run
//! that has not ended after [`HANG`] is killed and fails its test, so that a limit that does
//! not hold (or a loop that does not end) fails instead of hanging the suite.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

pub const GASP: &str = env!("CARGO_BIN_EXE_gasp");

/// How long a run may take before it counts as hung: far beyond what any test's command
/// needs on a loaded machine.
pub const HANG: Duration = Duration::from_secs(600);

pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
    /// Peak resident set of the process, in bytes.
    pub peak_rss: u64,
}

impl Run {
    pub fn first_stderr_line(&self) -> &str {
        self.stderr.lines().next().unwrap_or("")
    }
}

impl std::fmt::Debug for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cut = |s: &str| -> String { s.chars().take(4000).collect() };
        write!(
            f,
            "exit code {} after {:?}, peak {} MiB\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.code,
            self.elapsed,
            self.peak_rss >> 20,
            cut(&self.stdout),
            cut(&self.stderr)
        )
    }
}

/// This process's PATH without the directories that hold a `fast-downward`, so that what
/// gasp runs does not depend on whether the machine has one (the test that wants one
/// provides a stand-in).
fn without_fast_downward() -> std::ffi::OsString {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let kept: Vec<_> = std::env::split_paths(&path)
        .filter(|dir| !dir.join("fast-downward").exists())
        .collect();
    std::env::join_paths(kept).unwrap_or_default()
}

/// Runs gasp with `stdout` as its standard output (a pipe when `None`), without a
/// `fast-downward` on its PATH.
pub fn gasp_to<S: AsRef<std::ffi::OsStr>>(args: &[S], stdout: Option<std::fs::File>) -> Run {
    gasp_in(Command::new(GASP), args, stdout)
}

/// Runs gasp with its address space limited to `bytes` (`ulimit -v`).
pub fn gasp_within_address_space<S: AsRef<std::ffi::OsStr>>(args: &[S], bytes: u64) -> Run {
    use std::os::unix::process::CommandExt;
    let mut command = Command::new(GASP);
    // SAFETY: the closure runs in the child before exec and only calls setrlimit.
    unsafe {
        command.pre_exec(move || {
            let limit = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            match libc::setrlimit(libc::RLIMIT_AS, &limit) {
                0 => Ok(()),
                _ => Err(std::io::Error::last_os_error()),
            }
        });
    }
    gasp_in(command, args, None)
}

fn gasp_in<S: AsRef<std::ffi::OsStr>>(
    mut command: Command,
    args: &[S],
    stdout: Option<std::fs::File>,
) -> Run {
    let started = Instant::now();
    let piped = stdout.is_none();
    let mut child = command
        .args(args)
        .env("PATH", without_fast_downward())
        .env("NO_COLOR", "1")
        .env_remove("RUST_BACKTRACE")
        .stdout(stdout.map_or(Stdio::piped(), Stdio::from))
        .stderr(Stdio::piped())
        .spawn()
        .expect("run gasp");
    let read = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = Vec::new();
            r.read_to_end(&mut s).unwrap();
            String::from_utf8_lossy(&s).into_owned()
        })
    };
    let out = piped.then(|| read(Box::new(child.stdout.take().unwrap())));
    let err = read(Box::new(child.stderr.take().unwrap()));
    let status_file = format!("/proc/{}/status", child.id());
    let sampler = std::thread::spawn(move || {
        let mut peak = 0;
        while let Some(kb) = std::fs::read_to_string(&status_file).ok().and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
            line.split_whitespace().nth(1)?.parse::<u64>().ok()
        }) {
            peak = peak.max(kb * 1024);
            std::thread::sleep(Duration::from_millis(1));
        }
        peak
    });
    let status = wait_or_kill(child.id() as i32, started + HANG);
    assert!(libc::WIFEXITED(status), "gasp ended by signal {status}");
    Run {
        code: libc::WEXITSTATUS(status),
        stdout: out.map(|t| t.join().unwrap()).unwrap_or_default(),
        stderr: err.join().unwrap(),
        elapsed: started.elapsed(),
        peak_rss: sampler.join().unwrap(),
    }
}

/// The wait status of child `pid`, which is killed (and the test fails) if it is still
/// running at `deadline`.
fn wait_or_kill(pid: i32, deadline: Instant) -> i32 {
    let mut status = 0;
    loop {
        // SAFETY: waitpid on our own child.
        let done = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
        assert!(done >= 0, "waitpid failed");
        if done == pid {
            return status;
        }
        if Instant::now() >= deadline {
            // SAFETY: the child has not been reaped, so `pid` is still ours.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            panic!("gasp did not end within {HANG:?}: killed");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

pub fn gasp<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Run {
    gasp_to(args, None)
}

/// Runs gasp and expects a refusal: exit 2, no panic, and standard error containing
/// `expected`.
pub fn refused(args: &[&str], expected: &str) -> Run {
    let run = gasp(args);
    assert_eq!(run.code, 2, "{args:?}: {run:?}");
    assert!(run.stderr.contains(expected), "{args:?}: {run:?}");
    assert!(!run.stderr.contains("panicked"), "{args:?}: {run:?}");
    run
}

pub fn p(path: &Path) -> &str {
    path.to_str().expect("temp paths are UTF-8")
}

pub fn domain_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("domains")
        .join(name)
}
