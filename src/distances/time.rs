//! `S_time`: the gap between the time intervals `[first_i, last_i]` and `[first_j, last_j]`
//! of two submaps, 0 when they overlap.

use ndarray::Array2;

use crate::submaps::Submaps;

/// The gap in seconds between two closed time intervals, 0 when they overlap.
pub fn interval_gap(first_a: f64, last_a: f64, first_b: f64, last_b: f64) -> f64 {
    (first_a.max(first_b) - last_a.min(last_b)).max(0.0)
}

/// `S_time` (M x M, symmetric, zero diagonal).
pub fn time_distances(submaps: &Submaps) -> Array2<f64> {
    let m = submaps.len();
    Array2::from_shape_fn((m, m), |(i, j)| {
        if i == j {
            0.0
        } else {
            interval_gap(
                submaps.first[i],
                submaps.last[i],
                submaps.first[j],
                submaps.last[j],
            )
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps() {
        assert_eq!(interval_gap(0.0, 1.0, 3.0, 4.0), 2.0);
        assert_eq!(interval_gap(3.0, 4.0, 0.0, 1.0), 2.0);
        assert_eq!(interval_gap(0.0, 3.0, 1.0, 2.0), 0.0);
        assert_eq!(interval_gap(0.0, 1.0, 1.0, 2.0), 0.0);
    }
}
