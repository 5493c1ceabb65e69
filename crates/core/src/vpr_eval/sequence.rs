//! One sequence against itself, from descriptors and ground-truth poses, in bounded memory.
//!
//! Every pair of frames `i < j` at least `exclude_window` seconds apart is a decision; it is
//! true when the two frames show the same place (ground-truth positions closer than
//! `eps_dist` and orientations closer than `eps_rot`). With N = 50,000 frames that is
//! 1.25e9 pairs, so no matrix of pairs is ever held:
//! 1. the true pairs come from a k-d tree radius search (they are few);
//! 2. their similarities come from the tiles of the matrix product that hold them;
//! 3. one pass over all tiles (256 x 256 frames, upper triangle) bins every false pair
//!    against the sorted distinct similarities of the true pairs: how many false pairs lie
//!    at or above each, strictly above each, and the smallest false value between two
//!    consecutive true values. It also keeps each query's best match and its K best.
//!
//! That is exactly what the exact curve needs. Between two values where recall changes,
//! only false pairs are added: precision falls at constant recall, a vertical segment.
//! The curve keeps each point where recall changes and the point just before it (the
//! bottom of the vertical segment), plus the last point at the smallest similarity. The
//! points left out lie on those vertical segments, so the polyline, its AUC and R@100P
//! are exactly those of the curve over every distinct threshold. With N thresholds, a
//! second pass bins the false pairs at the thresholds instead.
//!
//! Similarities: the cosine similarity for the cosine metric, the negated distance for the
//! Euclidean one, rounded by [`snap`] so that pairs equal in exact arithmetic stay equal.
//! Each pair's value comes from the same tile product in every pass.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::pr::{Decisions, PrPoint, auc, linspace, r_at_100p};
use super::{Mode, Thresholds, VprResult, snap};
use crate::descriptors::{DescriptorMatrix, Metric};
use crate::distances::kernel::tile_dots_into;
use crate::distances::vpr::{TILE, tile_range};
use crate::error::{Error, Result};
use crate::geometry::Pose;
use crate::ground_truth::AdjacencyParams;
use crate::progress::Progress;
use crate::scratch::PerWorker;
use crate::timestamp::Nanos;

/// What makes two frames of one sequence a decision, and a true one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceParams {
    /// Pairs closer in time than this (seconds) are left out (default 30 s).
    pub exclude_window: f64,
    /// `eps_dist` and `eps_rot` of a true match.
    pub adjacency: AdjacencyParams,
    /// The descriptor metric.
    pub metric: Metric,
}

impl Default for SequenceParams {
    fn default() -> Self {
        SequenceParams {
            exclude_window: 30.0,
            adjacency: AdjacencyParams::default(),
            metric: Metric::Cosine,
        }
    }
}

/// Candidates of one query, best first: (similarity, database frame).
type TopK = Vec<(f64, usize)>;

/// The Recall@K order: higher similarity first, then the later frame (a stable ascending
/// sort read from its end).
fn rank_order(a: &(f64, usize), b: &(f64, usize)) -> std::cmp::Ordering {
    b.0.total_cmp(&a.0).then(b.1.cmp(&a.1))
}

/// The single-mode order: higher similarity first, then the earlier frame (numpy's argmax).
fn best_order(a: &(f64, usize), b: &(f64, usize)) -> std::cmp::Ordering {
    b.0.total_cmp(&a.0).then(a.1.cmp(&b.1))
}

fn push_top(top: &mut TopK, c: (f64, usize), k: usize) {
    if top.len() == k
        && top
            .last()
            .is_some_and(|w| rank_order(&c, w) != std::cmp::Ordering::Less)
    {
        return;
    }
    let at = top.partition_point(|x| rank_order(x, &c) == std::cmp::Ordering::Less);
    top.insert(at, c);
    top.truncate(k);
}

