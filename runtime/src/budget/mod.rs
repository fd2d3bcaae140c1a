//! Budgets: one deadline and one memory ceiling for a whole piece of work (a command, a
//! training run), handed to every phase of it — grounding, search, plan shortening — so that
//! a limit set once holds for all of them.
//!
//! A phase polls [`Budget::check`] at points where it can stop cleanly and returns what it
//! has (a search its status, the grounder an error with the count it reached). Memory is the
//! live heap as counted by [`CountingAllocator`] when the program installed it, else the
//! resident set read from `/proc/self/statm`.
//!
//! Rationale: a deadline (an [`Instant`]) rather than a duration per phase, so that time
//! spent parsing is not given again to the search, and the last phase gets what is left.

mod alloc;

use std::time::{Duration, Instant};

pub use alloc::{live_bytes, peak_bytes, CeilingHook, CountingAllocator, Refusal};

/// Limits for a piece of work: when it must end and how much memory it may hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Budget {
    pub deadline: Option<Instant>,
    /// Bytes of memory the process may hold, as [`Budget::used_bytes`] counts them.
    pub max_bytes: Option<u64>,
}

/// Which limit a phase ran into.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Exhausted {
    #[error("time limit reached")]
    Time,
    #[error(
        "memory limit of {} reached ({} in use{})",
        bytes_text(*limit),
        bytes_text(*used),
        if needed > used { format!(", {} needed to grow", bytes_text(*needed)) } else { String::new() }
    )]
    Memory { used: u64, needed: u64, limit: u64 },
}

impl Budget {
    /// No deadline and no memory ceiling.
    pub const UNLIMITED: Budget = Budget {
        deadline: None,
        max_bytes: None,
    };

    /// A budget of `time` from now (none if `time` is `None` or beyond the clock's range).
    pub fn starting_now(time: Option<Duration>, max_bytes: Option<u64>) -> Budget {
        Budget {
            deadline: time.and_then(|t| Instant::now().checked_add(t)),
            max_bytes,
        }
    }

    /// A share of this budget for one run: at most `time` from now, never past this
    /// budget's deadline, with its memory ceiling.
    pub fn share(&self, time: Option<Duration>) -> Budget {
        let run = Budget::starting_now(time, self.max_bytes);
        Budget {
            deadline: match (run.deadline, self.deadline) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            },
            max_bytes: run.max_bytes,
        }
    }

    /// Time left before the deadline (zero once it passed), `None` without a deadline.
    pub fn remaining(&self) -> Option<Duration> {
        self.deadline
            .map(|d| d.saturating_duration_since(Instant::now()))
    }

    pub fn time_is_up(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Memory in use now, as the budget measures it.
    pub fn used_bytes() -> u64 {
        live_bytes().or_else(resident_bytes).unwrap_or(0)
    }

    /// `Err` once the deadline passed or the memory in use reached `max_bytes`.
    pub fn check(&self) -> Result<(), Exhausted> {
        if self.time_is_up() {
            return Err(Exhausted::Time);
        }
        self.check_memory(0)
    }

    /// [`check`](Budget::check), and `Err` unless half as much again as is in use would fit:
    /// for work whose tables grow by doubling, which stops while one more growth fits.
    pub fn check_with_growth(&self) -> Result<(), Exhausted> {
        self.check()?;
        self.check_memory(Budget::used_bytes() / 2)
    }

    /// `Err` if `more` bytes on top of what is in use would exceed `max_bytes`.
    pub fn check_memory(&self, more: u64) -> Result<(), Exhausted> {
        match self.max_bytes {
            Some(limit) => {
                let used = Budget::used_bytes();
                let needed = used.saturating_add(more);
                if needed >= limit {
                    Err(Exhausted::Memory {
                        used,
                        needed,
                        limit,
                    })
                } else {
                    Ok(())
                }
            }
            None => Ok(()),
        }
    }
}

/// Resident memory of this process (Linux `/proc/self/statm`), if the platform tells.
pub fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// `bytes` in binary units with three significant digits: `512 B`, `1.50 KiB`, `20.0 GiB`.
pub fn bytes_text(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    match unit {
        0 => format!("{bytes} B"),
        _ if value >= 100.0 => format!("{value:.0} {}", UNITS[unit]),
        _ if value >= 10.0 => format!("{value:.1} {}", UNITS[unit]),
        _ => format!("{value:.2} {}", UNITS[unit]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_read_in_binary_units() {
        let check = |bytes: u64, expected: &str| assert_eq!(bytes_text(bytes), expected);
        check(0, "0 B");
        check(1023, "1023 B");
        check(1024, "1.00 KiB");
        check(1536, "1.50 KiB");
        check(20 << 30, "20.0 GiB");
        check(300 << 20, "300 MiB");
        check(u64::MAX, "16384 PiB");
    }

    /// A run's share ends at the earlier of its own limit and the whole budget's deadline,
    /// and keeps the budget's memory ceiling.
    #[test]
    fn a_share_never_outlasts_its_budget() {
        let hour = Duration::from_secs(3600);
        let whole = Budget::starting_now(Some(hour), Some(1 << 30));
        let short = whole.share(Some(Duration::from_secs(1)));
        assert!(short.deadline < whole.deadline);
        assert_eq!(short.max_bytes, Some(1 << 30));
        assert_eq!(whole.share(Some(2 * hour)).deadline, whole.deadline);
        assert_eq!(whole.share(None).deadline, whole.deadline);
        assert_eq!(Budget::UNLIMITED.share(None), Budget::UNLIMITED);
        assert!(Budget::UNLIMITED.share(Some(hour)).deadline.is_some());
    }

    #[test]
    fn a_deadline_beyond_the_clock_is_no_deadline() {
        let b = Budget::starting_now(Some(Duration::MAX), None);
        assert_eq!(b.deadline, None);
        assert!(b.check().is_ok());
        assert_eq!(b.remaining(), None);
    }

    #[test]
    fn a_passed_deadline_and_a_tiny_memory_limit_are_reported() {
        let past = Budget::starting_now(Some(Duration::ZERO), None);
        assert_eq!(past.check(), Err(Exhausted::Time));
        assert_eq!(past.remaining(), Some(Duration::ZERO));
        let tiny = Budget {
            deadline: None,
            max_bytes: Some(1),
        };
        assert!(matches!(
            tiny.check(),
            Err(Exhausted::Memory { limit: 1, .. })
        ));
        let roomy = Budget {
            deadline: None,
            max_bytes: Some(u64::MAX),
        };
        assert!(roomy.check().is_ok());
        assert!(roomy.check_memory(u64::MAX).is_err());
    }
}
