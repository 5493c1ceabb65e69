//! The SLAM system's own merging as one point beside the curves (the paper's Fig. 5
//! marker): its final maps are a partition `R_slam` of the submaps, whose coverage and
//! precision are those of step 6 with `R = R_slam`.

use std::collections::BTreeMap;

use super::metrics::weighted_metrics;
use crate::submaps::Submaps;

/// Coverage and precision of the partition the SLAM system ended the run with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlamMerging {
    /// Weighted coverage of `R_slam`.
    pub coverage: f64,
    /// Weighted precision of `R_slam` (1 when nothing was merged, as for curve points).
    pub precision: f64,
    /// Maps the evaluated submaps end in.
    pub maps: usize,
}

/// The metrics of the maps that `map_of` (submap id to the id of its final map, as
/// [`SlamMerges::map`](crate::input::slam_merges::SlamMerges::map) reads them) puts the
/// evaluated `submaps` in, against the ground-truth classes `gt_class`.
pub fn slam_merging(
    submaps: &Submaps,
    gt_class: &[usize],
    map_of: impl Fn(i64) -> i64,
) -> SlamMerging {
    let mut index: BTreeMap<i64, usize> = BTreeMap::new();
    let reach: Vec<usize> = submaps
        .ids
        .iter()
        .map(|&id| {
            let next = index.len();
            *index.entry(map_of(id)).or_insert(next)
        })
        .collect();
    let w = weighted_metrics(&submaps.weights, &reach, gt_class);
    SlamMerging {
        coverage: w.coverage(),
        precision: w.precision(),
        maps: index.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::slam_merges::SlamMerges;
    use crate::timestamp::Nanos;

    /// Submaps with ids `ids` and `w[k]` frames each.
    fn submaps(ids: &[i64], w: &[usize]) -> Submaps {
        let labels: Vec<i64> = ids
            .iter()
            .zip(w)
            .flat_map(|(&id, &n)| std::iter::repeat_n(id, n))
            .collect();
        let times: Vec<Nanos> = (0..labels.len() as i64).map(Nanos::from_seconds).collect();
        Submaps::new(&times, &labels)
    }

    #[test]
    fn hand_computed() {
        // submaps 10, 20, 30 of 1, 2 and 3 frames; SLAM merged 10 into 30 and 20 stayed
        // alone; the ground truth joins 10 with 20.
        let s = submaps(&[10, 20, 30], &[1, 2, 3]);
        let merges = SlamMerges::from_pairs("m", &[(10, 30)]).unwrap();
        let m = slam_merging(&s, &[0, 0, 1], |id| merges.map(id));
        // sum(W) = 36 - 14 = 22; R.W = 2*1*3 = 6; R.Rgt.W = 0
        assert_eq!(m.coverage, 6.0 / 22.0);
        assert_eq!(m.precision, 0.0);
        assert_eq!(m.maps, 2);
        // Merged into 20 instead: correct.
        let merges = SlamMerges::from_pairs("m", &[(10, 20)]).unwrap();
        let m = slam_merging(&s, &[0, 0, 1], |id| merges.map(id));
        assert_eq!((m.coverage, m.precision, m.maps), (4.0 / 22.0, 1.0, 2));
    }

    #[test]
    fn nothing_merged_covers_nothing() {
        let s = submaps(&[0, 1], &[3, 4]);
        let merges = SlamMerges::from_pairs("m", &[]).unwrap();
        let m = slam_merging(&s, &[0, 0], |id| merges.map(id));
        assert_eq!((m.coverage, m.precision, m.maps), (0.0, 1.0, 2));
    }

    #[test]
    fn map_ids_are_only_labels() {
        // The same partition under other map ids gives the same point.
        let s = submaps(&[0, 1, 2, 3], &[2, 5, 1, 4]);
        let gt = [0, 1, 0, 1];
        let a = SlamMerges::from_pairs("a", &[(0, 2), (1, 3)]).unwrap();
        let b = SlamMerges::from_pairs("b", &[(0, 77), (2, 77), (1, -5), (3, -5)]).unwrap();
        assert_eq!(
            slam_merging(&s, &gt, |id| a.map(id)),
            slam_merging(&s, &gt, |id| b.map(id))
        );
        assert_eq!(slam_merging(&s, &gt, |id| a.map(id)).precision, 1.0);
    }
}
