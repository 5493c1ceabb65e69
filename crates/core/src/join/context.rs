//! What joining at any threshold needs, computed once: the submaps, `S_time`, `S_vpr` of
//! the descriptor, and with ground truth `A_gt` and each submap's own Sim(3) alignment to
//! the ground truth (for the unjoined ATE and for ground-truth relative poses).

use nalgebra::Vector3;
use ndarray::Array2;

use crate::descriptors::{DescriptorMatrix, Metric};
use crate::distances::{Screening, VprDistances, time_distances, vpr_distances_with};
use crate::error::{Error, Result};
use crate::geometry::{Ate, Pose, Sim3, ate_rmse};
use crate::ground_truth::{AdjacencyParams, gt_adjacency};
use crate::progress::{Progress, timed};
use crate::rules::Rule;
use crate::run::{LoadedRun, NamedDescriptors};
use crate::submaps::Submaps;
use crate::timestamp::Nanos;

/// Where the transform of a VPR edge comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RelativePose {
    /// Matched frames are taken to be at the same place (what a system without ground
    /// truth can do).
    #[default]
    SamePlace,
    /// The ground-truth relative pose of each matched pair (the paper's assumption 3): an
    /// upper bound.
    GroundTruth,
}

impl RelativePose {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            RelativePose::SamePlace => "same-place",
            RelativePose::GroundTruth => "gt",
        }
    }
}

impl std::str::FromStr for RelativePose {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "same-place" => Ok(RelativePose::SamePlace),
            "gt" => Ok(RelativePose::GroundTruth),
            _ => Err(Error::Value(format!(
                "expected same-place or gt, found {s:?}"
            ))),
        }
    }
}

/// The parameters of joining (besides the threshold).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct JoinOptions {
    /// The rule whose edges join submaps.
    pub rule: Rule,
    /// The descriptor distance.
    pub metric: Metric,
    /// Where the transforms of VPR edges come from.
    pub relative_pose: RelativePose,
    /// `eps_dist` and `eps_rot` of the ground-truth adjacency (which confirms edges).
    pub adjacency: AdjacencyParams,
    /// The precision of the products that screen frame pairs.
    pub screening: Screening,
}

impl JoinOptions {
    /// The options of joining by `rule`, with the defaults of the command line.
    pub fn new(rule: Rule) -> Self {
        JoinOptions {
            rule,
            metric: Metric::Cosine,
            relative_pose: RelativePose::default(),
            adjacency: AdjacencyParams::default(),
            screening: Screening::default(),
        }
    }

    /// Fails, naming the field, when a parameter is outside its range.
    pub fn validate(&self) -> Result<()> {
        self.adjacency.validate()
    }
}

/// Everything joining needs that does not depend on the threshold.
#[derive(Debug, Clone)]
pub struct JoinContext {
    /// The run: its frames (time-ordered), SLAM poses, optional ground truth, and the
    /// descriptors of the rule (the first method's).
    pub input: LoadedRun,
    /// The options.
    pub options: JoinOptions,
    /// The submaps.
    pub submaps: Submaps,
    /// `S_time`.
    pub s_time: Array2<Nanos>,
    /// `S_vpr`, for rules that use descriptors.
    pub s_vpr: Option<VprDistances>,
    /// `A_gt`, with ground truth.
    pub a_gt: Option<Array2<bool>>,
    /// Each submap's rank in the order of their first frames: what breaks ties, orients
    /// edges and picks each component's reference, so that the submaps' ids do not matter.
    pub rank: Vec<usize>,
    /// Each submap's Sim(3) alignment to the ground truth, with its squared error sum
    /// (`None` without ground truth, or for a submap too small or straight to align).
    pub alignments: Vec<Option<GtAlignment>>,
}

