//! The whole pipeline for one run: frames with ground truth, submaps, `S_time`, `S_vpr` per
//! descriptor, `A_gt` and its reachability classes, and for every rule the curve and its AUC.

pub mod experiments;

pub use experiments::{Dataset, Evaluated, Experiments, evaluate_experiments};

use ndarray::Array2;

use crate::descriptors::Metric;
use crate::distances::{
    PartialDistances, Screening, VprDistances, time_distances, vpr_distances_part,
    vpr_distances_with,
};
use crate::error::{Error, Result};
use crate::ground_truth::{AdjacencyParams, AssociationParams, gt_adjacency};
use crate::progress::{Progress, timed};
use crate::rules::{DEFAULT_RULES, Rule};
use crate::run::{LoadedRun, RunFiles, RunInputs, too_few_submaps};
use crate::shards::Plan;
use crate::submaps::Submaps;
use crate::sweep::curve::Edge;
use crate::sweep::{Curve, SlamMerging, components, slam_merging, sweep};
use crate::timestamp::Nanos;

/// Why rules that use descriptors cannot run.
const NEEDS_DESCRIPTORS: &str =
    "the rules vpr and comb need descriptors: give `descriptors` NAME=PATH";

/// The parameters of an evaluation; `Default` gives the paper's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct EvaluateOptions {
    /// The rules to evaluate, in output order.
    pub rules: Vec<Rule>,
    /// The descriptor distance.
    pub metric: Metric,
    /// `eps_dist` and `eps_rot` of the ground-truth adjacency.
    pub adjacency: AdjacencyParams,
    /// The tolerances of the ground-truth association.
    pub association: AssociationParams,
    /// The precision of the products that screen frame pairs for `S_vpr` (the result is
    /// the same either way).
    pub screening: Screening,
}

impl EvaluateOptions {
    /// Fails, naming the field, when a parameter is outside its range.
    pub fn validate(&self) -> Result<()> {
        self.adjacency.validate()?;
        self.association.validate()
    }
}

impl Default for EvaluateOptions {
    fn default() -> Self {
        EvaluateOptions {
            rules: DEFAULT_RULES.to_vec(),
            metric: Metric::Cosine,
            adjacency: AdjacencyParams::default(),
            association: AssociationParams::default(),
            screening: Screening::default(),
        }
    }
}

/// The curve of one rule with one descriptor (none for `time`).
#[derive(Debug, Clone)]
pub struct RuleResult {
    /// The rule.
    pub rule: Rule,
    /// The descriptor's name; `None` for rules that use no descriptors.
    pub descriptor: Option<String>,
    /// Area under the curve.
    pub auc: f64,
    /// The precision-coverage curve.
    pub curve: Curve,
}

/// Everything the pipeline computed for a run.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// The submaps of the evaluated frames.
    pub submaps: Submaps,
    /// `S_time`, in nanoseconds.
    pub s_time: Array2<Nanos>,
    /// `S_vpr` of each descriptor, in the order given.
    pub s_vpr: Vec<(String, VprDistances)>,
    /// `A_gt`.
    pub a_gt: Array2<bool>,
    /// The `R_gt` class (connected component of `A_gt`) of each submap.
    pub gt_class: Vec<usize>,
    /// One result per rule and descriptor: rules in the order given, and for each rule
    /// that uses descriptors, the descriptors in the order given.
    pub results: Vec<RuleResult>,
    /// The SLAM system's own merging, when the run gives it (the curves' marker).
    pub slam_merging: Option<SlamMerging>,
}

impl Evaluation {
    /// The first result of `rule`.
    pub fn result_of(&self, rule: &Rule) -> Option<&RuleResult> {
        self.results.iter().find(|r| r.rule == *rule)
    }

    /// `S_vpr` of the descriptor named `name`.
    pub fn vpr_distances(&self, name: &str) -> Option<&Array2<f64>> {
        self.s_vpr
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| &v.distances)
    }

    /// `A` of a result at threshold `tau`, as its curve point there shows it (see
    /// [`Rule::adjacency_just_above`]).
    pub fn adjacency_at(&self, result: &RuleResult, tau: f64) -> Array2<bool> {
        let s_vpr = result.descriptor.as_ref().map(|d| {
            self.vpr_distances(d)
                .expect("the result's descriptor is evaluated")
        });
        result.rule.adjacency_just_above(&self.s_time, s_vpr, tau)
    }
}

/// The edges of `rule` between all submap pairs `i < j`, with their activation thresholds.
pub fn rule_edges(rule: &Rule, s_time: &Array2<Nanos>, s_vpr: Option<&Array2<f64>>) -> Vec<Edge> {
    let m = s_time.nrows();
    let mut edges = Vec::with_capacity(m * m.saturating_sub(1) / 2);
    for a in 0..m {
        for b in a + 1..m {
            let v = s_vpr.map_or(f64::NAN, |s| s[[a, b]]);
            edges.push(Edge {
                activation: rule.activation(s_time[[a, b]], v),
                a,
                b,
            });
        }
    }
    edges
}

