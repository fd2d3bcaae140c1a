//! `gasp inspect`: what a domain declares and, with a problem, what grounding makes of it.

use std::time::Instant;

use gasp_runtime::budget::Budget;
use gasp_runtime::compiled::{Instance, Storage};
use gasp_runtime::Task;
use serde_json::{json, Value};

use super::CommandOutcome;
use crate::cli::InspectArgs;
use gasp::files;
use gasp::phase::{in_phase, Phase};
use gasp::Error;

pub fn run(args: InspectArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let domain = files::load_domain(&args.domain, &budget)?;
    let static_preds = domain.static_predicates();
    let name_list = |pick: bool| -> Vec<String> {
        domain
            .predicates
            .iter()
            .zip(&static_preds)
            .filter(|(_, &s)| s == pick)
            .map(|(p, _)| format!("{}/{}", p.name, p.arity()))
            .collect()
    };
    let compiled = gasp::engine::compiled_match(&domain);
    let storage: Vec<String> = match &compiled {
        Ok(spec) => spec
            .predicates
            .iter()
            .map(|p| match p.storage {
                Storage::Static => format!("{}:static", p.name),
                Storage::Bits => format!("{}:bits", p.name),
                Storage::Group { fixed } => format!("{}:packed{fixed:?}", p.name),
            })
            .collect(),
        Err(_) => Vec::new(),
    };
    let mut summary = json!({
        "engine": if compiled.is_ok() { "compiled" } else { "interpreted" },
        "engine_fallback": compiled.as_ref().err(),
        "compiled_storage": storage,
        "domain": domain.name,
        "requirements": domain.requirements,
        "types": domain.types.len() - 1,
        "constants": domain.constants.len(),
        "predicates": domain.predicates.len(),
        "static_predicates": name_list(true),
        "fluent_predicates": name_list(false),
        "schemas": domain.schemas.iter().map(|s| format!("{}/{}", s.name, s.params.len())).collect::<Vec<_>>(),
    });
    if let Some(path) = &args.problem {
        let problem = files::load_problem(&domain, path, &budget)?;
        let t = Instant::now();
        let task = in_phase(Phase::Grounding, || {
            Task::ground_within(&domain, &problem, &budget)
        })?;
        let ground_s = t.elapsed().as_secs_f64();
        let extra = json!({
            "problem": problem.name,
            "objects": problem.objects.len(),
            "init_atoms": problem.init.len(),
            "goal_literals": problem.goal.len(),
            "static_atoms": task.static_atoms,
            "fluent_atoms": task.num_fluents(),
            "ground_actions": task.actions.len(),
            "state_bytes": task.state_words() * 8,
            "task_bytes": task.heap_bytes(),
            "goal_reachable_in_relaxation": !task.goal_unreachable,
            "ground_s": ground_s,
        });
        let compiled_instance = match &compiled {
            Ok(spec) => {
                let t = Instant::now();
                match Instance::new(spec, &domain, &problem) {
                    Ok(inst) => {
                        json!({ "compiled_state_bytes": inst.state_words() * 8, "instantiate_s": t.elapsed().as_secs_f64() })
                    }
                    Err(e) => json!({ "engine": "interpreted", "engine_fallback": e.to_string() }),
                }
            }
            Err(_) => json!({}),
        };
        if let (Value::Object(s), Value::Object(e)) = (&mut summary, compiled_instance) {
            s.extend(e);
        }
        if let (Value::Object(s), Value::Object(e)) = (&mut summary, extra) {
            s.extend(e);
        }
    }
    if args.json {
        crate::report::print(&format!("{summary}\n"))?;
    } else if let Value::Object(fields) = &summary {
        for (k, v) in fields
            .iter()
            .filter(|(_, v)| !v.is_null() && v.as_array().is_none_or(|a| !a.is_empty()))
        {
            let shown = match v {
                Value::Array(items) => items
                    .iter()
                    .map(|i| i.as_str().map_or(i.to_string(), str::to_string))
                    .collect::<Vec<_>>()
                    .join(" "),
                Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            crate::report::print(&format!(
                "{:<30} {}\n",
                format!("{}:", k.replace('_', " ")),
                shown
            ))?;
        }
    }
    Ok(CommandOutcome::Success)
}
