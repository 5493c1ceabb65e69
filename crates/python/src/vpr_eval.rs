//! `submerge.vpr_eval`: the three forms of `vpr-eval` as one [`vpr_eval_inputs`] call on
//! paths or arrays; its `--json` document and each method's curve as arrays.

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyList;
use submerge_core::ground_truth::AdjacencyParams;
use submerge_core::input::positions::{Positions, from_array, read_positions};
use submerge_core::vpr_eval::{
    BenchmarkPositions, Layout, MatrixGroundTruth, VprEvalInputs, VprEvalOptions, VprEvalReport,
    check_database_queries, read_similarity, similarity_of, vpr_eval_inputs,
};
use submerge_report::prelude::*;

use crate::call;
use crate::convert;
use crate::error::{parse, to_py};
use crate::evaluate::run_inputs;

/// The result of `vpr_eval`, as the Python layer reads it.
#[pyclass(module = "submerge._native", frozen)]
pub struct NativeVprEval {
    report: VprEvalReport,
    json: String,
}

#[pymethods]
impl NativeVprEval {
    /// The `--json` document, as text.
    fn json(&self) -> &str {
        &self.json
    }

    /// The table `vpr-eval` prints.
    fn table(&self) -> String {
        self.report.table()
    }

    /// Warnings for the user.
    fn warnings(&self) -> Vec<String> {
        self.report.warnings.clone()
    }

    /// Each method's `(name, points)`, points K x 3: threshold, precision, recall.
    fn curves<'py>(&self, py: Python<'py>) -> Vec<(String, Bound<'py, numpy::PyArray2<f64>>)> {
        let methods = &self.report.methods;
        methods
            .iter()
            .map(|(name, r)| {
                let mut a = Array2::<f64>::zeros((r.curve.len(), 3));
                for (k, p) in r.curve.iter().enumerate() {
                    a[[k, 0]] = p.threshold;
                    a[[k, 1]] = p.precision;
                    a[[k, 2]] = p.recall;
                }
                (name.clone(), a.into_pyarray(py))
            })
            .collect()
    }

    /// Each method's predictions (the benchmark form): `(name, predictions, distances,
    /// positives, first_positive_rank)`, the first two queries x K.
    #[allow(clippy::type_complexity)]
    fn predictions<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<
        Vec<(
            String,
            Bound<'py, numpy::PyArray2<i64>>,
            Bound<'py, numpy::PyArray2<f64>>,
            Bound<'py, numpy::PyArray1<i64>>,
            Bound<'py, numpy::PyArray1<i64>>,
        )>,
    > {
        let mut out = Vec::new();
        for (name, r) in &self.report.methods {
            let Some(b) = &r.benchmark else { continue };
            let p = &b.predictions;
            let shape = (p.positives.len(), p.k);
            let indices = Array2::from_shape_vec(shape, p.indices.clone()).expect("queries x k");
            let distances =
                Array2::from_shape_vec(shape, p.distances.clone()).expect("queries x k");
            out.push((
                name.clone(),
                indices.into_pyarray(py),
                distances.into_pyarray(py),
                p.positives.clone().into_pyarray(py),
                p.first_positive_rank.clone().into_pyarray(py),
            ));
        }
        Ok(out)
    }

    /// Writes the predictions `.npz`, as `vpr-eval --predictions`.
    fn write_predictions(&self, path: PathBuf) -> PyResult<()> {
        self.report.write_predictions(&path).map_err(to_py)
    }

    /// Writes the precision-recall figure (`.svg`, `.png` at `dpi`, or `.pdf`), as
    /// `vpr-eval --plot`.
    #[pyo3(signature = (path, dpi = 300))]
    fn write_plot(&self, path: PathBuf, dpi: i64) -> PyResult<()> {
        let dpi = submerge_report::plot::Dpi::from_i64(dpi).map_err(to_py)?;
        submerge_report::vpr_eval::check_plot_path(&path).map_err(to_py)?;
        self.report.write_plot(&path, dpi).map_err(to_py)
    }
}

