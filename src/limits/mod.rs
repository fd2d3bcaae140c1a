//! The whole command's limits: `--time-limit` and `--max-memory`, validated once before any
//! work, turned into one [`Budget`] that every phase receives, and two backstops for what a
//! phase cannot interrupt: a watchdog thread for the deadline (parsing a huge file) and the
//! counting allocator's ceiling for memory (one allocation past the limit).
//!
//! Exit codes when a limit is reached: 1 while searching (no plan was found within the
//! limits, as when the search itself stops), 2 in any other phase (the command could not do
//! its work: an error, with the phase named).
//!
//! Rationale: the backstops print and exit from a thread or from inside the allocator, so
//! they must not need the main thread: they remove the temporary files of atomic writes
//! (registered in [`gasp::files`]) themselves. The allocator lifts its ceiling before it
//! calls the hook, so the hook may allocate its message (the limit is below the machine's
//! memory).

use std::time::{Duration, Instant};

use gasp_runtime::budget::{bytes_text, Budget, CountingAllocator, Refusal};

use gasp::phase::current;

pub mod memory;

/// Seconds past the deadline the watchdog grants a phase to stop by itself.
const GRACE: Duration = Duration::from_millis(500);

/// Memory kept out of the heap's share of `--max-memory`: the program, its stacks and the
/// allocator's own overhead.
const RESERVE: u64 = 24 << 20;

/// The smallest `--max-memory` accepted.
pub const MIN_MEMORY: u64 = 64 << 20;

/// The validated limits of one command.
#[derive(Clone, Copy, Debug)]
pub struct CommandLimits {
    pub time: Option<Duration>,
    /// `--max-memory` as given or its default.
    pub max_memory: u64,
    pub budget: Budget,
}

impl CommandLimits {
    /// The limits from now on.
    pub fn start(time: Option<Duration>, max_memory: u64) -> CommandLimits {
        CommandLimits {
            time,
            max_memory,
            budget: Budget::starting_now(time, Some(max_memory)),
        }
    }

    /// Arms the allocator's ceiling (the heap may hold `max_memory` less [`RESERVE`]) and,
    /// with a deadline, the watchdog.
    pub fn install(&self) {
        CountingAllocator::set_ceiling(Some(self.max_memory), RESERVE, out_of_memory);
        let _ = MEMORY_TEXT.set(bytes_text(self.max_memory));
        if let (Some(deadline), Some(time)) = (self.budget.deadline, self.time) {
            let text = format!("{} s", time.as_secs_f64());
            std::thread::spawn(move || watchdog(deadline + GRACE, text));
        }
    }
}

/// `--max-memory` in words, for the allocator's hook.
static MEMORY_TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();

/// Three quarters of the memory this process may have ([`memory::ceiling`]; 16 GiB where
/// it cannot be read).
pub fn default_memory() -> u64 {
    memory::ceiling().map_or(16 << 30, |c| c.bytes / 4 * 3)
}

/// `--max-memory inf`: all the memory this process may have (no limit where it cannot be
/// read).
pub fn unlimited_memory() -> u64 {
    memory::ceiling().map_or(u64::MAX, |c| c.bytes)
}

/// A `--max-memory` past what this process may have: the limit to use instead (three
/// quarters of a limit set on the process, where allocations beyond it would fail; the
/// same limit past the machine's memory, which swap may hold) and a warning.
pub fn beyond_ceiling(max_memory: u64) -> Option<(u64, String)> {
    let ceiling = memory::ceiling().filter(|c| max_memory > c.bytes)?;
    let given = bytes_text(max_memory);
    let bound = bytes_text(ceiling.bytes);
    Some(if ceiling.bound.is_hard() {
        let used = ceiling.bytes / 4 * 3;
        let warning = format!(
            "--max-memory {given} is more than {} allows ({bound}): using {}",
            ceiling.bound.describe(),
            bytes_text(used)
        );
        (used, warning)
    } else {
        let warning = format!(
            "--max-memory {given} is more than {} ({bound}): the limit cannot prevent running \
             out of memory",
            ceiling.bound.describe()
        );
        (max_memory, warning)
    })
}

fn watchdog(deadline: Instant, limit: String) {
    loop {
        let now = Instant::now();
        if now >= deadline {
            break;
        }
        std::thread::sleep(deadline - now);
    }
    let phase = current();
    exit_with(
        phase.exit_code(),
        &format!(
            "error: time limit of {limit} reached while {}\n",
            phase.doing()
        ),
    );
}

