//! Frame-level evaluation of VPR descriptors with the metrics of Schubert et al., "Visual
//! Place Recognition: A Tutorial" (2023), as the paper uses them (its section 3.2, Fig. 2).
//!
//! A similarity matrix `S[db, query]` (higher = more similar) is judged against a boolean
//! ground truth `GT[db, query]`, optionally with a soft ground truth: entries that are true
//! only in the soft GT are set to the smallest similarity of the matrix, as the tutorial's
//! code does, so they take part in no decision but the one at the lowest threshold.
//! - `multi` mode: every (database, query) entry is a decision; positives = true entries.
//! - `single` mode: each query's best database entry (the first on ties) is its decision;
//!   positives = queries with at least one true match.
//! - The precision-recall curve at thresholds `S >= t`: over every distinct value (exact),
//!   or at the tutorial's `N` linearly spaced values from max to min; `(R = 0, P = 1)` is
//!   prepended for the AUC (trapezoid rule) and for R@100P (the largest recall with
//!   precision exactly 1).
//! - Recall@K over the queries with at least one true match: a hit when a true match is
//!   among the K most similar entries (on ties the later database index ranks first, as a
//!   stable ascending sort read from its end does).

pub mod benchmark;
pub mod binned;
pub mod files;
pub mod ground_truth;
pub mod json;
pub mod pr;
pub mod predictions;
pub mod ranking;
pub mod recall_at_k;
pub mod sequence;

use std::fmt;
use std::str::FromStr;

use ndarray::Array2;

use crate::error::{Error, Result};
pub use files::{
    BenchmarkPart, BenchmarkPositions, MatrixGroundTruth, MatrixPart, VprEvalFiles, VprEvalInputs,
    VprEvalOptions, VprEvalPart, VprEvalReport, benchmark_from_parts, check_database_queries,
    database_reads, read_similarity, similarity_of, vpr_eval_files, vpr_eval_files_planned,
    vpr_eval_inputs, vpr_eval_inputs_planned,
};
pub use pr::{Decisions, PrPoint, thin};

#[cfg(test)]
mod tests {
    use super::snap;

    #[test]
    fn snapping_joins_rounding_twins_only() {
        assert_eq!(snap(1.0000000000000002), 1.0);
        assert_eq!(snap(0.9999999999999998), 1.0);
        assert_eq!(snap(-0.9999999999999998), -1.0);
        assert_ne!(snap(0.999999999), snap(0.999999998));
        assert!((snap(0.123456789) - 0.123456789).abs() < 1e-12);
    }
}

/// Rounds a similarity computed from descriptors to 40 significant bits (a relative step
/// of about 1e-12). Values that are equal in exact arithmetic, such as those of duplicate
/// descriptors, then stay equal whatever order the products summed in; real differences
/// between descriptors are far larger than the step.
pub fn snap(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    const DROP: u32 = 12;
    let bits = v.to_bits();
    let rounded = (bits + (1u64 << (DROP - 1))) & !((1u64 << DROP) - 1);
    f64::from_bits(rounded)
}

/// How a matrix file is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Layout {
    /// Rows are queries, columns database images (VPR-Bench's layout); the default.
    #[default]
    QueryByDb,
    /// Rows are database images, columns queries (the tutorial's layout).
    DbByQuery,
}

impl FromStr for Layout {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        match s {
            "query-by-db" => Ok(Layout::QueryByDb),
            "db-by-query" => Ok(Layout::DbByQuery),
            _ => Err(crate::Error::Value(format!(
                "unknown layout {s:?}: expected query-by-db or db-by-query"
            ))),
        }
    }
}

/// Which decisions are counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    /// Every (database, query) entry.
    #[default]
    Multi,
    /// The best database entry of each query.
    Single,
}

impl FromStr for Mode {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        match s {
            "multi" => Ok(Mode::Multi),
            "single" => Ok(Mode::Single),
            _ => Err(crate::Error::Value(format!(
                "unknown mode {s:?}: expected multi or single"
            ))),
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Mode::Multi => "multi",
            Mode::Single => "single",
        })
    }
}

