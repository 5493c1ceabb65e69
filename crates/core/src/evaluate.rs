//! The whole pipeline for one run: frames with ground truth, submaps, `S_time`, `S_vpr` per
//! descriptor, `A_gt` and its reachability classes, and for every rule the curve and its AUC.

use std::path::PathBuf;

use ndarray::Array2;

use crate::descriptors::{DescriptorMatrix, Metric};
use crate::distances::{Screening, VprDistances, time_distances, vpr_distances_with};
use crate::error::{Error, Result, plural};
use crate::geometry::Pose;
use crate::ground_truth::{AdjacencyParams, AssociationParams, associate, gt_adjacency};
use crate::input::TimeUnit;
use crate::input::descriptors::{DescriptorFile, read_descriptor_file, rows_for_frames};
use crate::input::frame_times::checked_tracked_fraction;
use crate::input::ground_truth::{GroundTruth, GtFormat, read_ground_truth};
use crate::input::trajectory::{MultimapTrajectory, read_multimap};
use crate::progress::{Progress, timed};
use crate::rules::{DEFAULT_RULES, Rule};
use crate::submaps::Submaps;
use crate::sweep::curve::Edge;
use crate::sweep::{Curve, components, sweep};
use crate::timestamp::{Nanos, span};

/// The parameters of an evaluation; `Default` gives the paper's.
#[derive(Debug, Clone, PartialEq)]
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

/// The frames of a run that take part in the evaluation, each with its ground-truth pose.
#[derive(Debug, Clone)]
pub struct Run {
    /// Timestamps, ascending.
    pub timestamps: Vec<Nanos>,
    /// The SLAM submap id of each frame.
    pub submap_labels: Vec<i64>,
    /// The ground-truth pose of each frame.
    pub gt_poses: Vec<Pose>,
}

/// One VPR method's descriptors for the frames of a [`Run`].
#[derive(Debug, Clone)]
pub struct NamedDescriptors<'a> {
    /// The method's name, as given on the command line.
    pub name: String,
    /// The descriptor matrix.
    pub matrix: &'a DescriptorMatrix,
    /// The descriptor row of each frame of the run.
    pub rows: Vec<usize>,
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

/// Runs the pipeline on the frames of `run` with the given descriptors.
pub fn evaluate_run(
    run: &Run,
    descriptors: &[NamedDescriptors<'_>],
    options: &EvaluateOptions,
    progress: &dyn Progress,
) -> Result<Evaluation> {
    let n = run.timestamps.len();
    if run.submap_labels.len() != n || run.gt_poses.len() != n {
        return Err(Error::Invalid(
            "every frame needs a timestamp, a submap id and a ground-truth pose".into(),
        ));
    }
    let submaps = Submaps::new(&run.timestamps, &run.submap_labels);
    if submaps.len() < 2 {
        return Err(Error::Invalid(too_few_submaps(submaps.len())));
    }
    if options.rules.iter().any(Rule::uses_descriptors) && descriptors.is_empty() {
        return Err(Error::Invalid(
            "the rules vpr and comb need descriptors: give --descriptors NAME=PATH".into(),
        ));
    }
    let s_time = timed(progress, "S_time", || time_distances(&submaps));
    let a_gt = timed(progress, "ground-truth adjacency", || {
        gt_adjacency(&run.gt_poses, &submaps, &options.adjacency)
    });
    let gt_class = components(&a_gt);
    let mut s_vpr = Vec::with_capacity(descriptors.len());
    for d in descriptors {
        let v = timed(progress, &format!("S_vpr {}", d.name), || {
            vpr_distances_with(
                d.matrix,
                &d.rows,
                &submaps,
                options.metric,
                options.screening,
                progress,
            )
        })
        .map_err(|e| Error::Invalid(format!("descriptors {}: {e}", d.name)))?;
        s_vpr.push((d.name.clone(), v));
    }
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
    Ok(Evaluation {
        submaps,
        s_time,
        s_vpr,
        a_gt,
        gt_class,
        results,
    })
}

/// The frames of a trajectory that have ground truth, ready for [`evaluate_run`], with the
/// descriptor rows of each descriptor file for those frames.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The frames with ground truth.
    pub run: Run,
    /// Frames in the trajectory.
    pub frames_total: usize,
    /// Frames left out because no ground truth lies close enough in time.
    pub frames_without_gt: usize,
    /// For each descriptor file, the row of each frame of `run`.
    pub rows: Vec<Vec<usize>>,
    /// The SLAM pose (in its submap's frame) of each frame of `run`.
    pub slam_poses: Vec<Pose>,
}

