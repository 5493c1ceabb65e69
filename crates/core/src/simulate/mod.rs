//! Simulation of what a multimap SLAM run over a campus gives, for the demo and for tests:
//! a road network driven in several sessions (or a real ground-truth trajectory), tracking
//! losses that split the run into submaps with their own Sim(3) frames and drift, and the
//! descriptors of simulated VPR methods of different quality drawn from a place-appearance
//! model. Everything here is simulated; nothing is a real measurement.

pub mod appearance;
pub mod merging;
pub mod path;
pub mod roads;
pub mod tracking;
pub mod write;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::geometry::Pose;
use appearance::{MethodSpec, PlaceModel, default_methods, describe};
use path::Path2;
use tracking::{Tracked, TrackingModel, simulate_tracking};

/// The parameters of a simulation.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct SimulationConfig {
    /// Number of sessions (datasets), like the dates of NCLT.
    pub sessions: usize,
    /// Seed of everything; the same seed gives the same bytes.
    pub seed: u64,
    /// Camera frame rate (frames per second).
    pub fps: f64,
    /// Duration of a session in minutes: drawn uniformly from this range.
    pub minutes: (f64, f64),
    /// The simulated VPR methods.
    pub methods: Vec<MethodSpec>,
    /// The tracking-loss model.
    pub tracking: TrackingModel,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        SimulationConfig {
            sessions: 5,
            seed: 1,
            fps: 2.0,
            minutes: (40.0, 80.0),
            methods: default_methods(),
            tracking: TrackingModel::default(),
        }
    }
}

impl SimulationConfig {
    /// Fails unless the frame rate is positive, `0 < min <= max` minutes, and at least one
    /// session is asked for.
    pub fn validate(&self) -> crate::error::Result<()> {
        check_fps(self.fps)?;
        let (min, max) = self.minutes;
        if !(min > 0.0 && max >= min) {
            return Err(crate::Error::parameters(
                &["min_minutes", "max_minutes"],
                "`min_minutes` and `max_minutes`: expected 0 < min <= max".into(),
            ));
        }
        if self.sessions == 0 {
            return Err(crate::error::Error::parameter(
                "sessions",
                "expected at least 1",
            ));
        }
        Ok(())
    }
}

/// Fails unless `fps` is a positive number of frames per second.
fn check_fps(fps: f64) -> crate::error::Result<()> {
    match fps.is_finite() && fps > 0.0 {
        true => Ok(()),
        false => Err(crate::error::Error::parameter(
            "fps",
            format!("expected a positive number of frames per second, found {fps}"),
        )),
    }
}

/// One simulated session: every image with its ground truth, which images were tracked in
/// which submap (and with what SLAM pose), and the descriptors of the tracked frames.
#[derive(Debug, Clone)]
pub struct Session {
    /// The session's name (folder name).
    pub name: String,
    /// Timestamp of every image, seconds, ascending.
    pub times: Vec<f64>,
    /// Ground-truth pose of every image.
    pub gt: Vec<Pose>,
    /// For every image: the submap id and SLAM pose when tracked.
    pub tracked: Vec<Option<Tracked>>,
    /// Per method: its name, dimension and the descriptors of the tracked frames
    /// (row-major, rows in time order).
    pub descriptors: Vec<(String, usize, Vec<f32>)>,
    /// Number of tracking losses drawn.
    pub losses: usize,
}

impl Session {
    /// Number of images.
    pub fn images(&self) -> usize {
        self.times.len()
    }

    /// Number of tracked frames.
    pub fn tracked_frames(&self) -> usize {
        self.tracked.iter().filter(|t| t.is_some()).count()
    }

    /// Number of submaps (distinct ids among the tracked frames).
    pub fn submaps(&self) -> usize {
        let mut ids: Vec<i64> = self.tracked.iter().flatten().map(|t| t.submap).collect();
        ids.sort_unstable();
        ids.dedup();
        ids.len()
    }

    /// Fraction of the images that were tracked.
    pub fn tracked_fraction(&self) -> f64 {
        self.tracked_frames() as f64 / self.images() as f64
    }
}

/// Builds one session over a path: tracking losses, SLAM poses, descriptors.
pub fn simulate_over_path(
    name: &str,
    path: &Path2,
    gt: &[Pose],
    place: &PlaceModel,
    methods: &[MethodSpec],
    tracking_model: &TrackingModel,
    seed: u64,
) -> Session {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (tracked, losses) = simulate_tracking(path, gt, tracking_model, &mut rng);
    let frames: Vec<usize> = (0..tracked.len())
        .filter(|&i| tracked[i].is_some())
        .collect();
    let condition = PlaceModel::new(seed ^ 0xC0FFEE, place.length_scale, place.heading_scale);
    let descriptors = methods
        .par_iter()
        .enumerate()
        .map(|(k, m)| {
            let rows = describe(
                path,
                &frames,
                place,
                &condition,
                m,
                seed + 101 * (k as u64 + 1),
            );
            (m.name.clone(), m.dim, rows)
        })
        .collect();
    Session {
        name: name.to_string(),
        times: path.times.clone(),
        gt: gt.to_vec(),
        tracked,
        descriptors,
        losses,
    }
}