/// The ground truth of the matrix forms: a path or a boolean array.
fn matrix_gt(label: &str, value: &Bound<'_, PyAny>, layout: Layout) -> PyResult<MatrixGroundTruth> {
    if let Ok(path) = value.extract::<PathBuf>() {
        return Ok(MatrixGroundTruth::File(path, layout));
    }
    let m = convert::bool_matrix(label, value)?;
    Ok(MatrixGroundTruth::Matrix(label.into(), m, layout))
}

/// The positions of one set of images: a path (`.npy`, text, a list of image paths) or an
/// `N x 1|2|3` float array.
fn positions_of(label: &str, value: &Bound<'_, PyAny>) -> PyResult<Positions> {
    if let Ok(path) = value.extract::<PathBuf>() {
        return read_positions(&path).map_err(to_py);
    }
    let a = value
        .extract::<numpy::PyReadonlyArray2<'_, f64>>()
        .map_err(|_| {
            crate::error::keyword(
                label,
                format!(
                    "expected a path or an N x 2 (or N x 3) float array, found {}",
                    convert::type_name(value)
                ),
            )
        })?;
    let a = a.as_array();
    let values: Vec<f64> = a.iter().copied().collect();
    from_array(a.shape(), &values, &format!("`{label}`")).map_err(to_py)
}

/// The benchmark form's ground truth: `positions` (an `.npz` path) or both sets.
fn benchmark_positions(
    positions: Option<PathBuf>,
    db_positions: Option<&Bound<'_, PyAny>>,
    query_positions: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<BenchmarkPositions>> {
    let db = db_positions
        .map(|v| positions_of("db_positions", v))
        .transpose()?;
    let queries = query_positions
        .map(|v| positions_of("query_positions", v))
        .transpose()?;
    BenchmarkPositions::from_parts(positions.as_deref(), db, queries).map_err(to_py)
}

/// The keywords of the sequence form.
pub struct SequenceKeywords<'a, 'py> {
    pub slam: Option<&'a Bound<'py, PyAny>>,
    pub descriptors: &'a Bound<'py, PyList>,
    pub gt_format: Option<&'a str>,
    pub gt_times: Option<PathBuf>,
    pub slam_time_unit: Option<&'a str>,
    pub query_slam: Option<&'a Bound<'py, PyAny>>,
    pub query_gt: Option<&'a Bound<'py, PyAny>>,
    pub query_descriptors: &'a Bound<'py, PyList>,
}

/// The sequence form's inputs, when `slam` is given.
fn sequence(
    s: &SequenceKeywords<'_, '_>,
    gt: Option<&Bound<'_, PyAny>>,
) -> PyResult<
    Option<(
        submerge_core::run::RunInputs,
        Option<submerge_core::run::RunInputs>,
    )>,
> {
    let Some(slam) = s.slam else {
        return Ok(None);
    };
    // Missing ground truths and mismatched method counts are the library's to refuse.
    let run = run_inputs(
        slam,
        gt,
        s.descriptors,
        s.gt_format,
        s.gt_times.clone(),
        None,
        s.slam_time_unit,
    )?;
    let Some(query_slam) = s.query_slam else {
        return Ok(Some((run, None)));
    };
    // Each query descriptor set takes its method's name (extra ones a name of their own).
    let pairs = PyList::empty(s.descriptors.py());
    for (k, value) in s.query_descriptors.iter().enumerate() {
        let name = run
            .descriptors
            .get(k)
            .map_or(format!("query {k}"), |d| d.0.clone());
        pairs.append((name, value))?;
    }
    let queries = run_inputs(
        query_slam,
        s.query_gt,
        &pairs,
        None,
        None,
        None,
        s.slam_time_unit,
    )?;
    Ok(Some((run, Some(queries))))
}

/// The options of `vpr_eval` from its keywords, checked.
pub fn vpr_options(
    (mode, thresholds, metric): (&str, &str, &str),
    (k, recall_values, at, radius): (Vec<usize>, Vec<usize>, Option<f64>, Option<f64>),
    (exclude_window, eps_dist, eps_rot): (f64, f64, f64),
) -> PyResult<VprEvalOptions> {
    let mut options = VprEvalOptions::default();
    options.mode = parse("mode", mode)?;
    options.thresholds = parse("thresholds", thresholds)?;
    options.k = k;
    options.at = at;
    options.exclude_window = exclude_window;
    options.adjacency = AdjacencyParams::new(eps_dist, eps_rot);
    options.metric = parse("metric", metric)?;
    options.radius = radius;
    options.recall_values = recall_values;
    options.validate().map_err(to_py)?;
    Ok(options)
}

impl NativeVprEval {
    /// The Python view of a report.
    pub fn from_report(report: VprEvalReport) -> Self {
        let json = report.json();
        NativeVprEval { report, json }
    }
}

/// `vpr-eval` on paths or arrays (see `submerge.vpr_eval`).
#[pyfunction]
#[pyo3(signature = (similarity, gt, gt_soft, layout, distance, database, queries, slam,
    descriptors, gt_format, gt_times, slam_time_unit, query_slam, query_gt, query_descriptors,
    positions, db_positions, query_positions, radius, recall_values,
    mode, thresholds, k, at, exclude_window, eps_dist, eps_rot, metric, threads, progress))]
