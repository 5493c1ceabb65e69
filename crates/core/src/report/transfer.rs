//! The threshold-transfer table of a report (SPEC step 10): per rule and descriptor, each
//! dataset at the threshold the other datasets choose for a target precision, with the
//! mean coverage and the worst precision; and the threshold a new run would be joined at.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::json::threshold_json;
use crate::error::{Error, Result};
use crate::rules::Rule;
use crate::sweep::{Curve, chosen_threshold, transfer};

/// The target precision when `experiments.toml` names none.
pub const DEFAULT_TARGET_PRECISION: f64 = 1.0;

/// One dataset at its transferred threshold.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct TransferredJson {
    /// `tau*`, from the other datasets; `null` for `-inf` (only the always-present edges).
    pub threshold: Option<f64>,
    /// Coverage at `tau*`.
    pub coverage: f64,
    /// Precision at `tau*`; `null` when nothing is joined.
    pub precision: Option<f64>,
}

/// One rule and descriptor: every dataset that has it at its transferred threshold.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TransferRow {
    /// The rule.
    pub rule: String,
    /// The descriptor (`null` for `time`).
    pub descriptor: Option<String>,
    /// The precision each threshold is chosen to reach.
    pub target_precision: f64,
    /// The threshold all datasets choose together: what a new run would be joined at
    /// (`null` for `-inf`).
    pub threshold_from_all: Option<f64>,
    /// Each dataset at the threshold the others choose.
    pub datasets: BTreeMap<String, TransferredJson>,
    /// Mean coverage over the datasets.
    pub mean_coverage: f64,
    /// The smallest precision over the datasets that join something (`null`: none does).
    pub worst_precision: Option<f64>,
}

/// The transfer row of one rule and descriptor from the curves of the datasets that have
/// it `(dataset, curve)`, in dataset order; `None` for fewer than two datasets.
pub fn transfer_row(
    rule: &str,
    descriptor: Option<&str>,
    curves: &[(String, &Curve)],
    target: f64,
) -> Option<TransferRow> {
    let only: Vec<&Curve> = curves.iter().map(|(_, c)| *c).collect();
    let transferred = transfer(&only, target);
    if transferred.is_empty() {
        return None;
    }
    let datasets: BTreeMap<String, TransferredJson> = curves
        .iter()
        .zip(&transferred)
        .map(|((name, _), t)| {
            let value = TransferredJson {
                threshold: threshold_json(t.threshold),
                coverage: t.state.coverage,
                precision: t.state.precision,
            };
            (name.clone(), value)
        })
        .collect();
    // in dataset order, for a fixed summation order
    let coverage: f64 = transferred.iter().map(|t| t.state.coverage).sum();
    let worst_precision = transferred
        .iter()
        .filter_map(|t| t.state.precision)
        .reduce(f64::min);
    Some(TransferRow {
        rule: rule.to_string(),
        descriptor: descriptor.map(str::to_string),
        target_precision: target,
        threshold_from_all: chosen_threshold(only, target).and_then(threshold_json),
        datasets,
        mean_coverage: coverage / transferred.len() as f64,
        worst_precision,
    })
}

/// A coverage and precision as one cell: `0.2410 / 1.0000`, `0.0000 / -` when nothing
/// is joined.
pub fn state_cell(t: &TransferredJson) -> String {
    match t.precision {
        Some(p) => format!("{:.4} / {p:.4}", t.coverage),
        None => format!("{:.4} / -", t.coverage),
    }
}

