//! The Sim(3) between the two submaps of a forest edge, from correspondences between frames
//! of one submap and where those frames would be in the other submap's frame.
//!
//! A correspondence pairs a frame `g` of submap `b` (its SLAM pose in `b`'s frame) with a
//! target pose in `a`'s frame. Under the same-place assumption the target of a matched pair
//! `(f, g)` is `f`'s own pose; with ground-truth relative poses it is `f`'s pose moved by the
//! ground-truth offset from `f` to `g`; for a time edge it is `f`'s pose carried over the
//! lost gap at constant velocity. The estimators, from the most to the least constrained:
//! - [`Method::Umeyama`]: six or more correspondences whose positions span a plane: least
//!   median of squares over triples (seeded, so deterministic), then a least-squares
//!   Umeyama fit over the inliers. Scale free: no threshold in any submap's unit.
//! - [`Method::Orientation`]: four or more, not all at one point, but close to one line (a straight
//!   corridor), where positions leave the roll about the line open: the rotation is the
//!   chordal mean of the pairs' orientation differences, scale and translation by least
//!   squares along the line.
//! - [`Method::BestPair`]: fewer (or all at one point): rotation from the two
//!   orientations, scale given (the ratio of the submaps' speeds around the frames),
//!   translation so that the positions coincide.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::projection::principal_spreads;
use crate::geometry::{Pose, Sim3, umeyama};

/// How the transform of an edge was estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Robust Umeyama over six or more correspondences spanning a plane.
    Umeyama,
    /// Rotation from orientations, scale and translation from nearly collinear positions.
    Orientation,
    /// From the best correspondence alone, with a given scale.
    BestPair,
}

impl Method {
    /// The name used in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Umeyama => "umeyama",
            Method::Orientation => "orientation",
            Method::BestPair => "best-pair",
        }
    }
}

/// The estimate of one edge's transform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Maps the second submap's frame into the first's.
    pub transform: Sim3,
    /// The estimator used.
    pub method: Method,
    /// The correspondences the estimate is consistent with (all of them for the
    /// orientation and best-pair methods).
    pub inliers: usize,
}

/// Umeyama needs at least this many correspondences (twice its minimal three, so that a
/// wrong match can be outvoted) ...
pub const MIN_UMEYAMA_PAIRS: usize = 6;

/// ... and the orientation method this many (twice its minimal two); with fewer the best
/// pair alone is used.
pub const MIN_LINE_PAIRS: usize = 4;

/// Triples tried by the least-median-of-squares search (all of them when there are fewer).
pub const LMEDS_TRIPLES: usize = 300;

/// The positions count as spanning a plane when their second principal spread is at least
/// this fraction of the first (standard deviations): 5 %.
pub const PLANAR_SPREAD: f64 = 0.05;

/// What the estimators need of a set of correspondences besides the poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Needs {
    /// The scale of the best-pair method.
    pub scale: f64,
    /// The least principal spread (standard deviation along the main axis, in the source's
    /// unit) of the source positions for the Umeyama and orientation methods: the
    /// baseline must be long against the error of a correspondence.
    pub min_spread: f64,
    /// Seed of the least-median-of-squares search.
    pub seed: u64,
}

/// The transform that maps the `source` poses onto the `targets` (best first), as the
/// module describes. `targets` and `source` have the same length, at least one.
pub fn estimate(source: &[Pose], targets: &[Pose], needs: &Needs) -> Estimate {
    assert!(!source.is_empty() && source.len() == targets.len());
    let src: Vec<Vector3<f64>> = source.iter().map(|p| p.translation).collect();
    let tgt: Vec<Vector3<f64>> = targets.iter().map(|p| p.translation).collect();
    let long_enough = |points: &[Vector3<f64>]| principal_spreads(points)[0] >= needs.min_spread;
    let robust = if src.len() >= MIN_UMEYAMA_PAIRS {
        robust_umeyama(&src, &tgt, needs.seed)
    } else {
        None
    };
    if let Some((t, inliers)) = robust {
        let kept: Vec<Vector3<f64>> = src
            .iter()
            .zip(&inliers)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect();
        if kept.len() >= MIN_UMEYAMA_PAIRS && spans_plane(&kept) && long_enough(&kept) {
            return Estimate {
                transform: t,
                method: Method::Umeyama,
                inliers: inliers.iter().filter(|k| **k).count(),
            };
        }
    }
    if source.len() >= MIN_LINE_PAIRS
        && long_enough(&src)
        && let Some(t) = orientation_fit(source, targets)
    {
        return Estimate {
            transform: t,
            method: Method::Orientation,
            inliers: source.len(),
        };
    }
    Estimate {
        transform: best_pair(&source[0], &targets[0], needs.scale),
        method: Method::BestPair,
        inliers: 1,
    }
}

