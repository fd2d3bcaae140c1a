//! Reading inputs and writing outputs atomically (temp file in the same folder + rename).

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use gasp_compiler::{Domain, Problem, Source};

use crate::error::CliError;

pub fn read_source(path: &Path) -> Result<Arc<Source>, CliError> {
    let bytes = std::fs::read(path).map_err(|source| CliError::Io {
        path: path.into(),
        source,
    })?;
    Ok(Source::from_bytes(path.display().to_string(), bytes)?)
}

pub fn load_domain(path: &Path) -> Result<Domain, CliError> {
    Ok(gasp_compiler::load_domain(&read_source(path)?)?)
}

pub fn load_problem(domain: &Domain, path: &Path) -> Result<Problem, CliError> {
    Ok(gasp_compiler::load_problem(domain, &read_source(path)?)?)
}

/// The spatial sidecar of the domain file at `path` (the same path with extension `.toml`),
/// checked against `domain`, if the file exists.
pub fn load_sidecar(
    path: &Path,
    domain: &Domain,
) -> Result<Option<gasp_runtime::graph::SpatialConfig>, CliError> {
    let sidecar = path.with_extension("toml");
    if !sidecar.exists() {
        return Ok(None);
    }
    let source = read_source(&sidecar)?;
    Ok(Some(gasp_runtime::graph::SpatialConfig::parse(
        &source, domain,
    )?))
}

pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let io = |source| CliError::Io {
        path: path.into(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| CliError::Usage(format!("{}: not a file name", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Peak resident set size of this process in MiB (Linux `VmHWM`), if the platform tells.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
