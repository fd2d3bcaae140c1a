//! Compiles every `domains/*.pddl` with gasp-compiler into `$OUT_DIR/<module>.rs` (the
//! module named after the file, `codegen::module_name`), plus `$OUT_DIR/registry.rs` listing
//! them (`codegen::registry`). Files are rewritten only when their text changes.
//! A domain the compiler rejects fails the build with the front end's diagnostic.

use std::path::{Path, PathBuf};

fn write_if_changed(path: &Path, text: &str) {
    if std::fs::read_to_string(path).ok().as_deref() != Some(text) {
        std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}

fn main() {
    let manifest =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let domains = manifest.join("../domains");
    println!("cargo:rerun-if-changed={}", domains.display());
    println!(
        "cargo:rerun-if-changed={}",
        manifest.join("../compiler/src").display()
    );
    let mut files: Vec<PathBuf> = std::fs::read_dir(&domains)
        .unwrap_or_else(|e| panic!("{}: {e}", domains.display()))
        .map(|e| e.expect("readable directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "pddl"))
        .collect();
    files.sort();
    let mut compiled = Vec::new();
    for path in &files {
        println!("cargo:rerun-if-changed={}", path.display());
        let origin = format!(
            "domains/{}",
            path.file_name()
                .and_then(|s| s.to_str())
                .expect("UTF-8 file name")
        );
        let text = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let domain = gasp_compiler::Source::from_bytes(origin.clone(), text)
            .and_then(|s| gasp_compiler::load_domain(&s));
        let domain = match domain {
            Ok(d) => d,
            Err(e) => {
                let mut report = String::new();
                let handler = miette::GraphicalReportHandler::new_themed(
                    miette::GraphicalTheme::unicode_nocolor(),
                );
                let _ = handler.render_report(&mut report, &e);
                eprintln!(
                    "error: {}:{}: {}\n{report}",
                    e.source.name(),
                    e.location(),
                    e.kind
                );
                std::process::exit(1);
            }
        };
        let module = gasp_compiler::codegen::module_name(&origin);
        write_if_changed(
            &out.join(format!("{module}.rs")),
            &gasp_compiler::codegen::compile_domain(&domain, &origin),
        );
        compiled.push((origin, domain));
    }
    let listed: Vec<(&str, &gasp_compiler::Domain)> =
        compiled.iter().map(|(o, d)| (o.as_str(), d)).collect();
    match gasp_compiler::codegen::registry(&listed) {
        Ok(registry) => write_if_changed(&out.join("registry.rs"), &registry),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