/// The transform with the given scale that maps pose `source` exactly onto pose `target`.
pub fn best_pair(source: &Pose, target: &Pose, scale: f64) -> Sim3 {
    let rotation = target.rotation * source.rotation.inverse();
    Sim3 {
        scale,
        rotation,
        translation: target.translation - scale * (rotation * source.translation),
    }
}

/// Whether at least three points spread over a plane (see [`PLANAR_SPREAD`]).
fn spans_plane(points: &[Vector3<f64>]) -> bool {
    if points.len() < 3 {
        return false;
    }
    let s = principal_spreads(points);
    s[0] > 0.0 && s[1] >= PLANAR_SPREAD * s[0]
}

/// Least median of squares over triples of correspondences, then a least-squares fit over
/// the inliers (residual within 2.5 robust standard deviations, Rousseeuw's estimate).
/// Returns the transform and which correspondences are inliers; `None` when no triple
/// spans a plane.
pub fn robust_umeyama(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    seed: u64,
) -> Option<(Sim3, Vec<bool>)> {
    let n = source.len();
    if n < 3 {
        return None;
    }
    let LeastMedian {
        median,
        transform: t,
    } = least_median(source, target, seed)?;
    let sigma = 1.4826 * (1.0 + 5.0 / (n.saturating_sub(3).max(1)) as f64) * median.sqrt();
    let spread = principal_spreads(target)[0];
    // An exact fit (median 0) keeps the points it fits to rounding.
    let bound = (2.5 * sigma).powi(2).max((1e-9 * spread).powi(2));
    let inliers: Vec<bool> = source
        .iter()
        .zip(target)
        .map(|(s, y)| (t.apply(s) - y).norm_squared() <= bound)
        .collect();
    let (s_in, t_in): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) = source
        .iter()
        .zip(target)
        .zip(&inliers)
        .filter(|(_, k)| **k)
        .map(|((s, y), _)| (*s, *y))
        .unzip();
    let refined = umeyama(&s_in, &t_in, true).unwrap_or(t);
    Some((refined, inliers))
}

/// A fit to a triple of correspondences and the median of its squared residuals over all.
#[derive(Debug, Clone, Copy)]
struct LeastMedian {
    /// The lower median of the squared residuals.
    median: f64,
    /// The triple's Umeyama fit.
    transform: Sim3,
}

/// Of the triples tried (see [`triples`]; at least three correspondences), the fit with the
/// least median of squared residuals (ties: the first); `None` when no triple spans a plane.
fn least_median(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    seed: u64,
) -> Option<LeastMedian> {
    let mut best: Option<LeastMedian> = None;
    let mut residuals = vec![0.0; source.len()];
    for [i, j, k] in triples(source.len(), seed) {
        let Ok(t) = umeyama(
            &[source[i], source[j], source[k]],
            &[target[i], target[j], target[k]],
            true,
        ) else {
            continue;
        };
        for (r, (s, y)) in residuals.iter_mut().zip(source.iter().zip(target)) {
            *r = (t.apply(s) - y).norm_squared();
        }
        let median = lower_median(&mut residuals.clone());
        if best.as_ref().is_none_or(|b| median < b.median) {
            best = Some(LeastMedian {
                median,
                transform: t,
            });
        }
    }
    best
}

