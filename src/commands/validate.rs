//! `gasp validate`: replay a plan, report the first failing step or unmet goal.
//!
//! An invalid plan prints one `invalid plan: ...` line on standard output and, on standard
//! error, `error: PLAN:LINE:COL: ...` with the plan line rendered; exit code 1. Names and
//! literals are quoted as excerpts, and at most [`MAX_LISTED`] unsatisfied goal literals.

use gasp_compiler::{excerpt, ErrorKind, Span};
use gasp_runtime::plan::{read_plan, validate, Failure};

use super::CommandOutcome;
use crate::cli::ValidateArgs;
use gasp::Error;
use gasp_runtime::budget::Budget;

use crate::report::render;
use gasp::files;

/// Most unsatisfied goal literals an invalid-plan message lists.
const MAX_LISTED: usize = 10;

pub fn run(args: ValidateArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let domain = files::load_domain(&args.domain, &budget)?;
    let problem = files::load_problem(&domain, &args.problem, &budget)?;
    let source = files::read_source(&args.plan, &budget)?;
    let invalid = |headline: String, span: Span, label: String| {
        crate::report::print(&format!("invalid plan: {headline}\n"))?;
        eprintln!(
            "error: {}:{}: {headline}",
            source.name(),
            source.location(span.start())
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
        Err(e)
            if matches!(
                e.kind,
                ErrorKind::Syntax { .. }
                    | ErrorKind::TooDeep { .. }
                    | ErrorKind::InvalidName { .. }
            ) =>
        {
            return Err(e.into())
        }
        Err(e) => return invalid(e.kind.to_string(), e.span, e.label),
    };
    let result = validate(&domain, &problem, &steps);
    match result.failure {
        None => {
            crate::report::print(&format!(
                "valid plan: {} step(s) reach the goal\n",
                result.steps
            ))?;
            Ok(CommandOutcome::Success)
        }
        Some(Failure::Precondition {
            step,
            action,
            literal,
            span,
        }) => invalid(
            format!(
                "step {step} {} is not applicable: {} does not hold",
                excerpt(&action),
                excerpt(&literal)
            ),
            span,
            format!("precondition {} does not hold", excerpt(&literal)),
        ),
        Some(Failure::Goal { unsatisfied }) => {
            let span = steps.last().map_or(Span::new(0, 0), |s| s.span);
            let mut listed: Vec<String> = unsatisfied
                .iter()
                .take(MAX_LISTED)
                .map(|l| excerpt(l).to_string())
                .collect();
            if unsatisfied.len() > MAX_LISTED {
                listed.push(format!("and {} more", unsatisfied.len() - MAX_LISTED));
            }
            invalid(
                format!(
                    "the goal does not hold after all {} step(s): {} unsatisfied",
                    result.steps,
                    listed.join(" ")
                ),
                span,
                "the plan ends here".to_string(),
            )
        }
    }
}
