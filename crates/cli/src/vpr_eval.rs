//! `submerge vpr-eval`: flags into one [`vpr_eval_files`] call, its report into the table,
//! JSON and the precision-recall figure.

use anyhow::Result;
use std::path::Path;
use submerge_core::atomic::Outputs;
use submerge_core::distances::Kernel;
use submerge_report::prelude::*;
use submerge_report::vpr_eval::check_plot_path;

use submerge_core::partials::Request;
use submerge_core::vpr_eval::{VprEvalFiles, VprEvalOptions, VprEvalReport, vpr_eval_files};
use submerge_report::plot::Dpi;

use super::evaluate::write_shard;

use super::args::pairs;
use super::args::{Flags, VprEvalArgs};
use super::progress::Bar;

/// Runs `vpr-eval`.
pub fn run(a: &VprEvalArgs, flags: &Flags) -> Result<()> {
    let mut options = VprEvalOptions::default();
    options.mode = a.mode;
    options.thresholds = a.thresholds;
    options.k = a.k.clone();
    options.at = a.at;
    options.exclude_window = a.exclude_window;
    options.adjacency.eps_dist = a.eps_dist;
    options.adjacency.eps_rot_deg = a.eps_rot;
    options.metric = a.metric;
    options.recall_values = a.recall_values.clone();
    options.radius = a.radius;
    if let Some(p) = &a.plot {
        check_plot_path(p)?;
    }
    if a.predictions.is_some() && a.positions.is_none() && a.db_positions.is_none() {
        anyhow::bail!(
            "--predictions: predictions are written for --database and --queries with --positions (or --db-positions and --query-positions)"
        );
    }
    let mut files = VprEvalFiles::default();
    files.gt = a.gt.clone().unwrap_or_default();
    files.positions = a.positions.clone();
    files.db_positions = a.db_positions.clone();
    files.query_positions = a.query_positions.clone();
    files.gt_soft = a.gt_soft.clone();
    files.similarity = pairs(&a.similarity);
    files.layout = a.layout;
    files.distance = a.distance;
    files.database = pairs(&a.database);
    files.queries = a.queries.clone();
    files.slam = a.slam.clone();
    files.slam_time_unit = a.slam_time_unit;
    files.descriptors = pairs(&a.descriptors);
    files.gt_format = a.gt_format;
    files.gt_times = a.gt_times.clone();
    files.query_slam = a.query_slam.clone();
    files.query_gt = a.query_gt.clone();
    files.query_descriptors = a.query_descriptors.clone();
    let started = std::time::Instant::now();
    let bar = Bar::new();
    if let (Some(shard), Some(partial)) = (a.shard.shard, &a.shard.partial) {
        if a.json.is_some() || a.plot.is_some() || a.predictions.is_some() {
            anyhow::bail!(
                "--json, --plot, --predictions: a shard writes only its --partial; give them to `submerge merge`"
            );
        }
        let files = Box::new(files);
        let request = Request::VprEval { files, options };
        let timings = (a.compute.timings.as_deref(), started);
        return write_shard(request, shard, partial, &bar, flags, timings);
    }
    let report = vpr_eval_files(&files, &options, &bar)?;
    bar.print_warnings(flags);
    let outputs = (
        a.json.as_deref(),
        a.plot.as_deref(),
        a.predictions.as_deref(),
    );
    write_report(&report, outputs, a.figures.dpi)?;
    if let Some(path) = &a.compute.timings {
        // (vpr-eval's products are f64 whatever --screening says; with positions f32 in
        // one fixed order)
        let kernel = match report
            .methods
            .first()
            .is_some_and(|(_, r)| r.benchmark.is_some())
        {
            true => Kernel::F32,
            false => Kernel::F64,
        };
        bar.write_timings(path, started, Some(kernel))?;
    }
    Ok(())
}

/// Writes a report's table, JSON, figure and predictions (as `vpr-eval` and `merge` write
/// them): every output complete before any lands, so that a failing one leaves none.
pub fn write_report(
    report: &VprEvalReport,
    (json, plot, predictions): (Option<&Path>, Option<&Path>, Option<&Path>),
    dpi: Dpi,
) -> Result<()> {
    print!("{}", report.table());
    let mut out = Outputs::new();
    if let Some(path) = json {
        report.stage_json(&mut out, path)?;
    }
    if let Some(path) = plot {
        report.stage_plot(&mut out, path, dpi)?;
    }
    if let Some(path) = predictions {
        report.stage_predictions(&mut out, path)?;
    }
    out.commit()?;
    Ok(())
}
