//! `submerge merge`: the partials of every shard into what the unsharded command writes.

use anyhow::{Result, bail};
use submerge_core::partials::{Merged, merge};
use submerge_report::build::EvaluatedReport;
use submerge_report::vpr_eval::check_plot_path;

use super::args::{Flags, MergeArgs};
use super::evaluate::write_evaluation;
use super::progress::Bar;
use super::report::write_evaluated;
use super::vpr_eval::write_report;

/// Runs `merge`.
pub fn run(a: &MergeArgs, flags: &Flags) -> Result<()> {
    if let Some(p) = &a.plot {
        check_plot_path(p)?;
    }
    let started = std::time::Instant::now();
    let bar = Bar::new();
    let merged = merge(&a.partials, &bar)?;
    bar.print_warnings(flags);
    match merged {
        Merged::Evaluate(result) => {
            if a.plot.is_some() || a.predictions.is_some() {
                bail!(
                    "--plot and --predictions are vpr-eval's outputs: these are partials of evaluate"
                );
            }
            write_evaluation(&result, a.json.as_deref(), a.out.as_deref())?;
        }
        Merged::VprEval(report) => {
            if a.out.is_some() {
                bail!(
                    "--out is evaluate's output folder: these are partials of vpr-eval (give --json, --plot, --predictions)"
                );
            }
            let outputs = (
                a.json.as_deref(),
                a.plot.as_deref(),
                a.predictions.as_deref(),
            );
            write_report(&report, outputs, a.figures.dpi)?;
        }
        Merged::Report {
            experiments,
            evaluated,
            warnings,
            title,
        } => {
            let report = EvaluatedReport::new(&experiments, evaluated, warnings);
            let Some(out) = &a.out else {
                bail!("--out DIR: where the report goes (these are partials of report)");
            };
            if a.json.is_some() || a.plot.is_some() || a.predictions.is_some() {
                bail!("--json, --plot and --predictions are not report's outputs: give --out DIR");
            }
            write_evaluated(&report, &title, out, a.figures.dpi, &bar)?;
        }
    }
    if let Some(path) = &a.timings {
        bar.write_timings(path, started, None)?;
    }
    Ok(())
}
