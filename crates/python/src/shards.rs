//! Shards from Python (`submerge._shards`: Dask, Ray, submitit, any
//! `concurrent.futures.Executor`): a request as JSON text (small and picklable: paths and
//! options), one shard of it computed into its partial file, and the partials merged.

use std::path::PathBuf;

use pyo3::prelude::*;
use submerge_core::partials::{Merged, Request, merge, run_shard as shard_of};
use submerge_core::run::RunFiles;
use submerge_core::shards::Shard;
use submerge_core::vpr_eval::VprEvalFiles;
use submerge_report::build::{EvaluatedReport, ReportOptions, report_files};
use submerge_report::plot::Dpi;

use crate::call;
use crate::error::{invalid, parse, to_py};
use crate::evaluate::{GtKeywords, NativeEvaluation, evaluate_options};
use crate::vpr_eval::{NativeVprEval, vpr_options};

/// The request of `vpr_eval` on files, as JSON: database and queries (with positions, or
/// a ground-truth matrix `gt` and `gt_soft` in `layout`), or a sequence against itself
/// (`slam`, `gt`, `descriptors`).
#[pyfunction]
#[pyo3(signature = (database, queries, positions, db_positions, query_positions, radius,
    recall_values, slam, gt, gt_soft, layout, descriptors, gt_format, gt_times, slam_time_unit, mode,
    thresholds, k, at, exclude_window, eps_dist, eps_rot, metric))]
#[allow(clippy::too_many_arguments)]
pub fn vpr_eval_request(
    database: Vec<(String, PathBuf)>,
    queries: Vec<PathBuf>,
    positions: Option<PathBuf>,
    db_positions: Option<PathBuf>,
    query_positions: Option<PathBuf>,
    radius: Option<f64>,
    recall_values: Vec<usize>,
    slam: Option<PathBuf>,
    gt: Option<PathBuf>,
    gt_soft: Option<PathBuf>,
    layout: &str,
    descriptors: Vec<(String, PathBuf)>,
    gt_format: Option<&str>,
    gt_times: Option<PathBuf>,
    slam_time_unit: Option<&str>,
    mode: &str,
    thresholds: &str,
    k: Vec<usize>,
    at: Option<f64>,
    exclude_window: f64,
    eps_dist: f64,
    eps_rot: f64,
    metric: &str,
) -> PyResult<String> {
    let options = vpr_options(
        (mode, thresholds, metric),
        (k, recall_values, at, radius),
        (exclude_window, eps_dist, eps_rot),
    )?;
    let mut files = VprEvalFiles::default();
    files.database = database;
    files.queries = queries;
    files.positions = positions;
    files.db_positions = db_positions;
    files.query_positions = query_positions;
    files.slam = slam;
    files.gt = gt.unwrap_or_default();
    files.gt_soft = gt_soft;
    files.layout = parse("layout", layout)?;
    files.descriptors = descriptors;
    files.gt_format = gt_format.map(|f| parse("gt_format", f)).transpose()?;
    files.gt_times = gt_times;
    files.slam_time_unit = slam_time_unit
        .map(|u| parse("slam_time_unit", u))
        .transpose()?;
    let files = Box::new(files);
    json(&Request::VprEval { files, options })
}

/// The request of `evaluate` on files, as JSON.
#[pyfunction]
#[pyo3(signature = (slam, gt, descriptors, rules, metric, eps_dist, eps_rot, gt_format,
    gt_times, t_max_diff, gt_max_gap, frame_times, slam_time_unit, screening, slam_merges,
    slam_log))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_request(
    slam: PathBuf,
    gt: PathBuf,
    descriptors: Vec<(String, PathBuf)>,
    rules: Option<Vec<String>>,
    metric: &str,
    eps_dist: f64,
    eps_rot: f64,
    gt_format: Option<&str>,
    gt_times: Option<PathBuf>,
    t_max_diff: f64,
    gt_max_gap: f64,
    frame_times: Option<PathBuf>,
    slam_time_unit: Option<&str>,
    screening: &str,
    slam_merges: Option<PathBuf>,
    slam_log: Option<PathBuf>,
) -> PyResult<String> {
    let keywords = GtKeywords {
        eps_dist,
        eps_rot,
        t_max_diff,
        gt_max_gap,
    };
    let choices = (rules, metric, screening);
    let options = evaluate_options(choices, &keywords, !descriptors.is_empty())?;
    let mut files = RunFiles::new(slam, Some(gt));
    files.slam_time_unit = slam_time_unit
        .map(|u| parse("slam_time_unit", u))
        .transpose()?;
    files.gt_format = gt_format.map(|f| parse("gt_format", f)).transpose()?;
    files.gt_times = gt_times;
    files.descriptors = descriptors;
    files.frame_times = frame_times;
    files.slam_merges = slam_merges;
    files.slam_log = slam_log;
    json(&Request::Evaluate { files, options })
}