/// The triples of `0..n` to try: all of them when there are at most [`LMEDS_TRIPLES`],
/// else that many drawn with a seeded generator.
fn triples(n: usize, seed: u64) -> Vec<[usize; 3]> {
    let all = n * (n - 1) * (n - 2) / 6;
    if all <= LMEDS_TRIPLES {
        let mut out = Vec::with_capacity(all);
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    out.push([i, j, k]);
                }
            }
        }
        return out;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..LMEDS_TRIPLES)
        .map(|_| {
            let i = rng.gen_range(0..n);
            let mut j = rng.gen_range(0..n - 1);
            if j >= i {
                j += 1;
            }
            let mut k = rng.gen_range(0..n - 2);
            for m in [i.min(j), i.max(j)] {
                if k >= m {
                    k += 1;
                }
            }
            [i, j, k]
        })
        .collect()
}

/// The lower median (reorders `v`).
fn lower_median(v: &mut [f64]) -> f64 {
    let mid = (v.len() - 1) / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Rotation from the mean of the orientation differences, scale and translation by least
/// squares; `None` when all positions coincide.
fn orientation_fit(source: &[Pose], targets: &[Pose]) -> Option<Sim3> {
    let n = source.len() as f64;
    let sum = source
        .iter()
        .zip(targets)
        .fold(Matrix3::zeros(), |a, (s, t)| {
            a + (t.rotation * s.rotation.inverse())
                .to_rotation_matrix()
                .into_inner()
        });
    // The chordal mean: the rotation closest to the sum (SVD projection onto SO(3)).
    let svd = sum.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let rotation =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(u * d * v_t));
    let mx = source
        .iter()
        .fold(Vector3::zeros(), |a, p| a + p.translation)
        / n;
    let my = targets
        .iter()
        .fold(Vector3::zeros(), |a, p| a + p.translation)
        / n;
    let (mut num, mut den) = (0.0, 0.0);
    for (s, t) in source.iter().zip(targets) {
        let dx = rotation * (s.translation - mx);
        num += (t.translation - my).dot(&dx);
        den += dx.norm_squared();
    }
    let extent = source
        .iter()
        .chain(targets)
        .fold(0.0f64, |a, p| a.max(p.translation.norm()));
    // (NaN fails both tests too.)
    let spread = den > (1e-9 * extent.max(1e-300)).powi(2);
    if !spread || num.is_nan() || num <= 0.0 {
        return None;
    }
    let scale = num / den;
    Some(Sim3 {
        scale,
        rotation,
        translation: my - scale * (rotation * mx),
    })
}

/// The speed of a submap around frame `k` of its (time-ordered) frames: path length over
/// time across up to `half` frames on each side; `None` with one frame or no motion.
pub fn speed_around(times: &[f64], poses: &[Pose], k: usize, half: usize) -> Option<f64> {
    let lo = k.saturating_sub(half);
    let hi = (k + half).min(times.len() - 1);
    let dt = times[hi] - times[lo];
    let length: f64 = (lo..hi)
        .map(|i| (poses[i + 1].translation - poses[i].translation).norm())
        .sum();
    (dt > 0.0 && length > 0.0).then(|| length / dt)
}

/// The pose of a submap at time `t`, carried at constant velocity from frame `k` of its
/// (time-ordered) frames: the body-frame twist (angular and linear velocity) between the
/// frames up to `half` before and after `k`, applied from `k` for `t - t_k` seconds (exact
/// for uniform straight, circular and helical motion). With one frame, that frame's pose.
pub fn constant_velocity(times: &[f64], poses: &[Pose], k: usize, half: usize, t: f64) -> Pose {
    let lo = k.saturating_sub(half);
    let hi = (k + half).min(times.len() - 1);
    let dt = times[hi] - times[lo];
    if dt.is_nan() || dt <= 0.0 {
        return poses[k];
    }
    let (from, to) = (&poses[lo], &poses[hi]);
    let turn = (from.rotation.inverse() * to.rotation).scaled_axis();
    let moved = from.rotation.inverse() * (to.translation - from.translation);
    let (omega, v) = match twist_jacobian(&turn).try_inverse() {
        Some(inv) => (turn / dt, inv * moved / dt),
        None => (Vector3::zeros(), moved / dt),
    };
    let h = t - times[k];
    let here = &poses[k];
    Pose {
        translation: here.translation + here.rotation * (twist_jacobian(&(omega * h)) * v * h),
        rotation: here.rotation * UnitQuaternion::from_scaled_axis(omega * h),
    }
}

