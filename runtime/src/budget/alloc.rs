//! A global allocator that counts the live heap and enforces a ceiling.
//!
//! A program installs it with `#[global_allocator]`; [`live_bytes`] then reports the bytes
//! allocated and not yet freed, and [`CountingAllocator::set_ceiling`] makes an allocation
//! that would take the live heap past the ceiling call the program's hook instead of
//! allocating. The hook never returns: it is where a command line reports the limit and
//! exits, instead of the operating system killing the process or Rust aborting. Once a
//! ceiling is set, an allocation the system refuses (an address-space limit reached before
//! the ceiling: `ulimit -v` counts mappings the heap does not) calls the hook too.
//!
//! Rationale: phases poll their [`Budget`](super::Budget) where they can stop cleanly, but
//! one allocation (a table doubling, a weight matrix) can cross the limit between two polls;
//! the ceiling is the backstop that makes the limit hold for every allocation.
//!
//! Invariant: the hook runs inside an allocation; the ceiling is lifted before it is called,
//! so the hook's own allocations (its message) are not refused again, and a reserve the
//! allocator set aside is freed first, so that they find memory after the system refused
//! some. It is called once: another thread refused memory meanwhile waits for the process to
//! end, and the hook's own thread, refused again, gets no memory.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicUsize, Ordering};

/// Why an allocation was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// It would have taken the memory in use past the ceiling.
    Ceiling,
    /// The system allocator returned no memory.
    System,
}

/// Called with (why, requested bytes, bytes in use, limit) when an allocation is refused.
pub type CeilingHook = fn(Refusal, usize, usize, usize) -> !;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static CEILING: AtomicUsize = AtomicUsize::new(usize::MAX);
static RESERVE: AtomicUsize = AtomicUsize::new(0);
static INSTALLED: AtomicBool = AtomicBool::new(false);
static HOOK: AtomicPtr<()> = AtomicPtr::new(std::ptr::null_mut());
/// Memory set aside by [`CountingAllocator::set_ceiling`] for the hook, freed before it runs.
/// Set by the one refusal that calls the hook.
static REPORTING: AtomicBool = AtomicBool::new(false);
static EMERGENCY: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
const EMERGENCY_BYTES: usize = 1 << 20;

