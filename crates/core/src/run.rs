//! A run loaded for the pipeline: the frames of a multimap trajectory (their timestamps,
//! submaps and SLAM poses), their ground-truth poses when the ground truth is known, and
//! each VPR method's descriptor row of every frame. `evaluate`, `join` and the sequence
//! form of `vpr-eval` all start from one: read from files by [`LoadedRun::read`], or built
//! in memory by [`LoadedRun::new`].
//!
//! With ground truth, only the frames that have a ground-truth pose (by
//! [`associate`]) take part; without it, every frame does.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::descriptors::{DescriptorMatrix, zero_rows_warning};
use crate::error::{Error, Result, plural};
use crate::geometry::Pose;
use crate::ground_truth::{AssociationParams, associate};
use crate::input::TimeUnit;
use crate::input::descriptors::{DescriptorFile, read_descriptor_file, rows_for_frames};
use crate::input::frame_times::{check_tracked_fraction, read_with_unit};
use crate::input::ground_truth::{GroundTruth, GtFormat, read_ground_truth};
use crate::input::slam_log::{SlamLog, read_slam_log};
use crate::input::slam_merges::{SlamMerges, read_slam_merges};
use crate::input::trajectory::{MultimapTrajectory, read_multimap};
use crate::progress::{Progress, Warnings, timed};
use crate::timestamp::{Nanos, span};

/// Where the inputs of one run are, as the command line and `experiments.toml` name them.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct RunFiles {
    /// The multimap trajectory (file or folder).
    pub slam: PathBuf,
    /// Overrides the detection of the trajectory's time unit.
    pub slam_time_unit: Option<TimeUnit>,
    /// The ground truth (`join` works without it).
    pub gt: Option<PathBuf>,
    /// Its format (detected when `None`).
    pub gt_format: Option<GtFormat>,
    /// The KITTI times file.
    pub gt_times: Option<PathBuf>,
    /// The descriptor files, by method name.
    pub descriptors: Vec<(String, PathBuf)>,
    /// Timestamps of every image, for the tracked fraction.
    pub frame_times: Option<PathBuf>,
    /// The map that holds each submap at the end of the run (the SLAM system's own merging).
    pub slam_merges: Option<PathBuf>,
    /// The SLAM system's console output (ORB-SLAM3's), for its counts of maps, merges, loops.
    pub slam_log: Option<PathBuf>,
}

impl RunFiles {
    /// A trajectory and its ground truth, nothing else.
    pub fn new(slam: impl Into<PathBuf>, gt: Option<PathBuf>) -> Self {
        RunFiles {
            slam: slam.into(),
            gt,
            ..RunFiles::default()
        }
    }
}

/// The inputs of a run once read from files, or given as arrays in memory (Python): what
/// [`LoadedRun::from_inputs`] combines. Each carries the path that messages name it by (for
/// an array, a label such as `slam`).
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct RunInputs {
    /// The multimap trajectory, and its path or label.
    pub slam: (PathBuf, MultimapTrajectory),
    /// The ground truth, and its path or label.
    pub gt: Option<(PathBuf, GroundTruth)>,
    /// The descriptors of each method (each file's `path` is its path or label).
    pub descriptors: Vec<(String, DescriptorFile)>,
    /// Timestamps of every image (path or label, ascending times, the unit they were read in).
    pub frame_times: Option<(PathBuf, Vec<Nanos>, TimeUnit)>,
    /// The SLAM system's own merging.
    pub slam_merges: Option<SlamMerges>,
    /// The counts of the SLAM system's console output.
    pub slam_log: Option<SlamLog>,
}

impl RunInputs {
    /// A trajectory alone.
    pub fn new(slam: impl Into<PathBuf>, trajectory: MultimapTrajectory) -> Self {
        RunInputs {
            slam: (slam.into(), trajectory),
            gt: None,
            descriptors: Vec::new(),
            frame_times: None,
            slam_merges: None,
            slam_log: None,
        }
    }