/// Simulates `config.sessions` sessions over one campus road network.
pub fn simulate_campus(config: &SimulationConfig) -> Vec<Session> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let network = roads::campus(&mut rng);
    let place = PlaceModel::campus(config.seed, &network);
    (0..config.sessions)
        .into_par_iter()
        .map(|k| {
            let seed = config.seed.wrapping_mul(1000).wrapping_add(k as u64 + 1);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let minutes = config.minutes.0
                + (config.minutes.1 - config.minutes.0) * rand::Rng::gen_range(&mut rng, 0.0..=1.0);
            let start = 1_326_030_975.0 + 7.0 * 86_400.0 * k as f64;
            let (path, gt) = roads::drive(&network, &mut rng, minutes * 60.0, config.fps, start);
            let mut tracking = config.tracking.clone();
            tracking.hard_zones = network.hard_zones.clone();
            simulate_over_path(
                &format!("session-{}", k + 1),
                &path,
                &gt,
                &place,
                &config.methods,
                &tracking,
                seed,
            )
        })
        .collect()
}

/// Where a session simulated over a real ground truth comes from.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct FromGroundTruth {
    /// The ground-truth file.
    pub path: std::path::PathBuf,
    /// Its format (detected when `None`).
    pub gt_format: Option<crate::input::ground_truth::GtFormat>,
    /// The KITTI times file.
    pub gt_times: Option<std::path::PathBuf>,
    /// Frames at most at this rate.
    pub fps: f64,
    /// Seed of the appearance and tracking models.
    pub seed: u64,
    /// The session's name (default: the file's folder and stem).
    pub name: Option<String>,
}

impl FromGroundTruth {
    /// A session over the ground truth at `path`, with the command line's defaults.
    pub fn new(path: impl Into<std::path::PathBuf>) -> Self {
        FromGroundTruth {
            path: path.into(),
            gt_format: None,
            gt_times: None,
            fps: SimulationConfig::default().fps,
            seed: 1,
            name: None,
        }
    }

    /// The session's name: given, or `<folder>-<stem>` of the file.
    fn name(&self) -> String {
        if let Some(n) = &self.name {
            return n.clone();
        }
        let stem = self
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
        let parent = self
            .path
            .parent()
            .and_then(|p| p.file_name())
            .map(|s| s.to_string_lossy().into_owned());
        match (parent, stem) {
            (Some(p), Some(s)) => format!("{p}-{s}"),
            (None, Some(s)) => s,
            _ => "from-gt".into(),
        }
    }
}

/// Simulated tracking losses and VPR methods over a real ground-truth trajectory, its
/// poses taken at most at `fps` (to within a nanosecond).
pub fn simulate_over_ground_truth(from: &FromGroundTruth) -> crate::error::Result<Session> {
    use crate::timestamp::Nanos;
    check_fps(from.fps)?;
    let (gt, _) = crate::input::ground_truth::read_ground_truth(
        &from.path,
        from.gt_format,
        from.gt_times.as_deref(),
    )?;
    let min_step =
        Nanos::duration_from_seconds_f64(1.0 / from.fps - 1e-9).unwrap_or(Nanos(i64::MAX));
    let mut keep: Vec<usize> = Vec::new();
    for (i, &t) in gt.timestamps.iter().enumerate() {
        if keep
            .last()
            .is_none_or(|&k| t - gt.timestamps[k] >= min_step)
        {
            keep.push(i);
        }
    }
    let times: Vec<f64> = keep.iter().map(|&i| gt.timestamps[i].seconds()).collect();
    let poses: Vec<Pose> = keep.iter().map(|&i| gt.poses[i]).collect();
    if poses.len() < 20 {
        return Err(crate::error::Error::file(
            &from.path,
            "expected at least 20 ground-truth poses to simulate over",
        ));
    }
    let path2 = Path2::from_poses(&times, &poses);
    let mut place = PlaceModel::new(from.seed ^ 0xA11A5, 4.0, 1.5);
    // Two stretches of the route that look like two others.
    let n = path2.xy.len();
    for k in 0..2 {
        let (i, j) = ((n * (2 * k + 1)) / 7, (n * (2 * k + 4)) / 7);
        place.aliases.push((path2.xy[i], path2.xy[j], 25.0));
    }
    Ok(simulate_over_path(
        &from.name(),
        &path2,
        &poses,
        &place,
        &default_methods(),
        &TrackingModel::default(),
        from.seed,
    ))
}