/// The transfer table as cells: header, then one row per rule and descriptor.
pub fn transfer_cells(
    datasets: &[String],
    rows: &[TransferRow],
) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header = vec!["rule".to_string(), "descriptor".to_string()];
    header.extend(datasets.iter().cloned());
    header.extend(["mean coverage", "worst precision"].map(String::from));
    let cells = rows
        .iter()
        .map(|r| {
            let mut row = vec![
                r.rule.clone(),
                r.descriptor.clone().unwrap_or_else(|| "-".into()),
            ];
            row.extend(
                datasets
                    .iter()
                    .map(|d| r.datasets.get(d).map_or("-".into(), state_cell)),
            );
            row.push(format!("{:.4}", r.mean_coverage));
            row.push(r.worst_precision.map_or("-".into(), |p| format!("{p:.4}")));
            row
        })
        .collect();
    (header, cells)
}

/// A target precision in words: `1`, `0.95`, or `1e-5` for tiny ones.
pub fn short(target: f64) -> String {
    match target >= 1e-3 {
        true => target.to_string(),
        false => format!("{target:e}"),
    }
}

/// The sentence that says what the transfer table holds, for a target precision.
pub fn transfer_caption(target: f64) -> String {
    let target = short(target);
    format!(
        "Threshold transfer at target precision {target}: each dataset joined at the \
         threshold the other datasets choose (the smallest of their largest thresholds \
         with precision >= {target}); coverage / precision, '-' where nothing is joined."
    )
}

/// The part of `summary.json` that [`transferred_threshold`] reads.
#[derive(Debug, Deserialize)]
struct SummaryTransfer {
    #[serde(default)]
    datasets: Vec<String>,
    parameters: Option<SummaryMetric>,
    transfer: Option<Vec<TransferRow>>,
}

/// The descriptor metric of a summary's parameters.
#[derive(Debug, Deserialize)]
struct SummaryMetric {
    metric: String,
}

/// A threshold read from a report's `summary.json`, for `join`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferredThreshold {
    /// `tau*` as the summary gives it (`-inf`: only the always-present edges).
    pub threshold: f64,
    /// The precision it was chosen to reach.
    pub target_precision: f64,
    /// The dataset it was transferred to (`None`: chosen by all, for a new run).
    pub held_out: Option<String>,
    /// The `summary.json` it was read from (`None`: a summary in memory).
    pub summary: Option<std::path::PathBuf>,
    /// The descriptor metric of the report, when the summary gives it.
    pub metric: Option<crate::descriptors::Metric>,
    /// The threshold to give `join --threshold`: just above `tau*`, so that every edge
    /// whose activation is at most `tau*` is present (`None` for `-inf`: the smallest
    /// activation of the run that is not always present, which depends on the run).
    pub join_threshold: Option<f64>,
    /// Where it came from, in words.
    pub origin: String,
}

/// The threshold `summary` (a report's `summary.json`) transfers to `rule` and
/// `descriptor`: to the dataset `held_out` (chosen by the others), or with none named to
/// a new run (chosen by all of them).
pub fn transferred_threshold(
    summary: &Path,
    rule: &Rule,
    descriptor: Option<&str>,
    held_out: Option<&str>,
) -> Result<TransferredThreshold> {
    let text = crate::input::text::read_text(summary)?;
    let doc: SummaryTransfer = serde_json::from_str(&text).map_err(|e| {
        Error::line(
            summary,
            e.line(),
            format!("expected a report's summary.json: {e}"),
        )
    })?;
    let rows = doc.transfer.ok_or_else(|| {
        Error::file(
            summary,
            "has no \"transfer\": make it with `submerge report` of this version",
        )
    })?;
    let mut found = threshold_in(&rows, doc.datasets.len(), rule, descriptor, held_out)
        .map_err(|e| Error::file(summary, e))?;
    found.origin = format!("{} in {}", found.origin, summary.display());
    found.summary = Some(summary.to_path_buf());
    found.metric = match doc.parameters {
        Some(p) => Some(
            p.metric
                .parse()
                .map_err(|e: String| Error::file(summary, e))?,
        ),
        None => None,
    };
    Ok(found)
}