    /// Reads every file of `files`.
    pub fn read(files: &RunFiles, progress: &dyn Progress) -> Result<RunInputs> {
        let names: Vec<&str> = files.descriptors.iter().map(|(n, _)| n.as_str()).collect();
        check_names(&names)?;
        let trajectory = timed(progress, "read trajectory", || {
            read_multimap(&files.slam, files.slam_time_unit)
        })?;
        let mut inputs = RunInputs::new(&files.slam, trajectory);
        if let Some(path) = &files.gt {
            let (gt, _) = timed(progress, "read ground truth", || {
                read_ground_truth(path, files.gt_format, files.gt_times.as_deref())
            })?;
            inputs.gt = Some((path.clone(), gt));
        }
        inputs.descriptors = timed(progress, "read descriptors", || {
            files
                .descriptors
                .iter()
                .map(|(name, p)| Ok((name.clone(), read_descriptor_file(p)?)))
                .collect::<Result<Vec<_>>>()
        })?;
        if let Some(p) = &files.frame_times {
            let (times, unit) = read_with_unit(p)?;
            inputs.frame_times = Some((p.clone(), times, unit));
        }
        inputs.slam_merges = files
            .slam_merges
            .as_deref()
            .map(read_slam_merges)
            .transpose()?;
        inputs.slam_log = files.slam_log.as_deref().map(read_slam_log).transpose()?;
        Ok(inputs)
    }
}

/// One VPR method's descriptors for the frames of a [`LoadedRun`].
#[derive(Debug, Clone)]
pub struct NamedDescriptors {
    /// The method's name.
    pub name: String,
    /// The descriptor matrix (shared, so that a front end may keep it).
    pub matrix: Arc<DescriptorMatrix>,
    /// The descriptor row of each frame of the run.
    pub rows: Vec<usize>,
}

/// The frames of a run that take part in the pipeline, with what was learnt reading them.
#[derive(Debug, Clone)]
pub struct LoadedRun {
    /// Timestamps, ascending.
    pub timestamps: Vec<Nanos>,
    /// The SLAM submap id of each frame.
    pub submap_labels: Vec<i64>,
    /// The SLAM pose of each frame, in its submap's frame.
    pub slam_poses: Vec<Pose>,
    /// The ground-truth pose of each frame, when the ground truth is known.
    pub gt_poses: Option<Vec<Pose>>,
    /// The descriptors of each VPR method, in the order given.
    pub descriptors: Vec<NamedDescriptors>,
    /// Frames in the trajectory, before frames without ground truth were left out.
    pub frames_total: usize,
    /// Frames left out because no ground truth lies close enough in time.
    pub frames_without_gt: usize,
    /// The tracked fraction of the images, when their timestamps were given.
    pub tracked_fraction: Option<f64>,
    /// Warnings for the user (repeated stamps, frames without ground truth, blank images).
    pub warnings: Vec<String>,
    /// The ground truth as read, when it was read from a file.
    pub ground_truth: Option<Arc<GroundTruth>>,
    /// The SLAM system's own merging, checked against the trajectory's submaps.
    pub slam_merges: Option<SlamMerges>,
    /// The counts of the SLAM system's console output.
    pub slam_log: Option<SlamLog>,
    /// Both clocks' ranges, for messages about frames without ground truth.
    clocks: Option<String>,
}

impl LoadedRun {
    /// A run of frames built in memory, without ground truth or descriptors.
    pub fn new(timestamps: Vec<Nanos>, submap_labels: Vec<i64>, slam_poses: Vec<Pose>) -> Self {
        LoadedRun {
            frames_total: timestamps.len(),
            timestamps,
            submap_labels,
            slam_poses,
            gt_poses: None,
            descriptors: Vec::new(),
            frames_without_gt: 0,
            tracked_fraction: None,
            warnings: Vec::new(),
            ground_truth: None,
            slam_merges: None,
            slam_log: None,
            clocks: None,
        }
    }

    /// The run with the ground-truth pose of each frame.
    pub fn with_gt(mut self, gt_poses: Vec<Pose>) -> Self {
        self.gt_poses = Some(gt_poses);
        self
    }

    /// The run with one more method's descriptors: `rows[f]` is frame `f`'s row.
    pub fn with_descriptors(
        mut self,
        name: impl Into<String>,
        matrix: Arc<DescriptorMatrix>,
        rows: Vec<usize>,
    ) -> Self {
        self.descriptors.push(NamedDescriptors {
            name: name.into(),
            matrix,
            rows,
        });
        self
    }

    /// Frames of the run.
    pub fn len(&self) -> usize {
        self.timestamps.len()
    }

