//! The domains of `domains/*.pddl`, compiled to Rust at build time by `build.rs` (one module
//! per file, named after it), and the registry that finds one by structural fingerprint.
//! Adding a domain is adding a file to `domains/`.

include!(concat!(env!("OUT_DIR"), "/registry.rs"));
