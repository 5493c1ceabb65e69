//! The paper's Table 2 across datasets (AUC per rule and descriptor, per dataset, mean and
//! worst case, best three marked) and Table 1 (images, tracked fraction, submaps), as JSON,
//! Markdown and CSV.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::json::SlamMergingJson;
use crate::evaluate::FileEvaluation;
use crate::input::slam_log::SlamLogCounts;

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

/// A table cell: its text and its rank (1 to 3) when among the best three of its column.
pub type Cell = (String, Option<usize>);

/// `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Dataset names, in order.
    pub datasets: Vec<String>,
    /// Table 2.
    pub table: Vec<TableRow>,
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

/// Builds the summary of evaluated datasets `(name, evaluation)`.
pub fn summarize(results: &[(String, &FileEvaluation)]) -> Summary {
    let mut table: Vec<TableRow> = Vec::new();
    for (name, fe) in results {
        for r in &fe.evaluation.results {
            let rule = r.rule.to_string();
            let row = match table
                .iter_mut()
                .position(|t| t.rule == rule && t.descriptor == r.descriptor)
            {
                Some(k) => &mut table[k],
                None => {
                    table.push(TableRow {
                        rule,
                        descriptor: r.descriptor.clone(),
                        auc: BTreeMap::new(),
                        mean: 0.0,
                        worst: 0.0,
                    });
                    table.last_mut().expect("just pushed")
                }
            };
            row.auc.insert(name.clone(), r.auc);
        }
    }
    for row in &mut table {
        // in dataset order, for a fixed summation order
        let values: Vec<f64> = results
            .iter()
            .filter_map(|(n, _)| row.auc.get(n).copied())
            .collect();
        row.mean = values.iter().sum::<f64>() / values.len() as f64;
        row.worst = values.iter().copied().fold(f64::INFINITY, f64::min);
    }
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
        table,
        runs,
    }
}

/// The rank (1, 2, 3) of `value` among `column` when it is among the best three.
fn rank(value: f64, column: &[f64]) -> Option<usize> {
    let better = column.iter().filter(|&&v| v > value).count();
    (better < 3).then_some(better + 1)
}

impl Summary {
    /// The columns of Table 2: each dataset, then mean and worst.
    fn columns(&self) -> Vec<(String, Vec<Option<f64>>)> {
        let mut cols: Vec<(String, Vec<Option<f64>>)> = self
            .datasets
            .iter()
            .map(|d| {
                (
                    d.clone(),
                    self.table.iter().map(|r| r.auc.get(d).copied()).collect(),
                )
            })
            .collect();
        cols.push((
            "mean".into(),
            self.table.iter().map(|r| Some(r.mean)).collect(),
        ));
        cols.push((
            "worst".into(),
            self.table.iter().map(|r| Some(r.worst)).collect(),
        ));
        cols
    }

    /// Table 2 as cells: header, then rows of (text, rank among the best three).
    pub fn cells(&self) -> (Vec<String>, Vec<Vec<Cell>>) {
        let cols = self.columns();
        let mut header = vec!["rule".to_string(), "descriptor".to_string()];
        header.extend(cols.iter().map(|(n, _)| n.clone()));
        let rows = self
            .table
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let mut row = vec![
                    (r.rule.clone(), None),
                    (r.descriptor.clone().unwrap_or_else(|| "-".into()), None),
                ];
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
        (header, rows)
    }

    /// Table 2 as Markdown: the best value of each column in bold, ranks 1-3 in brackets.
    pub fn markdown(&self) -> String {
        let (header, rows) = self.cells();
        let mut out =
            String::from("AUC of precision over coverage (best three of each column marked)\n\n");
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
        let (header, rows) = self.run_cells();
        let _ = writeln!(out, "\n| {} |", header.join(" | "));
        let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
        for row in rows {
            let _ = writeln!(out, "| {} |", row.join(" | "));
        }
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

    /// Table 2 as CSV (full precision): `rule,descriptor,<datasets...>,mean,worst`.
    pub fn csv(&self) -> String {
        let mut out = String::from("rule,descriptor");
        for d in &self.datasets {
            out.push(',');
            out.push_str(d);
        }
        out.push_str(",mean,worst\n");
        for r in &self.table {
            let _ = write!(out, "{},{}", r.rule, r.descriptor.as_deref().unwrap_or(""));
            for d in &self.datasets {
                match r.auc.get(d) {
                    Some(v) => {
                        let _ = write!(out, ",{v}");
                    }
                    None => out.push(','),
                }
            }
            let _ = writeln!(out, ",{},{}", r.mean, r.worst);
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
