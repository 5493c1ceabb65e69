//! The exact multi-mode curve from counts: false decisions binned against the sorted
//! similarities of the true ones, so that no list of all decisions is ever held.
//!
//! With the distinct true values `u_0 > u_1 > ... > u_{T-1}` ([`TrueValues`]), a false
//! value `v` falls in bin `r = #{u > v}` (between `u_{r-1}` and `u_r`), or on a true value
//! (`v == u_r`, a tie). [`FalseBins`] counts both per `r` and keeps the smallest false
//! value of each bin. That is all the exact curve needs ([`FalseBins::exact_curve`]):
//! between two values where recall changes only false decisions are added, so precision
//! falls at constant recall, a vertical segment. The curve keeps each point where recall
//! changes, the point just before it (the bottom of the vertical segment, at the smallest
//! false value of the bin), and the last point at the smallest value. The points left out
//! lie on the vertical segments, so the polyline, its AUC and R@100P are exactly those of
//! the curve over every distinct threshold.
//!
//! [`CellIndex`] finds the bin of a value in a few instructions: a table of cells of equal
//! width over `[u_{T-1}, u_0]`, about 8 per true value (at most 2^21), each holding the
//! number of true values in the cells above it; only a value in a cell that holds true
//! values itself is compared with them, by binary search.

use super::pr::PrPoint;

/// The distinct similarities of the true decisions, descending, with their counts.
#[derive(Debug, Clone)]
pub struct TrueValues {
    /// `(value, count)`, descending by value.
    pub groups: Vec<(f64, u64)>,
    /// The values alone, descending.
    pub u: Vec<f64>,
}

impl TrueValues {
    /// The distinct values of `true_values` (any order) with their counts.
    pub fn new(mut true_values: Vec<f64>) -> Self {
        true_values.sort_by(|a, b| b.total_cmp(a));
        let mut groups: Vec<(f64, u64)> = Vec::new();
        for v in &true_values {
            match groups.last_mut() {
                Some(g) if g.0 == *v => g.1 += 1,
                _ => groups.push((*v, 1)),
            }
        }
        let u = groups.iter().map(|g| g.0).collect();
        TrueValues { groups, u }
    }

    /// How many true decisions have a similarity at or above `t`.
    pub fn at_least(&self, t: f64) -> u64 {
        let k = self.u.partition_point(|&x| x >= t);
        self.groups[..k].iter().map(|g| g.1).sum()
    }

    /// The number of true decisions.
    pub fn count(&self) -> u64 {
        self.groups.iter().map(|g| g.1).sum()
    }
}

/// Where a false value lies among the true values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// Strictly between `u_{r-1}` and `u_r` (above all for 0, below all for `T`).
    Inside(usize),
    /// Equal to `u_r`.
    Equal(usize),
}

/// A table of equal cells over the range of the true values (see the module documentation).
#[derive(Debug, Clone)]
pub struct CellIndex {
    lo: f64,
    scale: f64,
    /// The last cell, as a float.
    top: f64,
    /// Per cell: the number of true values in higher cells, and [`HOLDS`] when true values
    /// fall in the cell itself.
    cells: Vec<u32>,
}

/// The flag of a cell that holds true values.
const HOLDS: u32 = 1 << 31;

impl CellIndex {
    /// The index of the descending values `u` (fewer than 2^31).
    pub fn new(u: &[f64]) -> Self {
        assert!(u.len() < HOLDS as usize, "true values");
        let count = (u.len() * 8).next_power_of_two().clamp(1024, 1 << 21);
        let (hi, lo) = match (u.first(), u.last()) {
            (Some(&h), Some(&l)) => (h, l),
            _ => (0.0, 0.0),
        };
        let scale = if hi > lo {
            count as f64 / (hi - lo)
        } else {
            0.0
        };
        let mut index = CellIndex {
            lo,
            scale,
            top: (count - 1) as f64,
            cells: vec![0; count],
        };
        // cells from the highest down; u descends, so its cells do too
        let mut k = 0;
        for c in (0..count).rev() {
            let above = k;
            while k < u.len() && index.cell(u[k]) == c {
                k += 1;
            }
            index.cells[c] = above as u32 | if k > above { HOLDS } else { 0 };
        }
        index
    }

    /// The cell of `v`: monotone in `v`, values outside the range in the end cells.
    #[inline]
    fn cell(&self, v: f64) -> usize {
        // clamped as a float, so that the conversion is one instruction (Rust's saturating
        // `as` costs a few more, and this runs for every false pair)
        let pos = ((v - self.lo) * self.scale).max(0.0).min(self.top);
        // SAFETY: `max` and `min` return their non-NaN operand, so `pos` is a number in
        // [0, cells - 1], representable as an i64.
        unsafe { pos.to_int_unchecked::<i64>() as usize }
    }

