//! Threshold transfer (beyond the paper, SPEC step 10): a deployed system fixes `tau`
//! before it sees the run, so each run is evaluated at the threshold the *other* runs
//! choose.
//!
//! For a target precision, each run chooses the largest point threshold whose precision
//! reaches it (`-inf` when none does). Left out, a run gets `tau*`, the minimum of the
//! others' choices, and the state with every edge whose activation is at most `tau*`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::curve::Curve;
use super::operating::State;
use crate::rules::Rule;

/// One run at the threshold transferred from the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transferred {
    /// `tau*`: the others' smallest choice (`-inf`: some other run reaches the target at no
    /// threshold, so only the edges the rule always has are kept).
    pub threshold: f64,
    /// The run's coverage and precision at `tau*`.
    pub state: State,
}

/// The threshold runs with these curves agree on: the smallest of each one's largest
/// point threshold whose precision is at least `target` (`-inf` when a curve has none);
/// `None` for no curves.
pub fn chosen_threshold<'a>(
    curves: impl IntoIterator<Item = &'a Curve>,
    target: f64,
) -> Option<f64> {
    curves
        .into_iter()
        .map(|c| c.threshold_at_precision(target))
        .reduce(f64::min)
}

/// Each run of `curves` at the threshold chosen by all the others (leave one out); empty
/// for fewer than two runs.
///
/// # Examples
///
/// Two runs: the first is precise up to 0.2, the second up to 0.3. Each gets the other's:
///
/// ```
/// use submerge_core::sweep::{Curve, CurvePoint, transfer};
///
/// let point = |threshold, coverage, precision| CurvePoint { threshold, coverage, precision };
/// let a = Curve { points: vec![point(0.2, 0.4, 1.0), point(0.5, 1.0, 0.4)] };
/// let b = Curve { points: vec![point(0.3, 1.0, 1.0)] };
/// let t = transfer(&[&a, &b], 1.0);
/// assert_eq!(t[0].threshold, 0.3);
/// assert_eq!(t[0].state.coverage, 0.4); // a at 0.3: the point of 0.2
/// assert_eq!(t[1].threshold, 0.2);
/// assert_eq!(t[1].state.precision, None); // b at 0.2: nothing joined
/// ```
pub fn transfer(curves: &[&Curve], target: f64) -> Vec<Transferred> {
    if curves.len() < 2 {
        return Vec::new();
    }
    (0..curves.len())
        .map(|d| {
            let others = curves
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != d)
                .map(|(_, c)| *c);
            let threshold = chosen_threshold(others, target).expect("another run");
            Transferred {
                threshold,
                state: curves[d].state_at(threshold),
            }
        })
        .collect()
}

/// A threshold as JSON: `null` for `-inf`.
pub fn threshold_json(t: f64) -> Option<f64> {
    t.is_finite().then_some(t)
}

/// The target precision when a report's `experiments.toml` names none.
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

