//! The figures of a report, each from the evaluation of one dataset (or of all): the data
//! each shows, picked through [`submerge_core::evaluate`] and [`submerge_core::sweep`], drawn by
//! [`super::plot`].

use super::plot::Figure;
use super::plot::curves::TransferredPoints;
use super::plot::matrices::MatrixPanels;
use super::plot::trajectory::Tracks;
use super::plot::{bars, curves, matrices, trajectory};
use super::summary::{Summary, TableRow};
use submerge_core::error::{Error, Result};
use submerge_core::evaluate::{FileEvaluation, RuleResult};
use submerge_core::rules::Rule;
use submerge_core::sweep::components;

/// Precision-coverage curves of every rule and descriptor of one dataset, with the SLAM
/// system's own merging when known (Fig. 5) and each curve's point at the threshold
/// `summary` transfers to the dataset.
pub fn curves_figure(dataset: &str, fe: &FileEvaluation, summary: &Summary) -> Result<Figure> {
    let ev = &fe.evaluation;
    let transferred = (!summary.transfer.is_empty()).then(|| TransferredPoints {
        points: ev
            .results
            .iter()
            .map(|r| transferred_point(summary, dataset, r))
            .collect(),
        target_precision: summary.target_precision,
    });
    curves::curves_figure(
        dataset,
        &ev.results,
        ev.slam_merging.as_ref(),
        transferred.as_ref(),
    )
}

/// The `(coverage, precision)` of a result at the threshold transferred to `dataset`, when
/// it joins something there.
fn transferred_point(summary: &Summary, dataset: &str, r: &RuleResult) -> Option<(f64, f64)> {
    let rule = r.rule.to_string();
    let row = summary
        .transfer
        .iter()
        .find(|t| t.rule == rule && t.descriptor == r.descriptor)?;
    let t = row.datasets.get(dataset)?;
    t.precision.map(|p| (t.coverage, p))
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

/// Which descriptor the matrices figure shows, and the note that says why.
#[derive(Debug, Clone, PartialEq)]
pub struct MatricesChoice {
    /// The descriptor (`None`: the first result, e.g. `time` alone).
    pub descriptor: Option<String>,
    /// Why it was chosen, shown below the panels.
    pub note: String,
}

impl MatricesChoice {
    /// The descriptor named in `experiments.toml`, else the one with the best mean AUC of
    /// the `vpr` rule in `summary` (of any rule when no `vpr` was evaluated).
    pub fn pick(configured: Option<&str>, summary: &Summary) -> MatricesChoice {
        if let Some(d) = configured {
            return MatricesChoice {
                descriptor: Some(d.to_string()),
                note: format!("{d}: as `matrices` in experiments.toml says"),
            };
        }
        let described: Vec<&TableRow> = summary
            .table
            .iter()
            .filter(|r| r.descriptor.is_some())
            .collect();
        let vpr: Vec<&TableRow> = described
            .iter()
            .copied()
            .filter(|r| r.rule == "vpr")
            .collect();
        let pool = if vpr.is_empty() { described } else { vpr };
        // the first of equal means: the order of experiments.toml
        let best = pool
            .into_iter()
            .reduce(|b, r| if r.mean > b.mean { r } else { b });
        match best {
            Some(r) => {
                let d = r.descriptor.clone().expect("rows with a descriptor");
                MatricesChoice {
                    note: format!(
                        "{d}: best mean AUC of {} ({:.3}); set `matrices` in experiments.toml",
                        r.rule, r.mean
                    ),
                    descriptor: Some(d),
                }
            }
            None => MatricesChoice {
                descriptor: None,
                note: "no descriptor evaluated: the time rule".into(),
            },
        }
    }
}

/// The matrices of the `vpr` rule of the chosen descriptor (or of the first result) at the
/// curve's operating point (precision at least 0.9 where it reaches it), submaps in time
/// order (Fig. 4).
pub fn matrices_figure(
    dataset: &str,
    fe: &FileEvaluation,
    choice: &MatricesChoice,
) -> Result<Figure> {
    let ev = &fe.evaluation;
    let chosen = |r: &&RuleResult| r.descriptor == choice.descriptor;
    let result = ev
        .results
        .iter()
        .filter(chosen)
        .find(|r| r.rule == Rule::Vpr)
        .or_else(|| ev.results.iter().find(chosen))
        .or(ev.result_of(&Rule::Vpr))
        .or(ev.results.first())
        .ok_or_else(|| Error::Internal("no results to draw".into()))?;
    let point = result
        .curve
        .operating_point(MATRICES_MIN_PRECISION)
        .ok_or_else(|| Error::Internal("empty curve".into()))?;
    let (s, s_desc) = match &result.descriptor {
        Some(d) => (
            ev.vpr_distances(d).expect("descriptor evaluated").clone(),
            format!("{} distance", fe.options.metric),
        ),
        None => (
            ev.s_time.mapv(|t| t.seconds()),
            "time apart (s)".to_string(),
        ),
    };
    let a = ev.adjacency_at(result, point.threshold);
    // a dataset without the chosen descriptor (or rule) says what it shows instead
    let note = if result.descriptor == choice.descriptor {
        choice.note.clone()
    } else {
        let wanted = choice.descriptor.as_deref().unwrap_or("the time rule");
        format!(
            "{wanted} is not evaluated on this dataset: {} instead",
            result.rule
        ) + &result
            .descriptor
            .as_ref()
            .map_or(String::new(), |d| format!(" / {d}"))
    };
    let panels = MatrixPanels {
        result,
        point,
        s: &s,
        s_desc: &s_desc,
        note: &note,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(rule: &str, descriptor: Option<&str>, mean: f64) -> TableRow {
        TableRow {
            rule: rule.into(),
            descriptor: descriptor.map(String::from),
            auc: Default::default(),
            mean,
            worst: mean,
        }
    }

    fn summary(table: Vec<TableRow>) -> Summary {
        Summary {
            datasets: vec![],
            parameters: None,
            table,
            c_at_100p: vec![],
            target_precision: 1.0,
            transfer: vec![],
            runs: vec![],
        }
    }

    #[test]
    fn the_matrices_show_the_best_mean_auc_of_vpr_unless_the_config_says() {
        let s = summary(vec![
            row("time", None, 0.9),
            row("vpr", Some("b"), 0.5),
            row("vpr", Some("a"), 0.7),
            row("comb1", Some("b"), 0.95),
            row("vpr", Some("c"), 0.7),
        ]);
        // vpr rows only (comb1's 0.95 is not vpr); of the equal 0.7, the first in order
        let pick = MatricesChoice::pick(None, &s);
        assert_eq!(pick.descriptor.as_deref(), Some("a"));
        assert!(
            pick.note.contains("best mean AUC of vpr (0.700)"),
            "{}",
            pick.note
        );
        let pick = MatricesChoice::pick(Some("b"), &s);
        assert_eq!(pick.descriptor.as_deref(), Some("b"));
        assert!(pick.note.contains("experiments.toml"));
        // without vpr, the best of any rule with a descriptor; with none, the time rule
        let s = summary(vec![
            row("comb2", Some("x"), 0.4),
            row("comb1", Some("y"), 0.6),
        ]);
        assert_eq!(
            MatricesChoice::pick(None, &s).descriptor.as_deref(),
            Some("y")
        );
        let s = summary(vec![row("time", None, 0.9)]);
        assert_eq!(MatricesChoice::pick(None, &s).descriptor, None);
    }
}