std::thread_local! {
    /// Whether this thread is running the hook.
    static IN_HOOK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// The system allocator, counting.
pub struct CountingAllocator;

fn emergency_layout() -> Layout {
    Layout::from_size_align(EMERGENCY_BYTES, 16).expect("a valid layout")
}

/// Bytes the system allocator takes for a request of `size`: glibc's chunks (the size plus an
/// 8-byte header, in 16-byte steps, at least 32) below its mmap threshold, whole pages above.
///
/// Rationale: counting requested bytes alone misses a third of the memory in a heap of small
/// allocations (36-byte rows take 48-byte chunks), and the limit is on the process's memory.
#[inline]
fn footprint(size: usize) -> usize {
    if size < 128 << 10 {
        (size.saturating_add(8 + 15) & !15).max(32)
    } else {
        size.saturating_add(4095) & !4095
    }
}

impl CountingAllocator {
    /// Counts `reserve` bytes as in use besides the heap (the program, its stacks), and
    /// refuses allocations that would take the memory in use past `limit` (`None`: no
    /// ceiling), calling `hook` instead.
    pub fn set_ceiling(limit: Option<u64>, reserve: u64, hook: CeilingHook) {
        if EMERGENCY.load(Ordering::SeqCst).is_null() {
            // SAFETY: a non-zero size with a valid alignment; freed with the same layout.
            let p = unsafe { System.alloc(emergency_layout()) };
            EMERGENCY.store(p, Ordering::SeqCst);
        }
        HOOK.store(hook as *mut (), Ordering::SeqCst);
        let reserve = usize::try_from(reserve).unwrap_or(usize::MAX);
        RESERVE.store(reserve, Ordering::SeqCst);
        let ceiling = limit.map_or(usize::MAX, |b| {
            usize::try_from(b)
                .unwrap_or(usize::MAX)
                .saturating_sub(reserve)
        });
        CEILING.store(ceiling, Ordering::SeqCst);
    }

    /// Counts `size` more bytes; `false` (after calling the hook, if there is one) if they
    /// would pass the ceiling.
    #[inline]
    fn reserve(size: usize) -> bool {
        let live = LIVE.fetch_add(size, Ordering::Relaxed).wrapping_add(size);
        if live > CEILING.load(Ordering::Relaxed) {
            LIVE.fetch_sub(size, Ordering::Relaxed);
            CountingAllocator::refuse(Refusal::Ceiling, size);
            return false;
        }
        PEAK.fetch_max(live, Ordering::Relaxed);
        true
    }

    /// Calls the hook, if there is one, for an allocation of `size` refused.
    #[cold]
    fn refuse(why: Refusal, size: usize) {
        let hook = HOOK.load(Ordering::SeqCst);
        if hook.is_null() {
            return;
        }
        if REPORTING.swap(true, Ordering::SeqCst) {
            if IN_HOOK.with(std::cell::Cell::get) {
                return;
            }
            loop {
                std::thread::sleep(std::time::Duration::from_secs(3600));
            }
        }
        IN_HOOK.with(|h| h.set(true));
        let emergency = EMERGENCY.swap(std::ptr::null_mut(), Ordering::SeqCst);
        if !emergency.is_null() {
            // SAFETY: allocated by `set_ceiling` with this layout, freed once (swapped out).
            unsafe { System.dealloc(emergency, emergency_layout()) };
        }
        let ceiling = CEILING.swap(usize::MAX, Ordering::SeqCst);
        // SAFETY: HOOK only ever holds a `CeilingHook` stored by `set_ceiling`.
        let hook = unsafe { std::mem::transmute::<*mut (), CeilingHook>(hook) };
        let reserve = RESERVE.load(Ordering::Relaxed);
        hook(
            why,
            size,
            LIVE.load(Ordering::Relaxed).saturating_add(reserve),
            ceiling.saturating_add(reserve),
        );
    }

    /// Returns the bytes of an allocation of `size` the system refused (`p` null), and
    /// reports it.
    #[inline]
    fn allocated(p: *mut u8, size: usize) -> *mut u8 {
        if p.is_null() {
            CountingAllocator::release(size);
            CountingAllocator::refuse(Refusal::System, size);
        }
        p
    }

    #[inline]
    fn release(size: usize) {
        LIVE.fetch_sub(size, Ordering::Relaxed);
    }
}

// SAFETY: every method forwards to `System` with the same layout; the counters do not
// affect the memory returned.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !INSTALLED.load(Ordering::Relaxed) {
            INSTALLED.store(true, Ordering::Relaxed);
        }
        let size = footprint(layout.size());
        if !CountingAllocator::reserve(size) {
            return std::ptr::null_mut();
        }
        CountingAllocator::allocated(System.alloc(layout), size)
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !INSTALLED.load(Ordering::Relaxed) {
            INSTALLED.store(true, Ordering::Relaxed);
        }
        let size = footprint(layout.size());
        if !CountingAllocator::reserve(size) {
            return std::ptr::null_mut();
        }
        CountingAllocator::allocated(System.alloc_zeroed(layout), size)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout);
        CountingAllocator::release(footprint(layout.size()));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let (old, new) = (footprint(layout.size()), footprint(new_size));
        if new > old && !CountingAllocator::reserve(new - old) {
            return std::ptr::null_mut();
        }
        let p = System.realloc(ptr, layout, new_size);
        if p.is_null() {
            if new > old {
                CountingAllocator::release(new - old);
            }
            CountingAllocator::refuse(Refusal::System, new_size);
        } else if new < old {
            CountingAllocator::release(old - new);
        }
        p
    }
}

/// Memory in use: the heap's allocations not yet freed plus the reserve, if the program
/// installed [`CountingAllocator`].
pub fn live_bytes() -> Option<u64> {
    INSTALLED
        .load(Ordering::Relaxed)
        .then(|| (LIVE.load(Ordering::Relaxed) + RESERVE.load(Ordering::Relaxed)) as u64)
}

/// The most memory in use at once so far (as [`live_bytes`] counts it), if the program
/// installed [`CountingAllocator`].
pub fn peak_bytes() -> Option<u64> {
    INSTALLED
        .load(Ordering::Relaxed)
        .then(|| (PEAK.load(Ordering::Relaxed) + RESERVE.load(Ordering::Relaxed)) as u64)
}
