//! The join of `demo`: session 1 of the simulated campus joined with `comb1` and
//! `sim-strong` at the largest threshold whose precision is still 1, read off its curve.

use std::path::Path;

use crate::error::Result;
use crate::evaluate::{EvaluateOptions, evaluate_files};
use crate::ground_truth::AssociationParams;
use crate::join::{JoinAt, JoinOptions, JoinReport, join_files};
use crate::progress::{NoProgress, Progress};
use crate::rules::Rule;
use crate::run::RunFiles;

/// Joins `data/session-1` (as `demo` writes it); `None` when no threshold has precision 1.
pub fn demo_join(data: &Path, progress: &dyn Progress) -> Result<Option<JoinReport>> {
    let session = data.join("session-1");
    let mut files = RunFiles::new(session.join("slam.txt"), Some(session.join("gt.txt")));
    let descriptors = session.join("descriptors/sim-strong.npy");
    files.descriptors = vec![("sim-strong".into(), descriptors)];
    let rule = Rule::parse_one("comb1")?;
    let options = EvaluateOptions {
        rules: vec![rule],
        ..EvaluateOptions::default()
    };
    let evaluation = evaluate_files(&files, &options, &NoProgress)?;
    let curve = &evaluation.evaluation.results[0].curve;
    let Some(tau) = curve
        .points
        .iter()
        .rev()
        .find(|p| p.precision == 1.0 && p.threshold.is_finite())
        .map(|p| p.threshold.next_up())
    else {
        return Ok(None);
    };
    let mut join = JoinOptions::new(rule);
    join.adjacency = options.adjacency;
    let association = AssociationParams::default();
    let at = JoinAt::new(tau, 24);
    join_files(&files, &join, &association, &at, progress).map(Some)
}
