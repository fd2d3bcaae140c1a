//! `gasp validate`: replay a plan, report the first failing step or unmet goal.
//!
//! An invalid plan prints one `invalid plan: ...` line on standard output and, on standard
//! error, `error: PLAN:LINE:COL: ...` with the plan line rendered; exit code 1.

use gasp_compiler::{ErrorKind, Span};
use gasp_runtime::plan::{read_plan, validate, Failure};

use super::CommandOutcome;
use crate::cli::ValidateArgs;
use crate::error::{render, CliError};
use crate::files;

pub fn run(args: ValidateArgs) -> Result<CommandOutcome, CliError> {
    let domain = files::load_domain(&args.domain)?;
    let problem = files::load_problem(&domain, &args.problem)?;
    let source = files::read_source(&args.plan)?;
    let invalid = |headline: String, span: Span, label: String| {
        println!("invalid plan: {headline}");
        eprintln!(
            "error: {}:{}: {headline}",
            source.name(),
            source.location(span.start)
        );
        let diagnostic = miette::MietteDiagnostic::new(headline)
            .with_code("gasp::invalid_plan")
            .with_label(source.label(span, label));
        let report = miette::Report::new(diagnostic).with_source_code(source.clone());
        eprint!("{}", render(report.as_ref()));
        Ok(CommandOutcome::Failure)
    };
    let steps = match read_plan(&domain, &problem, &source) {
        Ok(steps) => steps,
        Err(e) if matches!(e.kind, ErrorKind::Syntax { .. } | ErrorKind::TooDeep { .. }) => {
            return Err(e.into())
        }
        Err(e) => return invalid(e.kind.to_string(), e.span, e.label),
    };
    let result = validate(&domain, &problem, &steps);
    match result.failure {
        None => {
            println!("valid plan: {} step(s) reach the goal", result.steps);
            Ok(CommandOutcome::Success)
        }
        Some(Failure::Precondition {
            step,
            action,
            literal,
            span,
        }) => invalid(
            format!("step {step} {action} is not applicable: {literal} does not hold"),
            span,
            format!("precondition {literal} does not hold"),
        ),
        Some(Failure::Goal { unsatisfied }) => {
            let span = steps.last().map_or(Span::new(0, 0), |s| s.span);
            invalid(
                format!(
                    "the goal does not hold after all {} step(s): {} unsatisfied",
                    result.steps,
                    unsatisfied.join(" ")
                ),
                span,
                "the plan ends here".to_string(),
            )
        }
    }
}
