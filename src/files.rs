//! Reading inputs and writing outputs: every output path is checked before the work starts
//! ([`OutputFile::prepare`]) and written at the end, atomically where it is a regular file.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use gasp_compiler::{Domain, Problem, Source};

use gasp_runtime::budget::{bytes_text, Budget};

use crate::error::Error;
use crate::phase::{in_phase, Phase};

/// What a file is parsed as, for the memory its parsing needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// PDDL: a domain, a problem (and the plans and sidecars read beside them).
    Pddl,
    /// A training run's `metrics.jsonl`, as `gasp plot` reads it.
    Metrics,
}

impl Format {
    /// Peak bytes of memory per byte of the file while parsing it, at most.
    ///
    /// PDDL: the precise grammar's (the text, the parse tree, the AST), which reads every
    /// file the fast path steps aside from. Peak resident memory of `gasp plan` on
    /// droneworld_simple problems of 10 MB and 43 MB with one variable in `:init` (read by the
    /// precise grammar): 14.9 and 14.7 bytes a byte, 15.0 on the 10 MB one with an unknown
    /// section instead (2026-12-20). The fast path peaked at 6.5 and 5.7 with grounding.
    ///
    /// Metrics: the text and the fields kept of each line, read one line at a time. Peak
    /// resident memory of `gasp plot` on a 185 MB metrics.jsonl of 300,000 lines: 249 MiB,
    /// 1.4 bytes a byte (2026-12-24).
    fn bytes_per_byte(self) -> u64 {
        match self {
            Format::Pddl => 16,
            Format::Metrics => 2,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Format::Pddl => "PDDL",
            Format::Metrics => "training metrics",
        }
    }
}

/// Refuses to parse `size` bytes of `format` (the text `shown`) where `budget` leaves too
/// little memory for it.
pub fn check_parse_memory(
    shown: &str,
    size: u64,
    format: Format,
    budget: &Budget,
) -> Result<(), Error> {
    let per_byte = format.bytes_per_byte();
    let needed = size.saturating_mul(per_byte);
    match (budget.check_memory(needed), budget.max_bytes) {
        (Err(_), Some(limit)) => Err(Error::Limit(format!(
            "{shown}: parsing {} of {} needs about {} ({per_byte} bytes a byte), more than the \
             memory limit of {} leaves (--max-memory)",
            bytes_text(size),
            format.name(),
            bytes_text(needed),
            bytes_text(limit)
        ))),
        _ => Ok(()),
    }
}

/// Reads a file of PDDL whole, refusing one whose parsing would not fit `budget`.
pub fn read_source(path: &Path, budget: &Budget) -> Result<Arc<Source>, Error> {
    read_as(path, Format::Pddl, budget)
}

