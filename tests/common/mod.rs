//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod run;

use std::path::{Path, PathBuf};

pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

pub struct CorpusDir {
    pub domain: PathBuf,
    pub problems: Vec<PathBuf>,
}

/// The corpus directories under `../shared/pddl/<part>`, sorted, each with its problems.
pub fn corpus_dirs(part: &str) -> Vec<CorpusDir> {
    let root = shared().join("pddl").join(part);
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap_or_else(|e| panic!("{}: {e}", root.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    dirs.into_iter()
        .map(|dir| {
            let mut problems: Vec<PathBuf> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| {
                    p.extension().is_some_and(|e| e == "pddl") && !p.ends_with("domain.pddl")
                })
                .collect();
            problems.sort();
            CorpusDir {
                domain: dir.join("domain.pddl"),
                problems,
            }
        })
        .collect()
}

pub fn render(err: &gasp_compiler::Error) -> String {
    let loc = err.location();
    format!(
        "{}:{}: {} [{}]",
        err.source.name(),
        loc,
        err.kind,
        err.snippet()
    )
}

pub mod load {
    use std::path::Path;

    use gasp_compiler::{Domain, Error, Problem, Source};

    pub fn source(path: &Path) -> std::sync::Arc<Source> {
        Source::from_bytes(path.display().to_string(), std::fs::read(path).unwrap()).unwrap()
    }

    pub fn domain(path: &Path) -> Result<Domain, Error> {
        gasp_compiler::load_domain(&source(path))
    }

    pub fn problem(domain: &Domain, path: &Path) -> Result<Problem, Error> {
        gasp_compiler::load_problem(domain, &source(path))
    }
}
