//! Weighted coverage and precision of a reachability, given as component labels.

/// The weighted sums behind coverage and precision, off-diagonal, exact in integers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Weighted {
    /// `sum(W)` over `i != j`.
    pub total: u64,
    /// `sum(R . W)` over `i != j`.
    pub reached: u64,
    /// `sum(R . R_gt . W)` over `i != j`.
    pub correct: u64,
}

impl Weighted {
    /// `c = sum(R . W) / sum(W)`.
    pub fn coverage(&self) -> f64 {
        self.reached as f64 / self.total as f64
    }

    /// `p = sum(R . R_gt . W) / sum(R . W)`; 1 when nothing is reached (no joining, no error).
    pub fn precision(&self) -> f64 {
        if self.reached == 0 {
            1.0
        } else {
            self.correct as f64 / self.reached as f64
        }
    }
}

/// The weighted sums for submaps of weights `w`, whose reachability classes are
/// `reach[i]` and ground-truth reachability classes `gt[i]`.
pub fn weighted_metrics(w: &[u64], reach: &[usize], gt: &[usize]) -> Weighted {
    use std::collections::BTreeMap;
    let sum: u64 = w.iter().sum();
    let sq: u64 = w.iter().map(|x| x * x).sum();
    let mut by_reach: BTreeMap<usize, u64> = BTreeMap::new();
    let mut by_both: BTreeMap<(usize, usize), u64> = BTreeMap::new();
    for i in 0..w.len() {
        *by_reach.entry(reach[i]).or_default() += w[i];
        *by_both.entry((reach[i], gt[i])).or_default() += w[i];
    }
    Weighted {
        total: sum * sum - sq,
        reached: by_reach.values().map(|x| x * x).sum::<u64>() - sq,
        correct: by_both.values().map(|x| x * x).sum::<u64>() - sq,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed() {
        // weights 1, 2, 3; submaps 0 and 1 reach each other; GT joins 0 and 2 only.
        let m = weighted_metrics(&[1, 2, 3], &[0, 0, 1], &[0, 1, 0]);
        // sum(W) off-diagonal = 36 - 14 = 22; R.W = 2*1*2 = 4; R.Rgt.W = 0
        assert_eq!(
            m,
            Weighted {
                total: 22,
                reached: 4,
                correct: 0
            }
        );
        assert_eq!(m.coverage(), 4.0 / 22.0);
        assert_eq!(m.precision(), 0.0);
    }
}
