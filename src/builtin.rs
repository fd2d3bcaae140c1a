//! The drone domains and blocksworld built into the binary (the files of `domains/`,
//! embedded), so the main job, training and the learning benchmarks run without any input
//! file.

use gasp_compiler::{Domain, Source};
use gasp_runtime::graph::SpatialConfig;

use crate::error::Error;
use crate::files::Sidecar;
use crate::generators::droneworld::DroneDomain;

/// `(path, PDDL text, sidecar text)` of a built-in domain.
pub fn texts(domain: DroneDomain) -> (&'static str, &'static str, &'static str) {
    match domain {
        DroneDomain::Simple => (
            "domains/droneworld_simple.pddl",
            include_str!("../domains/droneworld_simple.pddl"),
            include_str!("../domains/droneworld_simple.toml"),
        ),
        DroneDomain::Scan => (
            "domains/droneworld_scan.pddl",
            include_str!("../domains/droneworld_scan.pddl"),
            include_str!("../domains/droneworld_scan.toml"),
        ),
    }
}

pub fn domain(domain: DroneDomain) -> Result<Domain, Error> {
    let (path, pddl, _) = texts(domain);
    Ok(gasp_compiler::load_domain(&Source::new(path, pddl))?)
}

/// The domain's spatial sidecar, checked against `parsed`.
pub fn sidecar(domain: DroneDomain, parsed: &Domain) -> Result<Sidecar, Error> {
    let (path, _, toml) = texts(domain);
    let path = path.replace(".pddl", ".toml");
    let config = SpatialConfig::parse(&Source::new(path.clone(), toml), parsed)?;
    Ok(Sidecar {
        path: path.into(),
        config,
    })
}

/// The text of `domains/blocksworld.pddl`.
pub const BLOCKSWORLD: &str = include_str!("../domains/blocksworld.pddl");

/// `domains/blocksworld.pddl`, the built-in domain without a grid.
pub fn blocksworld() -> Result<Domain, Error> {
    let source = Source::new("domains/blocksworld.pddl", BLOCKSWORLD);
    Ok(gasp_compiler::load_domain(&source)?)
}
