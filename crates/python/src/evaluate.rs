//! `submerge.evaluate`: one [`evaluate_inputs`] call on paths or arrays, and its results
//! as NumPy arrays and the `--json` document.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use submerge_core::evaluate::{EvaluateOptions, FileEvaluation, default_rules, evaluate_inputs};
use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
use submerge_core::input::slam_log::read_slam_log;
use submerge_core::rules::Rule;
use submerge_core::run::RunInputs;
use submerge_core::sweep::PRECISION_KEYS;
use submerge_report::json::threshold_json;
use submerge_report::prelude::*;

use crate::call;
use crate::convert;
use crate::error::{invalid, keyword, parse, to_py};

/// The ground-truth keywords shared by `evaluate`, `join` and `vpr_eval`.
pub struct GtKeywords {
    pub eps_dist: f64,
    pub eps_rot: f64,
    pub t_max_diff: f64,
    pub gt_max_gap: f64,
}

impl GtKeywords {
    pub fn params(&self) -> (AdjacencyParams, AssociationParams) {
        (
            AdjacencyParams::new(self.eps_dist, self.eps_rot),
            AssociationParams::new(self.gt_max_gap, self.t_max_diff),
        )
    }
}

/// The inputs of a run from Python values (each a path or arrays).
#[allow(clippy::too_many_arguments)]
pub fn run_inputs(
    slam: &Bound<'_, PyAny>,
    gt: Option<&Bound<'_, PyAny>>,
    descriptors: &Bound<'_, PyList>,
    gt_format: Option<&str>,
    gt_times: Option<std::path::PathBuf>,
    frame_times: Option<&Bound<'_, PyAny>>,
    slam_time_unit: Option<&str>,
) -> PyResult<RunInputs> {
    let unit = slam_time_unit
        .map(|u| parse("slam_time_unit", u))
        .transpose()?;
    let format = gt_format.map(|f| parse("gt_format", f)).transpose()?;
    let (label, trajectory) = convert::trajectory(slam, unit)?;
    let mut inputs = RunInputs::new(label, trajectory);
    if let Some(gt) = gt {
        inputs.gt = Some(convert::ground_truth(
            "gt",
            gt,
            format,
            gt_times.as_deref(),
        )?);
    }
    for item in descriptors.iter() {
        let (name, value): (String, Bound<'_, PyAny>) = item.extract()?;
        let file = convert::descriptors(&name, &value)?;
        inputs.descriptors.push((name, file));
    }
    if let Some(f) = frame_times {
        inputs.frame_times = Some(convert::frame_times(f)?);
    }
    Ok(inputs)
}

/// One curve: rule, descriptor, AUC, points (threshold, coverage, precision).
type Curve<'py> = (String, Option<String>, f64, Bound<'py, PyArray2<f64>>);

/// The result of `evaluate`, as the Python `Evaluation` reads it.
#[pyclass(module = "submerge._native", frozen)]
pub struct NativeEvaluation {
    result: FileEvaluation,
    json: String,
}

#[pymethods]
impl NativeEvaluation {
    /// The `--json` document, as text.
    fn json(&self) -> &str {
        &self.json
    }

    /// The table `evaluate` prints.
    fn table(&self) -> String {
        self.result.table()
    }

    /// The SLAM system's own merging and its log's counts as the JSON document has them
    /// (`{"slam_merging": ..., "slam_log": ...}`, each `null` when not given).
    fn slam_json(&self) -> String {
        let ev = &self.result;
        let merging = ev
            .evaluation
            .slam_merging
            .map(submerge_report::json::SlamMergingJson::from);
        let log = ev.run.slam_log.as_ref().map(|l| l.counts);
        serde_json::json!({"slam_merging": merging, "slam_log": log}).to_string()
    }

    /// The warnings of reading the run.
    fn warnings(&self) -> Vec<String> {
        self.result.run.warnings.clone()
    }