/// Why a run cannot be evaluated with `submaps` submaps.
fn too_few_submaps(submaps: usize) -> String {
    format!(
        "the run has {} with ground truth: at least two are needed to evaluate joining",
        plural(submaps, "submap")
    )
}

/// The clocks of the trajectory and of the ground truth, for messages about frames left
/// out: both ranges exactly, and what to try.
fn clocks(gt: &GroundTruth, times: &[Nanos]) -> String {
    format!(
        "trajectory {}, ground truth {}; check that both use the same clock and unit \
         (--slam-time-unit s|ns sets the trajectory's)",
        span(times),
        span(&gt.timestamps)
    )
}

/// Associates ground truth with the trajectory's frames, keeps the frames that have it, and
/// matches every descriptor file to those frames.
pub fn prepare(
    trajectory: &MultimapTrajectory,
    gt: &GroundTruth,
    gt_label: &str,
    descriptor_files: &[&DescriptorFile],
    association: &AssociationParams,
) -> Result<Prepared> {
    let times = trajectory.timestamps();
    let poses = associate(gt, &times, association);
    let kept: Vec<usize> = (0..times.len()).filter(|&i| poses[i].is_some()).collect();
    if kept.is_empty() {
        return Err(Error::Invalid(format!(
            "{gt_label}: the ground truth covers none of the trajectory's {} ({})",
            plural(times.len(), "frame"),
            clocks(gt, &times)
        )));
    }
    let mut rows = Vec::with_capacity(descriptor_files.len());
    for file in descriptor_files {
        let all = rows_for_frames(file, &times)?;
        rows.push(kept.iter().map(|&i| all[i]).collect());
    }
    let run = Run {
        timestamps: kept.iter().map(|&i| times[i]).collect(),
        submap_labels: kept.iter().map(|&i| trajectory.frames[i].submap).collect(),
        gt_poses: kept.iter().map(|&i| poses[i].expect("kept")).collect(),
    };
    Ok(Prepared {
        run,
        frames_total: times.len(),
        frames_without_gt: times.len() - kept.len(),
        rows,
        slam_poses: kept.iter().map(|&i| trajectory.frames[i].pose).collect(),
    })
}

impl Prepared {
    /// The warning about frames left out for lack of ground truth (`None` when every frame
    /// has it); when most are left out, it names both clocks.
    pub fn frames_without_gt_warning(
        &self,
        gt: &GroundTruth,
        trajectory: &MultimapTrajectory,
        association: &AssociationParams,
    ) -> Option<String> {
        let (left, total) = (self.frames_without_gt, self.frames_total);
        if left == 0 {
            return None;
        }
        let mut w = format!(
            "{left} of {total} frames have no ground truth within {} s and are left out",
            association.max_diff
        );
        if 2 * left > total {
            w.push_str(&format!(" ({})", clocks(gt, &trajectory.timestamps())));
        }
        Some(w)
    }

    /// Fails, naming the trajectory file, when fewer than two submaps have ground truth.
    pub fn check_submaps(
        &self,
        slam: &std::path::Path,
        gt: &GroundTruth,
        trajectory: &MultimapTrajectory,
    ) -> Result<()> {
        let mut ids = self.run.submap_labels.clone();
        ids.sort_unstable();
        ids.dedup();
        if ids.len() >= 2 {
            return Ok(());
        }
        let mut message = too_few_submaps(ids.len());
        if self.frames_without_gt > 0 {
            message.push_str(&format!(
                " ({} of {} frames have ground truth: {})",
                self.frames_total - self.frames_without_gt,
                self.frames_total,
                clocks(gt, &trajectory.timestamps())
            ));
        }
        Err(Error::file(slam, message))
    }
}

