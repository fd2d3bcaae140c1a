//! Fuzzes problem loading, grounding and a bounded breadth-first search for the fixed
//! droneworld_scan domain.
#![no_main]

use std::sync::{Arc, OnceLock};
use std::time::Duration;

use libfuzzer_sys::fuzz_target;

use gasp_compiler::{Domain, Error, Source};
use gasp_runtime::budget::Budget;
use gasp_runtime::search::{bfs, BfsConfig, Limits};
use gasp_runtime::Task;

const DOMAIN: &str = include_str!("../../domains/droneworld_scan.pddl");

/// Problems with more objects than this are only loaded, not grounded.
const MAX_OBJECTS: usize = 200;

fn domain() -> &'static Domain {
    static DOMAIN_CELL: OnceLock<Domain> = OnceLock::new();
    DOMAIN_CELL.get_or_init(|| {
        let source: Arc<Source> = Source::new("droneworld_scan.pddl", DOMAIN);
        gasp_compiler::load_domain(&source).expect("the embedded domain loads")
    })
}

fn touch(err: &Error) {
    let location = err.location();
    let snippet = err.snippet();
    let text = format!("{}", err.kind);
    std::hint::black_box((location, snippet, text));
}

fuzz_target!(|data: &[u8]| {
    let domain = domain();
    let source = match Source::from_bytes("fuzz-problem.pddl", data.to_vec()) {
        Ok(source) => source,
        Err(err) => {
            touch(&err);
            return;
        }
    };
    let problem = match gasp_compiler::load_problem(domain, &source) {
        Ok(problem) => problem,
        Err(err) => {
            touch(&err);
            return;
        }
    };
    if problem.objects.len() > MAX_OBJECTS {
        return;
    }
    let budget = Budget::starting_now(Some(Duration::from_secs(1)), None);
    let Ok(task) = Task::ground_within(domain, &problem, &budget) else {
        return;
    };
    let config = BfsConfig {
        limits: Limits {
            max_expansions: Some(1000),
            ..Limits::default()
        },
        exhaust: false,
    };
    std::hint::black_box(bfs(&task, &config));
});
