//! `join` as one call: read the run, join its submaps at the threshold, and sweep the
//! trade-off over thresholds ([`join_files`]); or the same on a run already in memory
//! ([`join_run`]).

use super::compose::{Joining, join_at};
use super::context::{JoinContext, JoinOptions};
use super::tradeoff::{TradeoffPoint, tradeoff, tradeoff_thresholds};
use crate::error::{Error, Result};
use crate::ground_truth::AssociationParams;
use crate::progress::{Progress, timed};
use crate::run::{LoadedRun, RunFiles, RunInputs};

/// Where to join and how many other thresholds to sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct JoinAt {
    /// The threshold of the joining (finite).
    pub threshold: f64,
    /// Thresholds of the trade-off sweep (0: none).
    pub tradeoff_points: usize,
}

impl JoinAt {
    /// Joining at `threshold`, with the trade-off over `tradeoff_points` thresholds.
    pub fn new(threshold: f64, tradeoff_points: usize) -> Self {
        JoinAt {
            threshold,
            tradeoff_points,
        }
    }

    /// Fails unless the threshold is finite.
    pub fn validate(&self) -> Result<()> {
        match self.threshold.is_finite() {
            true => Ok(()),
            false => Err(Error::parameter(
                "threshold",
                format!("expected a finite number, found {}", self.threshold),
            )),
        }
    }
}

/// What `join` computed: the context, the joining at the threshold, the trade-off.
#[derive(Debug, Clone)]
pub struct JoinReport {
    /// The distances and alignments, with the loaded run (and its warnings).
    pub context: JoinContext,
    /// The descriptor's name (none for the time rule).
    pub descriptor: Option<String>,
    /// The joining at the threshold.
    pub joining: Joining,
    /// The trade-off points, ascending thresholds, the joining's own among them (empty
    /// without a sweep).
    pub tradeoff: Vec<TradeoffPoint>,
}

impl JoinReport {
    /// Warnings for the user, from reading the run.
    pub fn warnings(&self) -> &[String] {
        &self.context.input.warnings
    }
}

/// Reads the run (ground truth optional, at most one descriptor file) and joins it.
pub fn join_files(
    files: &RunFiles,
    options: &JoinOptions,
    association: &AssociationParams,
    at: &JoinAt,
    progress: &dyn Progress,
) -> Result<JoinReport> {
    let mut files = files.clone();
    let ignored = check_join(files.descriptors.len(), options, association, at)?;
    if ignored.is_some() {
        files.descriptors.clear();
    }
    let inputs = RunInputs::read(&files, progress)?;
    join_checked(inputs, options, association, at, ignored, progress)
}

/// Joins a run whose inputs were read or given in memory (ground truth optional, at most
/// one method's descriptors).
pub fn join_inputs(
    mut inputs: RunInputs,
    options: &JoinOptions,
    association: &AssociationParams,
    at: &JoinAt,
    progress: &dyn Progress,
) -> Result<JoinReport> {
    let ignored = check_join(inputs.descriptors.len(), options, association, at)?;
    if ignored.is_some() {
        inputs.descriptors.clear();
    }
    join_checked(inputs, options, association, at, ignored, progress)
}

/// Checks the parameters and the number of descriptor methods; the warning when the time
/// rule is given descriptors (they are then ignored).
fn check_join(
    methods: usize,
    options: &JoinOptions,
    association: &AssociationParams,
    at: &JoinAt,
) -> Result<Option<String>> {
    options.validate()?;
    association.validate()?;
    at.validate()?;
    if methods > 1 {
        return Err(Error::parameter(
            "descriptors",
            format!("expected one method, found {methods}"),
        ));
    }
    match (methods == 0, options.rule.uses_descriptors()) {
        (true, true) => Err(Error::Invalid(format!(
            "the rule {} needs descriptors: give `descriptors` NAME=PATH",
            options.rule
        ))),
        (false, false) => Ok(Some(
            "the time rule does not use descriptors; `descriptors` is ignored".into(),
        )),
        _ => Ok(None),
    }
}

fn join_checked(
    inputs: RunInputs,
    options: &JoinOptions,
    association: &AssociationParams,
    at: &JoinAt,
    ignored: Option<String>,
    progress: &dyn Progress,
) -> Result<JoinReport> {
    if let Some(w) = &ignored {
        progress.warn(w);
    }
    let mut run = LoadedRun::from_inputs(inputs, association, progress)?;
    run.warnings.splice(0..0, ignored);
    join_run(run, options, at, progress)
}

/// Joins a loaded run at `at.threshold` (with the first method's descriptors) and sweeps
/// the trade-off.
pub fn join_run(
    run: LoadedRun,
    options: &JoinOptions,
    at: &JoinAt,
    progress: &dyn Progress,
) -> Result<JoinReport> {
    at.validate()?;
    let descriptor = run.descriptors.first().map(|d| d.name.clone());
    let context = JoinContext::new(run, options.clone(), progress)?;
    let joining = timed(progress, "join", || join_at(&context, at.threshold));
    let tradeoff = match at.tradeoff_points {
        0 => Vec::new(),
        n => {
            // The chosen threshold's point is the joining already made.
            let mut thresholds = tradeoff_thresholds(&context, n);
            thresholds.retain(|&t| t != at.threshold);
            let mut points = timed(progress, "trade-off", || {
                tradeoff(&context, &thresholds, progress)
            });
            crate::progress::check_cancelled(progress)?;
            points.push(TradeoffPoint::of(&joining));
            points.sort_by(|x, y| x.threshold.total_cmp(&y.threshold));
            points
        }
    };
    Ok(JoinReport {
        context,
        descriptor: descriptor.filter(|_| options.rule.uses_descriptors()),
        joining,
        tradeoff,
    })
}
