//! A slow, literal implementation of the paper's pipeline, written from the definitions
//! alone: a dense N x N matrix of frame distances, the rule evaluated at every threshold
//! between candidate values, reachability as a boolean matrix power `A^M`, and the weighted
//! sums over dense M x M matrices. The fast pipeline must agree with it. Time is exact
//! rational arithmetic: gaps are integer nanoseconds (`i128`), a time threshold is a gap
//! plus one nanosecond, and `f_time * tau_time` is compared as a fraction read from the
//! rule's decimal text.
//! Index loops are kept on purpose: they read like the formulas.
#![allow(clippy::needless_range_loop)]

use nalgebra::Matrix3;
use submerge_core::descriptors::{DescriptorMatrix, Metric};
use submerge_core::geometry::Pose;
use submerge_core::rules::Rule;
use submerge_core::run::LoadedRun;
use submerge_core::timestamp::Nanos;

/// A run given directly: frames in ascending time.
#[derive(Debug, Clone)]
pub struct Case {
    pub times: Vec<Nanos>,
    pub labels: Vec<i64>,
    pub poses: Vec<Pose>,
    pub descriptors: Vec<Vec<f64>>,
}

impl Case {
    /// The case as a run with ground truth (its SLAM poses are the ground truth's:
    /// evaluation does not use them).
    pub fn run(&self) -> LoadedRun {
        LoadedRun::new(self.times.clone(), self.labels.clone(), self.poses.clone())
            .with_gt(self.poses.clone())
    }

    pub fn matrix(&self) -> DescriptorMatrix {
        DescriptorMatrix::from_rows_f64(&self.descriptors).unwrap()
    }
}

/// One literal curve point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub threshold: Option<f64>,
    pub coverage: f64,
    pub precision: f64,
}

fn rotation_matrix(p: &Pose) -> Matrix3<f64> {
    p.rotation.to_rotation_matrix().into_inner()
}