impl JoinContext {
    /// Checks the input and computes the distances and alignments.
    pub fn new(input: LoadedRun, options: JoinOptions, progress: &dyn Progress) -> Result<Self> {
        options.validate()?;
        input.check()?;
        if options.rule.uses_descriptors() && input.descriptors.is_empty() {
            return Err(Error::parameters(
                &["descriptors", "rule"],
                format!(
                    "the rule {} needs descriptors: give `descriptors` NAME=PATH",
                    options.rule
                ),
            ));
        }
        if options.relative_pose == RelativePose::GroundTruth && input.gt_poses.is_none() {
            return Err(Error::parameters(
                &["gt", "relative_pose"],
                "`relative_pose` gt needs the ground truth: give `gt` PATH".into(),
            ));
        }
        let submaps = Submaps::new(&input.timestamps, &input.submap_labels);
        if submaps.is_empty() {
            return Err(Error::Invalid("the run has no frames to join".into()));
        }
        let s_time = timed(progress, "S_time", || time_distances(&submaps));
        let s_vpr = match (input.descriptors.first(), options.rule.uses_descriptors()) {
            (Some(NamedDescriptors { matrix, rows, .. }), true) => {
                Some(timed(progress, "S_vpr", || {
                    vpr_distances_with(
                        matrix,
                        rows,
                        &submaps,
                        options.metric,
                        options.screening,
                        progress,
                    )
                })?)
            }
            _ => None,
        };
        let a_gt = input.gt_poses.as_ref().map(|gt| {
            timed(progress, "ground-truth adjacency", || {
                gt_adjacency(gt, &submaps, &options.adjacency)
            })
        });
        let alignments = (0..submaps.len())
            .map(|j| {
                let gt = input.gt_poses.as_ref()?;
                let frames = submaps.frames_of(j);
                align(
                    frames.iter().map(|&f| input.slam_poses[f].translation),
                    frames.iter().map(|&f| gt[f].translation),
                )
            })
            .collect();
        let mut by_time: Vec<usize> = (0..submaps.len()).collect();
        by_time.sort_by_key(|&j| submaps.frames_of(j)[0]);
        let mut rank = vec![0; submaps.len()];
        for (r, &j) in by_time.iter().enumerate() {
            rank[j] = r;
        }
        Ok(JoinContext {
            input,
            options,
            rank,
            submaps,
            s_time,
            s_vpr,
            a_gt,
            alignments,
        })
    }

    /// The descriptor matrix of the rule and each frame's row in it.
    pub fn descriptors(&self) -> Option<(&DescriptorMatrix, &[usize])> {
        let d = self.input.descriptors.first()?;
        Some((&d.matrix, &d.rows))
    }

    /// The time-ordered frames of submap `j` (their times as [`JoinContext::elapsed`])
    /// and their SLAM poses.
    pub fn submap_track(&self, j: usize) -> (Vec<f64>, Vec<Pose>) {
        let frames = self.submaps.frames_of(j);
        (
            frames.iter().map(|&f| self.elapsed(f)).collect(),
            frames.iter().map(|&f| self.input.slam_poses[f]).collect(),
        )
    }

    /// Seconds from the run's first frame to frame `f` (from the integer timestamps, so
    /// that motion over time does not depend on the clock's offset).
    pub fn elapsed(&self, f: usize) -> f64 {
        (self.input.timestamps[f] - self.input.timestamps[0]).seconds()
    }
}

/// A Sim(3) alignment of estimated positions to the ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtAlignment {
    /// Maps the estimate onto the ground truth.
    pub transform: Sim3,
    /// The sum of the squared position errors after it.
    pub squared_errors: f64,
}

/// The Sim(3) alignment of estimated positions onto reference positions (Umeyama) and the
/// sum of squared errors after it; `None` for fewer than three or degenerate points.
pub fn align(
    estimate: impl Iterator<Item = Vector3<f64>>,
    reference: impl Iterator<Item = Vector3<f64>>,
) -> Option<GtAlignment> {
    let est: Vec<Vector3<f64>> = estimate.collect();
    let reference: Vec<Vector3<f64>> = reference.collect();
    let Ate { rmse, alignment: t } = ate_rmse(&est, &reference).ok()?;
    Some(GtAlignment {
        transform: t,
        squared_errors: rmse * rmse * est.len() as f64,
    })
}
