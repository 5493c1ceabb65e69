//! Operating points of a curve (beyond the paper, SPEC step 9): the coverage a rule reaches
//! at a least precision, and the state a threshold chosen elsewhere gives on the curve's
//! run.
//!
//! Coverage never falls as the threshold rises, so the point of the largest threshold
//! whose precision is at least `p` is also the one of largest coverage among them; among
//! points of equal coverage (edges inside components already joined) it is the last.

use super::curve::{Curve, CurvePoint};

/// The least precisions of the operating points: C@100P, C@95P and C@90P.
pub const PRECISION_LEVELS: [f64; 3] = [1.0, 0.95, 0.9];

/// The JSON keys of [`PRECISION_LEVELS`].
pub const PRECISION_KEYS: [&str; 3] = ["1", "0.95", "0.9"];

/// The coverage a curve reaches at a least precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtPrecision {
    /// The least precision.
    pub min_precision: f64,
    /// The largest coverage among the points whose precision is at least `min_precision`;
    /// 0 when there is none.
    pub coverage: f64,
    /// The threshold of that point: `-inf` for the always-present state, and when no point
    /// reaches the precision.
    pub threshold: f64,
}

/// The coverage and precision of one state of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Weighted coverage.
    pub coverage: f64,
    /// Weighted precision; `None` when nothing is joined (coverage 0).
    pub precision: Option<f64>,
}

impl Curve {
    /// The point of the largest threshold whose precision is at least `min_precision`.
    pub fn last_point_with_precision(&self, min_precision: f64) -> Option<&CurvePoint> {
        self.points
            .iter()
            .rev()
            .find(|p| p.precision >= min_precision)
    }

    /// The largest threshold whose point has precision at least `min_precision`; `-inf`
    /// when no point has (only the edges the rule always has would be kept).
    pub fn threshold_at_precision(&self, min_precision: f64) -> f64 {
        self.last_point_with_precision(min_precision)
            .map_or(f64::NEG_INFINITY, |p| p.threshold)
    }

    /// The coverage at a least precision, with its point's threshold.
    pub fn coverage_at_precision(&self, min_precision: f64) -> AtPrecision {
        let point = self.last_point_with_precision(min_precision);
        AtPrecision {
            min_precision,
            coverage: point.map_or(0.0, |p| p.coverage),
            threshold: point.map_or(f64::NEG_INFINITY, |p| p.threshold),
        }
    }

    /// The operating points at each of [`PRECISION_LEVELS`].
    pub fn operating_points(&self) -> [AtPrecision; 3] {
        PRECISION_LEVELS.map(|p| self.coverage_at_precision(p))
    }

    /// The state with every edge whose activation is at most `tau`: the last point whose
    /// threshold is at most `tau`, or nothing joined when there is none.
    pub fn state_at(&self, tau: f64) -> State {
        match self.points.iter().rev().find(|p| p.threshold <= tau) {
            Some(p) if p.coverage > 0.0 => State {
                coverage: p.coverage,
                precision: Some(p.precision),
            },
            _ => State {
                coverage: 0.0,
                precision: None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(points: &[(f64, f64, f64)]) -> Curve {
        Curve {
            points: points
                .iter()
                .map(|&(threshold, coverage, precision)| CurvePoint {
                    threshold,
                    coverage,
                    precision,
                })
                .collect(),
        }
    }

    #[test]
    fn coverage_at_precision_by_hand() {
        let inf = f64::NEG_INFINITY;
        // always-present edges reach 0.1 correctly; 0.3 joins more correctly; 0.5 and 0.7
        // join nothing new (equal coverage); 0.9 joins wrongly
        let c = curve(&[
            (inf, 0.1, 1.0),
            (0.3, 0.4, 1.0),
            (0.5, 0.6, 0.95),
            (0.7, 0.6, 0.95),
            (0.9, 1.0, 0.5),
        ]);
        let [p100, p95, p90] = c.operating_points();
        assert_eq!((p100.coverage, p100.threshold), (0.4, 0.3));
        // ties in coverage: the last point of them
        assert_eq!((p95.coverage, p95.threshold), (0.6, 0.7));
        assert_eq!((p90.coverage, p90.threshold), (0.6, 0.7));
        assert_eq!(c.threshold_at_precision(0.5), 0.9);
        // only the always-present state is precise enough: its threshold is -inf
        let c = curve(&[(inf, 0.2, 1.0), (0.4, 1.0, 0.5)]);
        assert_eq!(c.coverage_at_precision(1.0).coverage, 0.2);
        assert_eq!(c.coverage_at_precision(1.0).threshold, inf);
        // no point reaches it: coverage 0, threshold -inf
        let c = curve(&[(0.4, 1.0, 0.5)]);
        assert_eq!(
            c.coverage_at_precision(0.9),
            AtPrecision {
                min_precision: 0.9,
                coverage: 0.0,
                threshold: inf
            }
        );
        assert_eq!(Curve::default().coverage_at_precision(1.0).coverage, 0.0);
    }

    #[test]
    fn state_at_a_threshold() {
        let inf = f64::NEG_INFINITY;
        let c = curve(&[(0.3, 0.4, 1.0), (0.9, 1.0, 0.5)]);
        let nothing = State {
            coverage: 0.0,
            precision: None,
        };
        assert_eq!(c.state_at(inf), nothing);
        assert_eq!(c.state_at(0.2999), nothing);
        // an edge whose activation equals the threshold is in
        assert_eq!(c.state_at(0.3).precision, Some(1.0));
        assert_eq!(c.state_at(0.5).coverage, 0.4);
        assert_eq!(c.state_at(0.9).precision, Some(0.5));
        assert_eq!(c.state_at(f64::INFINITY).coverage, 1.0);
        let always = curve(&[(inf, 0.5, 0.0)]);
        assert_eq!(
            always.state_at(inf),
            State {
                coverage: 0.5,
                precision: Some(0.0)
            }
        );
    }
}
