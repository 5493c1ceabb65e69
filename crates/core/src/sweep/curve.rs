//! The precision-coverage curve of one rule, by an incremental union-find sweep over the
//! edges in ascending order of their activation thresholds.

use std::collections::BTreeMap;

use super::metrics::Weighted;
use super::union_find::UnionFind;
use crate::rules::Activation;

/// One point of a precision-coverage curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// The threshold: the point is the state for `tau` just above it (`-inf` for the edges
    /// the rule always has).
    pub threshold: f64,
    /// Weighted coverage `c`.
    pub coverage: f64,
    /// Weighted precision `p`.
    pub precision: f64,
}

/// A precision-coverage curve: points in ascending threshold (and coverage).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Curve {
    /// The points in order.
    pub points: Vec<CurvePoint>,
}

impl Curve {
    /// The area under the curve (see [`super::auc`](fn@super::auc)).
    pub fn auc(&self) -> f64 {
        super::auc(&self.points)
    }

    /// The operating point: the point with the largest coverage x precision among those
    /// with precision at least `min_precision` (among all when there is none; ties: the
    /// lower threshold). `None` for an empty curve.
    pub fn operating_point(&self, min_precision: f64) -> Option<CurvePoint> {
        let precise = self.points.iter().any(|p| p.precision >= min_precision);
        self.points
            .iter()
            .filter(|p| !precise || p.precision >= min_precision)
            .max_by(|a, b| {
                (a.coverage * a.precision)
                    .total_cmp(&(b.coverage * b.precision))
                    .then(b.threshold.total_cmp(&a.threshold))
            })
            .copied()
    }
}

/// An edge between submaps `a` and `b` that a rule adds for every `tau > activation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// The activation threshold.
    pub activation: Activation,
    /// One submap.
    pub a: usize,
    /// The other submap.
    pub b: usize,
}

/// The curve for submaps of weights `w` and ground-truth reachability classes `gt_class`,
/// given every edge with its activation threshold. Activations must not be NaN. Edges whose
/// activations are equal (time gaps equal to the nanosecond, distances equal to the bit)
/// join at one threshold.
///
/// # Examples
///
/// Three submaps of 1, 1 and 2 frames; the ground truth joins 0 with 2. The edge 0-2
/// activates at 0.2 and the wrong edge 0-1 at 0.5:
///
/// ```
/// use submerge_core::rules::Activation;
/// use submerge_core::sweep::{Edge, sweep};
///
/// let edges = [
///     Edge { activation: Activation::Distance(0.2), a: 0, b: 2 },
///     Edge { activation: Activation::Distance(0.5), a: 0, b: 1 },
///     Edge { activation: Activation::Distance(0.9), a: 1, b: 2 },
/// ];
/// let curve = sweep(&[1, 1, 2], &[0, 1, 0], &edges);
/// let at = |t: f64| curve.points.iter().find(|p| p.threshold == t).unwrap();
/// // Above 0.2, submaps 0 and 2 (3 of 4 frames) are joined, correctly.
/// assert_eq!(at(0.2).precision, 1.0);
/// // Above 0.5, everything is joined, and submap 1 wrongly.
/// assert_eq!(at(0.5).coverage, 1.0);
/// assert!(at(0.5).precision < 1.0);
/// ```
pub fn sweep(w: &[u64], gt_class: &[usize], edges: &[Edge]) -> Curve {
    let m = w.len();
    let mut order: Vec<Edge> = edges.to_vec();
    assert!(
        order.iter().all(|e| !e.activation.is_nan()),
        "activation thresholds must not be NaN"
    );
    order.sort_by_key(|e| (e.activation, e.a, e.b));
    let sum: u64 = w.iter().sum();
    let sq: u64 = w.iter().map(|x| x * x).sum();
    let mut state = Weighted {
        total: sum * sum - sq,
        reached: 0,
        correct: 0,
    };
    let mut uf = UnionFind::new(m);
    let mut weight: Vec<u64> = w.to_vec();
    let mut hist: Vec<BTreeMap<usize, u64>> = (0..m)
        .map(|i| BTreeMap::from([(gt_class[i], w[i])]))
        .collect();
    let mut join = |a: usize, b: usize, state: &mut Weighted| {
        if let Some((keep, gone)) = uf.union(a, b) {
            state.reached += 2 * weight[keep] * weight[gone];
            weight[keep] += weight[gone];
            let mut small = std::mem::take(&mut hist[gone]);
            let mut large = std::mem::take(&mut hist[keep]);
            if small.len() > large.len() {
                std::mem::swap(&mut small, &mut large);
            }
            for (g, x) in small {
                let y = large.entry(g).or_insert(0);
                state.correct += 2 * x * *y;
                *y += x;
            }
            hist[keep] = large;
        }
    };
    let point = |threshold: f64, s: &Weighted| CurvePoint {
        threshold,
        coverage: s.coverage(),
        precision: s.precision(),
    };
    let mut points = Vec::new();
    let mut k = 0;
    while k < order.len() && order[k].activation == Activation::Always {
        join(order[k].a, order[k].b, &mut state);
        k += 1;
    }
    if state.reached > 0 {
        points.push(point(f64::NEG_INFINITY, &state));
    }
    while k < order.len() {
        let value = order[k].activation;
        while k < order.len() && order[k].activation == value {
            join(order[k].a, order[k].b, &mut state);
            k += 1;
        }
        points.push(point(value.value(), &state));
    }
    Curve { points }
}
