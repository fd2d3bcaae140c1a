//! Plans: writing them in the IPC format and checking them against the lifted domain.

mod validate;

pub use validate::{read_plan, validate, Failure, Step, Validation};

use crate::task::{ActionId, Task};

/// IPC plan text: one `(action arg ...)` a line, lower case, then `; cost = N (unit cost)`.
pub fn format_plan(task: &Task, plan: &[ActionId]) -> String {
    let mut out = String::new();
    for &a in plan {
        out.push_str(&task.action_text(a));
        out.push('\n');
    }
    out.push_str(&format!("; cost = {} (unit cost)\n", plan.len()));
    out
}