/// The angle of `R_a^T R_b`, from the trace.
fn rotation_angle(ra: &Matrix3<f64>, rb: &Matrix3<f64>) -> f64 {
    let rel = ra.transpose() * rb;
    ((rel.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

pub fn frame_distance(metric: Metric, a: &[f64], b: &[f64]) -> f64 {
    let zero = |v: &[f64]| v.iter().all(|&x| x == 0.0);
    match metric {
        // an all-zero descriptor: cosine similarity 0 to everything (scikit-learn's rule)
        Metric::Cosine if zero(a) || zero(b) => 1.0,
        // 1 - cos(a, b), written as half the squared distance of the unit vectors
        Metric::Cosine => {
            let mut na = 0.0;
            let mut nb = 0.0;
            for k in 0..a.len() {
                na += a[k] * a[k];
                nb += b[k] * b[k];
            }
            let (na, nb) = (na.sqrt(), nb.sqrt());
            let mut s = 0.0;
            for k in 0..a.len() {
                let d = a[k] / na - b[k] / nb;
                s += d * d;
            }
            0.5 * s
        }
        Metric::Euclidean => {
            let mut s = 0.0;
            for k in 0..a.len() {
                s += (a[k] - b[k]) * (a[k] - b[k]);
            }
            s.sqrt()
        }
    }
}

/// A decimal's text as an exact fraction `(numerator, denominator)`.
fn fraction(text: &str) -> (i128, i128) {
    let (whole, frac) = text.split_once('.').unwrap_or((text, ""));
    let den = 10i128.pow(frac.len() as u32);
    (format!("{whole}{frac}").parse::<i128>().unwrap(), den)
}

/// A threshold: integer nanoseconds for the time rule, a distance for the others.
#[derive(Debug, Clone, Copy)]
enum Tau {
    Gap(i128),
    Distance(f64),
}

/// A combined rule's parameters, read here from its name (the paper's presets, or the
/// `comb:TAU_TIME,F_TIME,F_VPR` text the rule was parsed from and prints as): `tau_time`
/// in nanoseconds, `f_time` as a fraction, `f_vpr`.
fn combined_params(rule: &Rule) -> (i128, (i128, i128), f64) {
    match rule.to_string().as_str() {
        "comb1" => (2_000_000_000, (10, 1), 2.0),
        "comb2" => (500_000_000, (10, 1), 4.0),
        text => {
            let v: Vec<&str> = text.strip_prefix("comb:").unwrap().split(',').collect();
            let (n, d) = fraction(v[0]);
            assert_eq!(n * 1_000_000_000 % d, 0, "whole nanoseconds in {text}");
            (n * 1_000_000_000 / d, fraction(v[1]), v[2].parse().unwrap())
        }
    }
}

fn adjacent(rule: &Rule, s_time: i128, s_vpr: f64, tau: Tau) -> bool {
    match (rule, tau) {
        (Rule::Time, Tau::Gap(t)) => s_time < t,
        (Rule::Vpr, Tau::Distance(t)) => s_vpr < t,
        (Rule::Combined(_), Tau::Distance(t)) => {
            let (tau_time, (num, den), f_vpr) = combined_params(rule);
            s_vpr < t || s_time < tau_time || (s_time * den < num * tau_time && s_vpr < f_vpr * t)
        }
        _ => unreachable!("a threshold of the rule's kind"),
    }
}

fn bool_matmul(a: &[Vec<bool>], b: &[Vec<bool>]) -> Vec<Vec<bool>> {
    let m = a.len();
    let mut out = vec![vec![false; m]; m];
    for i in 0..m {
        for j in 0..m {
            out[i][j] = (0..m).any(|k| a[i][k] && b[k][j]);
        }
    }
    out
}

/// `nonzero(A^M)` for an adjacency with unit diagonal.
fn reachability(a: &[Vec<bool>]) -> Vec<Vec<bool>> {
    let mut r = a.to_vec();
    for _ in 1..a.len() {
        r = bool_matmul(&r, a);
    }
    r
}

/// Literal matrices: submap labels in order of first appearance, weights, `S_time` in
/// integer nanoseconds, `S_vpr`, `A_gt`.
#[derive(Debug, Clone)]
pub struct Matrices {
    pub labels: Vec<i64>,
    pub w: Vec<f64>,
    pub s_time: Vec<Vec<i128>>,
    pub s_vpr: Vec<Vec<f64>>,
    pub a_gt: Vec<Vec<bool>>,
}

/// The literal matrices of a case.
pub fn literal_matrices(case: &Case, metric: Metric, eps_dist: f64, eps_rot_deg: f64) -> Matrices {
    let mut labels: Vec<i64> = Vec::new();
    for l in &case.labels {
        if !labels.contains(l) {
            labels.push(*l);
        }
    }
    let m = labels.len();
    let n = case.times.len();
    let sub: Vec<usize> = case
        .labels
        .iter()
        .map(|l| labels.iter().position(|x| x == l).unwrap())
        .collect();
    let w: Vec<f64> = (0..m)
        .map(|j| sub.iter().filter(|&&s| s == j).count() as f64)
        .collect();
    // dense N x N distances
    let mut d = vec![vec![0.0; n]; n];
    for a in 0..n {
        for b in 0..n {
            d[a][b] = frame_distance(metric, &case.descriptors[a], &case.descriptors[b]);
        }
    }
    let rot: Vec<Matrix3<f64>> = case.poses.iter().map(rotation_matrix).collect();
    let mut s_vpr = vec![vec![f64::INFINITY; m]; m];
    let mut a_gt = vec![vec![false; m]; m];
    for a in 0..n {
        for b in 0..n {
            let (i, j) = (sub[a], sub[b]);
            if i == j {
                continue;
            }
            s_vpr[i][j] = s_vpr[i][j].min(d[a][b]);
            let close = (case.poses[a].translation - case.poses[b].translation).norm() < eps_dist;
            let aligned = rotation_angle(&rot[a], &rot[b]) < eps_rot_deg.to_radians();
            if close && aligned {
                a_gt[i][j] = true;
            }
        }
    }
    let mut s_time = vec![vec![0i128; m]; m];
    for i in 0..m {
        a_gt[i][i] = true;
        s_vpr[i][i] = 0.0;
        for j in 0..m {
            let ti: Vec<i128> = (0..n)
                .filter(|&f| sub[f] == i)
                .map(|f| i128::from(case.times[f].0))
                .collect();
            let tj: Vec<i128> = (0..n)
                .filter(|&f| sub[f] == j)
                .map(|f| i128::from(case.times[f].0))
                .collect();
            let (fi, li) = (ti[0], *ti.last().unwrap());
            let (fj, lj) = (tj[0], *tj.last().unwrap());
            s_time[i][j] = if li < fj {
                fj - li
            } else if lj < fi {
                fi - lj
            } else {
                0
            };
        }
    }
    Matrices {
        labels,
        w,
        s_time,
        s_vpr,
        a_gt,
    }
}

/// The literal curve and AUC of `rule`.
pub fn literal_curve(
    case: &Case,
    rule: &Rule,
    metric: Metric,
    eps_dist: f64,
    eps_rot_deg: f64,
) -> (Vec<Point>, f64) {
    literal_curve_from(&literal_matrices(case, metric, eps_dist, eps_rot_deg), rule)
}

/// Coverage and precision of reachability `r` against `r_gt`, with `W = w w^T` summed over
/// `i != j` (precision 1 when nothing is reached).
pub fn literal_metrics(w: &[f64], r: &[Vec<bool>], r_gt: &[Vec<bool>]) -> (f64, f64) {
    let m = w.len();
    let (mut total, mut reached, mut correct) = (0.0, 0.0, 0.0);
    for i in 0..m {
        for j in 0..m {
            if i == j {
                continue;
            }
            let wij = w[i] * w[j];
            total += wij;
            if r[i][j] {
                reached += wij;
                if r_gt[i][j] {
                    correct += wij;
                }
            }
        }
    }
    let precision = if reached > 0.0 {
        correct / reached
    } else {
        1.0
    };
    (reached / total, precision)
}

/// The SLAM system's own merging, literally: `R[i][j]` when both submaps end in one map
/// (`map_of` of their labels), against `R_gt = nonzero(A_gt^M)`.
pub fn literal_slam_merging(matrices: &Matrices, map_of: impl Fn(i64) -> i64) -> (f64, f64) {
    let labels = &matrices.labels;
    let r: Vec<Vec<bool>> = labels
        .iter()
        .map(|&a| labels.iter().map(|&b| map_of(a) == map_of(b)).collect())
        .collect();
    literal_metrics(&matrices.w, &r, &reachability(&matrices.a_gt))
}

/// Every value at which `rule` could change, ascending and distinct, as thresholds: the
/// state just above each (a gap plus 1 ns, or halfway to the next distance), below all,
/// and the value reported for each.
fn candidates(m: &Matrices, rule: &Rule) -> (Tau, Vec<(Tau, f64)>) {
    let n = m.labels.len();
    let pairs = || (0..n).flat_map(move |i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)));
    if let Rule::Time = rule {
        let mut gaps: Vec<i128> = pairs().map(|(i, j)| m.s_time[i][j]).collect();
        gaps.sort_unstable();
        gaps.dedup();
        let below = Tau::Gap(gaps[0] - 1);
        let above = gaps
            .iter()
            .map(|&g| (Tau::Gap(g + 1), g as f64 / 1e9))
            .collect();
        return (below, above);
    }
    let mut values: Vec<f64> = Vec::new();
    for (i, j) in pairs() {
        values.push(m.s_vpr[i][j]);
        if let Rule::Combined(c) = rule {
            values.push(m.s_vpr[i][j] / c.f_vpr);
        }
    }
    values.sort_by(f64::total_cmp);
    values.dedup();
    let above = (0..values.len())
        .map(|k| {
            let t = match values.get(k + 1) {
                Some(next) => (values[k] + next) / 2.0,
                None => values[k] + 1.0,
            };
            (Tau::Distance(t), values[k])
        })
        .collect();
    (Tau::Distance(values[0] - 1.0), above)
}

/// The literal curve and AUC of `rule` from the matrices of [`literal_matrices`].
pub fn literal_curve_from(matrices: &Matrices, rule: &Rule) -> (Vec<Point>, f64) {
    let Matrices {
        labels,
        w,
        s_time,
        s_vpr,
        a_gt,
    } = matrices;
    let m = labels.len();
    let r_gt = reachability(a_gt);
    let (below, above) = candidates(matrices, rule);
    let a_at = |tau: Tau| -> Vec<Vec<bool>> {
        (0..m)
            .map(|i| {
                (0..m)
                    .map(|j| i == j || adjacent(rule, s_time[i][j], s_vpr[i][j], tau))
                    .collect()
            })
            .collect()
    };
    let metrics = |a: &[Vec<bool>]| literal_metrics(w, &reachability(a), &r_gt);
    let mut points = Vec::new();
    let mut prev = a_at(below);
    let (c0, p0) = metrics(&prev);
    if c0 > 0.0 {
        points.push(Point {
            threshold: None,
            coverage: c0,
            precision: p0,
        });
    }
    for &(tau, value) in &above {
        let a = a_at(tau);
        if a != prev {
            let (c, p) = metrics(&a);
            points.push(Point {
                threshold: Some(value),
                coverage: c,
                precision: p,
            });
            prev = a;
        }
    }
    let mut auc = 0.0;
    let (mut cx, mut py) = (0.0, 1.0);
    for p in &points {
        auc += (p.coverage - cx) * (p.precision + py) / 2.0;
        cx = p.coverage;
        py = p.precision;
    }
    (points, auc)
}

/// Asserts that a fast curve and AUC equal the literal ones: the same points, thresholds
/// to rounding (the two sum distances in different orders), coverage, precision and AUC
/// to 1e-12.
pub fn assert_equals_literal(
    fast: &[submerge_core::sweep::CurvePoint],
    fast_auc: f64,
    (points, auc): &(Vec<Point>, f64),
    label: &str,
) {
    assert_eq!(fast.len(), points.len(), "{label}: {fast:?} vs {points:?}");
    for (f, l) in fast.iter().zip(points) {
        match l.threshold {
            None => assert_eq!(f.threshold, f64::NEG_INFINITY, "{label}"),
            Some(t) => assert!(
                (f.threshold - t).abs() <= 1e-12 * (1.0 + t.abs()),
                "{label}: {} vs {t}",
                f.threshold
            ),
        }
        assert!((f.coverage - l.coverage).abs() < 1e-12, "{label}");
        assert!((f.precision - l.precision).abs() < 1e-12, "{label}");
    }
    assert!(
        (fast_auc - auc).abs() < 1e-12,
        "{label}: {fast_auc} vs {auc}"
    );
}

/// The literal state with every edge whose activation is at most `tau` (`None`: `-inf`,
/// only the edges the rule always has): `A` at a threshold just above `tau`, its
/// reachability, and coverage and precision (`None` when nothing is reached).
pub fn literal_state_at(matrices: &Matrices, rule: &Rule, tau: Option<f64>) -> (f64, Option<f64>) {
    let m = matrices.labels.len();
    let above = match (rule, tau) {
        // a time threshold is a whole number of nanoseconds here (gaps are exact)
        (Rule::Time, Some(t)) => Tau::Gap((t * 1e9).round() as i128 + 1),
        (Rule::Time, None) => Tau::Gap(i128::MIN),
        (_, Some(t)) => Tau::Distance(t.next_up()),
        (_, None) => Tau::Distance(f64::NEG_INFINITY),
    };
    let a: Vec<Vec<bool>> = (0..m)
        .map(|i| {
            (0..m)
                .map(|j| {
                    i == j || adjacent(rule, matrices.s_time[i][j], matrices.s_vpr[i][j], above)
                })
                .collect()
        })
        .collect();
    let r = reachability(&a);
    let reached = (0..m).any(|i| (0..m).any(|j| i != j && r[i][j]));
    let (c, p) = literal_metrics(&matrices.w, &r, &reachability(&matrices.a_gt));
    (c, reached.then_some(p))
}
