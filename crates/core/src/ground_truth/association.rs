//! Association of ground-truth poses with SLAM frames by timestamp.
//!
//! For a frame at time `t`, with `g0 <= t <= g1` the two bracketing ground-truth samples:
//! when both lie within `max_gap` of `t`, the pose is interpolated (linear in position,
//! slerp in orientation); otherwise the nearer of the two is taken when it lies within
//! `max_diff` of `t`; otherwise the frame has no ground truth.

use crate::geometry::Pose;
use crate::input::ground_truth::GroundTruth;
use crate::timestamp::{Nanos, nearest};

/// Tolerances of the association, in seconds (compared, to the nearest nanosecond, with
/// the integer timestamps).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct AssociationParams {
    /// Interpolate when both bracketing samples lie within this of the frame (default 0.1 s).
    pub max_gap: f64,
    /// Otherwise take the nearest sample when it lies within this (default 0.02 s).
    pub max_diff: f64,
}

impl Default for AssociationParams {
    fn default() -> Self {
        AssociationParams {
            max_gap: 0.1,
            max_diff: 0.02,
        }
    }
}

impl AssociationParams {
    /// Interpolate within `max_gap` seconds, else take the nearest sample within `max_diff`.
    pub fn new(max_gap: f64, max_diff: f64) -> Self {
        AssociationParams { max_gap, max_diff }
    }

    /// Fails unless both tolerances are non-negative (`gt_max_gap`, `t_max_diff`).
    pub fn validate(&self) -> crate::error::Result<()> {
        crate::error::check_seconds("t_max_diff", self.max_diff)?;
        crate::error::check_seconds("gt_max_gap", self.max_gap)
    }

    /// `(max_gap, max_diff)` in nanoseconds (negative or NaN tolerances match nothing).
    fn tolerances(&self) -> (Nanos, Nanos) {
        let ns = |s: f64| match s >= 0.0 {
            true => Nanos::duration_from_seconds_f64(s).unwrap_or(Nanos(i64::MAX)),
            false => Nanos(-1),
        };
        (ns(self.max_gap), ns(self.max_diff))
    }
}

/// The ground-truth pose of every frame (`None` where there is none).
pub fn associate(
    gt: &GroundTruth,
    times: &[Nanos],
    params: &AssociationParams,
) -> Vec<Option<Pose>> {
    let tolerances = params.tolerances();
    times.iter().map(|&t| pose_at(gt, t, tolerances)).collect()
}

fn pose_at(gt: &GroundTruth, t: Nanos, (max_gap, max_diff): (Nanos, Nanos)) -> Option<Pose> {
    let ts = &gt.timestamps;
    let k = ts.partition_point(|&s| s < t);
    if k < ts.len() && ts[k] == t {
        return Some(gt.poses[k]);
    }
    let before = k.checked_sub(1);
    let after = (k < ts.len()).then_some(k);
    if let (Some(a), Some(b)) = (before, after)
        && t - ts[a] <= max_gap
        && ts[b] - t <= max_gap
    {
        let s = (t - ts[a]).0 as f64 / (ts[b] - ts[a]).0 as f64;
        return Some(gt.poses[a].interpolate(&gt.poses[b], s));
    }
    nearest(ts, t)
        .filter(|&i| ts[i].abs_diff(t) <= max_diff)
        .map(|i| gt.poses[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn gt(times: &[f64]) -> GroundTruth {
        GroundTruth {
            timestamps: times.iter().map(|&t| secs(t)).collect(),
            poses: times
                .iter()
                .map(|&t| Pose {
                    translation: Vector3::new(t * 10.0, 0.0, 0.0),
                    rotation: nalgebra::UnitQuaternion::identity(),
                })
                .collect(),
            skipped_rows: 0,
            duplicate_rows: Vec::new(),
        }
    }

    fn secs(t: f64) -> Nanos {
        Nanos::from_seconds_f64(t).unwrap()
    }

    #[test]
    fn interpolates_nearest_or_none() {
        let g = gt(&[0.0, 0.1, 1.0]);
        let p = AssociationParams::default().tolerances();
        let x = |o: Option<Pose>| o.map(|p| p.translation.x);
        // bracketed within 0.1 s on both sides: interpolated
        assert!((x(pose_at(&g, secs(0.05), p)).unwrap() - 0.5).abs() < 1e-12);
        // exact hit
        assert_eq!(x(pose_at(&g, secs(0.1), p)), Some(1.0));
        // gap of 0.9 s: nearest within 0.02 s
        assert_eq!(x(pose_at(&g, secs(0.115), p)), Some(1.0));
        assert_eq!(x(pose_at(&g, secs(0.985), p)), Some(10.0));
        // nothing within 0.02 s
        assert_eq!(x(pose_at(&g, secs(0.5), p)), None);
        // before the first and after the last sample
        assert_eq!(x(pose_at(&g, secs(-0.01), p)), Some(0.0));
        assert_eq!(x(pose_at(&g, secs(1.05), p)), None);
    }
}
