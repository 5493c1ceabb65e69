//! The similarity transform (rotation, translation and scale) that best maps one set of
//! points onto corresponding others in the least-squares sense (Umeyama, "Least-squares
//! estimation of transformation parameters between two point patterns", IEEE PAMI 1991),
//! and the absolute trajectory error after that alignment (what `evo_ape ... -as` reports:
//! the RMSE of the translation differences).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::sim3::Sim3;
use crate::error::{Error, Result};

/// The transform that maps `source[i]` closest to `target[i]` in the least-squares sense:
/// with scale when `with_scale`, a rigid motion otherwise. Fails with fewer than three
/// pairs, different lengths, or points that do not span a plane.
///
/// # Examples
///
/// ```
/// use nalgebra::Vector3;
/// use submerge_core::join::umeyama;
///
/// let source = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0)];
/// // Scaled by 2 and moved by (5, 0, 0).
/// let target: Vec<_> = source.iter().map(|p| 2.0 * p + Vector3::new(5.0, 0.0, 0.0)).collect();
/// let t = umeyama(&source, &target, true).unwrap();
/// assert!((t.scale - 2.0).abs() < 1e-12);
/// assert!((t.translation - Vector3::new(5.0, 0.0, 0.0)).norm() < 1e-12);
/// ```
pub fn umeyama(source: &[Vector3<f64>], target: &[Vector3<f64>], with_scale: bool) -> Result<Sim3> {
    let n = source.len();
    if n != target.len() {
        return Err(Error::Mismatch(format!(
            "alignment: {n} source points but {} target points",
            target.len()
        )));
    }
    if n < 3 {
        return Err(Error::Invalid(format!(
            "alignment: expected at least 3 corresponding points, found {n}"
        )));
    }
    let nf = n as f64;
    let mean = |v: &[Vector3<f64>]| v.iter().fold(Vector3::zeros(), |a, p| a + p) / nf;
    let (mx, my) = (mean(source), mean(target));
    let mut cov = Matrix3::zeros();
    let mut var_x = 0.0;
    for (x, y) in source.iter().zip(target) {
        let (dx, dy) = (x - mx, y - my);
        cov += dy * dx.transpose();
        var_x += dx.norm_squared();
    }
    cov /= nf;
    var_x /= nf;
    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u.expect("u requested"), svd.v_t.expect("v_t requested"));
    let d = svd.singular_values;
    // The points must span at least a plane: two non-zero singular values.
    let mut sorted = [d[0], d[1], d[2]];
    sorted.sort_by(|a, b| b.total_cmp(a));
    // (False for NaN input too.)
    let spans_plane = var_x > 0.0 && sorted[1] > 1e-12 * sorted[0].max(f64::MIN_POSITIVE);
    if !spans_plane {
        return Err(Error::Invalid(
            "alignment: the points are degenerate (all equal or on one line)".into(),
        ));
    }
    let mut s = Matrix3::identity();
    if (u.determinant() * v_t.determinant()) < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let r = u * s * v_t;
    let scale = if with_scale {
        (Matrix3::from_diagonal(&d) * s).trace() / var_x
    } else {
        1.0
    };
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Sim3 {
        scale,
        rotation,
        translation: my - scale * (rotation * mx),
    })
}

/// The absolute trajectory error of an estimate: the RMSE of its positions after the
/// alignment to the reference, and that alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ate {
    /// RMSE of the position differences after the alignment.
    pub rmse: f64,
    /// The Sim(3) that maps the estimate onto the reference.
    pub alignment: Sim3,
}