/// The thresholds of the curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Thresholds {
    /// Every distinct similarity value.
    #[default]
    Exact,
    /// `N` linearly spaced values from the largest to the smallest similarity.
    Linear(usize),
}

impl FromStr for Thresholds {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        if s == "exact" {
            return Ok(Thresholds::Exact);
        }
        match s.parse::<usize>() {
            Ok(n) if n >= 2 => Ok(Thresholds::Linear(n)),
            _ => Err(crate::Error::Value(format!(
                "expected exact or a number of thresholds >= 2, found {s:?}"
            ))),
        }
    }
}

/// Everything computed for one similarity matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct VprResult {
    /// Area under the precision-recall curve.
    pub auc: f64,
    /// Largest recall with precision 1.
    pub r_at_100p: f64,
    /// Recall@K for each K asked (`None` when no query has a true match).
    pub recall_at_k: Vec<(usize, Option<f64>)>,
    /// The curve, without the prepended `(R = 0, P = 1)`.
    pub curve: Vec<PrPoint>,
    /// Precision and recall at a chosen threshold.
    pub at_threshold: Option<PrPoint>,
    /// R@N over all queries and the predictions (the benchmark form only).
    pub benchmark: Option<benchmark::BenchmarkRecall>,
}

/// Evaluates `s[db, query]` against `gt` (and `soft`), all of the same shape.
///
/// # Examples
///
/// Two queries; the first one's true match is the most similar, the second one's not:
///
/// ```
/// use ndarray::array;
/// use submerge_core::vpr_eval::{Mode, Thresholds, evaluate_matrix};
///
/// let s = array![[0.9, 0.2], [0.1, 0.3], [0.0, 0.6]];
/// let gt = array![[true, false], [false, true], [false, false]];
/// let r = evaluate_matrix(&s, &gt, None, Mode::Single, Thresholds::Exact, &[1, 2], None)?;
/// assert_eq!(r.recall_at_k, vec![(1, Some(0.5)), (2, Some(1.0))]);
/// assert_eq!(r.r_at_100p, 0.5);
/// # Ok::<(), submerge_core::Error>(())
/// ```
pub fn evaluate_matrix(
    s: &Array2<f64>,
    gt: &Array2<bool>,
    soft: Option<&Array2<bool>>,
    mode: Mode,
    thresholds: Thresholds,
    ks: &[usize],
    at: Option<f64>,
) -> Result<VprResult> {
    if s.dim() != gt.dim() || soft.is_some_and(|x| x.dim() != s.dim()) {
        return Err(Error::Mismatch(format!(
            "the similarity matrix is {} x {} (database x query) but the ground truth is {} x {}",
            s.nrows(),
            s.ncols(),
            gt.nrows(),
            gt.ncols()
        )));
    }
    if s.is_empty() {
        return Err(Error::Invalid("the similarity matrix is empty".into()));
    }
    if let Some(((r, c), v)) = s.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(Error::Invalid(format!(
            "similarity [{r}, {c}] (database, query) is {v}: expected finite values"
        )));
    }
    let masked = pr::mask_soft(s, gt, soft);
    let decisions = Decisions::new(&masked, gt, mode);
    if decisions.positives == 0 {
        return Err(Error::Invalid(
            "the ground truth has no true match: recall is undefined".into(),
        ));
    }
    let curve = match thresholds {
        Thresholds::Exact => decisions.exact_curve(),
        Thresholds::Linear(n) => decisions.linear_curve(n),
    };
    Ok(VprResult {
        auc: pr::auc(&curve),
        r_at_100p: pr::r_at_100p(&curve),
        recall_at_k: ks
            .iter()
            .map(|&k| (k, recall_at_k::recall_at_k(&masked, gt, k)))
            .collect(),
        at_threshold: at.map(|t| decisions.at(t)),
        curve,
        benchmark: None,
    })
}
