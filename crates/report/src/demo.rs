//! The join of `demo`: session 1 of the simulated campus joined with `comb1` and
//! `sim-strong` at the threshold transferred to it from the other sessions, as a deployed
//! system would have to choose it (not session 1's own best, which it could not know).

use std::path::Path;

use super::summary::Summary;
use super::transfer::{TransferredThreshold, threshold_in};
use submerge_core::descriptors::Metric;
use submerge_core::error::Result;
use submerge_core::ground_truth::AssociationParams;
use submerge_core::join::{JoinAt, JoinOptions, JoinReport, join_files};
use submerge_core::progress::Progress;
use submerge_core::rules::Rule;
use submerge_core::run::RunFiles;

/// The session the demo joins.
pub const DEMO_SESSION: &str = "session-1";

/// The rule and descriptor the demo joins with.
pub const DEMO_RULE: (&str, &str) = ("comb1", "sim-strong");

/// Joins `data/session-1` (as `demo` writes it) at the threshold `summary` transfers to
/// it, with the report's descriptor `metric`; `None` when the summary has no transfer (a
/// single session).
pub fn demo_join(
    data: &Path,
    summary: &Summary,
    metric: Metric,
    progress: &dyn Progress,
) -> Result<Option<(JoinReport, TransferredThreshold)>> {
    let session = data.join(DEMO_SESSION);
    let mut files = RunFiles::new(session.join("slam.txt"), Some(session.join("gt.txt")));
    let (rule, descriptor) = DEMO_RULE;
    let descriptors = session.join(format!("descriptors/{descriptor}.npy"));
    files.descriptors = vec![(descriptor.into(), descriptors)];
    let rule = Rule::parse_one(rule)?;
    if summary.transfer.is_empty() {
        return Ok(None);
    }
    let datasets = summary.datasets.len();
    let session = Some(DEMO_SESSION);
    let threshold = threshold_in(
        &summary.transfer,
        datasets,
        &rule,
        Some(descriptor),
        session,
    )?;
    let mut join = JoinOptions::new(rule);
    join.metric = metric;
    let association = AssociationParams::default();
    let at = JoinAt::transferred(&threshold, 24);
    let report = join_files(&files, &join, &association, &at, progress)?;
    Ok(Some((report, threshold)))
}
