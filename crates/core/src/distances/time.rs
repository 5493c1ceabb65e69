//! `S_time`: the gap between the time intervals `[first_i, last_i]` and `[first_j, last_j]`
//! of two submaps, 0 when they overlap, in integer nanoseconds (so that gaps equal in the
//! files are equal here, whatever the clock's offset or unit).

use ndarray::Array2;

use crate::submaps::Submaps;
use crate::timestamp::Nanos;

/// The gap between two closed time intervals, 0 when they overlap.
pub fn interval_gap(first_a: Nanos, last_a: Nanos, first_b: Nanos, last_b: Nanos) -> Nanos {
    (first_a.max(first_b) - last_a.min(last_b)).max(Nanos::ZERO)
}

/// `S_time` (M x M, symmetric, zero diagonal).
pub fn time_distances(submaps: &Submaps) -> Array2<Nanos> {
    let m = submaps.len();
    Array2::from_shape_fn((m, m), |(i, j)| {
        if i == j {
            Nanos::ZERO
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
        let s = Nanos::from_seconds;
        assert_eq!(interval_gap(s(0), s(1), s(3), s(4)), s(2));
        assert_eq!(interval_gap(s(3), s(4), s(0), s(1)), s(2));
        assert_eq!(interval_gap(s(0), s(3), s(1), s(2)), s(0));
        assert_eq!(interval_gap(s(0), s(1), s(1), s(2)), s(0));
        assert_eq!(
            interval_gap(Nanos(7), Nanos(8), Nanos(10), Nanos(20)),
            Nanos(2)
        );
    }
}
