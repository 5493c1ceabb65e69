//! Submaps: the partition of the frames by the submap they were tracked in, with the
//! quantities the pipeline needs of each (its weight `w_j`, its time interval).

use std::collections::BTreeMap;

use crate::timestamp::Nanos;

/// The frames of a run grouped into `M` submaps, indexed `0..M` in ascending order of the
/// SLAM system's submap ids.
#[derive(Debug, Clone)]
pub struct Submaps {
    /// The SLAM system's id of each submap, ascending.
    pub ids: Vec<i64>,
    /// The submap index of every frame.
    pub of_frame: Vec<usize>,
    /// `w_j`: the number of frames of each submap.
    pub weights: Vec<u64>,
    /// The first timestamp of each submap.
    pub first: Vec<Nanos>,
    /// The last timestamp of each submap.
    pub last: Vec<Nanos>,
    /// All frame indices grouped by submap (submap 0 first), ascending within a submap.
    pub order: Vec<usize>,
    /// Submap `j`'s frames are `order[offsets[j]..offsets[j + 1]]`.
    pub offsets: Vec<usize>,
}

impl Submaps {
    /// Groups frames, given their timestamps (ascending) and their submap labels.
    pub fn new(timestamps: &[Nanos], labels: &[i64]) -> Self {
        assert_eq!(timestamps.len(), labels.len(), "one label per frame");
        let mut index: BTreeMap<i64, usize> = labels.iter().map(|&l| (l, 0)).collect();
        for (k, v) in index.values_mut().enumerate() {
            *v = k;
        }
        let ids: Vec<i64> = index.keys().copied().collect();
        let m = ids.len();
        let of_frame: Vec<usize> = labels.iter().map(|l| index[l]).collect();
        let mut weights = vec![0u64; m];
        let mut first = vec![Nanos(i64::MAX); m];
        let mut last = vec![Nanos(i64::MIN); m];
        for (f, &j) in of_frame.iter().enumerate() {
            weights[j] += 1;
            first[j] = first[j].min(timestamps[f]);
            last[j] = last[j].max(timestamps[f]);
        }
        let mut offsets = vec![0usize; m + 1];
        for j in 0..m {
            offsets[j + 1] = offsets[j] + weights[j] as usize;
        }
        let mut fill = offsets.clone();
        let mut order = vec![0usize; of_frame.len()];
        for (f, &j) in of_frame.iter().enumerate() {
            order[fill[j]] = f;
            fill[j] += 1;
        }
        Submaps {
            ids,
            of_frame,
            weights,
            first,
            last,
            order,
            offsets,
        }
    }

    /// `M`, the number of submaps.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when there are no submaps.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The frame indices of submap `j`, ascending.
    pub fn frames_of(&self, j: usize) -> &[usize] {
        &self.order[self.offsets[j]..self.offsets[j + 1]]
    }

    /// The number of frames.
    pub fn frame_count(&self) -> usize {
        self.of_frame.len()
    }

    /// The submaps in the order of their first timestamps (ties: the smaller index).
    pub fn in_time_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&a| self.first[a]);
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_by_ascending_id() {
        let t: Vec<Nanos> = (0..5).map(Nanos::from_seconds).collect();
        let s = Submaps::new(&t, &[7, -2, 7, 7, -2]);
        assert_eq!(s.ids, vec![-2, 7]);
        assert_eq!(s.of_frame, vec![1, 0, 1, 1, 0]);
        assert_eq!(s.weights, vec![2, 3]);
        assert_eq!(s.frames_of(0), &[1, 4]);
        assert_eq!(s.frames_of(1), &[0, 2, 3]);
        assert_eq!((s.first[1], s.last[1]), (Nanos(0), Nanos::from_seconds(3)));
    }
}