/// A lookup table over descending values `u`, so that the two ranks of a value (how many
/// of `u` are above it, and how many at or above it) take a few comparisons instead of a
/// binary search over millions of values.
struct ValueIndex {
    lo: f64,
    scale: f64,
    /// For bucket b: the first index of `u` whose value falls in bucket b or a lower one.
    start: Vec<u32>,
}

impl ValueIndex {
    fn new(u: &[f64]) -> Self {
        let buckets = (u.len() * 2).clamp(1, 1 << 22);
        let (hi, lo) = match (u.first(), u.last()) {
            (Some(&h), Some(&l)) => (h, l),
            _ => (0.0, 0.0),
        };
        let scale = if hi > lo {
            buckets as f64 / (hi - lo)
        } else {
            0.0
        };
        let bucket = |v: f64| (((v - lo) * scale) as usize).min(buckets - 1);
        // start[b] = first k with bucket(u[k]) <= b (u descending, so buckets descend)
        let mut start = vec![0u32; buckets];
        let mut k = u.len();
        for (b, slot) in start.iter_mut().enumerate() {
            while k > 0 && bucket(u[k - 1]) <= b {
                k -= 1;
            }
            *slot = k as u32;
        }
        ValueIndex { lo, scale, start }
    }

    /// (number of `u` greater than `v`, number of `u` greater than or equal to `v`).
    fn ranks(&self, u: &[f64], v: f64) -> (usize, usize) {
        let pos = (v - self.lo) * self.scale;
        if pos.is_nan() || pos < 0.0 {
            return (u.len(), u.len());
        }
        let b = (pos as usize).min(self.start.len() - 1);
        // values of higher buckets are all above v, of lower buckets all below: only
        // bucket b, u[start[b]..start[b - 1]], needs comparing
        let from = self.start[b] as usize;
        let to = if b == 0 {
            u.len()
        } else {
            self.start[b - 1] as usize
        };
        let bucket = &u[from..to];
        (
            from + bucket.partition_point(|&x| x > v),
            from + bucket.partition_point(|&x| x >= v),
        )
    }
}

/// The buffers of one worker's tile pair: the rows of both tiles, their products, and which
/// entries are true pairs; kept from tile to tile (see [`crate::scratch`]).
#[derive(Default)]
struct TileBuffers {
    a: Vec<f64>,
    b: Vec<f64>,
    dots: Vec<f64>,
    mask: Vec<bool>,
}

/// Per-worker sums of the pass over the tiles.
#[derive(Debug, Clone)]
struct Acc {
    ge: Vec<u64>,
    gt: Vec<u64>,
    min_above: Vec<f64>,
    negatives: u64,
    neg_at: u64,
    max: f64,
    min: f64,
    best: Vec<Option<(f64, usize)>>,
    top: Vec<TopK>,
}

impl Acc {
    /// Empty sums for `groups` true values and `n` frames, with room for the `k` best of
    /// each query that has a true match (`has_true`), so that the pass over the tiles
    /// allocates nothing that outlives a tile (see [`crate::scratch`]).
    fn new(groups: usize, has_true: &[bool], k: usize) -> Self {
        let n = has_true.len();
        Acc {
            ge: vec![0; groups + 1],
            gt: vec![0; groups + 1],
            min_above: vec![f64::INFINITY; groups + 1],
            negatives: 0,
            neg_at: 0,
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            best: vec![None; n],
            top: has_true
                .iter()
                .map(|&t| {
                    if t {
                        Vec::with_capacity(k + 1)
                    } else {
                        Vec::new()
                    }
                })
                .collect(),
        }
    }

    fn merge(mut self, o: Acc, k: usize) -> Acc {
        for i in 0..self.ge.len() {
            self.ge[i] += o.ge[i];
            self.gt[i] += o.gt[i];
            self.min_above[i] = self.min_above[i].min(o.min_above[i]);
        }
        self.negatives += o.negatives;
        self.neg_at += o.neg_at;
        self.max = self.max.max(o.max);
        self.min = self.min.min(o.min);
        for (q, b) in o.best.into_iter().enumerate() {
            if let Some(b) = b {
                let keep = self.best[q].is_some_and(|a| best_order(&a, &b).is_le());
                if !keep {
                    self.best[q] = Some(b);
                }
            }
        }
        for (q, t) in o.top.into_iter().enumerate() {
            for c in t {
                push_top(&mut self.top[q], c, k);
            }
        }
        self
    }
}

