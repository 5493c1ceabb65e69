//! Area under a precision-coverage curve.

use super::curve::CurvePoint;

/// The trapezoid rule over the points in order, with `(c = 0, p = 1)` prepended (the
/// VPR-tutorial convention for precision-recall curves).
pub fn auc(points: &[CurvePoint]) -> f64 {
    let mut area = 0.0;
    let (mut c0, mut p0) = (0.0, 1.0);
    for pt in points {
        area += (pt.coverage - c0) * (pt.precision + p0) / 2.0;
        c0 = pt.coverage;
        p0 = pt.precision;
    }
    area
}