/// The threshold the transfer `rows` of a summary of `datasets` datasets give `rule` and
/// `descriptor` (ignored for the time rule), for the dataset `held_out` or for a new run;
/// the reason when they have none.
pub fn threshold_in(
    rows: &[TransferRow],
    datasets: usize,
    rule: &Rule,
    descriptor: Option<&str>,
    held_out: Option<&str>,
) -> std::result::Result<TransferredThreshold, String> {
    let name = rule.to_string();
    let descriptor = descriptor.filter(|_| rule.uses_descriptors());
    let same = |r: &&TransferRow| {
        let alike = r
            .rule
            .parse::<Rule>()
            .is_ok_and(|x| x.same_parameters(rule));
        alike && r.descriptor.as_deref() == descriptor
    };
    let row = rows
        .iter()
        .find(same)
        .ok_or_else(|| no_row(&name, descriptor, rows, datasets))?;
    let (threshold, origin) = match held_out {
        Some(d) => {
            let t = row.datasets.get(d).ok_or_else(|| {
                let known: Vec<&str> = row.datasets.keys().map(String::as_str).collect();
                format!(
                    "dataset {d:?} is not in the transfer of {name}; expected one of {}",
                    known.join(", ")
                )
            })?;
            (
                t.threshold,
                format!("transferred to {d} from the other datasets"),
            )
        }
        None => (
            row.threshold_from_all,
            format!("chosen by all {} datasets", row.datasets.len()),
        ),
    };
    let threshold = threshold.unwrap_or(f64::NEG_INFINITY);
    let value = match threshold.is_finite() {
        true => threshold.to_string(),
        false => "-inf".into(),
    };
    Ok(TransferredThreshold {
        threshold,
        target_precision: row.target_precision,
        held_out: held_out.map(str::to_string),
        summary: None,
        metric: None,
        join_threshold: threshold.is_finite().then(|| rule.just_above(threshold)),
        origin: format!(
            "{value}, {origin} at target precision {}",
            short(row.target_precision)
        ),
    })
}

