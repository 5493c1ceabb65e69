//! Rigid poses: a position and an orientation, with the few operations the pipeline needs
//! (construction from the layouts of the input formats, interpolation, the angle between
//! two orientations).

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// A camera (or body) pose in some world frame: `x_world = rotation * x_body + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position of the body in the world frame.
    pub translation: Vector3<f64>,
    /// Orientation of the body in the world frame.
    pub rotation: UnitQuaternion<f64>,
}

impl Pose {
    /// The identity pose.
    pub fn identity() -> Self {
        Pose {
            translation: Vector3::zeros(),
            rotation: UnitQuaternion::identity(),
        }
    }

    /// A pose from a position and a quaternion given as `(w, x, y, z)`; the quaternion is
    /// normalised. `None` when its norm is zero or not finite.
    pub fn from_wxyz(t: [f64; 3], q: [f64; 4]) -> Option<Self> {
        let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
        let norm = quat.norm();
        if !norm.is_finite() || norm < 1e-12 || t.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Pose {
            translation: Vector3::new(t[0], t[1], t[2]),
            rotation: UnitQuaternion::new_normalize(quat),
        })
    }

    /// A pose from a row-major 3x4 matrix `[R | t]` (the KITTI layout). The rotation part is
    /// projected onto the nearest rotation through its quaternion. `None` when not finite.
    pub fn from_matrix_3x4(m: &[f64; 12]) -> Option<Self> {
        if m.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        let q = q.into_inner();
        if q.norm() < 1e-12 {
            return None;
        }
        Some(Pose {
            translation: Vector3::new(m[3], m[7], m[11]),
            rotation: UnitQuaternion::new_normalize(q),
        })
    }

    /// A pose from a position and roll, pitch, yaw (radians) with
    /// `R = Rz(yaw) * Ry(pitch) * Rx(roll)` (the NCLT convention).
    pub fn from_roll_pitch_yaw(t: [f64; 3], roll: f64, pitch: f64, yaw: f64) -> Option<Self> {
        if t.iter()
            .chain([roll, pitch, yaw].iter())
            .any(|v| !v.is_finite())
        {
            return None;
        }
        Some(Pose {
            translation: Vector3::new(t[0], t[1], t[2]),
            rotation: UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        })
    }

    /// Interpolation at fraction `s` in `[0, 1]` from `self` to `other`: linear in position,
    /// spherical (shortest arc) in orientation.
    pub fn interpolate(&self, other: &Pose, s: f64) -> Pose {
        let translation = self.translation + (other.translation - self.translation) * s;
        let rotation = self
            .rotation
            .try_slerp(&other.rotation, s, 1e-12)
            .unwrap_or(if s < 0.5 {
                self.rotation
            } else {
                other.rotation
            });
        Pose {
            translation,
            rotation,
        }
    }

    /// The angle in radians of the relative rotation `R_a^T R_b`, in `[0, pi]`.
    pub fn rotation_angle_to(&self, other: &Pose) -> f64 {
        self.rotation.angle_to(&other.rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_pitch_yaw_is_rz_ry_rx() {
        let (roll, pitch, yaw) = (0.3_f64, -0.2_f64, 1.1_f64);
        let rx = Matrix3::new(
            1.0,
            0.0,
            0.0,
            0.0,
            roll.cos(),
            -roll.sin(),
            0.0,
            roll.sin(),
            roll.cos(),
        );
        let ry = Matrix3::new(
            pitch.cos(),
            0.0,
            pitch.sin(),
            0.0,
            1.0,
            0.0,
            -pitch.sin(),
            0.0,
            pitch.cos(),
        );
        let rz = Matrix3::new(
            yaw.cos(),
            -yaw.sin(),
            0.0,
            yaw.sin(),
            yaw.cos(),
            0.0,
            0.0,
            0.0,
            1.0,
        );
        let expected = rz * ry * rx;
        let pose = Pose::from_roll_pitch_yaw([0.0; 3], roll, pitch, yaw).unwrap();
        let got = pose.rotation.to_rotation_matrix().into_inner();
        assert!((got - expected).abs().max() < 1e-12);
    }

    #[test]
    fn matrix_round_trip_and_angle() {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5);
        let m = r.matrix();
        let flat = [
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            1.0,
            m[(1, 0)],
            m[(1, 1)],
            m[(1, 2)],
            2.0,
            m[(2, 0)],
            m[(2, 1)],
            m[(2, 2)],
            3.0,
        ];
        let p = Pose::from_matrix_3x4(&flat).unwrap();
        assert_eq!(p.translation, Vector3::new(1.0, 2.0, 3.0));
        assert!((p.rotation_angle_to(&Pose::identity()) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn interpolation_halfway() {
        let a = Pose::identity();
        let b = Pose {
            translation: Vector3::new(2.0, 0.0, 0.0),
            rotation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0),
        };
        let m = a.interpolate(&b, 0.5);
        assert!((m.translation.x - 1.0).abs() < 1e-15);
        assert!((m.rotation_angle_to(&a) - 0.5).abs() < 1e-12);
        assert!(Pose::from_wxyz([0.0; 3], [0.0; 4]).is_none());
    }
}