/// The threshold the transfer `rows` of a summary of `datasets` datasets give `rule` and
/// `descriptor` (ignored for the time rule), for the dataset `held_out` or for a new run;
/// the reason when they have none.
pub fn threshold_in(
    rows: &[TransferRow],
    datasets: usize,
    rule: &Rule,
    descriptor: Option<&str>,
    held_out: Option<&str>,
) -> crate::error::Result<TransferredThreshold> {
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
        .ok_or_else(|| crate::error::Error::Value(no_row(&name, descriptor, rows, datasets)))?;
    let (threshold, origin) = match held_out {
        Some(d) => {
            let t = row.datasets.get(d).ok_or_else(|| {
                let known: Vec<&str> = row.datasets.keys().map(String::as_str).collect();
                crate::error::Error::Value(format!(
                    "dataset {d:?} is not in the transfer of {name}; expected one of {}",
                    known.join(", ")
                ))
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

/// A target precision in words: `1`, `0.95`, or `1e-5` for tiny ones.
pub fn short(target: f64) -> String {
    match target >= 1e-3 {
        true => target.to_string(),
        false => format!("{target:e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::Activation;
    use crate::sweep::curve::Edge;
    use crate::sweep::sweep;

    fn edge(activation: Activation, a: usize, b: usize) -> Edge {
        Edge { activation, a, b }
    }

    /// Three runs by hand: A and B are precise up to 0.2, C at no threshold (its
    /// always-present edge is wrong); C also has an edge at exactly 0.2.
    #[test]
    fn three_runs_by_hand() {
        use Activation::{Always, Distance as D};
        // A: weights 1, 1, 2; the ground truth joins 0 and 2. sum(W) = 16 - 6 = 10.
        let a = sweep(
            &[1, 1, 2],
            &[0, 1, 0],
            &[edge(D(0.2), 0, 2), edge(D(0.5), 0, 1), edge(D(0.9), 1, 2)],
        );
        // B: weights 1, 1, 1; the ground truth joins 0 and 1. sum(W) = 6.
        let b = sweep(
            &[1, 1, 1],
            &[0, 0, 1],
            &[edge(D(0.2), 0, 1), edge(D(0.3), 1, 2), edge(D(0.7), 0, 2)],
        );
        // C: weights 1, 1, 1; the ground truth joins 1 and 2; 0-1 is always there, wrongly.
        let c = sweep(
            &[1, 1, 1],
            &[0, 1, 1],
            &[edge(Always, 0, 1), edge(D(0.2), 1, 2), edge(D(0.6), 0, 2)],
        );
        assert_eq!(a.threshold_at_precision(1.0), 0.2);
        assert_eq!(a.coverage_at_precision(1.0).coverage, 4.0 / 10.0);
        assert_eq!(b.threshold_at_precision(1.0), 0.2);
        assert_eq!(b.coverage_at_precision(1.0).coverage, 2.0 / 6.0);
        assert_eq!(c.threshold_at_precision(1.0), f64::NEG_INFINITY);
        assert_eq!(c.coverage_at_precision(1.0).coverage, 0.0);
        let t = transfer(&[&a, &b, &c], 1.0);
        let nothing = State {
            coverage: 0.0,
            precision: None,
        };
        // A and B get -inf from C: neither has an always-present edge, so nothing joins
        assert_eq!(t[0].threshold, f64::NEG_INFINITY);
        assert_eq!(t[0].state, nothing);
        assert_eq!(t[1].threshold, f64::NEG_INFINITY);
        assert_eq!(t[1].state, nothing);
        // C gets 0.2 from both; its edge at exactly 0.2 is in: all joined, 1-2 right
        assert_eq!(t[2].threshold, 0.2);
        assert_eq!(
            t[2].state,
            State {
                coverage: 1.0,
                precision: Some(2.0 / 6.0)
            }
        );
        // at a target of 0.4, A keeps its last point of equal coverage (0.9)
        assert_eq!(a.threshold_at_precision(0.4), 0.9);
        let t = transfer(&[&a, &b, &c], 0.4);
        // A and B get -inf (C reaches 0.4 nowhere); C gets min(0.9, 0.2)
        assert_eq!((t[0].threshold, t[0].state), (f64::NEG_INFINITY, nothing));
        assert_eq!((t[1].threshold, t[1].state), (f64::NEG_INFINITY, nothing));
        assert_eq!(t[2].threshold, 0.2);
        assert_eq!(t[2].state.precision, Some(2.0 / 6.0));
        // a run that gets -inf but has a correct always-present edge keeps that edge
        let d = sweep(
            &[1, 1, 2],
            &[0, 0, 1],
            &[edge(Always, 0, 1), edge(D(0.4), 1, 2), edge(D(0.8), 0, 2)],
        );
        let t = transfer(&[&d, &c], 1.0);
        assert_eq!(t[0].threshold, f64::NEG_INFINITY);
        assert_eq!(
            t[0].state,
            State {
                coverage: 2.0 / 10.0,
                precision: Some(1.0)
            }
        );
        assert!(transfer(&[&a], 1.0).is_empty());
        assert_eq!(chosen_threshold([&a, &b], 0.4), Some(0.2));
        assert_eq!(chosen_threshold([], 1.0), None);
    }
}

#[cfg(test)]
mod table_tests {
    use super::*;
    use crate::rules::Rule;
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
        let e = threshold_in(&rows, 3, &Rule::Vpr, Some("d"), Some("Z"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected one of A, B, C"), "{e}");
        let e = threshold_in(&rows, 3, &Rule::Vpr, Some("x"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no transfer of vpr / x; it has vpr / d"), "{e}");
        let e = threshold_in(&[], 1, &Rule::Vpr, None, None)
            .unwrap_err()
            .to_string();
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
