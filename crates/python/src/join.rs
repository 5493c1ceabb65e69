//! `submerge.join`: one [`join_inputs`] call on paths or arrays; its `--json` document, the
//! joined trajectories as arrays, and `out` written as `join --out` writes it.

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyList;
use submerge_core::join::{JoinAt, JoinOptions, JoinReport, Threshold, join_inputs};
use submerge_core::rules::Rule;
use submerge_report::prelude::*;

use crate::call;
use crate::error::{parse, to_py};
use crate::evaluate::{GtKeywords, run_inputs};

/// The result of `join`, as the Python layer reads it.
#[pyclass(module = "submerge._native", frozen)]
pub struct NativeJoin {
    report: JoinReport,
    json: String,
}

#[pymethods]
impl NativeJoin {
    /// The `--json` document, as text.
    fn json(&self) -> &str {
        &self.json
    }

    /// The lines `join` prints.
    fn summary(&self) -> String {
        self.report.summary()
    }

    /// The warnings of reading the run.
    fn warnings(&self) -> Vec<String> {
        self.report.warnings().to_vec()
    }

    /// Each component's joined trajectory: `(timestamps s, positions N x 3, quaternions
    /// N x 4 as qx qy qz qw)`, in the order of the document's components.
    fn trajectories<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyAny>> {
        let times = &self.report.context.input.timestamps;
        let components = &self.report.joining.components;
        components
            .iter()
            .map(|c| {
                let n = c.frames.len();
                let t: Vec<f64> = c.frames.iter().map(|&f| times[f].seconds()).collect();
                let mut p = Array2::<f64>::zeros((n, 3));
                let mut q = Array2::<f64>::zeros((n, 4));
                for (k, pose) in c.poses.iter().enumerate() {
                    let (v, r) = (pose.translation, pose.rotation.coords);
                    p.row_mut(k).assign(&numpy::ndarray::arr1(&[v.x, v.y, v.z]));
                    q.row_mut(k)
                        .assign(&numpy::ndarray::arr1(&[r.x, r.y, r.z, r.w]));
                }
                let parts = (t.into_pyarray(py), p.into_pyarray(py), q.into_pyarray(py));
                parts.into_pyobject(py).expect("a tuple").into_any()
            })
            .collect()
    }

    /// Writes the joined trajectories, `join.json`, `tradeoff.csv` and the figures (PNGs
    /// at `dpi`) into `dir`, as `join --out`.
    #[pyo3(signature = (dir, dpi = 300))]
    fn write_dir(&self, dir: std::path::PathBuf, dpi: i64) -> PyResult<()> {
        let dpi = submerge_report::plot::Dpi::from_i64(dpi).map_err(to_py)?;
        self.report.write_dir(&dir, dpi).map(|_| ()).map_err(to_py)
    }
}

/// `join` on paths or arrays (see `submerge.join`).
#[pyfunction]
#[pyo3(signature = (slam, gt, descriptors, rule, threshold, threshold_from, held_out,
    relative_pose, metric, eps_dist, eps_rot, gt_format, gt_times, t_max_diff, gt_max_gap,
    slam_time_unit, tradeoff_points, screening, threads, progress))]
#[allow(clippy::too_many_arguments)]
pub fn join(
    py: Python<'_>,
    slam: &Bound<'_, PyAny>,
    gt: Option<&Bound<'_, PyAny>>,
    descriptors: &Bound<'_, PyList>,
    rule: &str,
    threshold: Option<f64>,
    threshold_from: Option<std::path::PathBuf>,
    held_out: Option<String>,
    relative_pose: &str,
    metric: &str,
    eps_dist: f64,
    eps_rot: f64,
    gt_format: Option<&str>,
    gt_times: Option<std::path::PathBuf>,
    t_max_diff: f64,
    gt_max_gap: f64,
    slam_time_unit: Option<&str>,
    tradeoff_points: usize,
    screening: &str,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<NativeJoin> {
    call::guard(|| {
        let mut options = JoinOptions::new(Rule::parse_one(rule).map_err(to_py)?);
        options.metric = parse("metric", metric)?;
        options.relative_pose = parse("relative_pose", relative_pose)?;
        options.screening = parse("screening", screening)?;
        let keywords = GtKeywords {
            eps_dist,
            eps_rot,
            t_max_diff,
            gt_max_gap,
        };
        let association;
        (options.adjacency, association) = keywords.params();
        let threshold = match (threshold_from, threshold) {
            (Some(summary), None) => Threshold::FromSummary { summary, held_out },
            (None, Some(t)) if held_out.is_none() => Threshold::Below(t),
            _ => {
                return Err(to_py(submerge_core::Error::parameter(
                    "threshold",
                    "expected `threshold`, or `threshold_from` (with `held_out` optional)",
                )));
            }
        };
        let at = JoinAt::with(threshold, tradeoff_points);
        let inputs = run_inputs(
            slam,
            gt,
            descriptors,
            gt_format,
            gt_times,
            None,
            slam_time_unit,
        )?;
        let report = call::run(py, threads, progress, move |p| {
            join_inputs(inputs, &options, &association, &at, p)
        })?;
        let json = report.json();
        Ok(NativeJoin { report, json })
    })
}

/// The threshold a report's `summary.json` transfers to a rule and descriptor (see
/// `submerge.transferred_threshold`): `(tau*, the threshold to join at, origin)`, with
/// `tau*` `None` for `-inf`.
#[pyfunction]
#[pyo3(signature = (summary, rule, descriptor, held_out))]
pub fn transferred_threshold(
    summary: std::path::PathBuf,
    rule: &str,
    descriptor: Option<&str>,
    held_out: Option<&str>,
) -> PyResult<(Option<f64>, Option<f64>, String)> {
    call::guard(|| {
        let rule = Rule::parse_one(rule).map_err(to_py)?;
        let t =
            submerge_report::transfer::transferred_threshold(&summary, &rule, descriptor, held_out)
                .map_err(to_py)?;
        let tau = submerge_report::json::threshold_json(t.threshold);
        Ok((tau, t.join_threshold, t.origin))
    })
}