/// Runs the pipeline on the frames of `run` with its descriptors (every method's, in
/// order); the run needs ground truth.
///
/// # Examples
///
/// Four frames in two submaps at the same place, with descriptors that tell it:
///
/// ```
/// use std::sync::Arc;
/// use submerge_core::descriptors::DescriptorMatrix;
/// use submerge_core::evaluate::{EvaluateOptions, evaluate_run};
/// use submerge_core::geometry::Pose;
/// use submerge_core::progress::NoProgress;
/// use submerge_core::run::LoadedRun;
/// use submerge_core::timestamp::Nanos;
///
/// let gt = vec![Pose::identity(); 4];
/// let times = (0..4).map(|s| Nanos::from_seconds(10 * s)).collect();
/// let rows = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 0.1], vec![0.1, 1.0]];
/// let matrix = Arc::new(DescriptorMatrix::from_rows_f64(&rows)?);
/// let run = LoadedRun::new(times, vec![0, 0, 1, 1], gt.clone())
///     .with_gt(gt)
///     .with_descriptors("toy", matrix, vec![0, 1, 2, 3]);
/// let evaluation = evaluate_run(&run, &EvaluateOptions::default(), &NoProgress)?;
/// // time, vpr, comb1, comb2: every rule joins the two submaps correctly.
/// assert_eq!(evaluation.results.len(), 4);
/// assert!(evaluation.results.iter().all(|r| r.auc == 1.0));
/// # Ok::<(), submerge_core::Error>(())
/// ```
pub fn evaluate_run(
    run: &LoadedRun,
    options: &EvaluateOptions,
    progress: &dyn Progress,
) -> Result<Evaluation> {
    let evaluation = evaluate_run_planned(run, options, &mut Plan::Whole, progress)?;
    Ok(evaluation.expect("a whole evaluation"))
}

/// [`evaluate_run`] by `plan`: whole; one shard of `S_vpr` (the partial distances of each
/// descriptor go to the plan, and there is no evaluation: `None`); or with the merged
/// distances of every shard.
pub fn evaluate_run_planned(
    run: &LoadedRun,
    options: &EvaluateOptions,
    plan: &mut Plan<PartialDistances>,
    progress: &dyn Progress,
) -> Result<Option<Evaluation>> {
    options.validate()?;
    run.check()?;
    let gt_poses = run.require_gt("evaluating joining")?;
    let descriptors = &run.descriptors;
    let submaps = Submaps::new(&run.timestamps, &run.submap_labels);
    if submaps.len() < 2 {
        return Err(Error::Invalid(too_few_submaps(submaps.len())));
    }
    if options.rules.iter().any(Rule::uses_descriptors) && descriptors.is_empty() {
        return Err(Error::parameters(
            &["descriptors", "rules"],
            NEEDS_DESCRIPTORS.into(),
        ));
    }
    if plan.is_shard() {
        // a shard computes its part of S_vpr alone: the parts go to the plan
        every_distances(descriptors, &submaps, options, (plan, progress))?;
        return Ok(None);
    }
    let s_time = timed(progress, "S_time", || time_distances(&submaps));
    let a_gt = timed(progress, "ground-truth adjacency", || {
        gt_adjacency(gt_poses, &submaps, &options.adjacency)
    });
    let gt_class = components(&a_gt);
    let s_vpr = every_distances(descriptors, &submaps, options, (plan, progress))?;
    let sweep_start = std::time::Instant::now();
    let mut results = Vec::new();
    for rule in &options.rules {
        let runs: Vec<(Option<String>, Option<&Array2<f64>>)> = if rule.uses_descriptors() {
            s_vpr
                .iter()
                .map(|(name, v)| (Some(name.clone()), Some(&v.distances)))
                .collect()
        } else {
            vec![(None, None)]
        };
        for (descriptor, s) in runs {
            let edges = rule_edges(rule, &s_time, s);
            let curve = sweep(&submaps.weights, &gt_class, &edges);
            results.push(RuleResult {
                rule: *rule,
                descriptor,
                auc: curve.auc(),
                curve,
            });
        }
    }
    progress.timed("rules and sweep", sweep_start.elapsed().as_secs_f64());
    let slam_merging = run
        .slam_merges
        .as_ref()
        .map(|m| slam_merging(&submaps, &gt_class, |id| m.map(id)));
    Ok(Some(Evaluation {
        submaps,
        s_time,
        s_vpr,
        a_gt,
        gt_class,
        results,
        slam_merging,
    }))
}