/// The left Jacobian `V(phi)` of SO(3): a body moving with constant angular velocity `phi/s`
/// and constant body velocity `v` for `s` seconds moves by `V(phi) v s` in its start frame.
fn twist_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = phi.cross_matrix();
    if theta < 1e-8 {
        return Matrix3::identity() + 0.5 * k;
    }
    let t2 = theta * theta;
    Matrix3::identity()
        + (1.0 - theta.cos()) / t2 * k
        + (theta - theta.sin()) / (t2 * theta) * (k * k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    fn random_sim3(rng: &mut ChaCha8Rng) -> Sim3 {
        let axis = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        Sim3 {
            scale: rng.gen_range(-1.5f64..1.5).exp(),
            rotation: UnitQuaternion::from_scaled_axis(axis * 2.0),
            translation: Vector3::new(
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-5.0..5.0),
            ),
        }
    }

    fn needs(scale: f64, seed: u64) -> Needs {
        Needs {
            scale,
            min_spread: 0.0,
            seed,
        }
    }

    fn close(a: &Sim3, b: &Sim3, tol: f64) -> bool {
        (a.scale / b.scale - 1.0).abs() < tol
            && a.rotation.angle_to(&b.rotation) < tol
            && (a.translation - b.translation).norm() < tol * (1.0 + b.translation.norm())
    }

    fn pose(rng: &mut ChaCha8Rng, spread: [f64; 3]) -> Pose {
        Pose {
            translation: Vector3::new(
                rng.gen_range(-spread[0]..=spread[0]),
                rng.gen_range(-spread[1]..=spread[1]),
                rng.gen_range(-spread[2]..=spread[2]),
            ),
            rotation: UnitQuaternion::from_euler_angles(0.1, -0.2, rng.gen_range(-3.0..3.0)),
        }
    }

    #[test]
    fn recovers_a_transform_despite_a_third_of_outliers() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for case in 0..30 {
            let truth = random_sim3(&mut rng);
            let n: usize = rng.gen_range(9..80);
            let source: Vec<Pose> = (0..n).map(|_| pose(&mut rng, [20.0, 10.0, 1.0])).collect();
            let noise = Normal::new(0.0, 0.01).unwrap();
            let mut targets: Vec<Pose> = source
                .iter()
                .map(|p| {
                    let mut q = truth.apply_pose(p);
                    q.translation += Vector3::from_fn(|_, _| noise.sample(&mut rng));
                    q
                })
                .collect();
            // A third of the correspondences are wrong matches, far off.
            for t in targets.iter_mut().skip(1).step_by(3) {
                t.translation += Vector3::new(rng.gen_range(30.0..90.0), 40.0, 0.0);
            }
            let e = estimate(&source, &targets, &needs(1.0, case));
            assert_eq!(e.method, Method::Umeyama, "case {case}");
            assert_eq!(e.inliers, n - (n - 1).div_ceil(3), "case {case}");
            // Noise of 0.01 on spreads of a few metres: a few thousandths.
            assert!(
                close(&e.transform, &truth, 5e-3),
                "case {case}: {e:?} {truth:?}"
            );
            // Deterministic for a seed.
            assert_eq!(e, estimate(&source, &targets, &needs(1.0, case)));
        }
    }

    #[test]
    fn exact_correspondences_give_the_transform_to_rounding() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for n in [6, 7, 40] {
            let truth = random_sim3(&mut rng);
            let source: Vec<Pose> = (0..n).map(|_| pose(&mut rng, [5.0, 5.0, 5.0])).collect();
            let targets: Vec<Pose> = source.iter().map(|p| truth.apply_pose(p)).collect();
            let e = estimate(&source, &targets, &needs(1.0, 0));
            assert_eq!((e.method, e.inliers), (Method::Umeyama, n));
            assert!(close(&e.transform, &truth, 1e-9), "{n}: {e:?}");
        }
        // Below six pairs Umeyama has no redundancy: the orientation method from four, the
        // best pair (with the scale given) below.
        for (n, method, inliers) in [(3, Method::BestPair, 1), (5, Method::Orientation, 5)] {
            let truth = random_sim3(&mut rng);
            let source: Vec<Pose> = (0..n).map(|_| pose(&mut rng, [5.0, 5.0, 5.0])).collect();
            let targets: Vec<Pose> = source.iter().map(|p| truth.apply_pose(p)).collect();
            let e = estimate(&source, &targets, &needs(truth.scale, 0));
            assert_eq!((e.method, e.inliers), (method, inliers), "{n}");
            assert!(close(&e.transform, &truth, 1e-9), "{n}: {e:?}");
        }
    }

    #[test]
    fn collinear_positions_take_the_rotation_from_the_orientations() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let truth = random_sim3(&mut rng);
        // A straight corridor: positions on the x axis, any headings.
        let source: Vec<Pose> = (0..12)
            .map(|k| Pose {
                translation: Vector3::new(k as f64 * 0.7, 0.0, 0.0),
                rotation: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1 * k as f64),
            })
            .collect();
        let targets: Vec<Pose> = source.iter().map(|p| truth.apply_pose(p)).collect();
        let e = estimate(&source, &targets, &needs(1.0, 0));
        assert_eq!(e.method, Method::Orientation);
        assert!(close(&e.transform, &truth, 1e-9), "{e:?} {truth:?}");
        // The positions spread 2.4 (standard deviation); a longer baseline required: the
        // best pair.
        let short = Needs {
            min_spread: 2.5,
            ..needs(truth.scale, 0)
        };
        assert_eq!(estimate(&source, &targets, &short).method, Method::BestPair);
    }

    #[test]
    fn a_single_pair_uses_its_orientations_and_the_given_scale() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let truth = random_sim3(&mut rng);
        let p = pose(&mut rng, [3.0, 3.0, 3.0]);
        let e = estimate(&[p], &[truth.apply_pose(&p)], &needs(truth.scale, 0));
        assert_eq!((e.method, e.inliers), (Method::BestPair, 1));
        assert!(close(&e.transform, &truth, 1e-9));
        // Two correspondences at one point: still the best pair.
        let e = estimate(&[p, p], &[truth.apply_pose(&p); 2], &needs(truth.scale, 0));
        assert_eq!(e.method, Method::BestPair);
        let mapped = e.transform.apply_pose(&p);
        assert!((mapped.translation - truth.apply(&p.translation)).norm() < 1e-9);
    }

    #[test]
    fn constant_velocity_extrapolates_a_turning_motion() {
        // Uniform circular motion at 2 m/s on a 10 m circle, heading along the tangent.
        let times: Vec<f64> = (0..10).map(|k| k as f64 * 0.5).collect();
        let at = |t: f64| {
            let a = 0.2 * t;
            Pose {
                translation: Vector3::new(10.0 * a.cos(), 10.0 * a.sin(), 0.0),
                rotation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
            }
        };
        let poses: Vec<Pose> = times.iter().map(|&t| at(t)).collect();
        let p = constant_velocity(&times, &poses, 9, 1, 5.0);
        // Uniform circular motion is a constant twist: carried exactly, forwards ...
        assert!(p.rotation.angle_to(&at(5.0).rotation) < 1e-12);
        assert!((p.translation - at(5.0).translation).norm() < 1e-9);
        // ... and backwards from the first frame, over a longer gap.
        let p = constant_velocity(&times, &poses, 0, 2, -3.0);
        assert!(p.rotation.angle_to(&at(-3.0).rotation) < 1e-12);
        assert!((p.translation - at(-3.0).translation).norm() < 1e-9);
        // A straight line at 3 m/s.
        let line: Vec<Pose> = times
            .iter()
            .map(|&t| Pose {
                translation: Vector3::new(3.0 * t, 1.0, 0.0),
                rotation: UnitQuaternion::identity(),
            })
            .collect();
        let p = constant_velocity(&times, &line, 9, 2, 7.0);
        assert!((p.translation - Vector3::new(21.0, 1.0, 0.0)).norm() < 1e-12);
        let speed = speed_around(&times, &poses, 9, 2).unwrap();
        assert!((speed - 2.0).abs() < 1e-3, "{speed}");
        assert_eq!(speed_around(&[1.0], &poses[..1], 0, 2), None);
        assert_eq!(constant_velocity(&[1.0], &poses[..1], 0, 2, 9.0), poses[0]);
    }
}