    /// `S_time` in seconds (M x M).
    fn s_time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.result
            .evaluation
            .s_time
            .mapv(|t| t.seconds())
            .into_pyarray(py)
    }

    /// The names of the descriptors, in order.
    fn descriptor_names(&self) -> Vec<String> {
        let s = &self.result.evaluation.s_vpr;
        s.iter().map(|(n, _)| n.clone()).collect()
    }

    /// `S_vpr` of descriptor `name` (M x M).
    fn s_vpr<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = self.result.evaluation.vpr_distances(name);
        let d = d.ok_or_else(|| invalid(format!("no descriptors named {name:?}")))?;
        Ok(d.clone().into_pyarray(py))
    }

    /// The frame pair behind every `S_vpr` entry of `name`, as timestamps in seconds
    /// (M x M x 2; NaN on the diagonal).
    fn s_vpr_frames<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let e = &self.result.evaluation;
        let (_, v) = e
            .s_vpr
            .iter()
            .find(|(n, _)| n == name)
            .ok_or_else(|| invalid(format!("no descriptors named {name:?}")))?;
        let times = &self.result.run.timestamps;
        let m = v.pairs.nrows();
        let mut out = numpy::ndarray::Array3::<f64>::from_elem((m, m, 2), f64::NAN);
        for ((i, j), p) in v.pairs.indexed_iter() {
            if let Some(p) = p {
                out[[i, j, 0]] = times[p.first].seconds();
                out[[i, j, 1]] = times[p.second].seconds();
            }
        }
        Ok(out.into_pyarray(py).into_any())
    }

    /// `A_gt` (M x M, boolean).
    fn a_gt<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        self.result.evaluation.a_gt.clone().into_pyarray(py)
    }

    /// The SLAM ids of the submaps, in index order.
    fn submap_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.result.evaluation.submaps.ids.clone().into_pyarray(py)
    }

    /// `w_j` of each submap.
    fn submap_frames<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        self.result
            .evaluation
            .submaps
            .weights
            .clone()
            .into_pyarray(py)
    }

    /// Every curve: `(rule, descriptor, auc, points)` with `points` K x 3 (threshold,
    /// coverage, precision; a threshold of `-inf` for the always-present state).
    fn curves<'py>(&self, py: Python<'py>) -> Vec<Curve<'py>> {
        let results = &self.result.evaluation.results;
        results
            .iter()
            .map(|r| {
                let points = &r.curve.points;
                let mut a = Array2::<f64>::zeros((points.len(), 3));
                for (k, p) in points.iter().enumerate() {
                    a[[k, 0]] = p.threshold;
                    a[[k, 1]] = p.coverage;
                    a[[k, 2]] = p.precision;
                }
                let name = r.rule.to_string();
                (name, r.descriptor.clone(), r.auc, a.into_pyarray(py))
            })
            .collect()
    }

    /// Every curve's operating points: `(least precision's JSON key, coverage, threshold)`
    /// for 1, 0.95 and 0.9, the threshold `None` for `-inf`.
    fn operating_points(&self) -> Vec<Vec<(&'static str, f64, Option<f64>)>> {
        let results = &self.result.evaluation.results;
        results
            .iter()
            .map(|r| {
                let points = r.curve.operating_points();
                PRECISION_KEYS
                    .iter()
                    .zip(points)
                    .map(|(key, p)| (*key, p.coverage, threshold_json(p.threshold)))
                    .collect()
            })
            .collect()
    }

    /// Writes `results.json` and one CSV per curve into `dir`, as `evaluate --out`.
    fn write_dir(&self, dir: std::path::PathBuf) -> PyResult<()> {
        self.result.write_dir_with(&dir, &self.json).map_err(to_py)
    }
}

/// The options of `evaluate` from its keywords (`rules`, `metric`, `screening`), checked.
pub fn evaluate_options(
    (rules, metric, screening): (Option<Vec<String>>, &str, &str),
    keywords: &GtKeywords,
    with_descriptors: bool,
) -> PyResult<EvaluateOptions> {
    let mut options = EvaluateOptions::default();
    options.rules = match rules {
        Some(r) => Rule::parse_list(&r.join(",")).map_err(|e| keyword("rules", e))?,
        None => default_rules(with_descriptors),
    };
    options.metric = parse("metric", metric)?;
    options.screening = parse("screening", screening)?;
    (options.adjacency, options.association) = keywords.params();
    options.validate().map_err(to_py)?;
    Ok(options)
}

impl NativeEvaluation {
    /// The Python view of an evaluation (its descriptors let go: the results need none).
    pub fn from_result(mut result: FileEvaluation) -> Self {
        result.run.descriptors.clear();
        let json = result.json();
        NativeEvaluation { result, json }
    }
}

/// `evaluate` on paths or arrays (see `submerge.evaluate`).
#[pyfunction]
#[pyo3(signature = (slam, gt, descriptors, rules, metric, eps_dist, eps_rot, gt_format,
    gt_times, t_max_diff, gt_max_gap, frame_times, slam_time_unit, screening, threads,
    progress, slam_merges, slam_log))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    py: Python<'_>,
    slam: &Bound<'_, PyAny>,
    gt: &Bound<'_, PyAny>,
    descriptors: &Bound<'_, PyList>,
    rules: Option<Vec<String>>,
    metric: &str,
    eps_dist: f64,
    eps_rot: f64,
    gt_format: Option<&str>,
    gt_times: Option<std::path::PathBuf>,
    t_max_diff: f64,
    gt_max_gap: f64,
    frame_times: Option<&Bound<'_, PyAny>>,
    slam_time_unit: Option<&str>,
    screening: &str,
    threads: Option<usize>,
    progress: bool,
    slam_merges: Option<&Bound<'_, PyAny>>,
    slam_log: Option<std::path::PathBuf>,
) -> PyResult<NativeEvaluation> {
    call::guard(|| {
        let keywords = GtKeywords {
            eps_dist,
            eps_rot,
            t_max_diff,
            gt_max_gap,
        };
        let choices = (rules, metric, screening);
        let options = evaluate_options(choices, &keywords, !descriptors.is_empty())?;
        let mut inputs = run_inputs(
            slam,
            Some(gt),
            descriptors,
            gt_format,
            gt_times,
            frame_times,
            slam_time_unit,
        )?;
        inputs.slam_merges = slam_merges.map(convert::slam_merges).transpose()?;
        inputs.slam_log = slam_log
            .map(|p| read_slam_log(&p))
            .transpose()
            .map_err(to_py)?;
        let result = call::run(py, threads, progress, move |p| {
            evaluate_inputs(inputs, &options, p)
        })?;
        Ok(NativeEvaluation::from_result(result))
    })
}