/// `S_vpr` of every descriptor set by `plan`, by name (none for a shard, whose parts go to
/// the plan).
fn every_distances(
    descriptors: &[crate::run::NamedDescriptors],
    submaps: &Submaps,
    options: &EvaluateOptions,
    (plan, progress): (&mut Plan<PartialDistances>, &dyn Progress),
) -> Result<Vec<(String, VprDistances)>> {
    let mut s_vpr = Vec::with_capacity(descriptors.len());
    for d in descriptors {
        let v = timed(progress, &format!("S_vpr {}", d.name), || {
            planned_distances(d, submaps, options, plan, progress)
        })
        .map_err(|e| e.context(format!("descriptors {}", d.name)))?;
        s_vpr.extend(v.map(|v| (d.name.clone(), v)));
    }
    Ok(s_vpr)
}

/// `S_vpr` of descriptors `d` by `plan` (`None` for a shard, whose part goes to the plan).
fn planned_distances(
    d: &crate::run::NamedDescriptors,
    submaps: &Submaps,
    options: &EvaluateOptions,
    plan: &mut Plan<PartialDistances>,
    progress: &dyn Progress,
) -> Result<Option<VprDistances>> {
    let (metric, screening) = (options.metric, options.screening);
    match plan {
        Plan::Whole => {
            vpr_distances_with(&d.matrix, &d.rows, submaps, metric, screening, progress).map(Some)
        }
        Plan::Shard(shard, parts) => {
            let part = vpr_distances_part(
                &d.matrix, &d.rows, submaps, metric, screening, *shard, progress,
            )?;
            parts.push(part);
            Ok(None)
        }
        Plan::Merged(_) => {
            let part = plan.next_merged()?;
            if part.submaps != submaps.len() {
                return Err(Error::Mismatch(format!(
                    "the partials of S_vpr hold {} submaps, the run {}: another input",
                    part.submaps,
                    submaps.len()
                )));
            }
            part.into_distances().map(Some)
        }
    }
}

/// The evaluation of a run read from files, with what was read.
#[derive(Debug, Clone)]
pub struct FileEvaluation {
    /// The pipeline's results.
    pub evaluation: Evaluation,
    /// The evaluated frames, their descriptors and the warnings of reading them.
    pub run: LoadedRun,
    /// The parameters it was evaluated with.
    pub options: EvaluateOptions,
}

/// Reads the inputs of a run (it needs ground truth) and evaluates it.
pub fn evaluate_files(
    files: &RunFiles,
    options: &EvaluateOptions,
    progress: &dyn Progress,
) -> Result<FileEvaluation> {
    let evaluation = evaluate_files_planned(files, options, &mut Plan::Whole, progress)?;
    Ok(evaluation.expect("a whole evaluation"))
}

/// [`evaluate_files`] by `plan` (see [`evaluate_run_planned`]).
pub fn evaluate_files_planned(
    files: &RunFiles,
    options: &EvaluateOptions,
    plan: &mut Plan<PartialDistances>,
    progress: &dyn Progress,
) -> Result<Option<FileEvaluation>> {
    options.validate()?;
    if files.gt.is_none() {
        return Err(needs_gt());
    }
    evaluate_inputs_planned(RunInputs::read(files, progress)?, options, plan, progress)
}

/// Evaluates a run whose inputs were read or given in memory (it needs ground truth).
pub fn evaluate_inputs(
    inputs: RunInputs,
    options: &EvaluateOptions,
    progress: &dyn Progress,
) -> Result<FileEvaluation> {
    let evaluation = evaluate_inputs_planned(inputs, options, &mut Plan::Whole, progress)?;
    Ok(evaluation.expect("a whole evaluation"))
}

/// [`evaluate_inputs`] by `plan` (see [`evaluate_run_planned`]).
pub fn evaluate_inputs_planned(
    inputs: RunInputs,
    options: &EvaluateOptions,
    plan: &mut Plan<PartialDistances>,
    progress: &dyn Progress,
) -> Result<Option<FileEvaluation>> {
    options.validate()?;
    if inputs.gt.is_none() {
        return Err(needs_gt());
    }
    let slam = inputs.slam.0.clone();
    let run = LoadedRun::from_inputs(inputs, &options.association, progress)?;
    run.check_submaps(&slam)?;
    let evaluation = evaluate_run_planned(&run, options, plan, progress)?;
    Ok(evaluation.map(|evaluation| FileEvaluation {
        evaluation,
        run,
        options: options.clone(),
    }))
}

fn needs_gt() -> Error {
    Error::parameter("gt", "evaluating joining needs the ground truth")
}

/// The rules evaluated when none are named: the paper's four, or with no descriptors the
/// time rule alone.
pub fn default_rules(with_descriptors: bool) -> Vec<Rule> {
    let mut rules = DEFAULT_RULES.to_vec();
    if !with_descriptors {
        rules.retain(|r| !r.uses_descriptors());
    }
    rules
}

impl FileEvaluation {
    /// The ground truth as read.
    pub fn ground_truth(&self) -> &crate::input::ground_truth::GroundTruth {
        self.run
            .ground_truth
            .as_deref()
            .expect("an evaluation has ground truth")
    }
}