/// Where the inputs of one run are, as the command line and `experiments.toml` name them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunFiles {
    /// The multimap trajectory (file or folder).
    pub slam: PathBuf,
    /// Overrides the detection of the trajectory's time unit.
    pub slam_time_unit: Option<TimeUnit>,
    /// The ground truth.
    pub gt: PathBuf,
    /// Its format (detected when `None`).
    pub gt_format: Option<GtFormat>,
    /// The KITTI times file.
    pub gt_times: Option<PathBuf>,
    /// The descriptor files, by method name.
    pub descriptors: Vec<(String, PathBuf)>,
    /// Timestamps of every image, for the tracked fraction.
    pub frame_times: Option<PathBuf>,
}

/// The evaluation of a run read from files, with what was read.
#[derive(Debug, Clone)]
pub struct FileEvaluation {
    /// The pipeline's results.
    pub evaluation: Evaluation,
    /// The evaluated frames and their descriptor rows.
    pub prepared: Prepared,
    /// The ground truth as read.
    pub gt: GroundTruth,
    /// The tracked fraction of the images, when their timestamps were given.
    pub tracked_fraction: Option<f64>,
    /// Warnings for the user (frames without ground truth, skipped rows).
    pub warnings: Vec<String>,
}

/// Reads the inputs of a run and evaluates it.
pub fn evaluate_files(
    files: &RunFiles,
    options: &EvaluateOptions,
    progress: &dyn Progress,
) -> Result<FileEvaluation> {
    let mut warnings = Vec::new();
    for (k, (name, _)) in files.descriptors.iter().enumerate() {
        if files.descriptors[..k].iter().any(|(n, _)| n == name) {
            return Err(Error::Invalid(format!(
                "descriptors: the name {name:?} is given twice"
            )));
        }
    }
    let trajectory = timed(progress, "read trajectory", || {
        read_multimap(&files.slam, files.slam_time_unit)
    })?;
    if let Some(r) = &trajectory.repeated {
        warnings.push(r.warning());
    }
    let (gt, _) = timed(progress, "read ground truth", || {
        read_ground_truth(&files.gt, files.gt_format, files.gt_times.as_deref())
    })?;
    warnings.extend(gt.warnings(&files.gt));
    let descriptor_files = timed(progress, "read descriptors", || {
        files
            .descriptors
            .iter()
            .map(|(_, p)| read_descriptor_file(p))
            .collect::<Result<Vec<_>>>()
    })?;
    for ((_, path), file) in files.descriptors.iter().zip(&descriptor_files) {
        warnings.extend(crate::descriptors::zero_rows_warning(path, &file.matrix));
    }
    let refs: Vec<&DescriptorFile> = descriptor_files.iter().collect();
    let prepared = timed(progress, "associate ground truth", || {
        prepare(
            &trajectory,
            &gt,
            &files.gt.display().to_string(),
            &refs,
            &options.association,
        )
    })?;
    warnings.extend(prepared.frames_without_gt_warning(&gt, &trajectory, &options.association));
    prepared.check_submaps(&files.slam, &gt, &trajectory)?;
    let tracked_fraction = match &files.frame_times {
        Some(p) => {
            let (fraction, warning) = checked_tracked_fraction(p, &trajectory.timestamps())?;
            warnings.extend(warning);
            Some(fraction)
        }
        None => None,
    };
    let named: Vec<NamedDescriptors<'_>> = files
        .descriptors
        .iter()
        .zip(&descriptor_files)
        .zip(&prepared.rows)
        .map(|(((name, _), file), rows)| NamedDescriptors {
            name: name.clone(),
            matrix: &file.matrix,
            rows: rows.clone(),
        })
        .collect();
    let evaluation = evaluate_run(&prepared.run, &named, options, progress)?;
    Ok(FileEvaluation {
        evaluation,
        prepared,
        gt,
        tracked_fraction,
        warnings,
    })
}