#[allow(clippy::too_many_arguments)]
pub fn vpr_eval(
    py: Python<'_>,
    similarity: &Bound<'_, PyList>,
    gt: Option<&Bound<'_, PyAny>>,
    gt_soft: Option<&Bound<'_, PyAny>>,
    layout: &str,
    distance: bool,
    database: &Bound<'_, PyList>,
    queries: &Bound<'_, PyList>,
    slam: Option<&Bound<'_, PyAny>>,
    descriptors: &Bound<'_, PyList>,
    gt_format: Option<&str>,
    gt_times: Option<PathBuf>,
    slam_time_unit: Option<&str>,
    query_slam: Option<&Bound<'_, PyAny>>,
    query_gt: Option<&Bound<'_, PyAny>>,
    query_descriptors: &Bound<'_, PyList>,
    positions: Option<PathBuf>,
    db_positions: Option<&Bound<'_, PyAny>>,
    query_positions: Option<&Bound<'_, PyAny>>,
    radius: Option<f64>,
    recall_values: Vec<usize>,
    mode: &str,
    thresholds: &str,
    k: Vec<usize>,
    at: Option<f64>,
    exclude_window: f64,
    eps_dist: f64,
    eps_rot: f64,
    metric: &str,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<NativeVprEval> {
    call::guard(|| {
        let layout: Layout = parse("layout", layout)?;
        let options = vpr_options(
            (mode, thresholds, metric),
            (k, recall_values, at, radius),
            (exclude_window, eps_dist, eps_rot),
        )?;
        let keywords = SequenceKeywords {
            slam,
            descriptors,
            gt_format,
            gt_times,
            slam_time_unit,
            query_slam,
            query_gt,
            query_descriptors,
        };
        let mut inputs = VprEvalInputs::default();
        inputs.sequence = sequence(&keywords, gt)?;
        inputs.positions = benchmark_positions(positions, db_positions, query_positions)?;
        for item in similarity.iter() {
            let (name, value): (String, Bound<'_, PyAny>) = item.extract()?;
            let s = match value.extract::<PathBuf>() {
                Ok(path) => read_similarity(&path, layout, distance).map_err(to_py)?,
                Err(_) => similarity_of(&convert::float_matrix(&name, &value)?, layout, distance),
            };
            inputs.similarity.push((name, s));
        }
        check_database_queries(database.len(), queries.len()).map_err(to_py)?;
        for (item, q) in database.iter().zip(queries.iter()) {
            let (name, value): (String, Bound<'_, PyAny>) = item.extract()?;
            let d = convert::descriptors(&name, &value)?;
            let q = convert::descriptors(&format!("{name} queries"), &q)?;
            inputs.descriptor_pairs.push((name, d, q));
        }
        let matrices = !inputs.similarity.is_empty() || !inputs.descriptor_pairs.is_empty();
        // (without `gt` the library says that the matrices need one)
        if let (true, Some(gt)) = (matrices, gt) {
            inputs.gt = Some(matrix_gt("gt", gt, layout)?);
        }
        if let Some(s) = gt_soft {
            inputs.gt_soft = Some(matrix_gt("gt_soft", s, layout)?);
        }
        let report = call::run(py, threads, progress, move |p| {
            vpr_eval_inputs(inputs, &options, p)
        })?;
        Ok(NativeVprEval::from_report(report))
    })
}
