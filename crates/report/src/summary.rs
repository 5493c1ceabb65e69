//! The paper's Table 2 across datasets (AUC per rule and descriptor, per dataset, mean and
//! worst case, best three marked), the coverage at precision 1 (C@100P) in the same layout,
//! the threshold transfer ([`super::transfer`]) and Table 1 (images, tracked fraction,
//! submaps), as JSON, Markdown and CSV.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::json::{ParametersJson, SlamMergingJson, threshold_json};
use super::transfer::{TransferRow, transfer_caption, transfer_cells, transfer_row};
use submerge_core::evaluate::{FileEvaluation, RuleResult};
use submerge_core::input::slam_log::SlamLogCounts;
use submerge_core::sweep::AtPrecision;

/// One row of Table 2.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TableRow {
    /// The rule.
    pub rule: String,
    /// The descriptor (`null` for `time`).
    pub descriptor: Option<String>,
    /// AUC per dataset.
    pub auc: BTreeMap<String, f64>,
    /// Mean AUC over the datasets that have this row.
    pub mean: f64,
    /// Smallest AUC over those datasets.
    pub worst: f64,
}

/// One row of the C@100P table: the largest coverage at precision 1 of each dataset.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CoverageRow {
    /// The rule.
    pub rule: String,
    /// The descriptor (`null` for `time`).
    pub descriptor: Option<String>,
    /// C@100P per dataset.
    pub coverage: BTreeMap<String, f64>,
    /// The threshold of that point per dataset (`null`: the always-present state, or none).
    pub threshold: BTreeMap<String, Option<f64>>,
    /// Mean over the datasets that have this row.
    pub mean: f64,
    /// Smallest over those datasets.
    pub worst: f64,
}

/// A row of values per dataset with their mean and worst case (the AUC and C@100P tables).
trait ValueRow {
    /// The rule and descriptor (`-` for none).
    fn key(&self) -> (&str, &str);
    /// The value of a dataset, when it has this row.
    fn value(&self, dataset: &str) -> Option<f64>;
    /// Mean and worst case.
    fn mean_worst(&self) -> (f64, f64);
}

impl ValueRow for TableRow {
    fn key(&self) -> (&str, &str) {
        (&self.rule, self.descriptor.as_deref().unwrap_or("-"))
    }
    fn value(&self, dataset: &str) -> Option<f64> {
        self.auc.get(dataset).copied()
    }
    fn mean_worst(&self) -> (f64, f64) {
        (self.mean, self.worst)
    }
}

impl ValueRow for CoverageRow {
    fn key(&self) -> (&str, &str) {
        (&self.rule, self.descriptor.as_deref().unwrap_or("-"))
    }
    fn value(&self, dataset: &str) -> Option<f64> {
        self.coverage.get(dataset).copied()
    }
    fn mean_worst(&self) -> (f64, f64) {
        (self.mean, self.worst)
    }
}

/// A table cell: its text and its rank (1 to 3) when among the best three of its column.
pub type Cell = (String, Option<usize>);

/// `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Dataset names, in order.
    pub datasets: Vec<String>,
    /// The parameters every dataset was evaluated with (`None` for no datasets).
    pub parameters: Option<ParametersJson>,
    /// Table 2.
    pub table: Vec<TableRow>,
    /// Coverage at precision 1.
    pub c_at_100p: Vec<CoverageRow>,
    /// The precision the transferred thresholds are chosen to reach.
    pub target_precision: f64,
    /// Threshold transfer: empty with fewer than two datasets.
    pub transfer: Vec<TransferRow>,
    /// Table 1.
    pub runs: Vec<RunRow>,
}

/// One row of Table 1.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunRow {
    /// The dataset.
    pub dataset: String,
    /// Frames in the trajectory.
    pub frames: usize,
    /// Frames with ground truth (evaluated).
    pub frames_with_gt: usize,
    /// Submaps evaluated.
    pub submaps: usize,
    /// Tracked fraction of the images, when known.
    pub tracked_fraction: Option<f64>,
    /// The counts of the SLAM system's log, when it was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slam_log: Option<SlamLogCounts>,
    /// The SLAM system's own merging, when its merges were given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slam_merging: Option<SlamMergingJson>,
}