    /// Where `v` lies among `u` (the values the index was made of).
    #[inline]
    pub fn place(&self, u: &[f64], v: f64) -> Place {
        self.place_in(self.cell(v), u, v)
    }

    /// [`CellIndex::place`] of a value `v` of cell `c`.
    #[inline]
    fn place_in(&self, c: usize, u: &[f64], v: f64) -> Place {
        let e = self.cells[c];
        let above = (e & !HOLDS) as usize;
        if e & HOLDS == 0 {
            return Place::Inside(above);
        }
        // the cell's own true values: up to those of the cell below (all, for cell 0),
        // searched by halves (an outlier can crowd most true values into a few cells)
        let end = match c {
            0 => u.len(),
            _ => (self.cells[c - 1] & !HOLDS) as usize,
        };
        let r = above + u[above..end].partition_point(|&x| x > v);
        match u.get(r) {
            Some(&x) if x == v => Place::Equal(r),
            _ => Place::Inside(r),
        }
    }
}

/// One bin of false values: how many, and the smallest.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct Bin {
    n: u64,
    min: f64,
}

/// False values binned against the true values (see the module documentation); one per
/// worker, merged.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FalseBins {
    bins: Vec<Bin>,
    ties: Vec<u64>,
    /// All false values added.
    pub count: u64,
    /// The smallest false value added.
    pub min: f64,
}

impl FalseBins {
    /// Empty bins for `t` distinct true values.
    pub fn new(t: usize) -> Self {
        FalseBins {
            bins: vec![
                Bin {
                    n: 0,
                    min: f64::INFINITY
                };
                t + 1
            ],
            ties: vec![0; t],
            count: 0,
            min: f64::INFINITY,
        }
    }

    /// Adds false value `v`, which lies at `place`.
    #[inline]
    pub fn add(&mut self, v: f64, place: Place) {
        self.count += 1;
        if v < self.min {
            self.min = v;
        }
        match place {
            Place::Inside(r) => {
                let b = &mut self.bins[r];
                b.n += 1;
                if v < b.min {
                    b.min = v;
                }
            }
            Place::Equal(r) => self.ties[r] += 1,
        }
    }

    /// Adds the false values `values`, placed by `index` among `u`. The table cells, true
    /// values and bins that a value needs are random reads of megabytes; they are fetched
    /// ahead in a pipeline of batches (the cells of batch `b`, then the bins of batch
    /// `b - 1`, then the sums of batch `b - 2`), so that the reads of many values overlap.
    pub fn add_all(&mut self, index: &CellIndex, u: &[f64], values: &[f64]) {
        const BATCH: usize = 16;
        let batches = values.len().div_ceil(BATCH);
        let batch = |b: usize| {
            let start = (b * BATCH).min(values.len());
            &values[start..(start + BATCH).min(values.len())]
        };
        let mut cells = [[0usize; BATCH]; 3];
        let mut places = [[Place::Inside(0); BATCH]; 3];
        for b in 0..batches + 2 {
            // batch b: its cells, fetched
            for (c, &v) in cells[b % 3].iter_mut().zip(batch(b)) {
                *c = index.cell(v);
                prefetch(&index.cells[*c]);
            }
            // batch b - 1: placed, its bins fetched
            if let Some(p) = b.checked_sub(1) {
                let (cs, ps) = (&cells[p % 3], &mut places[p % 3]);
                for ((place, &c), &v) in ps.iter_mut().zip(cs).zip(batch(p)) {
                    *place = index.place_in(c, u, v);
                    if let Place::Inside(r) = *place {
                        prefetch(&self.bins[r]);
                    }
                }
            }
            // batch b - 2: added
            if let Some(p) = b.checked_sub(2) {
                for (&place, &v) in places[p % 3].iter().zip(batch(p)) {
                    self.add(v, place);
                }
            }
        }
    }

    /// The number of bins.
    pub fn len(&self) -> usize {
        self.bins.len()
    }

    /// Whether there are no bins.
    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }

    /// Adds the values of `o`.
    pub fn merge(&mut self, o: &FalseBins) {
        for (a, b) in self.bins.iter_mut().zip(&o.bins) {
            a.n += b.n;
            a.min = a.min.min(b.min);
        }
        for (a, b) in self.ties.iter_mut().zip(&o.ties) {
            *a += b;
        }
        self.count += o.count;
        self.min = self.min.min(o.min);
    }

    /// The exact curve (see the module documentation) of `positives` true decisions with
    /// the values of `truth`.
    pub fn exact_curve(&self, truth: &TrueValues, positives: u64) -> Vec<PrPoint> {
        let mut curve = Vec::new();
        // ge: false values >= the current true value; gt: false values above it
        let (mut tp, mut ge, mut gt) = (0u64, 0u64, 0u64);
        for (k, g) in truth.groups.iter().enumerate() {
            let below_previous = if k > 0 { self.ties[k - 1] } else { 0 };
            ge += self.bins[k].n + self.ties[k];
            gt += self.bins[k].n + below_previous;
            if self.bins[k].min.is_finite() {
                curve.push(pr_point(self.bins[k].min, tp, gt, positives));
            }
            tp += g.1;
            curve.push(pr_point(g.0, tp, ge, positives));
        }
        if let Some(&last) = truth.u.last()
            && self.min < last
        {
            curve.push(pr_point(self.min, tp, self.count, positives));
        }
        curve
    }
}

