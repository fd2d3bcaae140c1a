//! How much memory this process may have: the least of the machine's physical memory, the
//! address-space and data-segment limits (`ulimit -v`, `ulimit -d`: RLIMIT_AS, RLIMIT_DATA)
//! and the memory limit of its control group (cgroup v2 `memory.max` or v1
//! `memory.limit_in_bytes`, of its own group and every ancestor).
//!
//! Rationale: on a cluster node or in a container the machine's memory is not what the
//! process can use; a default budget taken from it let allocations fail (an abort under
//! `ulimit -v`, the OOM killer in a cgroup) long before the budget's limit was reached.

use std::path::Path;

/// One bound on the process's memory and what sets it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ceiling {
    pub bytes: u64,
    pub bound: Bound,
}

/// What bounds the process's memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    Machine,
    AddressSpace,
    DataSegment,
    ControlGroup,
}

impl Bound {
    /// Whether going past it makes allocations fail (a limit of the process), rather than
    /// swapping (the machine's memory).
    pub fn is_hard(self) -> bool {
        self != Bound::Machine
    }

    pub fn describe(self) -> &'static str {
        match self {
            Bound::Machine => "this machine's memory",
            Bound::AddressSpace => "the address-space limit (ulimit -v)",
            Bound::DataSegment => "the data-segment limit (ulimit -d)",
            Bound::ControlGroup => "the memory limit of the control group",
        }
    }
}

/// The least of the bounds that apply to this process, `None` where none can be read.
pub fn ceiling() -> Option<Ceiling> {
    let cgroup = std::fs::read_to_string("/proc/self/cgroup")
        .ok()
        .and_then(|groups| cgroup_limit(Path::new("/sys/fs/cgroup"), &groups));
    [
        (physical_memory(), Bound::Machine),
        (rlimit(libc::RLIMIT_AS), Bound::AddressSpace),
        (rlimit(libc::RLIMIT_DATA), Bound::DataSegment),
        (cgroup, Bound::ControlGroup),
    ]
    .into_iter()
    .filter_map(|(bytes, bound)| bytes.map(|bytes| Ceiling { bytes, bound }))
    .min_by_key(|c| c.bytes)
}

fn physical_memory() -> Option<u64> {
    // SAFETY: sysconf only reads system configuration.
    let (pages, size) = unsafe {
        (
            libc::sysconf(libc::_SC_PHYS_PAGES),
            libc::sysconf(libc::_SC_PAGESIZE),
        )
    };
    (pages > 0 && size > 0).then(|| pages as u64 * size as u64)
}

/// The soft limit `resource`, if one is set.
fn rlimit(resource: libc::__rlimit_resource_t) -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the limit into the struct we own.
    let ok = unsafe { libc::getrlimit(resource, &mut limit) } == 0;
    (ok && limit.rlim_cur != libc::RLIM_INFINITY).then_some(limit.rlim_cur)
}

/// The least memory limit of the control groups in `proc_cgroup` (the text of
/// `/proc/self/cgroup`) and their ancestors, under the cgroup file system mounted at `root`.
///
/// Values of 2^62 bytes and more are the kernel's "no limit" of cgroup v1.
pub fn cgroup_limit(root: &Path, proc_cgroup: &str) -> Option<u64> {
    let read = |file: &Path| -> Option<u64> {
        let text = std::fs::read_to_string(file).ok()?;
        text.trim().parse::<u64>().ok().filter(|&b| b < 1 << 62)
    };
    let mut least: Option<u64> = None;
    for line in proc_cgroup.lines() {
        let mut fields = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) =
            (fields.next(), fields.next(), fields.next())
        else {
            continue;
        };
        let (base, file) = match controllers {
            "" => (root.to_path_buf(), "memory.max"),
            c if c.split(',').any(|c| c == "memory") => {
                (root.join("memory"), "memory.limit_in_bytes")
            }
            _ => continue,
        };
        let mut group = Path::new(path.trim_start_matches('/'));
        loop {
            if let Some(bytes) = read(&base.join(group).join(file)) {
                least = Some(least.map_or(bytes, |l| l.min(bytes)));
            }
            match group.parent() {
                Some(parent) => group = parent,
                None => break,
            }
        }
    }
    least
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each case: the files under the cgroup root (path, contents), the text of
    /// `/proc/self/cgroup`, and the limit expected.
    #[test]
    fn cgroup_limits_are_the_least_of_the_group_and_its_ancestors() {
        let check = |files: &[(&str, &str)], groups: &str, expected: Option<u64>| {
            let root = tempfile::TempDir::new().unwrap();
            for (path, text) in files {
                let file = root.path().join(path);
                std::fs::create_dir_all(file.parent().unwrap()).unwrap();
                std::fs::write(file, text).unwrap();
            }
            assert_eq!(
                cgroup_limit(root.path(), groups),
                expected,
                "{files:?} {groups}"
            );
        };
        let v2 = "0::/user.slice/job\n";
        check(&[("user.slice/job/memory.max", "max\n")], v2, None);
        check(
            &[("user.slice/job/memory.max", "1073741824\n")],
            v2,
            Some(1 << 30),
        );
        check(
            &[
                ("user.slice/job/memory.max", "max\n"),
                ("user.slice/memory.max", "536870912\n"),
            ],
            v2,
            Some(1 << 29),
        );
        check(&[("memory.max", "4294967296")], "0::/\n", Some(4 << 30));
        let v1 = "5:cpu,cpuacct:/x\n4:memory:/batch/42\n0::/\n";
        check(
            &[(
                "memory/batch/42/memory.limit_in_bytes",
                "9223372036854771712\n",
            )],
            v1,
            None,
        );
        check(
            &[
                (
                    "memory/batch/42/memory.limit_in_bytes",
                    "9223372036854771712\n",
                ),
                ("memory/batch/memory.limit_in_bytes", "2147483648\n"),
            ],
            v1,
            Some(2 << 30),
        );
        check(&[], v1, None);
        check(&[("memory.max", "12")], "garbage\n", None);
    }

    #[test]
    fn the_ceiling_is_at_most_the_machine_memory() {
        let c = ceiling().expect("Linux tells its memory");
        assert!(c.bytes <= physical_memory().unwrap());
    }
}