/// Evaluates a sequence against itself. Frame `f` has time `times[f]` (ascending), pose
/// `poses[f]` and descriptor row `rows[f]`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_sequence(
    times: &[Nanos],
    poses: &[Pose],
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    params: &SequenceParams,
    mode: Mode,
    thresholds: Thresholds,
    ks: &[usize],
    at: Option<f64>,
    progress: &dyn Progress,
) -> Result<VprResult> {
    let n = times.len();
    // Bags of words (ORB-BOW) are compared by DBoW2's L1 score, tile by tile through an
    // inverted index of the tile's columns.
    let bow = descriptors.bow();
    let dim = descriptors.dim();
    let metric = params.metric;
    let norms_all = descriptors.row_norms();
    let norms: Vec<f64> = rows.iter().map(|&r| norms_all[r]).collect();
    let window = Nanos::duration_from_seconds_f64(params.exclude_window)
        .filter(|w| *w >= Nanos::ZERO)
        .ok_or_else(|| {
            Error::Invalid(format!(
                "exclude window: expected a non-negative number of seconds, found {}",
                params.exclude_window
            ))
        })?;
    let far = |i: usize, j: usize| times[j].abs_diff(times[i]) >= window;
    // 1. the true pairs
    let points: Vec<[f64; 3]> = poses
        .iter()
        .map(|p| [p.translation.x, p.translation.y, p.translation.z])
        .collect();
    let mut true_of: Vec<Vec<usize>> = vec![Vec::new(); n];
    if n > 0 {
        let tree: ImmutableKdTree<f64, 3> =
            ImmutableKdTree::new_from_slice(&points).expect("k-d tree over finite positions");
        let r2 = params.adjacency.eps_dist * params.adjacency.eps_dist;
        true_of = (0..n)
            .into_par_iter()
            .map(|a| {
                let mut v: Vec<usize> = tree
                    .query(&points[a])
                    .within::<SquaredEuclidean<f64>>(r2)
                    .exclusive_boundaries()
                    .unsorted()
                    .execute()
                    .into_iter()
                    .map(|x| x.item as usize)
                    .filter(|&b| {
                        b != a && far(a, b) && params.adjacency.same_place(&poses[a], &poses[b])
                    })
                    .collect();
                v.sort_unstable();
                v
            })
            .collect();
    }
    let is_true = |i: usize, j: usize| true_of[i].binary_search(&j).is_ok();
    let true_pairs: usize = true_of.iter().map(|v| v.len()).sum::<usize>() / 2;
    let has_true: Vec<bool> = true_of.iter().map(|v| !v.is_empty()).collect();
    let positives = match mode {
        Mode::Multi => true_pairs,
        Mode::Single => has_true.iter().filter(|&&x| x).count(),
    };
    if positives == 0 {
        return Err(Error::Invalid(format!(
            "no two frames at least {window} s apart show the same place: recall is undefined"
        )));
    }
    // tiles of the upper triangle that hold a pair far enough apart in time
    let tiles = n.div_ceil(TILE);
    let mut tile_pairs = Vec::new();
    for a in 0..tiles {
        for b in a..tiles {
            let (ra, rb) = (tile_range(a, n), tile_range(b, n));
            if times[rb.end - 1] - times[ra.start] >= window {
                tile_pairs.push((a, b));
            }
        }
    }
    // The rows of frames `range` into `buf`, to unit length for the cosine metric: an
    // all-zero descriptor stays zero, so its similarity to every frame is 0.
    let load = |range: std::ops::Range<usize>, buf: &mut Vec<f64>| {
        buf.clear();
        buf.resize(range.len() * dim, 0.0);
        for (k, f) in range.enumerate() {
            let out = &mut buf[k * dim..(k + 1) * dim];
            descriptors.row_into(rows[f], out);
            if metric == Metric::Cosine {
                let inv = if norms[f] > 0.0 { 1.0 / norms[f] } else { 0.0 };
                out.iter_mut().for_each(|x| *x *= inv);
            }
        }
    };
    let similarity = |dot: f64, i: usize, j: usize| {
        snap(match metric {
            _ if bow.is_some() => dot,
            Metric::Cosine => dot,
            Metric::Euclidean => -(norms[i] * norms[i] + norms[j] * norms[j] - 2.0 * dot)
                .max(0.0)
                .sqrt(),
        })
    };
    // The products of tile pair (a, b) into `buf.dots`; each worker keeps its buffers.
    let workers: PerWorker<TileBuffers> = PerWorker::new();
    let tile = |a: usize, b: usize, buf: &mut TileBuffers| {
        let (ra, rb) = (tile_range(a, n), tile_range(b, n));
        if let Some(vectors) = bow {
            let pick = |r: std::ops::Range<usize>| -> Vec<&crate::descriptors::bow::BowVector> {
                r.map(|f| &vectors[rows[f]]).collect()
            };
            buf.dots = crate::distances::bow::bow_tile(&pick(ra.clone()), &pick(rb.clone()));
            return (ra, rb);
        }
        load(ra.clone(), &mut buf.a);
        if a != b {
            load(rb.clone(), &mut buf.b);
        }
        let right = if a == b { &buf.a } else { &buf.b };
        tile_dots_into(&buf.a, right, ra.len(), rb.len(), dim, &mut buf.dots);
        (ra, rb)
    };
    // which entries of a tile pair are true pairs
    let truth_mask =
        |ra: &std::ops::Range<usize>, rb: &std::ops::Range<usize>, mask: &mut Vec<bool>| {
            let mb = rb.len();
            mask.clear();
            mask.resize(ra.len() * mb, false);
            for i in ra.clone() {
                let t = &true_of[i];
                let from = t.partition_point(|&j| j < rb.start);
                for &j in t[from..].iter().take_while(|&&j| j < rb.end) {
                    mask[(i - ra.start) * mb + (j - rb.start)] = true;
                }
            }
        };
    // every decision of tile pair (a, b): frames i < j far enough apart, their similarity,
    // and whether they are a true pair
    let decisions_of = |a: usize, b: usize, visit: &mut dyn FnMut(usize, usize, f64, bool)| {
        workers.with(TileBuffers::default, |buf| {
            let (ra, rb) = tile(a, b, buf);
            let mb = rb.len();
            truth_mask(&ra, &rb, &mut buf.mask);
            for i in ra.clone() {
                for j in rb.clone() {
                    if j <= i || !far(i, j) {
                        continue;
                    }
                    let e = (i - ra.start) * mb + (j - rb.start);
                    visit(i, j, similarity(buf.dots[e], i, j), buf.mask[e]);
                }
            }
        })
    };
    // 2. the similarities of the true pairs, from the tiles that hold them
    let mut with_true: Vec<(usize, usize)> = true_of
        .iter()
        .enumerate()
        .flat_map(|(i, v)| {
            v.iter()
                .filter(move |&&j| j > i)
                .map(move |&j| (i / TILE, j / TILE))
        })
        .collect();
    with_true.sort_unstable();
    with_true.dedup();
    // (in a few chunks, each with room for its values from the start)
    let true_in = |&(a, b): &(usize, usize)| -> usize {
        let (ra, rb) = (tile_range(a, n), tile_range(b, n));
        let later = |i: usize, j: &usize| *j > i && rb.contains(j);
        ra.map(|i| true_of[i].iter().filter(|j| later(i, j)).count())
            .sum()
    };
    let true_chunk = with_true.len().div_ceil(rayon::current_num_threads() * 2);
    let parts: Vec<Vec<f64>> = with_true
        .par_chunks(true_chunk.max(1))
        .map(|pairs| {
            let mut out = Vec::with_capacity(pairs.iter().map(true_in).sum());
            for &(a, b) in pairs {
                workers.with(TileBuffers::default, |buf| {
                    let (ra, rb) = tile(a, b, buf);
                    let mb = rb.len();
                    for i in ra.clone() {
                        for &j in &true_of[i] {
                            if j > i && rb.contains(&j) {
                                let d = buf.dots[(i - ra.start) * mb + (j - rb.start)];
                                out.push(similarity(d, i, j));
                            }
                        }
                    }
                });
            }
            out
        })
        .collect();
    let mut true_values: Vec<f64> = parts.concat();
    true_values.sort_by(|a, b| b.total_cmp(a));
    let mut groups: Vec<(f64, u64)> = Vec::new();
    for v in &true_values {
        match groups.last_mut() {
            Some(g) if g.0 == *v => g.1 += 1,
            _ => groups.push((*v, 1)),
        }
    }
    let u: Vec<f64> = groups.iter().map(|g| g.0).collect();
    let index = ValueIndex::new(&u);
    // 3. every pair: bins of the false ones, each query's best and K best
    let kmax = ks.iter().copied().max().unwrap_or(1);
    let chunks = (rayon::current_num_threads() * 2).max(1);
    let chunk = tile_pairs.len().div_ceil(chunks).max(1);
    progress.start("pairs", tile_pairs.len() as u64);
    let accs: Vec<Acc> = tile_pairs
        .par_chunks(chunk)
        .map(|pairs| {
            let mut acc = Acc::new(u.len(), &has_true, kmax);
            for &(a, b) in pairs {
                decisions_of(a, b, &mut |i, j, v, truth| {
                    acc.max = acc.max.max(v);
                    acc.min = acc.min.min(v);
                    for (q, d) in [(j, i), (i, j)] {
                        let c = (v, d);
                        if acc.best[q].is_none_or(|x| best_order(&c, &x).is_lt()) {
                            acc.best[q] = Some(c);
                        }
                        if has_true[q] {
                            push_top(&mut acc.top[q], c, kmax);
                        }
                    }
                    if truth {
                        return;
                    }
                    acc.negatives += 1;
                    if at.is_some_and(|t| v >= t) {
                        acc.neg_at += 1;
                    }
                    let (ge, gt) = index.ranks(&u, v);
                    acc.ge[ge] += 1;
                    acc.gt[gt] += 1;
                    if ge == gt {
                        acc.min_above[ge] = acc.min_above[ge].min(v);
                    }
                });
                progress.advance(1);
            }
            acc
        })
        .collect();
    progress.finish();
    let acc = accs
        .into_iter()
        .reduce(|x, y| x.merge(y, kmax))
        .unwrap_or_else(|| Acc::new(u.len(), &has_true, kmax));
    let recall_at_k = ks
        .iter()
        .map(|&k| {
            let queries = has_true.iter().filter(|&&x| x).count();
            let hits = (0..n)
                .filter(|&q| has_true[q] && acc.top[q].iter().take(k).any(|&(_, d)| is_true(q, d)))
                .count();
            (k, (queries > 0).then(|| hits as f64 / queries as f64))
        })
        .collect();
    let (curve, at_threshold) = match mode {
        Mode::Single => {
            let items: Vec<(f64, bool)> = acc
                .best
                .iter()
                .enumerate()
                .filter_map(|(q, b)| b.map(|(v, d)| (v, is_true(q, d))))
                .collect();
            let dec = Decisions::from_items(items, positives);
            let curve = match thresholds {
                Thresholds::Exact => dec.exact_curve(),
                Thresholds::Linear(k) => dec.linear_curve(k),
            };
            (curve, at.map(|t| dec.at(t)))
        }
        Mode::Multi => {
            let point = |threshold: f64, tp: u64, fp: u64| PrPoint {
                threshold,
                precision: if tp + fp == 0 {
                    1.0
                } else {
                    tp as f64 / (tp + fp) as f64
                },
                recall: tp as f64 / positives as f64,
            };
            let true_at_least = |t: f64| -> u64 {
                let k = u.partition_point(|&x| x >= t);
                groups[..k].iter().map(|g| g.1).sum()
            };
            let curve = match thresholds {
                Thresholds::Exact => {
                    let mut curve = Vec::new();
                    let (mut tp, mut ge, mut gt) = (0u64, 0u64, 0u64);
                    for (k, g) in groups.iter().enumerate() {
                        ge += acc.ge[k];
                        gt += acc.gt[k];
                        if acc.min_above[k].is_finite() {
                            curve.push(point(acc.min_above[k], tp, gt));
                        }
                        tp += g.1;
                        curve.push(point(g.0, tp, ge));
                    }
                    let last = *u.last().expect("positives exist");
                    if acc.min < last {
                        curve.push(point(acc.min, tp, acc.negatives));
                    }
                    curve
                }
                Thresholds::Linear(count) => {
                    let ts = linspace(acc.max, acc.min, count);
                    let bins: Vec<u64> = tile_pairs
                        .par_chunks(chunk)
                        .map(|pairs| {
                            let mut h = vec![0u64; ts.len() + 1];
                            for &(a, b) in pairs {
                                decisions_of(a, b, &mut |_, _, v, truth| {
                                    if !truth {
                                        h[ts.partition_point(|&t| t > v)] += 1;
                                    }
                                });
                            }
                            h
                        })
                        .reduce(
                            || vec![0u64; ts.len() + 1],
                            |mut x, y| {
                                x.iter_mut().zip(y).for_each(|(a, b)| *a += b);
                                x
                            },
                        );
                    let mut fp = 0;
                    ts.iter()
                        .enumerate()
                        .map(|(k, &t)| {
                            fp += bins[k];
                            point(t, true_at_least(t), fp)
                        })
                        .collect()
                }
            };
            let at_threshold = at.map(|t| point(t, true_at_least(t), acc.neg_at));
            (curve, at_threshold)
        }
    };
    Ok(VprResult {
        auc: auc(&curve),
        r_at_100p: r_at_100p(&curve),
        recall_at_k,
        curve,
        at_threshold,
    })
}