/// The bin of `v` among descending thresholds `ts`: bin `k` holds the values below
/// `ts[k - 1]` and at or above `ts[k]` (the last, those below every threshold).
pub fn linear_bin(ts: &[f64], v: f64) -> usize {
    ts.partition_point(|&t| t > v)
}

/// The curve at descending thresholds `ts` (the tutorial's N linearly spaced ones) from
/// the false values binned at them ([`linear_bin`]; `counts` has `ts.len() + 1` bins) and
/// the true values.
pub fn linear_curve(
    ts: &[f64],
    counts: &[u64],
    truth: &TrueValues,
    positives: u64,
) -> Vec<PrPoint> {
    let mut fp = 0;
    ts.iter()
        .zip(counts)
        .map(|(&t, &n)| {
            fp += n;
            pr_point(t, truth.at_least(t), fp, positives)
        })
        .collect()
}

/// Asks the processor to fetch the cache line of `x` (a hint: it changes no result).
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing into the program and cannot fault; `x` is a valid
    // reference anyway.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((x as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// The point of threshold `threshold` with `tp` true and `fp` false decisions at or above it.
pub fn pr_point(threshold: f64, tp: u64, fp: u64, positives: u64) -> PrPoint {
    PrPoint {
        threshold,
        precision: if tp + fp == 0 {
            1.0
        } else {
            tp as f64 / (tp + fp) as f64
        },
        recall: tp as f64 / positives as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vpr_eval::pr::Decisions;
    use rand::{Rng, SeedableRng};

    #[test]
    fn places_equal_a_binary_search() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for t in [1usize, 2, 7, 500, 5000, 300_000] {
            // values on a coarse grid, so that ties with the true values are frequent
            let grid =
                |rng: &mut rand_chacha::ChaCha8Rng| (rng.gen_range(-400..400) as f64) / 997.0;
            let mut values: Vec<f64> = (0..t).map(|_| grid(&mut rng)).collect();
            if t > 2 {
                // an outlier crowds the others into a few cells
                values[0] = 1e5;
            }
            let truth = TrueValues::new(values);
            let u = &truth.u;
            let index = CellIndex::new(u);
            for _ in 0..5_000 {
                let v = if rng.gen_bool(0.5) {
                    grid(&mut rng)
                } else {
                    rng.gen_range(-0.6..0.6)
                };
                let gt = u.partition_point(|&x| x > v);
                let want = if u.get(gt) == Some(&v) {
                    Place::Equal(gt)
                } else {
                    Place::Inside(gt)
                };
                assert_eq!(index.place(u, v), want, "{v} among {t}");
            }
        }
    }

    #[test]
    fn the_binned_curve_is_the_curve_over_every_threshold() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        for round in 0..30 {
            let n = rng.gen_range(1..400);
            let grid = if round % 2 == 0 { 37.0 } else { 1e6 };
            let items: Vec<(f64, bool)> = (0..n)
                .map(|_| {
                    (
                        (rng.gen_range(0.0..1.0f64) * grid).round() / grid,
                        rng.gen_bool(0.3),
                    )
                })
                .chain([(0.5, true)])
                .collect();
            let truth = TrueValues::new(items.iter().filter(|x| x.1).map(|x| x.0).collect());
            let index = CellIndex::new(&truth.u);
            let mut bins = FalseBins::new(truth.u.len());
            let mut other = FalseBins::new(truth.u.len());
            for (k, &(v, t)) in items.iter().enumerate() {
                if !t {
                    let b = if k % 3 == 0 { &mut other } else { &mut bins };
                    b.add(v, index.place(&truth.u, v));
                }
            }
            bins.merge(&other);
            let positives = truth.count();
            let curve = bins.exact_curve(&truth, positives);
            let full = Decisions::from_items(items.clone(), positives as usize).exact_curve();
            // every kept point is a point of the full curve, and the areas are equal
            for p in &curve {
                assert!(full.contains(p), "round {round}: {p:?}");
            }
            let auc = crate::vpr_eval::pr::auc;
            assert_eq!(auc(&curve), auc(&full), "round {round}");
            assert_eq!(curve.last(), full.last(), "round {round}");
        }
    }
}
