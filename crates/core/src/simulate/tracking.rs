//! Tracking losses and the submaps they leave: a loss hazard that rises at fast turns and in
//! hard zones, a lost gap after each loss, and a new submap whose first frame is the origin
//! of its own frame (as ORB-SLAM3 starts a map), with an unknown scale (monocular) and drift
//! in scale and heading.

use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Exp, Normal};

use super::path::Path2;
use crate::geometry::Pose;

/// The parameters of the tracking-loss model.
#[derive(Debug, Clone)]
pub struct TrackingModel {
    /// Losses per minute on a straight road outside hard zones.
    pub base_rate_per_min: f64,
    /// Extra losses per minute per rad/s of yaw rate.
    pub turn_rate_per_min: f64,
    /// Extra losses per minute inside a hard zone.
    pub hard_rate_per_min: f64,
    /// Zones where tracking is hard: (centre, radius).
    pub hard_zones: Vec<([f64; 2], f64)>,
    /// Mean duration of the lost gap after a loss, seconds (at least 1 s).
    pub gap_mean_s: f64,
    /// Submaps with fewer frames are discarded (their frames count as untracked).
    pub min_submap_frames: usize,
}

impl Default for TrackingModel {
    fn default() -> Self {
        TrackingModel {
            base_rate_per_min: 0.25,
            turn_rate_per_min: 4.0,
            hard_rate_per_min: 2.0,
            hard_zones: Vec::new(),
            gap_mean_s: 6.0,
            min_submap_frames: 5,
        }
    }
}

/// A tracked frame: its submap and its pose in that submap's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracked {
    /// The submap id (increasing with creation; discarded maps leave gaps).
    pub submap: i64,
    /// The SLAM pose in the submap's frame.
    pub pose: Pose,
}

/// Draws the tracking of every image of `path`; returns it with the number of losses.
pub fn simulate_tracking<R: Rng>(
    path: &Path2,
    gt: &[Pose],
    model: &TrackingModel,
    rng: &mut R,
) -> (Vec<Option<Tracked>>, usize) {
    let n = path.times.len();
    let mut out: Vec<Option<Tracked>> = vec![None; n];
    let gap = Exp::new(1.0 / model.gap_mean_s.max(1e-3)).expect("valid rate");
    let scale_walk = Normal::new(0.0f64, 0.002).expect("valid normal");
    let yaw_walk = Normal::new(0.0f64, 0.0015).expect("valid normal");
    let mut next_id: i64 = 0;
    let mut losses = 0;
    let mut i = 0;
    while i < n {
        // a new submap starts at image i
        let id = next_id;
        next_id += 1;
        let mut scale: f64 = (rng.gen_range(-1.2f64..1.2)).exp();
        let mut pose = Pose::identity();
        let start = i;
        out[i] = Some(Tracked { submap: id, pose });
        i += 1;
        while i < n {
            let dt = path.times[i] - path.times[i - 1];
            let in_zone = model.hard_zones.iter().any(|(c, r)| {
                (path.xy[i][0] - c[0]).powi(2) + (path.xy[i][1] - c[1]).powi(2) < r * r
            });
            let rate = model.base_rate_per_min
                + model.turn_rate_per_min * path.yaw_rate(i)
                + if in_zone {
                    model.hard_rate_per_min
                } else {
                    0.0
                };
            if rng.gen_bool(1.0 - (-rate * dt / 60.0).exp()) {
                break;
            }
            // relative motion in the body frame, with drift in scale and heading
            let rel_rot = gt[i - 1].rotation.inverse() * gt[i].rotation;
            let rel_t = gt[i - 1].rotation.inverse() * (gt[i].translation - gt[i - 1].translation);
            scale *= scale_walk.sample(rng).exp();
            let drift = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_walk.sample(rng));
            pose = Pose {
                translation: pose.translation + pose.rotation * (rel_t * scale),
                rotation: pose.rotation * drift * rel_rot,
            };
            out[i] = Some(Tracked { submap: id, pose });
            i += 1;
        }
        if i - start < model.min_submap_frames {
            for o in &mut out[start..i] {
                *o = None;
            }
        }
        if i < n {
            losses += 1;
            let lost = 1.0 + gap.sample(rng);
            let resume = path.times[i - 1] + lost;
            while i < n && path.times[i] < resume {
                i += 1;
            }
        }
    }
    (out, losses)
}