fn out_of_memory(why: Refusal, requested: usize, used: usize, _limit: usize) -> ! {
    let phase = current();
    let limit = MEMORY_TEXT.get().map_or("the limit", String::as_str);
    let (used, requested) = (bytes_text(used as u64), bytes_text(requested as u64));
    let message = match why {
        Refusal::Ceiling => format!(
            "error: memory limit of {limit} (--max-memory) reached while {}: {used} in use, \
             {requested} more requested\n",
            phase.doing(),
        ),
        Refusal::System => format!(
            "error: out of memory while {}: the system refused {requested} more with {used} \
             in use, within the limit of {limit} (--max-memory); the process's own limits \
             (ulimit -v, its control group) leave less\n",
            phase.doing(),
        ),
    };
    exit_with(phase.exit_code(), &message);
}

fn exit_with(code: i32, message: &str) -> ! {
    gasp::files::remove_temporaries();
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(message.as_bytes());
    for stale in gasp::files::remove_stale_results() {
        let _ = writeln!(err, "{}", stale.note());
    }
    let _ = err.flush();
    // SAFETY: `_exit` ends the process at once, without running destructors or atexit
    // handlers that other threads' state could make unsafe.
    unsafe { libc::_exit(code) }
}

/// `--time-limit`: positive seconds, `inf` or a value past the clock's range for none.
pub fn parse_seconds(text: &str) -> Result<Option<Duration>, String> {
    let t: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds (or `inf`)"))?;
    if t.is_nan() || t <= 0.0 {
        return Err(format!(
            "must be a positive number of seconds (or `inf`), got `{text}`"
        ));
    }
    Ok(Duration::try_from_secs_f64(t).ok())
}

/// `--max-memory`: a size with an optional binary unit (`K`, `M`, `G`, `T`, also `KiB`.. or
/// `KB`..; no unit means MiB, as in Fast Downward), or `inf` (`None`) for no limit beyond
/// the machine's.
pub fn parse_memory(text: &str) -> Result<Option<u64>, String> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("inf") || t.eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let number = t.trim_end_matches(|c: char| c.is_ascii_alphabetic());
    let unit = &t[number.len()..];
    let shift = match unit.to_ascii_uppercase().as_str() {
        "" | "M" | "MB" | "MIB" => 20,
        "B" => 0,
        "K" | "KB" | "KIB" => 10,
        "G" | "GB" | "GIB" => 30,
        "T" | "TB" | "TIB" => 40,
        _ => {
            return Err(format!(
                "`{text}`: the unit must be K, M, G or T (binary units; no unit: MiB)"
            ))
        }
    };
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a size such as 512M, 4G or inf"))?;
    if value.is_nan() || value <= 0.0 || value.is_infinite() {
        return Err(format!(
            "must be a positive size such as 512M, 4G or inf, got `{text}`"
        ));
    }
    let bytes = value * (1u64 << shift) as f64;
    if bytes < MIN_MEMORY as f64 {
        return Err(format!(
            "`{text}` is less than the {} GASP needs to run",
            bytes_text(MIN_MEMORY)
        ));
    }
    Ok(Some(if bytes >= u64::MAX as f64 {
        u64::MAX
    } else {
        bytes as u64
    }))
}

/// Worker threads for `requested` (0: one per core), capped at the cores with a warning.
pub fn worker_threads(requested: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match requested {
        0 => cores,
        n if n > cores => {
            eprintln!(
                "warning: --threads {n} is more than the {cores} core(s) here; using {cores}"
            );
            cores
        }
        n => n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits() {
        let check = |text: &str, expected: Result<Option<Duration>, ()>| {
            assert_eq!(parse_seconds(text).map_err(|_| ()), expected, "{text}");
        };
        check("1.5", Ok(Some(Duration::from_millis(1500))));
        check("inf", Ok(None));
        check("1e20", Ok(None));
        check("0", Err(()));
        check("-1", Err(()));
        check("NaN", Err(()));
        check("ten", Err(()));
    }

    #[test]
    fn memory_limits() {
        let check = |text: &str, expected: Result<Option<u64>, ()>| {
            assert_eq!(parse_memory(text).map_err(|_| ()), expected, "{text}");
        };
        check("512", Ok(Some(512 << 20)));
        check("512M", Ok(Some(512 << 20)));
        check("4G", Ok(Some(4 << 30)));
        check("1.5GiB", Ok(Some(3 << 29)));
        check("2t", Ok(Some(2 << 40)));
        check("inf", Ok(None));
        check("1e30G", Ok(Some(u64::MAX)));
        check("1K", Err(()));
        check("0", Err(()));
        check("-1G", Err(()));
        check("NaN", Err(()));
        check("4X", Err(()));
        check("", Err(()));
    }
}
