//! `join` as one call: read the run, join its submaps at the threshold, and sweep the
//! trade-off over thresholds ([`join_files`]); or the same on a run already in memory
//! ([`join_run`]).

use super::compose::{Joining, join_at};
use super::context::{JoinContext, JoinOptions};
use super::tradeoff::{TradeoffPoint, tradeoff, tradeoff_thresholds};
use crate::error::{Error, Result};
use crate::evaluate::rule_edges;
use crate::ground_truth::AssociationParams;
use crate::input::summary::transferred_threshold;
use crate::progress::{Progress, timed};
use crate::rules::Activation;
use crate::run::{LoadedRun, RunFiles, RunInputs};
use crate::sweep::transfer::TransferredThreshold;
use std::path::PathBuf;

/// The threshold of a join.
#[derive(Debug, Clone, PartialEq)]
pub enum Threshold {
    /// The rule at `tau`: the edges whose activation is below it (`join --threshold`).
    Below(f64),
    /// Every edge whose activation is at most this: the state of a curve point of this
    /// threshold (`-inf`: only the edges the rule always has).
    AtMost(f64),
    /// The threshold a report's `summary.json` transfers to the rule and descriptor: to
    /// its dataset `held_out`, or with none to a new run (`join --threshold-from`).
    FromSummary {
        /// The report's `summary.json`.
        summary: PathBuf,
        /// The report's dataset this run is (it gets the threshold the others choose).
        held_out: Option<String>,
    },
}

/// Where to join and how many other thresholds to sweep.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct JoinAt {
    /// The threshold of the joining.
    pub threshold: Threshold,
    /// Thresholds of the trade-off sweep (0: none).
    pub tradeoff_points: usize,
    /// The report's threshold this one is, when it was transferred.
    pub transferred: Option<TransferredThreshold>,
}

/// The largest threshold magnitude a join takes: the trade-off's axis must stay finite.
const MAX_THRESHOLD: f64 = 1e300;

impl JoinAt {
    /// Joining below `threshold` (finite), with the trade-off over `tradeoff_points`
    /// thresholds.
    pub fn new(threshold: f64, tradeoff_points: usize) -> Self {
        JoinAt::with(Threshold::Below(threshold), tradeoff_points)
    }

    /// Joining at `threshold`, with the trade-off over `tradeoff_points` thresholds.
    pub fn with(threshold: Threshold, tradeoff_points: usize) -> Self {
        JoinAt {
            threshold,
            tradeoff_points,
            transferred: None,
        }
    }

    /// Joining at a threshold transferred from a report: every edge whose activation is at
    /// most its `tau*`.
    pub fn transferred(t: &TransferredThreshold, tradeoff_points: usize) -> Self {
        JoinAt {
            threshold: Threshold::AtMost(t.threshold),
            tradeoff_points,
            transferred: Some(t.clone()),
        }
    }

    /// Fails unless the threshold is a number the rule can compare with.
    pub fn validate(&self) -> Result<()> {
        let bad = |t: f64, what: &str| {
            let found = match t.abs() < 1e15 {
                true => t.to_string(),
                false => format!("{t:e}"),
            };
            Err(Error::parameter(
                "threshold",
                format!("expected {what}, found {found}"),
            ))
        };
        // NaN is in range nowhere
        let in_range = |t: f64| t.abs() < MAX_THRESHOLD;
        match self.threshold {
            Threshold::Below(t) if !in_range(t) => {
                bad(t, "a finite number (of magnitude below 1e300)")
            }
            Threshold::AtMost(t) if !(in_range(t) || t == f64::NEG_INFINITY) => {
                bad(t, "a finite number (of magnitude below 1e300) or -inf")
            }
            _ => Ok(()),
        }
    }

    /// The threshold `FromSummary` names, read for the rule and `descriptor` of `options`
    /// (whose metric must be the report's); any other threshold as it is.
    fn read_summary(&self, options: &JoinOptions, descriptor: Option<&str>) -> Result<JoinAt> {
        let Threshold::FromSummary { summary, held_out } = &self.threshold else {
            return Ok(self.clone());
        };
        let rule = &options.rule;
        let t = transferred_threshold(summary, rule, descriptor, held_out.as_deref())?;
        if let Some(m) = t
            .metric
            .filter(|&m| rule.uses_descriptors() && m != options.metric)
        {
            return Err(Error::file(
                summary,
                format!(
                    "its thresholds are {m} distances and this join measures {}: give `metric` {m}",
                    options.metric
                ),
            ));
        }
        let at = JoinAt::transferred(&t, self.tradeoff_points);
        at.validate()?;
        Ok(at)
    }

    /// The threshold below which the context's rule has the edges of this one:
    /// `AtMost(t)` is just above `t`, or for `-inf` the smallest activation that is not
    /// always present (0 when there is none).
    fn below(&self, ctx: &JoinContext) -> Result<f64> {
        let rule = &ctx.options.rule;
        match &self.threshold {
            Threshold::Below(t) => Ok(*t),
            Threshold::AtMost(t) if t.is_finite() => Ok(rule.just_above(*t)),
            Threshold::AtMost(_) => {
                let s_vpr = ctx.s_vpr.as_ref().map(|v| &v.distances);
                let smallest = rule_edges(rule, &ctx.s_time, s_vpr)
                    .iter()
                    .filter(|e| e.activation != Activation::Always)
                    .map(|e| e.activation)
                    .min();
                Ok(smallest.map_or(0.0, Activation::value))
            }
            Threshold::FromSummary { summary, .. } => Err(Error::file(
                summary,
                "the summary's threshold was not read before joining",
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
    /// The report's threshold it joined at, when it was transferred.
    pub transferred: Option<TransferredThreshold>,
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
    let descriptor = files.descriptors.first().map(|d| d.0.as_str());
    let at = at.read_summary(options, descriptor)?;
    let inputs = RunInputs::read(&files, progress)?;
    join_checked(inputs, options, association, &at, ignored, progress)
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
    let descriptor = inputs.descriptors.first().map(|d| d.0.as_str());
    let at = at.read_summary(options, descriptor)?;
    join_checked(inputs, options, association, &at, ignored, progress)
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
        (true, true) => Err(Error::parameters(
            &["descriptors", "rule"],
            format!(
                "the rule {} needs descriptors: give `descriptors` NAME=PATH",
                options.rule
            ),
        )),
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
    let at = at.read_summary(options, descriptor.as_deref())?;
    let context = JoinContext::new(run, options.clone(), progress)?;
    let threshold = at.below(&context)?;
    let joining = timed(progress, "join", || join_at(&context, threshold));
    let tradeoff = match at.tradeoff_points {
        0 => Vec::new(),
        n => {
            // The chosen threshold's point is the joining already made.
            let mut thresholds = tradeoff_thresholds(&context, n);
            thresholds.retain(|&t| t != threshold);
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
        transferred: at.transferred,
    })
}
