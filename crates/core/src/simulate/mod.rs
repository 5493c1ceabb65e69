//! Simulation of what a multimap SLAM run over a campus gives, for the demo and for tests:
//! a road network driven in several sessions (or a real ground-truth trajectory), tracking
//! losses that split the run into submaps with their own Sim(3) frames and drift, and the
//! descriptors of simulated VPR methods of different quality drawn from a place-appearance
//! model. Everything here is simulated; nothing is a real measurement.

pub mod appearance;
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
