//! Threshold transfer (beyond the paper, SPEC step 10): a deployed system fixes `tau`
//! before it sees the run, so each run is evaluated at the threshold the *other* runs
//! choose.
//!
//! For a target precision, each run chooses the largest point threshold whose precision
//! reaches it (`-inf` when none does). Left out, a run gets `tau*`, the minimum of the
//! others' choices, and the state with every edge whose activation is at most `tau*`.

use super::curve::Curve;
use super::operating::State;

/// One run at the threshold transferred from the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transferred {
    /// `tau*`: the others' smallest choice (`-inf`: some other run reaches the target at no
    /// threshold, so only the edges the rule always has are kept).
    pub threshold: f64,
    /// The run's coverage and precision at `tau*`.
    pub state: State,
}

/// The threshold runs with these curves agree on: the smallest of each one's largest
/// point threshold whose precision is at least `target` (`-inf` when a curve has none);
/// `None` for no curves.
pub fn chosen_threshold<'a>(
    curves: impl IntoIterator<Item = &'a Curve>,
    target: f64,
) -> Option<f64> {
    curves
        .into_iter()
        .map(|c| c.threshold_at_precision(target))
        .reduce(f64::min)
}

/// Each run of `curves` at the threshold chosen by all the others (leave one out); empty
/// for fewer than two runs.
///
/// # Examples
///
/// Two runs: the first is precise up to 0.2, the second up to 0.3. Each gets the other's:
///
/// ```
/// use submerge_core::sweep::{Curve, CurvePoint, transfer};
///
/// let point = |threshold, coverage, precision| CurvePoint { threshold, coverage, precision };
/// let a = Curve { points: vec![point(0.2, 0.4, 1.0), point(0.5, 1.0, 0.4)] };
/// let b = Curve { points: vec![point(0.3, 1.0, 1.0)] };
/// let t = transfer(&[&a, &b], 1.0);
/// assert_eq!(t[0].threshold, 0.3);
/// assert_eq!(t[0].state.coverage, 0.4); // a at 0.3: the point of 0.2
/// assert_eq!(t[1].threshold, 0.2);
/// assert_eq!(t[1].state.precision, None); // b at 0.2: nothing joined
/// ```
pub fn transfer(curves: &[&Curve], target: f64) -> Vec<Transferred> {
    if curves.len() < 2 {
        return Vec::new();
    }
    (0..curves.len())
        .map(|d| {
            let others = curves
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != d)
                .map(|(_, c)| *c);
            let threshold = chosen_threshold(others, target).expect("another run");
            Transferred {
                threshold,
                state: curves[d].state_at(threshold),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::Activation;
    use crate::sweep::curve::Edge;
    use crate::sweep::sweep;

    fn edge(activation: Activation, a: usize, b: usize) -> Edge {
        Edge { activation, a, b }
    }

    /// Three runs by hand: A and B are precise up to 0.2, C at no threshold (its
    /// always-present edge is wrong); C also has an edge at exactly 0.2.
    #[test]
    fn three_runs_by_hand() {
        use Activation::{Always, Distance as D};
        // A: weights 1, 1, 2; the ground truth joins 0 and 2. sum(W) = 16 - 6 = 10.
        let a = sweep(
            &[1, 1, 2],
            &[0, 1, 0],
            &[edge(D(0.2), 0, 2), edge(D(0.5), 0, 1), edge(D(0.9), 1, 2)],
        );
        // B: weights 1, 1, 1; the ground truth joins 0 and 1. sum(W) = 6.
        let b = sweep(
            &[1, 1, 1],
            &[0, 0, 1],
            &[edge(D(0.2), 0, 1), edge(D(0.3), 1, 2), edge(D(0.7), 0, 2)],
        );
        // C: weights 1, 1, 1; the ground truth joins 1 and 2; 0-1 is always there, wrongly.
        let c = sweep(
            &[1, 1, 1],
            &[0, 1, 1],
            &[edge(Always, 0, 1), edge(D(0.2), 1, 2), edge(D(0.6), 0, 2)],
        );
        assert_eq!(a.threshold_at_precision(1.0), 0.2);
        assert_eq!(a.coverage_at_precision(1.0).coverage, 4.0 / 10.0);
        assert_eq!(b.threshold_at_precision(1.0), 0.2);
        assert_eq!(b.coverage_at_precision(1.0).coverage, 2.0 / 6.0);
        assert_eq!(c.threshold_at_precision(1.0), f64::NEG_INFINITY);
        assert_eq!(c.coverage_at_precision(1.0).coverage, 0.0);
        let t = transfer(&[&a, &b, &c], 1.0);
        let nothing = State {
            coverage: 0.0,
            precision: None,
        };
        // A and B get -inf from C: neither has an always-present edge, so nothing joins
        assert_eq!(t[0].threshold, f64::NEG_INFINITY);
        assert_eq!(t[0].state, nothing);
        assert_eq!(t[1].threshold, f64::NEG_INFINITY);
        assert_eq!(t[1].state, nothing);
        // C gets 0.2 from both; its edge at exactly 0.2 is in: all joined, 1-2 right
        assert_eq!(t[2].threshold, 0.2);
        assert_eq!(
            t[2].state,
            State {
                coverage: 1.0,
                precision: Some(2.0 / 6.0)
            }
        );
        // at a target of 0.4, A keeps its last point of equal coverage (0.9)
        assert_eq!(a.threshold_at_precision(0.4), 0.9);
        let t = transfer(&[&a, &b, &c], 0.4);
        // A and B get -inf (C reaches 0.4 nowhere); C gets min(0.9, 0.2)
        assert_eq!((t[0].threshold, t[0].state), (f64::NEG_INFINITY, nothing));
        assert_eq!((t[1].threshold, t[1].state), (f64::NEG_INFINITY, nothing));
        assert_eq!(t[2].threshold, 0.2);
        assert_eq!(t[2].state.precision, Some(2.0 / 6.0));
        // a run that gets -inf but has a correct always-present edge keeps that edge
        let d = sweep(
            &[1, 1, 2],
            &[0, 0, 1],
            &[edge(Always, 0, 1), edge(D(0.4), 1, 2), edge(D(0.8), 0, 2)],
        );
        let t = transfer(&[&d, &c], 1.0);
        assert_eq!(t[0].threshold, f64::NEG_INFINITY);
        assert_eq!(
            t[0].state,
            State {
                coverage: 2.0 / 10.0,
                precision: Some(1.0)
            }
        );
        assert!(transfer(&[&a], 1.0).is_empty());
        assert_eq!(chosen_threshold([&a, &b], 0.4), Some(0.2));
        assert_eq!(chosen_threshold([], 1.0), None);
    }
}
