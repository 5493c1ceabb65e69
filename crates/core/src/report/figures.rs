//! The figures of a report, each from the evaluation of one dataset (or of all): the data
//! each shows, picked through [`crate::evaluate`] and [`crate::sweep`], drawn by
//! [`super::plot`].

use super::plot::Figure;
use super::plot::matrices::MatrixPanels;
use super::plot::trajectory::Tracks;
use super::plot::{bars, curves, matrices, trajectory};
use crate::error::{Error, Result};
use crate::evaluate::FileEvaluation;
use crate::rules::Rule;
use crate::sweep::components;

/// Precision-coverage curves of every rule and descriptor of one dataset, with the SLAM
/// system's own merging when known (Fig. 5).
pub fn curves_figure(dataset: &str, fe: &FileEvaluation) -> Result<Figure> {
    let ev = &fe.evaluation;
    curves::curves_figure(dataset, &ev.results, ev.slam_merging.as_ref())
}

/// The ground truth coloured by submap beside the disjoint submaps (Fig. 1 a-b).
pub fn trajectory_figure(dataset: &str, fe: &FileEvaluation) -> Result<Figure> {
    let tracks = Tracks {
        submaps: &fe.evaluation.submaps,
        gt: &fe.ground_truth().poses,
        frame_gt: fe.run.require_gt("a trajectory figure")?,
        slam: &fe.run.slam_poses,
    };
    trajectory::trajectory_figure(dataset, &tracks)
}

/// The least precision of the operating point of the matrices figure.
const MATRICES_MIN_PRECISION: f64 = 0.9;

/// The matrices of the `vpr` rule of the first descriptor (or of the first result) at the
/// curve's operating point (precision at least 0.9 where it reaches it), submaps in time
/// order (Fig. 4).
pub fn matrices_figure(dataset: &str, fe: &FileEvaluation) -> Result<Figure> {
    let ev = &fe.evaluation;
    let result = ev
        .result_of(&Rule::Vpr)
        .or(ev.results.first())
        .ok_or_else(|| Error::Invalid("no results to draw".into()))?;
    let point = result
        .curve
        .operating_point(MATRICES_MIN_PRECISION)
        .ok_or_else(|| Error::Invalid("empty curve".into()))?;
    let s = match &result.descriptor {
        Some(d) => ev.vpr_distances(d).expect("descriptor evaluated").clone(),
        None => ev.s_time.mapv(|t| t.seconds()),
    };
    let a = ev.adjacency_at(result, point.threshold);
    let panels = MatrixPanels {
        result,
        point,
        s: &s,
        a: &a,
        reach: &components(&a),
        gt_class: &ev.gt_class,
    };
    matrices::matrices_figure(dataset, &ev.submaps, &panels)
}

/// Tracked fraction and number of submaps of every dataset (Table 1).
pub fn runs_figure(names: &[String], fes: &[&FileEvaluation]) -> Result<Figure> {
    bars::runs_figure(
        names,
        fes.iter()
            .map(|f| 100.0 * f.run.tracked_fraction.unwrap_or(f64::NAN))
            .collect(),
        fes.iter()
            .map(|f| f.evaluation.submaps.len() as f64)
            .collect(),
    )
}