/// The dense similarity matrix `s[db, query]` of two sets of descriptor rows: the cosine
/// similarity, or minus the Euclidean distance, rounded by [`snap`].
pub fn similarity_matrix(
    db: (&DescriptorMatrix, &[usize]),
    queries: (&DescriptorMatrix, &[usize]),
    metric: Metric,
) -> Result<ndarray::Array2<f64>> {
    let ((dm, dr), (qm, qr)) = (db, queries);
    match (dm.bow(), qm.bow()) {
        (Some(d), Some(q)) => {
            // DBoW2's L1 score through an inverted index, whatever the metric.
            let pick = |v: &[crate::descriptors::bow::BowVector], rows: &[usize]| -> Vec<_> {
                rows.iter().map(|&r| v[r].clone()).collect()
            };
            return Ok(crate::distances::bow::bow_similarity(
                &pick(d, dr),
                &pick(q, qr),
            ));
        }
        (None, None) => {}
        _ => {
            return Err(Error::Invalid(
                "one side has ORB-BOW descriptors and the other dense ones: they cannot be compared".into(),
            ));
        }
    }
    if dm.dim() != qm.dim() {
        return Err(Error::Invalid(format!(
            "the database descriptors have {} dimensions, the queries {}",
            dm.dim(),
            qm.dim()
        )));
    }
    // Rows to unit length for the cosine metric; an all-zero row stays zero (similarity 0
    // to every frame).
    let gather = |m: &DescriptorMatrix, rows: &[usize]| -> ndarray::Array2<f64> {
        let mut a = ndarray::Array2::zeros((rows.len(), m.dim()));
        for (k, &r) in rows.iter().enumerate() {
            let mut row = m.row_f64(r);
            if metric == Metric::Cosine {
                let n = row.iter().map(|x| x * x).sum::<f64>().sqrt();
                if n > 0.0 {
                    row.iter_mut().for_each(|x| *x /= n);
                }
            }
            a.row_mut(k).assign(&ndarray::ArrayView1::from(&row));
        }
        a
    };
    let a = gather(dm, dr);
    let b = gather(qm, qr);
    let dots = a.dot(&b.t());
    Ok(match metric {
        Metric::Cosine => dots.mapv(snap),
        Metric::Euclidean => {
            let na: Vec<f64> = a.rows().into_iter().map(|r| r.dot(&r)).collect();
            let nb: Vec<f64> = b.rows().into_iter().map(|r| r.dot(&r)).collect();
            ndarray::Array2::from_shape_fn(dots.dim(), |(i, j)| {
                snap(-(na[i] + nb[j] - 2.0 * dots[[i, j]]).max(0.0).sqrt())
            })
        }
    })
}

