//! A slow, literal implementation of the paper's pipeline, written from the definitions
//! alone: a dense N x N matrix of frame distances, the rule evaluated at every threshold
//! between candidate values, reachability as a boolean matrix power `A^M`, and the weighted
//! sums over dense M x M matrices. The fast pipeline must agree with it.
//! Index loops are kept on purpose: they read like the formulas.
#![allow(clippy::needless_range_loop)]

use nalgebra::Matrix3;
use submerge::descriptors::{DescriptorMatrix, Metric};
use submerge::evaluate::Run;
use submerge::geometry::Pose;
use submerge::rules::Rule;

/// A run given directly: frames in ascending time.
#[derive(Debug, Clone)]
pub struct Case {
    pub times: Vec<f64>,
    pub labels: Vec<i64>,
    pub poses: Vec<Pose>,
    pub descriptors: Vec<Vec<f64>>,
}

impl Case {
    pub fn run(&self) -> Run {
        Run {
            timestamps: self.times.clone(),
            submap_labels: self.labels.clone(),
            gt_poses: self.poses.clone(),
        }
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

fn adjacent(rule: &Rule, s_time: f64, s_vpr: f64, tau: f64) -> bool {
    match rule {
        Rule::Time => s_time < tau,
        Rule::Vpr => s_vpr < tau,
        Rule::Combined(c) => {
            s_vpr < tau
                || s_time < c.tau_time
                || (s_time < c.f_time * c.tau_time && s_vpr < c.f_vpr * tau)
        }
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

/// Literal distance matrices: (submap labels in order of first appearance, weights,
/// S_time, S_vpr, A_gt).
#[allow(clippy::type_complexity)]
pub fn literal_matrices(
    case: &Case,
    metric: Metric,
    eps_dist: f64,
    eps_rot_deg: f64,
) -> (
    Vec<i64>,
    Vec<f64>,
    Vec<Vec<f64>>,
    Vec<Vec<f64>>,
    Vec<Vec<bool>>,
) {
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
    let mut s_time = vec![vec![0.0; m]; m];
    for i in 0..m {
        a_gt[i][i] = true;
        s_vpr[i][i] = 0.0;
        for j in 0..m {
            let ti: Vec<f64> = (0..n)
                .filter(|&f| sub[f] == i)
                .map(|f| case.times[f])
                .collect();
            let tj: Vec<f64> = (0..n)
                .filter(|&f| sub[f] == j)
                .map(|f| case.times[f])
                .collect();
            let (fi, li) = (ti[0], *ti.last().unwrap());
            let (fj, lj) = (tj[0], *tj.last().unwrap());
            s_time[i][j] = if li < fj {
                fj - li
            } else if lj < fi {
                fi - lj
            } else {
                0.0
            };
        }
    }
    (labels, w, s_time, s_vpr, a_gt)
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

/// The literal curve and AUC of `rule` from the matrices of [`literal_matrices`].
#[allow(clippy::type_complexity)]
pub fn literal_curve_from(
    matrices: &(
        Vec<i64>,
        Vec<f64>,
        Vec<Vec<f64>>,
        Vec<Vec<f64>>,
        Vec<Vec<bool>>,
    ),
    rule: &Rule,
) -> (Vec<Point>, f64) {
    let (labels, w, s_time, s_vpr, a_gt) = matrices;
    let m = labels.len();
    let r_gt = reachability(a_gt);
    // every value at which the rule could change
    let mut candidates: Vec<f64> = Vec::new();
    for i in 0..m {
        for j in 0..m {
            if i != j {
                candidates.push(s_time[i][j]);
                candidates.push(s_vpr[i][j]);
                if let Rule::Combined(c) = rule {
                    candidates.push(s_vpr[i][j] / c.f_vpr);
                }
            }
        }
    }
    candidates.sort_by(f64::total_cmp);
    candidates.dedup();
    let a_at = |tau: f64| -> Vec<Vec<bool>> {
        (0..m)
            .map(|i| {
                (0..m)
                    .map(|j| i == j || adjacent(rule, s_time[i][j], s_vpr[i][j], tau))
                    .collect()
            })
            .collect()
    };
    let metrics = |a: &[Vec<bool>]| -> (f64, f64) {
        let r = reachability(a);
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
        (
            reached / total,
            if reached > 0.0 {
                correct / reached
            } else {
                1.0
            },
        )
    };
    // thresholds strictly between candidates, and beyond both ends
    let below = candidates[0] - 1.0;
    let above = |k: usize| {
        if k + 1 < candidates.len() {
            (candidates[k] + candidates[k + 1]) / 2.0
        } else {
            candidates[k] + 1.0
        }
    };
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
    for k in 0..candidates.len() {
        let a = a_at(above(k));
        if a != prev {
            let (c, p) = metrics(&a);
            points.push(Point {
                threshold: Some(candidates[k]),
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
