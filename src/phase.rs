//! The phase a command is in (parsing, grounding, searching, ...), set by the code that runs
//! it and read by whatever reports a limit reached from outside the work: the command line's
//! watchdog and allocator hook name the phase and choose the exit code by it.
//!
//! Rationale: one process-wide value (an atomic), because the backstops run on another
//! thread or inside the allocator, where nothing can be passed to them.

use std::sync::atomic::{AtomicU8, Ordering};

/// The part of a command running now, for the backstops' messages and exit codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    Starting = 0,
    Reading,
    Parsing,
    Grounding,
    Searching,
    Shortening,
    Writing,
    Working,
    Generating,
    /// Playing episodes with a policy (training's rollouts).
    Playing,
    /// Training a policy: iterations of episodes, updates and evaluations.
    Training,
}

static PHASE: AtomicU8 = AtomicU8::new(Phase::Starting as u8);

pub fn set_phase(phase: Phase) {
    PHASE.store(phase as u8, Ordering::SeqCst);
}

/// Runs `work` as `phase`, then returns to [`Phase::Working`].
pub fn in_phase<R>(phase: Phase, work: impl FnOnce() -> R) -> R {
    set_phase(phase);
    let result = work();
    set_phase(Phase::Working);
    result
}

/// The phase being run now.
pub fn current() -> Phase {
    const ALL: [Phase; 11] = [
        Phase::Starting,
        Phase::Reading,
        Phase::Parsing,
        Phase::Grounding,
        Phase::Searching,
        Phase::Shortening,
        Phase::Writing,
        Phase::Working,
        Phase::Generating,
        Phase::Playing,
        Phase::Training,
    ];
    ALL[usize::from(PHASE.load(Ordering::SeqCst)).min(ALL.len() - 1)]
}

impl Phase {
    /// The phase as a gerund: "parsing", "grounding", ...
    pub fn doing(self) -> &'static str {
        match self {
            Phase::Starting => "starting",
            Phase::Reading => "reading the input",
            Phase::Parsing => "parsing",
            Phase::Grounding => "grounding",
            Phase::Searching => "searching",
            Phase::Shortening => "shortening the plan",
            Phase::Writing => "writing the output",
            Phase::Working => "working",
            Phase::Generating => "generating the problem",
            Phase::Playing => "playing episodes",
            Phase::Training => "training",
        }
    }

    /// The exit code of a limit reached in this phase: 1 while searching (no plan within
    /// the limits), 2 in any other (the command could not do its work).
    pub fn exit_code(self) -> i32 {
        match self {
            Phase::Searching => 1,
            _ => 2,
        }
    }
}