/// Two sequences, database and queries, from descriptors and ground-truth poses: the dense
/// similarity matrix `s[db, query]` (cosine similarity, or minus the Euclidean distance,
/// rounded by [`snap`]) and the ground truth (positions closer than `eps_dist`,
/// orientations closer than `eps_rot`), for [`super::evaluate_matrix`]. The matrix has
/// `n_db x n_query` entries.
pub fn two_sequences(
    db: (&[Pose], &DescriptorMatrix, &[usize]),
    queries: (&[Pose], &DescriptorMatrix, &[usize]),
    adjacency: &AdjacencyParams,
    metric: Metric,
) -> Result<(ndarray::Array2<f64>, ndarray::Array2<bool>)> {
    let (dp, dm, dr) = db;
    let (qp, qm, qr) = queries;
    let s = similarity_matrix((dm, dr), (qm, qr), metric)?;
    let mut gt = ndarray::Array2::from_elem((dp.len(), qp.len()), false);
    if !dp.is_empty() {
        let points: Vec<[f64; 3]> = dp
            .iter()
            .map(|p| [p.translation.x, p.translation.y, p.translation.z])
            .collect();
        let tree: ImmutableKdTree<f64, 3> =
            ImmutableKdTree::new_from_slice(&points).expect("k-d tree over finite positions");
        let r2 = adjacency.eps_dist * adjacency.eps_dist;
        for (q, p) in qp.iter().enumerate() {
            let t = p.translation;
            for n in tree
                .query(&[t.x, t.y, t.z])
                .within::<SquaredEuclidean<f64>>(r2)
                .exclusive_boundaries()
                .unsorted()
                .execute()
            {
                let d = n.item as usize;
                if adjacency.same_place(&dp[d], p) {
                    gt[[d, q]] = true;
                }
            }
        }
    }
    Ok((s, gt))
}

#[cfg(test)]
mod tests {
    use super::ValueIndex;

    #[test]
    fn value_index_ranks_equal_binary_search() {
        let mut u: Vec<f64> = (0..500).map(|k| ((k * 7919) % 613) as f64 / 37.0).collect();
        u.sort_by(|a, b| b.total_cmp(a));
        u.dedup();
        let index = ValueIndex::new(&u);
        for k in -50i64..800 {
            let v = k as f64 / 41.0;
            for v in [v, u[(k.unsigned_abs() as usize) % u.len()]] {
                let want = (
                    u.partition_point(|&x| x > v),
                    u.partition_point(|&x| x >= v),
                );
                assert_eq!(index.ranks(&u, v), want, "{v}");
            }
        }
        let one = [0.5];
        let index = ValueIndex::new(&one);
        assert_eq!(index.ranks(&one, 0.5), (0, 1));
        assert_eq!(index.ranks(&one, 0.4), (1, 1));
        assert_eq!(index.ranks(&one, 0.6), (0, 0));
    }
}