    /// Whether the run has no frames.
    pub fn is_empty(&self) -> bool {
        self.timestamps.is_empty()
    }

    /// Fails unless every frame has a submap, a SLAM pose, a ground-truth pose (when
    /// known) and a descriptor row inside each matrix.
    pub fn check(&self) -> Result<()> {
        let n = self.len();
        if self.submap_labels.len() != n
            || self.slam_poses.len() != n
            || self.gt_poses.as_ref().is_some_and(|g| g.len() != n)
        {
            return Err(Error::Invalid(
                "every frame needs a timestamp, a submap id and a pose".into(),
            ));
        }
        for d in &self.descriptors {
            let rows = d.matrix.rows();
            if d.rows.len() != n || d.rows.iter().any(|&r| r >= rows) {
                return Err(Error::Mismatch(format!(
                    "descriptors {}: expected a row below {rows} for each of the {}",
                    d.name,
                    plural(n, "frame")
                )));
            }
        }
        Ok(())
    }

    /// The ground-truth poses, or an error saying that `what` needs them.
    pub fn require_gt(&self, what: &str) -> Result<&[Pose]> {
        self.gt_poses.as_deref().ok_or_else(|| {
            Error::parameters(
                &["gt"],
                format!("{what} needs the ground truth: give `gt` PATH"),
            )
        })
    }

    /// Reads the run's files: the trajectory, the descriptors matched to its frames, and
    /// with ground truth only the frames that have it.
    pub fn read(
        files: &RunFiles,
        association: &AssociationParams,
        progress: &dyn Progress,
    ) -> Result<LoadedRun> {
        LoadedRun::from_inputs(RunInputs::read(files, progress)?, association, progress)
    }

    /// The run of inputs read from files or given in memory: the descriptors matched to the
    /// trajectory's frames, and with ground truth only the frames that have it.
    pub fn from_inputs(
        inputs: RunInputs,
        association: &AssociationParams,
        progress: &dyn Progress,
    ) -> Result<LoadedRun> {
        let names: Vec<&str> = inputs.descriptors.iter().map(|(n, _)| n.as_str()).collect();
        check_names(&names)?;
        let trajectory = &inputs.slam.1;
        let mut warnings = Warnings::new(progress);
        warnings.extend(trajectory.repeated.iter().map(|r| r.warning()));
        if let Some((path, gt)) = &inputs.gt {
            warnings.extend(gt.warnings(path));
        }
        for (_, file) in &inputs.descriptors {
            warnings.extend(zero_rows_warning(&file.path, &file.matrix));
        }
        let (mut run, rows) = match inputs.gt {
            Some((path, gt)) => timed(progress, "associate ground truth", || {
                let label = path.display().to_string();
                with_ground_truth(trajectory, gt, &label, &inputs.descriptors, association)
            })?,
            None => without_ground_truth(trajectory, &inputs.descriptors)?,
        };
        warnings.extend(run.frames_without_gt_warning(association));
        if let Some((path, images, unit)) = &inputs.frame_times {
            let tracked = trajectory.timestamps();
            let (fraction, warning) = check_tracked_fraction(path, images, *unit, &tracked)?;
            warnings.extend(warning);
            run.tracked_fraction = Some(fraction);
        }
        if let Some(merges) = &inputs.slam_merges {
            let known = trajectory.frames.iter().map(|f| f.submap).collect();
            merges.check_submaps(&known)?;
        }
        run.slam_merges = inputs.slam_merges;
        run.slam_log = inputs.slam_log;
        for ((name, file), rows) in inputs.descriptors.into_iter().zip(rows) {
            run = run.with_descriptors(name, Arc::new(file.matrix), rows);
        }
        run.warnings = warnings.into_list();
        Ok(run)
    }

    /// The warning about frames left out for lack of ground truth (`None` when every frame
    /// has it); when most are left out, it names both clocks.
    fn frames_without_gt_warning(&self, association: &AssociationParams) -> Option<String> {
        let (left, total) = (self.frames_without_gt, self.frames_total);
        if left == 0 {
            return None;
        }
        let mut w = format!(
            "{left} of {total} frames have no ground truth within {} s and are left out",
            association.max_diff
        );
        if 2 * left > total
            && let Some(clocks) = &self.clocks
        {
            w.push_str(&format!(" ({clocks})"));
        }
        Some(w)
    }

