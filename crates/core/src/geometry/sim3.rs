//! Similarity transforms `x -> scale * rotation * x + translation`: applied to points and
//! poses, composed and inverted.

use nalgebra::{UnitQuaternion, Vector3};

use super::pose::Pose;

/// A similarity transform `x -> scale * rotation * x + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sim3 {
    /// The scale factor (positive).
    pub scale: f64,
    /// The rotation.
    pub rotation: UnitQuaternion<f64>,
    /// The translation.
    pub translation: Vector3<f64>,
}

impl Sim3 {
    /// The identity.
    pub fn identity() -> Self {
        Sim3 {
            scale: 1.0,
            rotation: UnitQuaternion::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The image of point `p`.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.scale * (self.rotation * p) + self.translation
    }

    /// The image of a pose: its position mapped, its orientation rotated.
    pub fn apply_pose(&self, p: &Pose) -> Pose {
        Pose {
            translation: self.apply(&p.translation),
            rotation: self.rotation * p.rotation,
        }
    }

    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Sim3) -> Sim3 {
        Sim3 {
            scale: self.scale * other.scale,
            rotation: self.rotation * other.rotation,
            translation: self.apply(&other.translation),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Sim3 {
        let rotation = self.rotation.inverse();
        let scale = 1.0 / self.scale;
        Sim3 {
            scale,
            rotation,
            translation: -(scale * (rotation * self.translation)),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A random similarity with scale in [0.2, 5] and a rotation of up to 2.5 * sqrt(3) rad.
    pub(crate) fn random_sim3(rng: &mut impl Rng) -> Sim3 {
        let axis = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        Sim3 {
            scale: rng.gen_range(0.2..5.0),
            rotation: UnitQuaternion::from_scaled_axis(axis * 2.5),
            translation: Vector3::new(
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-5.0..5.0),
            ),
        }
    }

    #[test]
    fn composition_and_inverse() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (a, b) = (random_sim3(&mut rng), random_sim3(&mut rng));
        let p = Vector3::new(1.0, -2.0, 0.5);
        assert!((a.compose(&b).apply(&p) - a.apply(&b.apply(&p))).norm() < 1e-9);
        assert!((a.inverse().apply(&a.apply(&p)) - p).norm() < 1e-9);
    }
}
