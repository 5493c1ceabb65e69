//! A trajectory in the ground plane: what the appearance and tracking models look at.

use nalgebra::Vector3;

use crate::geometry::Pose;
use crate::geometry::projection::principal_plane;

/// Positions in the ground plane and headings (direction of motion) at each image.
#[derive(Debug, Clone, Default)]
pub struct Path2 {
    /// Timestamps in seconds.
    pub times: Vec<f64>,
    /// Ground-plane positions, metres.
    pub xy: Vec<[f64; 2]>,
    /// Heading in radians.
    pub heading: Vec<f64>,
}

impl Path2 {
    /// The magnitude of the yaw rate at image `i`, radians per second.
    pub fn yaw_rate(&self, i: usize) -> f64 {
        if self.times.len() < 2 {
            return 0.0;
        }
        let (a, b) = if i == 0 { (0, 1) } else { (i - 1, i) };
        let dt = (self.times[b] - self.times[a]).max(1e-6);
        wrap_angle(self.heading[b] - self.heading[a]).abs() / dt
    }

    /// The ground-plane path of real ground-truth poses: the positions projected onto
    /// their principal plane ([`principal_plane`]); headings follow the direction of motion.
    pub fn from_poses(times: &[f64], poses: &[Pose]) -> Path2 {
        let n = poses.len();
        let positions: Vec<Vector3<f64>> = poses.iter().map(|p| p.translation).collect();
        let xy = principal_plane(&positions);
        let mut heading = vec![0.0; n];
        for i in 0..n {
            // direction over a window of about +-1 m of travel
            let (mut a, mut b) = (i, i);
            while a > 0 && dist(&xy[a], &xy[i]) < 1.0 {
                a -= 1;
            }
            while b + 1 < n && dist(&xy[b], &xy[i]) < 1.0 {
                b += 1;
            }
            heading[i] = if a == b {
                if i > 0 { heading[i - 1] } else { 0.0 }
            } else {
                (xy[b][1] - xy[a][1]).atan2(xy[b][0] - xy[a][0])
            };
        }
        Path2 {
            times: times.to_vec(),
            xy,
            heading,
        }
    }
}

fn dist(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// An angle in `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI { r - t } else { r }
}