fn json(request: &Request) -> PyResult<String> {
    serde_json::to_string(request).map_err(|e| invalid(format!("the request: {e}")))
}

/// Computes shard `index` of `count` of the JSON `request` into the file `partial`, on
/// `threads` threads (default: every core).
#[pyfunction]
#[pyo3(signature = (request, index, count, partial, threads))]
pub fn run_shard(
    py: Python<'_>,
    request: &str,
    index: usize,
    count: usize,
    partial: PathBuf,
    threads: Option<usize>,
) -> PyResult<()> {
    let request: Request =
        serde_json::from_str(request).map_err(|e| invalid(format!("the request: {e}")))?;
    let shard = Shard::new(index, count).map_err(to_py)?;
    // A pool of its own, never rayon's global one: a worker forked from a process whose
    // global pool had started (`ProcessPoolExecutor` under `fork`) has none that works.
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    call::run(py, Some(threads.unwrap_or(cores)), false, move |p| {
        shard_of(request, shard, p)?.write(&partial)
    })
}

/// Merges the partial files of every shard of a `vpr_eval` request.
#[pyfunction]
#[pyo3(signature = (partials, threads, progress))]
pub fn merge_vpr_eval(
    py: Python<'_>,
    partials: Vec<PathBuf>,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<NativeVprEval> {
    match call::run(py, threads, progress, move |p| merge(&partials, p))? {
        Merged::VprEval(report) => Ok(NativeVprEval::from_report(report)),
        _ => Err(invalid("these are not partials of vpr_eval")),
    }
}

/// Merges the partial files of every shard of an `evaluate` request.
#[pyfunction]
#[pyo3(signature = (partials, threads, progress))]
pub fn merge_evaluate(
    py: Python<'_>,
    partials: Vec<PathBuf>,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<NativeEvaluation> {
    match call::run(py, threads, progress, move |p| merge(&partials, p))? {
        Merged::Evaluate(result) => Ok(NativeEvaluation::from_result(*result)),
        _ => Err(invalid("these are not partials of evaluate")),
    }
}

/// `report`: every dataset of `config` evaluated and written into `out`; returns the
/// warnings.
#[pyfunction]
#[pyo3(signature = (config, out, title, dpi, threads, progress))]
pub fn report(
    py: Python<'_>,
    config: PathBuf,
    out: PathBuf,
    title: String,
    dpi: i64,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Vec<String>> {
    let dpi = Dpi::from_i64(dpi).map_err(to_py)?;
    call::run(py, threads, progress, move |p| {
        let mut options = ReportOptions::new(&title);
        options.dpi = dpi;
        Ok(report_files(&config, &out, &options, p)?.warnings)
    })
}

/// The request of `report`, as JSON.
#[pyfunction]
pub fn report_request(config: PathBuf, title: String) -> PyResult<String> {
    json(&submerge_report::build::report_request(&config, &title).map_err(to_py)?)
}

/// Merges the partial files of every shard of a `report` request into the folder `out`;
/// returns the warnings.
#[pyfunction]
#[pyo3(signature = (partials, out, dpi, threads, progress))]
pub fn merge_report(
    py: Python<'_>,
    partials: Vec<PathBuf>,
    out: PathBuf,
    dpi: i64,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Vec<String>> {
    let dpi = Dpi::from_i64(dpi).map_err(to_py)?;
    call::run(py, threads, progress, move |p| match merge(&partials, p)? {
        Merged::Report {
            experiments,
            evaluated,
            warnings,
            title,
        } => {
            let report = EvaluatedReport::new(&experiments, evaluated, warnings);
            let mut options = ReportOptions::new(&title);
            options.dpi = dpi;
            report.write(&out, &options, p)?;
            Ok(report.warnings.clone())
        }
        _ => Err(submerge_core::Error::Mismatch(
            "these are not partials of report".into(),
        )),
    })
}