/// The absolute trajectory error of `estimate` against `reference` (corresponding
/// positions): the RMSE of the position differences after aligning `estimate` to
/// `reference` with [`umeyama`] (with scale), and that alignment.
pub fn ate_rmse(estimate: &[Vector3<f64>], reference: &[Vector3<f64>]) -> Result<Ate> {
    let t = umeyama(estimate, reference, true)?;
    let sq: f64 = estimate
        .iter()
        .zip(reference)
        .map(|(e, r)| (t.apply(e) - r).norm_squared())
        .sum();
    Ok(Ate {
        rmse: (sq / estimate.len() as f64).sqrt(),
        alignment: t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::sim3::tests::random_sim3;
    use rand::{Rng, SeedableRng};

    fn random_points(rng: &mut impl Rng, n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|_| {
                Vector3::new(
                    rng.gen_range(-20.0..20.0),
                    rng.gen_range(-20.0..20.0),
                    rng.gen_range(-2.0..2.0),
                )
            })
            .collect()
    }

    #[test]
    fn recovers_a_known_similarity_exactly() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let t = random_sim3(&mut rng);
            let x = random_points(&mut rng, 12);
            let y: Vec<_> = x.iter().map(|p| t.apply(p)).collect();
            let found = umeyama(&x, &y, true).unwrap();
            assert!(
                (found.scale - t.scale).abs() < 1e-9 * t.scale,
                "{} vs {}",
                found.scale,
                t.scale
            );
            assert!(found.rotation.angle_to(&t.rotation) < 1e-9);
            assert!((found.translation - t.translation).norm() < 1e-7);
            let ate = ate_rmse(&x, &y).unwrap().rmse;
            assert!(ate < 1e-8, "{ate}");
        }
    }

    #[test]
    fn planar_points_and_the_reflection_case() {
        // Points on a plane (z = 0) under a rotation that flips the plane's normal: the SVD
        // alone would give a reflection; the determinant correction keeps a rotation.
        let x: Vec<Vector3<f64>> = [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (3.0, 1.0)]
            .iter()
            .map(|&(a, b)| Vector3::new(a, b, 0.0))
            .collect();
        let t = Sim3 {
            scale: 2.0,
            rotation: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            translation: Vector3::new(1.0, 2.0, 3.0),
        };
        let y: Vec<_> = x.iter().map(|p| t.apply(p)).collect();
        let found = umeyama(&x, &y, true).unwrap();
        assert!(found.rotation.to_rotation_matrix().matrix().determinant() > 0.0);
        for (p, q) in x.iter().zip(&y) {
            assert!((found.apply(p) - q).norm() < 1e-9);
        }
    }

    #[test]
    fn hand_computed_ate_and_the_rigid_case() {
        // An estimate at half scale of a unit square's corners, shifted: aligned exactly
        // with scale; without scale the best rigid fit leaves half of each corner's offset
        // from the centre, 0.5 * sqrt(0.5) = 0.3536 m.
        let r: Vec<Vector3<f64>> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .iter()
            .map(|&(a, b)| Vector3::new(a, b, 0.0))
            .collect();
        let e: Vec<_> = r
            .iter()
            .map(|p| p * 0.5 + Vector3::new(10.0, 0.0, 0.0))
            .collect();
        let Ate {
            rmse: ate,
            alignment: t,
        } = ate_rmse(&e, &r).unwrap();
        assert!(
            ate < 1e-12 && (t.scale - 2.0).abs() < 1e-12,
            "{ate} {}",
            t.scale
        );
        let rigid = umeyama(&e, &r, false).unwrap();
        let sq: f64 = e
            .iter()
            .zip(&r)
            .map(|(p, q)| (rigid.apply(p) - q).norm_squared())
            .sum();
        assert!(((sq / 4.0).sqrt() - 0.5 * 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn ate_is_invariant_to_a_similarity_of_the_estimate_and_noise_shows() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let r = random_points(&mut rng, 40);
        let e: Vec<_> = r
            .iter()
            .map(|p| p + Vector3::new(rng.gen_range(-0.3..0.3), rng.gen_range(-0.3..0.3), 0.0))
            .collect();
        let ate = ate_rmse(&e, &r).unwrap().rmse;
        assert!(ate > 0.05 && ate < 0.3, "{ate}");
        let t = random_sim3(&mut rng);
        let moved: Vec<_> = e.iter().map(|p| t.apply(p)).collect();
        let again = ate_rmse(&moved, &r).unwrap().rmse;
        assert!((again - ate).abs() < 1e-9, "{again} vs {ate}");
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let p = Vector3::new(1.0, 2.0, 3.0);
        let e = umeyama(&[p, p], &[p, p], true).unwrap_err().to_string();
        assert!(e.contains("at least 3"), "{e}");
        let e = umeyama(&[p, p, p], &[p, p, p], true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("degenerate"), "{e}");
        let line: Vec<_> = (0..5).map(|k| Vector3::new(k as f64, 0.0, 0.0)).collect();
        let e = umeyama(&line, &line, true).unwrap_err().to_string();
        assert!(e.contains("degenerate"), "{e}");
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        let e = umeyama(&[p, nan, p * 2.0], &[p, p, p], true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("degenerate"), "{e}");
        let e = umeyama(&[p, p, p], &[p, p], true).unwrap_err().to_string();
        assert!(e.contains("3 source points but 2"), "{e}");
    }
}