/// The results of every rule and descriptor, in the order first met, each with its value
/// per dataset in dataset order.
type Gathered<'a, T> = Vec<(&'a RuleResult, Vec<(String, T)>)>;

/// Gathers `value` of every result of every dataset by rule and descriptor.
fn gather<'a, T>(
    results: &[(String, &'a FileEvaluation)],
    value: impl Fn(&'a RuleResult) -> T,
) -> Gathered<'a, T> {
    let mut rows: Gathered<'a, T> = Vec::new();
    for (name, fe) in results {
        for r in &fe.evaluation.results {
            let same = |(x, _): &(&RuleResult, _)| x.rule == r.rule && x.descriptor == r.descriptor;
            let k = match rows.iter().position(same) {
                Some(k) => k,
                None => {
                    rows.push((r, Vec::new()));
                    rows.len() - 1
                }
            };
            rows[k].1.push((name.clone(), value(r)));
        }
    }
    rows
}

/// Mean and smallest of values, summed in their order.
fn mean_worst(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    (mean, values.fold(f64::INFINITY, f64::min))
}

/// Builds the summary of evaluated datasets `(name, evaluation)`, with the thresholds
/// transferred for `target_precision`.
pub fn summarize(results: &[(String, &FileEvaluation)], target_precision: f64) -> Summary {
    let table = gather(results, |r| r.auc)
        .into_iter()
        .map(|(r, values)| {
            let (mean, worst) = mean_worst(values.iter().map(|v| v.1));
            TableRow {
                rule: r.rule.to_string(),
                descriptor: r.descriptor.clone(),
                auc: values.into_iter().collect(),
                mean,
                worst,
            }
        })
        .collect();
    let c_at_100p = gather(results, |r| r.curve.coverage_at_precision(1.0))
        .into_iter()
        .map(|(r, values)| coverage_row(r, &values))
        .collect();
    let transfer = gather(results, |r| &r.curve)
        .into_iter()
        .filter_map(|(r, curves)| {
            let rule = r.rule.to_string();
            transfer_row(&rule, r.descriptor.as_deref(), &curves, target_precision)
        })
        .collect();
    let runs = results
        .iter()
        .map(|(name, fe)| RunRow {
            dataset: name.clone(),
            frames: fe.run.frames_total,
            frames_with_gt: fe.evaluation.submaps.frame_count(),
            submaps: fe.evaluation.submaps.len(),
            tracked_fraction: fe.run.tracked_fraction,
            slam_log: fe.run.slam_log.as_ref().map(|l| l.counts),
            slam_merging: fe.evaluation.slam_merging.map(SlamMergingJson::from),
        })
        .collect();
    Summary {
        datasets: results.iter().map(|(n, _)| n.clone()).collect(),
        parameters: results
            .first()
            .map(|(_, fe)| ParametersJson::of(&fe.options)),
        table,
        c_at_100p,
        target_precision,
        transfer,
        runs,
    }
}

/// The C@100P row of one rule and descriptor.
fn coverage_row(r: &RuleResult, values: &[(String, AtPrecision)]) -> CoverageRow {
    let (mean, worst) = mean_worst(values.iter().map(|v| v.1.coverage));
    CoverageRow {
        rule: r.rule.to_string(),
        descriptor: r.descriptor.clone(),
        coverage: values
            .iter()
            .map(|(n, v)| (n.clone(), v.coverage))
            .collect(),
        threshold: values
            .iter()
            .map(|(n, v)| (n.clone(), threshold_json(v.threshold)))
            .collect(),
        mean,
        worst,
    }
}

/// The rank (1, 2, 3) of `value` among `column` when it is among the best three.
fn rank(value: f64, column: &[f64]) -> Option<usize> {
    let better = column.iter().filter(|&&v| v > value).count();
    (better < 3).then_some(better + 1)
}

/// Rows of values as cells: header (rule, descriptor, each dataset, mean, worst), then rows
/// of (text, rank among the best three of the column).
fn ranked_cells<R: ValueRow>(datasets: &[String], rows: &[R]) -> (Vec<String>, Vec<Vec<Cell>>) {
    let mut cols: Vec<(String, Vec<Option<f64>>)> = datasets
        .iter()
        .map(|d| (d.clone(), rows.iter().map(|r| r.value(d)).collect()))
        .collect();
    cols.push((
        "mean".into(),
        rows.iter().map(|r| Some(r.mean_worst().0)).collect(),
    ));
    cols.push((
        "worst".into(),
        rows.iter().map(|r| Some(r.mean_worst().1)).collect(),
    ));
    let mut header = vec!["rule".to_string(), "descriptor".to_string()];
    header.extend(cols.iter().map(|(n, _)| n.clone()));
    let cells = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (rule, descriptor) = r.key();
            let mut row = vec![(rule.to_string(), None), (descriptor.to_string(), None)];
            for (_, values) in &cols {
                let present: Vec<f64> = values.iter().flatten().copied().collect();
                row.push(match values[i] {
                    Some(v) => (format!("{v:.4}"), rank(v, &present)),
                    None => ("-".into(), None),
                });
            }
            row
        })
        .collect();
    (header, cells)
}

