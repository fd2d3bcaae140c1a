//! `gasp validate`: replay a plan, report the first failing step or unmet goal.

use gasp_runtime::plan::{read_plan, validate, Failure};

use super::CommandOutcome;
use crate::cli::ValidateArgs;
use crate::error::{render, CliError};
use crate::files;

pub fn run(args: ValidateArgs) -> Result<CommandOutcome, CliError> {
    let domain = files::load_domain(&args.domain)?;
    let problem = files::load_problem(&domain, &args.problem)?;
    let source = files::read_source(&args.plan)?;
    let steps = match read_plan(&domain, &problem, &source) {
        Ok(steps) => steps,
        Err(e)
            if matches!(
                e.kind,
                gasp_compiler::ErrorKind::Syntax { .. }
                    | gasp_compiler::ErrorKind::TooDeep { .. }
                    | gasp_compiler::ErrorKind::NotUtf8 { .. }
            ) =>
        {
            return Err(e.into())
        }
        Err(e) => {
            eprintln!(
                "invalid plan: {}:{}: {}",
                e.source.name(),
                e.location(),
                e.kind
            );
            eprint!("{}", render(&e));
            return Ok(CommandOutcome::Failure);
        }
    };
    let result = validate(&domain, &problem, &steps);
    match &result.failure {
        None => {
            println!("valid plan: {} steps reach the goal", result.steps);
            Ok(CommandOutcome::Success)
        }
        Some(Failure::Precondition {
            step,
            action,
            literal,
            span,
        }) => {
            let loc = source.location(span.start);
            println!(
                "invalid plan: step {step} {action} is not applicable: {literal} does not hold"
            );
            let diagnostic =
                miette::MietteDiagnostic::new(format!("step {step} is not applicable"))
                    .with_code("gasp::plan_precondition")
                    .with_label(miette::LabeledSpan::at(
                        span.start..span.end,
                        format!("precondition {literal} does not hold"),
                    ));
            let report = miette::Report::new(diagnostic).with_source_code(
                miette::NamedSource::new(source.name(), source.text().to_string()),
            );
            eprintln!(
                "error: {}:{loc}: step {step} {action}: precondition {literal} does not hold",
                source.name()
            );
            eprint!("{}", render(report.as_ref()));
            Ok(CommandOutcome::Failure)
        }
        Some(Failure::Goal { unsatisfied }) => {
            println!(
                "invalid plan: all {} steps apply but the goal does not hold: {} unsatisfied",
                result.steps,
                unsatisfied.join(" ")
            );
            Ok(CommandOutcome::Failure)
        }
    }
}