    /// Fails, naming the trajectory file, when fewer than two submaps have ground truth.
    pub fn check_submaps(&self, slam: &Path) -> Result<()> {
        let mut ids = self.submap_labels.clone();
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
                self.clocks.as_deref().unwrap_or_default()
            ));
        }
        Err(Error::file(slam, message))
    }
}

/// Fails when a method name is given twice.
fn check_names(names: &[&str]) -> Result<()> {
    for (k, name) in names.iter().enumerate() {
        if names[..k].contains(name) {
            return Err(Error::parameters(
                &["descriptors"],
                format!("descriptors: the name {name:?} is given twice"),
            ));
        }
    }
    Ok(())
}

/// Why a run cannot be evaluated with `submaps` submaps.
pub(crate) fn too_few_submaps(submaps: usize) -> String {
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
         (`slam_time_unit` s|ns sets the trajectory's)",
        span(times),
        span(&gt.timestamps)
    )
}

/// The descriptor row of every frame ([`rows_for_frames`]); when a file has one row per row
/// of the trajectory as given, before its repeated timestamps were skipped, the message
/// says so.
fn frame_rows(
    file: &DescriptorFile,
    times: &[Nanos],
    trajectory: &MultimapTrajectory,
) -> Result<Vec<usize>> {
    rows_for_frames(file, times).map_err(|e| match &trajectory.repeated {
        Some(r) if file.timestamps.is_none() && file.matrix.rows() == times.len() + r.count => {
            Error::file(
                &file.path,
                format!(
                    "expected one descriptor row per trajectory frame ({}), found {}: the trajectory \
                     repeats a timestamp in {} and keeps the first of each ({}:{}); leave out the \
                     descriptors of the skipped rows, or use an .npz with timestamps",
                    plural(times.len(), "frame"),
                    plural(file.matrix.rows(), "row"),
                    plural(r.count, "row"),
                    r.path.display(),
                    r.line
                ),
            )
        }
        _ => e,
    })
}

/// Every frame of the trajectory, with each file's rows.
fn without_ground_truth(
    trajectory: &MultimapTrajectory,
    files: &[(String, DescriptorFile)],
) -> Result<(LoadedRun, Vec<Vec<usize>>)> {
    let times = trajectory.timestamps();
    let rows = files
        .iter()
        .map(|(_, f)| frame_rows(f, &times, trajectory))
        .collect::<Result<Vec<_>>>()?;
    let loaded = LoadedRun::new(
        times,
        trajectory.frames.iter().map(|f| f.submap).collect(),
        trajectory.frames.iter().map(|f| f.pose).collect(),
    );
    Ok((loaded, rows))
}

/// Associates ground truth with the trajectory's frames, keeps the frames that have it, and
/// matches every descriptor file to those frames.
fn with_ground_truth(
    trajectory: &MultimapTrajectory,
    gt: GroundTruth,
    gt_label: &str,
    files: &[(String, DescriptorFile)],
    association: &AssociationParams,
) -> Result<(LoadedRun, Vec<Vec<usize>>)> {
    let times = trajectory.timestamps();
    let poses = associate(&gt, &times, association);
    let kept: Vec<usize> = (0..times.len()).filter(|&i| poses[i].is_some()).collect();
    if kept.is_empty() {
        return Err(Error::Mismatch(format!(
            "{gt_label}: the ground truth covers none of the trajectory's {} ({})",
            plural(times.len(), "frame"),
            clocks(&gt, &times)
        )));
    }
    let mut rows = Vec::with_capacity(files.len());
    for (_, file) in files {
        let all = frame_rows(file, &times, trajectory)?;
        rows.push(kept.iter().map(|&i| all[i]).collect());
    }
    let mut loaded = LoadedRun::new(
        kept.iter().map(|&i| times[i]).collect(),
        kept.iter().map(|&i| trajectory.frames[i].submap).collect(),
        kept.iter().map(|&i| trajectory.frames[i].pose).collect(),
    )
    .with_gt(kept.iter().map(|&i| poses[i].expect("kept")).collect());
    loaded.frames_total = times.len();
    loaded.frames_without_gt = times.len() - kept.len();
    loaded.clocks = Some(clocks(&gt, &times));
    loaded.ground_truth = Some(Arc::new(gt));
    Ok((loaded, rows))
}
