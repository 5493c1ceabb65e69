//! Decisions, the precision-recall curve, its AUC and R@100P.

use ndarray::Array2;

use super::Mode;

/// One point of a precision-recall curve: the state for `S >= threshold`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrPoint {
    /// The threshold.
    pub threshold: f64,
    /// `TP / (TP + FP)`.
    pub precision: f64,
    /// `TP / positives`.
    pub recall: f64,
}

/// The matrix with entries that are true only in the soft ground truth set to the smallest
/// similarity of the matrix (the tutorial's convention).
pub fn mask_soft(s: &Array2<f64>, gt: &Array2<bool>, soft: Option<&Array2<bool>>) -> Array2<f64> {
    let mut out = s.clone();
    if let Some(soft) = soft {
        let min = s.iter().copied().fold(f64::INFINITY, f64::min);
        ndarray::Zip::from(&mut out)
            .and(gt)
            .and(soft)
            .for_each(|v, &g, &so| {
                if so && !g {
                    *v = min;
                }
            });
    }
    out
}

/// The decisions of a mode, sorted by similarity (descending), with their labels.
#[derive(Debug, Clone)]
pub struct Decisions {
    /// Similarities, descending.
    pub values: Vec<f64>,
    /// `true_before[k]`: number of true decisions among the first `k`.
    pub true_before: Vec<usize>,
    /// Number of positives (the recall's denominator).
    pub positives: usize,
}

impl Decisions {
    /// The decisions of `s[db, query]` (already masked) in `mode`.
    pub fn new(s: &Array2<f64>, gt: &Array2<bool>, mode: Mode) -> Self {
        let items: Vec<(f64, bool)> = match mode {
            Mode::Multi => s.iter().zip(gt.iter()).map(|(&v, &g)| (v, g)).collect(),
            Mode::Single => (0..s.ncols())
                .map(|q| {
                    let col = s.column(q);
                    // the first maximum, as numpy's argmax
                    let mut best = 0;
                    for (d, &v) in col.iter().enumerate() {
                        if v > col[best] {
                            best = d;
                        }
                    }
                    (col[best], gt[[best, q]])
                })
                .collect(),
        };
        let positives = match mode {
            Mode::Multi => gt.iter().filter(|&&g| g).count(),
            Mode::Single => (0..gt.ncols())
                .filter(|&q| gt.column(q).iter().any(|&g| g))
                .count(),
        };
        Decisions::from_items(items, positives)
    }

    /// Decisions from (similarity, is true) items in any order and the number of positives.
    pub fn from_items(mut items: Vec<(f64, bool)>, positives: usize) -> Self {
        items.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut true_before = Vec::with_capacity(items.len() + 1);
        true_before.push(0);
        for (_, g) in &items {
            true_before.push(true_before.last().copied().unwrap_or(0) + usize::from(*g));
        }
        Decisions {
            values: items.iter().map(|x| x.0).collect(),
            true_before,
            positives,
        }
    }

    /// The state after the first `taken` decisions, at `threshold`.
    pub fn point(&self, threshold: f64, taken: usize) -> PrPoint {
        let tp = self.true_before[taken];
        PrPoint {
            threshold,
            precision: if taken == 0 {
                1.0
            } else {
                tp as f64 / taken as f64
            },
            recall: tp as f64 / self.positives as f64,
        }
    }

    /// The state at `S >= t`.
    pub fn at(&self, t: f64) -> PrPoint {
        let taken = self.values.partition_point(|&v| v >= t);
        self.point(t, taken)
    }

    /// One point per distinct similarity value, descending.
    pub fn exact_curve(&self) -> Vec<PrPoint> {
        let mut out = Vec::new();
        let mut k = 0;
        while k < self.values.len() {
            let v = self.values[k];
            while k < self.values.len() && self.values[k] == v {
                k += 1;
            }
            out.push(self.point(v, k));
        }
        out
    }

    /// The tutorial's `n` thresholds `numpy.linspace(max, min, n)`.
    pub fn linear_curve(&self, n: usize) -> Vec<PrPoint> {
        let start = self.values[0];
        let stop = *self.values.last().expect("non-empty");
        linspace(start, stop, n)
            .into_iter()
            .map(|t| self.at(t))
            .collect()
    }
}

/// `numpy.linspace(start, stop, n)` value for value: `start + i * step` with
/// `step = (stop - start) / (n - 1)`, and the last value exactly `stop`.
pub fn linspace(start: f64, stop: f64, n: usize) -> Vec<f64> {
    let div = (n - 1) as f64;
    let delta = stop - start;
    let step = delta / div;
    let mut out: Vec<f64> = (0..n)
        .map(|i| {
            if step == 0.0 {
                (i as f64 / div) * delta + start
            } else {
                i as f64 * step + start
            }
        })
        .collect();
    if n > 1 {
        out[n - 1] = stop;
    }
    out
}

/// Trapezoid rule over the curve with `(R = 0, P = 1)` prepended.
pub fn auc(curve: &[PrPoint]) -> f64 {
    let (mut r0, mut p0) = (0.0, 1.0);
    let mut area = 0.0;
    for p in curve {
        area += (p.recall - r0) * (p.precision + p0) / 2.0;
        r0 = p.recall;
        p0 = p.precision;
    }
    area
}

/// The largest recall with precision exactly 1 (0 from the prepended point at least).
pub fn r_at_100p(curve: &[PrPoint]) -> f64 {
    curve
        .iter()
        .filter(|p| p.precision == 1.0)
        .map(|p| p.recall)
        .fold(0.0, f64::max)
}

/// At most about 4,000 points of a curve, for drawing only: a point is kept when recall or
/// precision moved by at least 1/4,000 since the last kept one (the last point is kept).
pub fn thin(curve: &[PrPoint]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (k, p) in curve.iter().enumerate() {
        let keep = match out.last() {
            None => true,
            Some(&(r, q)) => {
                k + 1 == curve.len()
                    || (p.recall - r).abs() >= 2.5e-4
                    || (p.precision - q).abs() >= 2.5e-4
            }
        };
        if keep {
            out.push((p.recall, p.precision));
        }
    }
    out
}