/// Reads a file whole, refusing one whose parsing as `format` would not fit `budget`.
pub fn read_as(path: &Path, format: Format, budget: &Budget) -> Result<Arc<Source>, Error> {
    let io = |source| Error::Io {
        path: path.into(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    Source::check_size(&path.display().to_string(), size).map_err(Box::new)?;
    check_parse_memory(&path.display().to_string(), size, format, budget)?;
    let bytes = in_phase(Phase::Reading, || std::fs::read(path)).map_err(io)?;
    Ok(Source::from_bytes(path.display().to_string(), bytes)?)
}

pub fn load_domain(path: &Path, budget: &Budget) -> Result<Domain, Error> {
    let source = read_source(path, budget)?;
    Ok(in_phase(Phase::Parsing, || {
        gasp_compiler::load_domain(&source)
    })?)
}

pub fn load_problem(domain: &Domain, path: &Path, budget: &Budget) -> Result<Problem, Error> {
    let source = read_source(path, budget)?;
    Ok(in_phase(Phase::Parsing, || {
        gasp_compiler::load_problem(domain, &source)
    })?)
}

/// A grid sidecar, read for a domain, and the file it came from.
#[derive(Clone, Debug)]
pub struct Sidecar {
    pub path: PathBuf,
    pub config: gasp_runtime::graph::SpatialConfig,
}

/// The spatial sidecar of the domain file at `path`, checked against `domain`: the file
/// `given` (`--sidecar`), else the domain's path with extension `.toml` if that exists.
pub fn load_sidecar(
    path: &Path,
    given: Option<&Path>,
    domain: &Domain,
    budget: &Budget,
) -> Result<Option<Sidecar>, Error> {
    let sidecar = match given {
        Some(file) => file.to_path_buf(),
        None => path.with_extension("toml"),
    };
    if given.is_none() && !sidecar.exists() {
        return Ok(None);
    }
    let source = read_source(&sidecar, budget)?;
    let config = gasp_runtime::graph::SpatialConfig::parse(&source, domain)?;
    Ok(Some(Sidecar {
        path: sidecar,
        config,
    }))
}

/// Temporary files of atomic writes in progress, removed by the limits' backstops when they
/// end the process during a write.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Regular files a command would replace with its answer (a plan, its statistics): removed
/// when it ends without one (an error, a limit), so that an old answer is never read as the
/// new one. Outputs that are artifacts (a generated problem, a checkpoint) are not registered:
/// a refused command leaves them as they were.
static STALE: Mutex<Vec<(PathBuf, ResultKind)>> = Mutex::new(Vec::new());

pub fn remove_temporaries() {
    if let Ok(list) = TEMPORARIES.try_lock() {
        for path in list.iter() {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// What an answer file holds: an old file is removed only if it holds what GASP writes there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResultKind {
    /// An IPC plan: lines of actions in parentheses and `;` comments.
    Plan,
    /// `plan --stats-json`: a JSON object with `solved` and `status`.
    Stats,
}

/// The most bytes of an old answer read to recognise it.
const RECOGNISED_BYTES: u64 = 64 << 20;

impl ResultKind {
    fn holds(self, bytes: &[u8]) -> bool {
        match self {
            ResultKind::Plan => bytes.split(|&b| b == b'\n').all(|line| {
                let line = line.trim_ascii();
                line.is_empty() || line.starts_with(b"(") || line.starts_with(b";")
            }),
            ResultKind::Stats => serde_json::from_slice::<serde_json::Value>(bytes)
                .is_ok_and(|v| v.get("solved").is_some() && v.get("status").is_some()),
        }
    }

    fn name(self) -> &'static str {
        match self {
            ResultKind::Plan => "a plan",
            ResultKind::Stats => "search statistics",
        }
    }
}

/// An old answer of a command that wrote none: removed, or kept with the reason.
#[derive(Debug)]
pub struct Stale {
    /// The path as the user gave it.
    pub shown: PathBuf,
    /// Why it was left as it was, if it was.
    pub kept: Option<String>,
}

impl Stale {
    /// The note for standard error.
    pub fn note(&self) -> String {
        match &self.kept {
            None => format!(
                "note: removed the old {}: this command wrote no result",
                self.shown.display()
            ),
            Some(why) => format!(
                "note: left {} as it was ({why}): it is not this command's result",
                self.shown.display()
            ),
        }
    }

    /// The same, for a summary line: `removed the old PATH` or `left PATH as it was: WHY`.
    pub fn summary(&self) -> String {
        match &self.kept {
            None => format!("removed the old {}", self.shown.display()),
            Some(why) => format!("left {} as it was: {why}", self.shown.display()),
        }
    }
}

/// Removes the results registered by [`OutputFile::replaced_on_success`] and not written,
/// where each is a regular file (not a link) holding what GASP writes there.
///
/// Invariant: nothing but such a file is ever deleted; a link, or a file GASP did not write,
/// is reported and kept.
pub fn remove_stale_results() -> Vec<Stale> {
    let Ok(mut list) = STALE.try_lock() else {
        return Vec::new();
    };
    list.drain(..)
        .filter_map(|(shown, kind)| {
            let kept = match std::fs::symlink_metadata(&shown) {
                Err(_) => return None,
                Ok(m) if m.file_type().is_symlink() => Some("it is a symbolic link".to_string()),
                Ok(m) if !m.is_file() => Some("it is not a regular file".to_string()),
                Ok(m) if m.len() > RECOGNISED_BYTES => {
                    Some(format!("it is not {} GASP wrote", kind.name()))
                }
                Ok(_) => match std::fs::read(&shown) {
                    Ok(bytes) if kind.holds(&bytes) => std::fs::remove_file(&shown)
                        .err()
                        .map(|e| format!("it could not be removed: {e}")),
                    Ok(_) => Some(format!("it is not {} GASP wrote", kind.name())),
                    Err(e) => Some(format!("it could not be read: {e}")),
                },
            };
            Some(Stale { shown, kept })
        })
        .collect()
}

/// An output path checked before the work starts.
///
/// Invariant: only a regular file or a missing path is replaced (atomically: a temporary file
/// beside it, then a rename); a symbolic link is followed to its target; a device, a FIFO or
/// a path under `/proc` or `/dev/fd` (such as `/dev/stdout`) is written in place; anything
/// else is refused.
#[derive(Debug)]
pub struct OutputFile {
    /// The path as the user gave it, for messages.
    shown: PathBuf,
    /// Where the bytes go: the end of the symbolic links.
    target: PathBuf,
    kind: OutputKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OutputKind {
    /// A regular file that exists, replaced atomically.
    Replace,
    /// A path that does not exist yet, created atomically.
    Create,
    /// A device, FIFO or file descriptor, written in place.
    InPlace,
}

impl OutputFile {
    /// Checks that `path` can be written, without writing it.
    pub fn prepare(path: &Path) -> Result<OutputFile, Error> {
        let fail = |why: &str| Error::Usage(format!("cannot write {}: {why}", path.display()));
        let io = |source| Error::Io {
            path: path.into(),
            source,
        };
        let target = follow_links(path).map_err(io)?;
        if is_descriptor_path(&target) {
            return Ok(OutputFile {
                shown: path.into(),
                target,
                kind: OutputKind::InPlace,
            });
        }
        let kind = match std::fs::metadata(&target) {
            Ok(meta) if meta.is_file() => {
                if !writable(&target) {
                    return Err(fail("the file is not writable"));
                }
                OutputKind::Replace
            }
            Ok(meta) if meta.is_dir() => return Err(fail("it is a directory")),
            Ok(meta) if is_device_or_fifo(&meta) => {
                if !writable(&target) {
                    return Err(fail("permission denied"));
                }
                OutputKind::InPlace
            }
            Ok(_) => return Err(fail("it is neither a file, a device nor a FIFO")),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => OutputKind::Create,
            Err(e) => return Err(io(e)),
        };
        if kind != OutputKind::InPlace {
            let dir = parent(&target);
            match std::fs::metadata(dir) {
                Ok(m) if m.is_dir() => {}
                Ok(_) => return Err(fail(&format!("{} is not a directory", dir.display()))),
                Err(_) => {
                    return Err(fail(&format!(
                        "the directory {} does not exist",
                        dir.display()
                    )))
                }
            }
            if !writable(dir) {
                return Err(fail(&format!(
                    "the directory {} is not writable",
                    dir.display()
                )));
            }
        }
        Ok(OutputFile {
            shown: path.into(),
            target,
            kind,
        })
    }

    /// Whether `other` names the same file: through links, or as the same inode.
    pub fn same_file(&self, other: &Path) -> bool {
        let Ok(other) = follow_links(other) else {
            return false;
        };
        same_path(&self.target, &other)
    }

    /// Writes `bytes`: atomically where the target is (or will be) a regular file.
    pub fn write(&self, bytes: &[u8]) -> Result<(), Error> {
        let io = |source| Error::Io {
            path: self.shown.clone(),
            source,
        };
        if self.kind == OutputKind::InPlace {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .truncate(true)
                .open(&self.target)
                .map_err(io)?;
            return f.write_all(bytes).and_then(|()| f.flush()).map_err(io);
        }
        replace_atomically(&self.target, bytes).map_err(io)?;
        self.written();
        Ok(())
    }

    /// Marks the file this output replaces as the command's result, holding `kind`: if the
    /// command ends without writing it, [`remove_stale_results`] removes the old one.
    pub fn replaced_on_success(&self, kind: ResultKind) {
        if self.kind == OutputKind::Replace {
            if let Ok(mut list) = STALE.lock() {
                list.push((self.shown.clone(), kind));
            }
        }
    }

    fn written(&self) {
        if let Ok(mut list) = STALE.lock() {
            list.retain(|(shown, _)| shown != &self.shown);
        }
    }
}

/// Writes several outputs so that a failure leaves every one as it was: the atomic ones go to
/// temporary files first, then the in-place ones (a device may fail, `/dev/full`), and only
/// then are the temporary files renamed over their targets.
pub fn write_all(outputs: &[(&OutputFile, &[u8])]) -> Result<(), Error> {
    let mut staged: Vec<(PathBuf, &OutputFile)> = Vec::new();
    let discard = |staged: &[(PathBuf, &OutputFile)]| {
        for (tmp, _) in staged {
            let _ = std::fs::remove_file(tmp);
            forget_temporary(tmp);
        }
    };
    for (out, bytes) in outputs
        .iter()
        .filter(|(o, _)| o.kind != OutputKind::InPlace)
    {
        match stage(&out.target, bytes) {
            Ok(tmp) => staged.push((tmp, out)),
            Err(source) => {
                discard(&staged);
                return Err(Error::Io {
                    path: out.shown.clone(),
                    source,
                });
            }
        }
    }
    for (out, bytes) in outputs
        .iter()
        .filter(|(o, _)| o.kind == OutputKind::InPlace)
    {
        if let Err(e) = out.write(bytes) {
            discard(&staged);
            return Err(e);
        }
    }
    for (tmp, out) in &staged {
        let renamed = std::fs::rename(tmp, &out.target);
        forget_temporary(tmp);
        if let Err(source) = renamed {
            let _ = std::fs::remove_file(tmp);
            return Err(Error::Io {
                path: out.shown.clone(),
                source,
            });
        }
        out.written();
    }
    Ok(())
}

/// Refuses two outputs that are one file, and an output that is one of the inputs.
pub fn check_distinct(
    outputs: &[(&str, &OutputFile)],
    inputs: &[(&str, &Path)],
) -> Result<(), Error> {
    for (i, (flag, out)) in outputs.iter().enumerate() {
        for (other_flag, other) in &outputs[..i] {
            let in_place = out.kind == OutputKind::InPlace || other.kind == OutputKind::InPlace;
            if !in_place && same_path(&other.target, &out.target) {
                return Err(Error::Usage(format!(
                    "{other_flag} and {flag} are the same file ({}): one would overwrite the other",
                    out.shown.display()
                )));
            }
        }
        for (what, input) in inputs {
            if out.kind != OutputKind::InPlace && out.same_file(input) {
                return Err(Error::Usage(format!(
                    "{flag} {} is the {what}: writing it would destroy the input",
                    out.shown.display()
                )));
            }
        }
    }
    Ok(())
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// `path` with every symbolic link of its last component followed (at most 40, as Linux).
fn follow_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut path = path.to_path_buf();
    for _ in 0..40 {
        if is_descriptor_path(&path) {
            return Ok(path);
        }
        match std::fs::symlink_metadata(&path) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&path)?;
                path = parent(&path).join(link);
            }
            _ => return Ok(path),
        }
    }
    Err(std::io::Error::other("too many levels of symbolic links"))
}

/// A path whose links name open descriptors (`/proc/self/fd/1`, `/dev/fd/1`), not files.
fn is_descriptor_path(path: &Path) -> bool {
    path.starts_with("/proc") || path.starts_with("/dev/fd")
}

/// One file: the same device and inode where both exist (hard links too), else the same
/// canonical path.
fn same_path(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return (x.dev(), x.ino()) == (y.dev(), y.ino());
        }
    }
    let canonical = |p: &Path| -> Option<PathBuf> {
        let name = p.file_name()?;
        Some(std::fs::canonicalize(parent(p)).ok()?.join(name))
    };
    match (canonical(a), canonical(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

#[cfg(unix)]
fn is_device_or_fifo(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    t.is_char_device() || t.is_block_device() || t.is_fifo()
}

#[cfg(not(unix))]
fn is_device_or_fifo(_: &std::fs::Metadata) -> bool {
    false
}

#[cfg(unix)]
fn writable(path: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(path.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: `c` is a NUL-terminated path; access only reads it.
    unsafe { libc::access(c.as_ptr(), libc::W_OK) == 0 }
}

#[cfg(not(unix))]
fn writable(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.permissions().readonly())
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`, keeping the
/// permissions of the file it replaces.
fn replace_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = stage(path, bytes)?;
    let renamed = std::fs::rename(&tmp, path);
    if renamed.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    forget_temporary(&tmp);
    renamed
}

/// Writes `bytes` to a temporary file beside `path` (synced, with the permissions of the file
/// at `path` if there is one) and returns its path, registered for removal by the backstops.
fn stage(path: &Path, bytes: &[u8]) -> std::io::Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file name"))?;
    let tmp = parent(path).join(temporary_name(&name.to_string_lossy(), std::process::id()));
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.push(tmp.clone());
    }
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        if let Ok(meta) = std::fs::metadata(path) {
            std::fs::set_permissions(&tmp, meta.permissions())?;
        }
        Ok(())
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            forget_temporary(&tmp);
            Err(e)
        }
    }
}

/// The name of the temporary file process `pid` writes the file `name` to before renaming it.
fn temporary_name(name: &str, pid: u32) -> String {
    format!(".{name}.tmp{pid}")
}

/// Removes the temporary files of atomic writes of the files `names` in `dir` that a process
/// ended during a write (SIGKILL) left there: only names [`temporary_name`] gives, of another
/// process than this one. The caller must know that no other process writes those files (it
/// holds the directory's [`DirLock`]). Returns the paths removed.
pub fn remove_stale_temporaries(dir: &Path, names: &[&str]) -> Result<Vec<PathBuf>, Error> {
    let io = |source| Error::Io {
        path: dir.into(),
        source,
    };
    let mine = std::process::id();
    let is_stale = |file: &str| {
        names.iter().any(|name| {
            file.strip_prefix(&format!(".{name}.tmp"))
                .and_then(|pid| pid.parse::<u32>().ok())
                .is_some_and(|pid| temporary_name(name, pid) == file && pid != mine)
        })
    };
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        let stale = entry.file_name().to_str().is_some_and(is_stale)
            && entry.file_type().map_err(io)?.is_file();
        if stale {
            let path = entry.path();
            std::fs::remove_file(&path).map_err(|source| Error::Io {
                path: path.clone(),
                source,
            })?;
            removed.push(path);
        }
    }
    Ok(removed)
}

/// An exclusive advisory lock on a directory, held as long as the value lives: `flock` on a
/// lock file in it.
///
/// Rationale: `flock` rather than a lock file's mere existence, because the kernel releases
/// it when the process ends however it ends (SIGKILL too), so a killed process leaves no
/// stale lock to remove by hand. Called through `libc`, already a dependency; std's
/// `File::try_lock` is newer than the Rust this crate supports (1.82). Without `flock` (not
/// Unix) the lock is not taken.
#[derive(Debug)]
pub struct DirLock {
    _file: std::fs::File,
}

impl DirLock {
    /// Locks `dir` through its file `name` (created if missing); `None` if another process
    /// holds the lock.
    pub fn try_lock(dir: &Path, name: &str) -> Result<Option<DirLock>, Error> {
        let path = dir.join(name);
        let io = |source| Error::Io {
            path: path.clone(),
            source,
        };
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io)?;
        #[cfg(unix)]
        {
            use std::os::unix::io::AsRawFd;
            // SAFETY: flock on a descriptor this function owns.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                let e = std::io::Error::last_os_error();
                return match e.kind() {
                    std::io::ErrorKind::WouldBlock => Ok(None),
                    _ => Err(io(e)),
                };
            }
        }
        Ok(Some(DirLock { _file: file }))
    }
}

fn forget_temporary(tmp: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.retain(|p| p != tmp);
    }
}

/// Peak resident set size of this process in MiB (Linux `VmHWM`), if the platform tells.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_answers_are_recognised_by_what_gasp_writes() {
        let check = |kind: ResultKind, text: &str, expected: bool| {
            assert_eq!(kind.holds(text.as_bytes()), expected, "{kind:?} {text:?}");
        };
        check(
            ResultKind::Plan,
            "(a b)\n(c)\n; cost = 2 (unit cost)\n",
            true,
        );
        check(ResultKind::Plan, "", true);
        check(ResultKind::Plan, "  (a)\r\n\n", true);
        check(ResultKind::Plan, "(a)\nmy notes\n", false);
        check(ResultKind::Plan, "\u{feff}(a)", false);
        check(
            ResultKind::Stats,
            r#"{"solved": false, "status": "time-limit"}"#,
            true,
        );
        check(ResultKind::Stats, r#"{"solved": false}"#, false);
        check(ResultKind::Stats, r#"[1, 2]"#, false);
        check(ResultKind::Stats, "(a)", false);
    }

    /// A second lock of a held directory is refused until the first is dropped.
    #[test]
    fn a_directory_is_locked_once_at_a_time() {
        let dir = tempfile::TempDir::new().unwrap();
        let first = DirLock::try_lock(dir.path(), ".lock").unwrap();
        assert!(first.is_some());
        assert!(DirLock::try_lock(dir.path(), ".lock").unwrap().is_none());
        drop(first);
        assert!(DirLock::try_lock(dir.path(), ".lock").unwrap().is_some());
    }

    /// Only the names this process's atomic writes would give, of another process, are
    /// stale temporaries.
    #[test]
    fn only_temporaries_of_the_named_files_are_removed() {
        let dir = tempfile::TempDir::new().unwrap();
        let mine = temporary_name("a.toml", std::process::id());
        let stale = [".a.toml.tmp7", ".b.json.tmp4294967295"];
        let kept = [
            mine.as_str(),
            ".a.toml.tmp",
            ".a.toml.tmp7x",
            ".a.toml.tmp+7",
            ".a.toml.tmp07",
            ".c.toml.tmp7",
            "a.toml.tmp7",
            "a.toml",
        ];
        for name in stale.iter().chain(&kept) {
            std::fs::write(dir.path().join(name), "x").unwrap();
        }
        let mut removed = remove_stale_temporaries(dir.path(), &["a.toml", "b.json"]).unwrap();
        removed.sort();
        let expected: Vec<PathBuf> = stale.iter().map(|n| dir.path().join(n)).collect();
        assert_eq!(removed, expected);
        for name in kept {
            assert!(dir.path().join(name).exists(), "{name}");
        }
    }
}
