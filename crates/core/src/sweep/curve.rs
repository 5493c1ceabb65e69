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
    /// The area under the curve (see [`super::auc`]).
    pub fn auc(&self) -> f64 {
        super::auc(&self.points)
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
