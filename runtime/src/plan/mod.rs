//! Plans: writing them in the IPC format and checking them against the lifted domain.

mod validate;

pub use validate::{read_plan, validate, Failure, Step, Validation};

/// IPC plan text: one `(action arg ...)` a line, lower case, then `; cost = N (unit cost)`.
pub fn format_plan<S: AsRef<str>>(steps: &[S]) -> String {
    let mut out = String::new();
    for step in steps {
        out.push_str(step.as_ref());
        out.push('\n');
    }
    out.push_str(&format!("; cost = {} (unit cost)\n", steps.len()));
    out
}