/// A ranked table as Markdown under its title: the best value of each column in bold,
/// ranks 1-3 in brackets.
fn ranked_markdown(out: &mut String, title: &str, (header, rows): (Vec<String>, Vec<Vec<Cell>>)) {
    let _ = writeln!(out, "{title}\n");
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
    for row in rows {
        let cells: Vec<String> = row
            .iter()
            .map(|(text, rank)| match rank {
                Some(1) => format!("**{text}** (1)"),
                Some(r) => format!("{text} ({r})"),
                None => text.clone(),
            })
            .collect();
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
}

/// A plain table as Markdown.
fn plain_markdown(out: &mut String, (header, rows): (Vec<String>, Vec<Vec<String>>)) {
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
    for row in rows {
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
}

/// The title of the AUC table.
pub const AUC_TITLE: &str = "AUC of precision over coverage (best three of each column marked)";

/// The title of the C@100P table.
pub const C_AT_100P_TITLE: &str =
    "C@100P: the largest coverage at precision 1 (best three of each column marked)";

impl Summary {
    /// Table 2 as cells: header, then rows of (text, rank among the best three).
    pub fn cells(&self) -> (Vec<String>, Vec<Vec<Cell>>) {
        ranked_cells(&self.datasets, &self.table)
    }

    /// The C@100P table as cells, laid out as Table 2.
    pub fn coverage_cells(&self) -> (Vec<String>, Vec<Vec<Cell>>) {
        ranked_cells(&self.datasets, &self.c_at_100p)
    }

    /// The transfer table as cells (see [`transfer_cells`]).
    pub fn transfer_cells(&self) -> (Vec<String>, Vec<Vec<String>>) {
        transfer_cells(&self.datasets, &self.transfer)
    }

    /// What the transfer table holds, or why there is none.
    pub fn transfer_caption(&self) -> String {
        if self.transfer.is_empty() {
            "Threshold transfer needs two or more datasets with the same rule and descriptor."
                .into()
        } else {
            transfer_caption(self.target_precision)
        }
    }

    /// The tables as Markdown: AUC, C@100P, the transfer, and Table 1.
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        ranked_markdown(&mut out, AUC_TITLE, self.cells());
        out.push('\n');
        ranked_markdown(&mut out, C_AT_100P_TITLE, self.coverage_cells());
        let _ = writeln!(out, "\n{}", self.transfer_caption());
        if !self.transfer.is_empty() {
            out.push('\n');
            plain_markdown(&mut out, self.transfer_cells());
        }
        out.push('\n');
        plain_markdown(&mut out, self.run_cells());
        out
    }

    /// Table 1 as cells: header, then one row per dataset. The SLAM system's counts and
    /// its own merging are columns when some dataset has them.
    pub fn run_cells(&self) -> (Vec<String>, Vec<Vec<String>>) {
        let logs = self.runs.iter().any(|r| r.slam_log.is_some());
        let merging = self.runs.iter().any(|r| r.slam_merging.is_some());
        let mut header: Vec<String> = ["dataset", "frames", "frames with GT", "submaps", "tracked"]
            .map(String::from)
            .to_vec();
        if logs {
            header.extend(["maps created", "merges", "loops"].map(String::from));
        }
        if merging {
            header.push("SLAM merging (coverage, precision)".into());
        }
        let rows =
            self.runs
                .iter()
                .map(|r| {
                    let mut row = vec![
                        r.dataset.clone(),
                        r.frames.to_string(),
                        r.frames_with_gt.to_string(),
                        r.submaps.to_string(),
                        r.tracked_fraction
                            .map_or("-".into(), |t| format!("{:.1}%", 100.0 * t)),
                    ];
                    if logs {
                        match &r.slam_log {
                            Some(c) => row
                                .extend([c.maps_created, c.merges, c.loops].map(|n| n.to_string())),
                            None => row.extend(["-", "-", "-"].map(String::from)),
                        }
                    }
                    if merging {
                        row.push(r.slam_merging.as_ref().map_or("-".into(), |m| {
                            format!("{:.4}, {:.4}", m.coverage, m.precision)
                        }));
                    }
                    row
                })
                .collect();
        (header, rows)
    }

    /// The tables as one CSV (full precision): `measure,rule,descriptor,<datasets...>,mean,worst`
    /// with the measures `auc`, `c_at_100p`, `transfer_coverage` and `transfer_precision`
    /// (an empty cell where nothing is joined).
    pub fn csv(&self) -> String {
        let mut out = String::from("measure,rule,descriptor");
        for d in &self.datasets {
            out.push(',');
            out.push_str(d);
        }
        out.push_str(",mean,worst\n");
        let mut line =
            |measure: &str, rule: &str, descriptor: &Option<String>, values: Vec<Option<f64>>| {
                let _ = write!(
                    out,
                    "{measure},{rule},{}",
                    descriptor.as_deref().unwrap_or("")
                );
                let present: Vec<f64> = values.iter().flatten().copied().collect();
                for v in values {
                    out.push(',');
                    if let Some(v) = v {
                        let _ = write!(out, "{v}");
                    }
                }
                match present.is_empty() {
                    true => out.push_str(",,\n"),
                    false => {
                        let (mean, worst) = mean_worst(present.iter().copied());
                        let _ = writeln!(out, ",{mean},{worst}");
                    }
                }
            };
        let each = |get: &dyn Fn(&str) -> Option<f64>| -> Vec<Option<f64>> {
            self.datasets.iter().map(|d| get(d)).collect()
        };
        for r in &self.table {
            line(
                "auc",
                &r.rule,
                &r.descriptor,
                each(&|d| r.auc.get(d).copied()),
            );
        }
        for r in &self.c_at_100p {
            line(
                "c_at_100p",
                &r.rule,
                &r.descriptor,
                each(&|d| r.coverage.get(d).copied()),
            );
        }
        for r in &self.transfer {
            let coverage = each(&|d| r.datasets.get(d).map(|t| t.coverage));
            line("transfer_coverage", &r.rule, &r.descriptor, coverage);
            let precision = each(&|d| r.datasets.get(d).and_then(|t| t.precision));
            line("transfer_precision", &r.rule, &r.descriptor, precision);
        }
        out
    }

    /// `summary.json` text.
    pub fn json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("plain values");
        s.push('\n');
        s
    }
}
