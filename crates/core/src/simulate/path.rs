//! A trajectory in the ground plane: what the appearance and tracking models look at.

use nalgebra::Vector3;

use crate::geometry::Pose;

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

    /// The ground-plane path of real ground-truth poses: the plane is spanned by the two
    /// directions of largest spread of the positions (so KITTI's x-z ground plane is found
    /// as well as a y-up or z-up one); headings follow the direction of motion.
    pub fn from_poses(times: &[f64], poses: &[Pose]) -> Path2 {
        let n = poses.len();
        let mean = poses
            .iter()
            .fold(Vector3::zeros(), |a, p| a + p.translation)
            / n.max(1) as f64;
        let mut cov = nalgebra::Matrix3::zeros();
        for p in poses {
            let d = p.translation - mean;
            cov += d * d.transpose();
        }
        let eig = cov.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let e1 = eig.eigenvectors.column(order[0]).into_owned();
        let e2 = eig.eigenvectors.column(order[1]).into_owned();
        let xy: Vec<[f64; 2]> = poses
            .iter()
            .map(|p| {
                let d = p.translation - mean;
                [d.dot(&e1), d.dot(&e2)]
            })
            .collect();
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
