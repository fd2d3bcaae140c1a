//! `gasp plot`: the figures of training runs, one per metric, written next to the runs; their
//! paths on standard output, one a line.

use gasp::plots::{self, Format, PlotConfig, XAxis};
use gasp::Error;
use gasp_runtime::budget::Budget;

use super::CommandOutcome;
use crate::cli::{PlotArgs, PlotFormatArg, PlotXArg};

pub fn run(args: PlotArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let config = PlotConfig {
        runs: args.runs,
        out: args.out,
        format: match args.format {
            PlotFormatArg::Svg => Format::Svg,
            PlotFormatArg::Png => Format::Png,
        },
        x: match args.x {
            PlotXArg::Iteration => XAxis::Iteration,
            PlotXArg::EnvSteps => XAxis::EnvSteps,
            PlotXArg::Seconds => XAxis::Seconds,
        },
    };
    let plotted = plots::plot(&config, &budget)?;
    for warning in &plotted.warnings {
        eprintln!("warning: {warning}");
    }
    let paths: String = plotted
        .written
        .iter()
        .map(|path| format!("{}\n", path.display()))
        .collect();
    crate::report::print(&paths)?;
    Ok(CommandOutcome::Success)
}