/// Why the transfer `rows` have no row for a rule and descriptor.
fn no_row(rule: &str, descriptor: Option<&str>, rows: &[TransferRow], datasets: usize) -> String {
    if rows.is_empty() {
        let why = match datasets {
            0 | 1 => "its report had one dataset; transfer needs two or more",
            _ => "no rule and descriptor is in two or more of its datasets",
        };
        return format!("has no threshold transfer: {why}");
    }
    let known: Vec<String> = rows
        .iter()
        .map(|r| match &r.descriptor {
            Some(d) => format!("{} / {d}", r.rule),
            None => r.rule.clone(),
        })
        .collect();
    let wanted = match descriptor {
        Some(d) => format!("{rule} / {d}"),
        None => rule.to_string(),
    };
    format!("no transfer of {wanted}; it has {}", known.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::CurvePoint;

    fn curve(points: &[(f64, f64, f64)]) -> Curve {
        let points = points
            .iter()
            .map(|&(threshold, coverage, precision)| CurvePoint {
                threshold,
                coverage,
                precision,
            })
            .collect();
        Curve { points }
    }

    /// The three runs of `sweep::transfer`'s hand case, as their curves.
    fn three() -> [Curve; 3] {
        let inf = f64::NEG_INFINITY;
        [
            curve(&[(0.2, 0.4, 1.0), (0.5, 1.0, 0.4), (0.9, 1.0, 0.4)]),
            curve(&[
                (0.2, 1.0 / 3.0, 1.0),
                (0.3, 1.0, 1.0 / 3.0),
                (0.7, 1.0, 1.0 / 3.0),
            ]),
            curve(&[
                (inf, 1.0 / 3.0, 0.0),
                (0.2, 1.0, 1.0 / 3.0),
                (0.6, 1.0, 1.0 / 3.0),
            ]),
        ]
    }

    #[test]
    fn a_row_by_hand() {
        let [a, b, c] = three();
        let curves = vec![("A".to_string(), &a), ("B".into(), &b), ("C".into(), &c)];
        let row = transfer_row("vpr", Some("d"), &curves, 1.0).unwrap();
        let nothing = TransferredJson {
            threshold: None,
            coverage: 0.0,
            precision: None,
        };
        assert_eq!(row.datasets["A"], nothing);
        assert_eq!(row.datasets["B"], nothing);
        assert_eq!(
            row.datasets["C"],
            TransferredJson {
                threshold: Some(0.2),
                coverage: 1.0,
                precision: Some(1.0 / 3.0)
            }
        );
        assert_eq!(row.mean_coverage, 1.0 / 3.0);
        assert_eq!(row.worst_precision, Some(1.0 / 3.0));
        // C reaches the target nowhere, so all three choose -inf together
        assert_eq!(row.threshold_from_all, None);
        let (header, cells) = transfer_cells(&["A".into(), "B".into(), "C".into()], &[row]);
        assert_eq!(header.len(), 7);
        assert_eq!(cells[0][2], "0.0000 / -");
        assert_eq!(cells[0][4], "1.0000 / 0.3333");
        assert_eq!(cells[0][6], "0.3333");
        // one run: nothing to transfer; two that join nothing: no worst precision
        assert!(transfer_row("vpr", None, &curves[..1], 1.0).is_none());
        let row = transfer_row("vpr", None, &curves[..2], 1.0).unwrap();
        assert_eq!(row.threshold_from_all, Some(0.2));
        assert_eq!(row.datasets["A"].threshold, Some(0.2));
        assert_eq!(row.datasets["A"].coverage, 0.4);
        assert_eq!(row.worst_precision, Some(1.0));
    }

    #[test]
    fn thresholds_for_join() {
        let [a, b, c] = three();
        let curves = vec![("A".to_string(), &a), ("B".into(), &b), ("C".into(), &c)];
        let rows = vec![transfer_row("vpr", Some("d"), &curves, 1.0).unwrap()];
        let t = threshold_in(&rows, 3, &Rule::Vpr, Some("d"), Some("C")).unwrap();
        assert_eq!(
            (t.threshold, t.join_threshold),
            (0.2, Some(0.2f64.next_up()))
        );
        assert!(t.origin.contains("transferred to C"), "{}", t.origin);
        // a new run: -inf, so the join keeps only the always-present edges
        let t = threshold_in(&rows, 3, &Rule::Vpr, Some("d"), None).unwrap();
        assert_eq!(t.threshold, f64::NEG_INFINITY);
        assert_eq!(t.join_threshold, None);
        let e = threshold_in(&rows, 3, &Rule::Vpr, Some("d"), Some("Z")).unwrap_err();
        assert!(e.contains("expected one of A, B, C"), "{e}");
        let e = threshold_in(&rows, 3, &Rule::Vpr, Some("x"), None).unwrap_err();
        assert!(e.contains("no transfer of vpr / x; it has vpr / d"), "{e}");
        let e = threshold_in(&[], 1, &Rule::Vpr, None, None).unwrap_err();
        assert!(e.contains("one dataset"), "{e}");
        // the time rule ignores a descriptor, and its threshold rises by a nanosecond
        let time = vec![transfer_row("time", None, &curves, 1.0).unwrap()];
        let t = threshold_in(&time, 3, &Rule::Time, Some("d"), Some("C")).unwrap();
        assert_eq!(t.join_threshold, Some(0.2 + 1e-9));
        // a rule found by its parameters, whatever its name
        let comb = vec![transfer_row("comb1", Some("d"), &curves, 1.0).unwrap()];
        let same = Rule::parse_one("comb:2,10,2").unwrap();
        assert!(threshold_in(&comb, 3, &same, Some("d"), Some("C")).is_ok());
        let other = Rule::parse_one("comb:2,10,3").unwrap();
        assert!(threshold_in(&comb, 3, &other, Some("d"), Some("C")).is_err());
    }
}
