//! One sequence against itself, from descriptors and ground-truth poses, in bounded memory.
//!
//! Every pair of frames `i < j` at least `exclude_window` seconds apart is a decision; it is
//! true when the two frames show the same place (ground-truth positions closer than
//! `eps_dist` and orientations closer than `eps_rot`). With N = 50,000 frames that is
//! 1.25e9 pairs, so no matrix of pairs is ever held:
//! 1. the true pairs come from a k-d tree radius search (they are few);
//! 2. their similarities come from the tiles of the matrix product that hold them;
//! 3. one pass over all tiles (256 x 256 frames, upper triangle) bins every false pair
//!    against the sorted distinct similarities of the true pairs ([`super::binned`]: that
//!    is exactly what the exact curve needs), and keeps each query's best match and its K
//!    best. With N thresholds, a second pass bins the false pairs at the thresholds instead.
//!
//! Similarities: the cosine similarity for the cosine metric, the negated distance for the
//! Euclidean one (DBoW2's L1 score for bags of words, whatever the metric), from the tiles
//! of `TileScores`, rounded by [`snap`] so that pairs equal in exact arithmetic stay
//! equal. Each pair's value comes from the same tile in every pass.
//!
//! Ties: a query's best match is the higher similarity, then the earlier frame (numpy's
//! argmax); its K best rank the later frame first among equals (a stable ascending sort read
//! from its end).

use rayon::prelude::*;

use super::binned::{
    CellIndex, FalseBins, TrueValues as Truth, linear_bin, linear_curve, pr_point,
};
use super::pr::{Decisions, PrPoint, auc, linspace, r_at_100p};
use super::ranking::{Best, Candidate, Ties, before};
use super::{Mode, Thresholds, VprEvalOptions, VprResult, snap};
use std::ops::Range;

use crate::descriptors::bow::BowVector;
use crate::descriptors::bow::bow_tile;
use crate::descriptors::tiles::{DenseScores, TileLoader, TileScores};
use crate::descriptors::{BowMatrix, DenseMatrix, DescriptorMatrix, Metric};
use crate::distances::vpr::{TILE, tile_range};
use crate::error::{Error, Result};
use crate::geometry::{PlaceIndex, Pose};
use crate::ground_truth::AdjacencyParams;
use crate::progress::{Progress, check_cancelled};
use crate::scratch::PerWorker;
use crate::shards::Plan;
use crate::timestamp::Nanos;

/// The exclusion window of `options` in nanoseconds: a non-negative number of seconds.
fn exclusion_window(options: &VprEvalOptions) -> Result<Nanos> {
    Nanos::duration_from_seconds_f64(options.exclude_window)
        .filter(|w| *w >= Nanos::ZERO)
        .ok_or_else(|| {
            Error::parameters(
                &["exclude_window"],
                format!(
                    "exclude window: expected a non-negative number of seconds, found {}",
                    options.exclude_window
                ),
            )
        })
}

/// Per-worker sums of the pass over the tiles (and, merged, of all of them; the partial
/// result of a shard of the tiles).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Acc {
    bins: FalseBins,
    /// The false values of the current tile pair, before they are binned.
    #[serde(skip)]
    falses: Vec<f64>,
    neg_at: u64,
    max: f64,
    min: f64,
    /// Each frame's best match (single mode).
    best: Vec<Option<Candidate>>,
    /// Each frame's K best (Recall@K), for the frames with a true match.
    top: Vec<Best>,
}

impl Acc {
    /// Empty sums for `groups` true values and `n` frames, with room for the `k` best of
    /// each query that has a true match (`has_true`), so that the pass over the tiles
    /// allocates nothing that outlives a tile (see [`crate::scratch`]).
    fn new(groups: usize, has_true: &[bool], k: usize) -> Self {
        let n = has_true.len();
        Acc {
            bins: FalseBins::new(groups),
            falses: Vec::with_capacity(TILE * TILE),
            neg_at: 0,
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            best: vec![None; n],
            top: has_true
                .iter()
                .map(|&t| match t {
                    true => Best::with_capacity(k),
                    false => Best::default(),
                })
                .collect(),
        }
    }

    /// Adds decision `(i, j, v, truth)` (frames `i < j`, similarity `v`): to both frames'
    /// best and K best, and a false one to the count at `at` and the values to bin.
    fn add(
        &mut self,
        (i, j, v, truth): (usize, usize, f64, bool),
        has_true: &[bool],
        kmax: usize,
        at: Option<f64>,
    ) {
        self.max = self.max.max(v);
        self.min = self.min.min(v);
        for (q, d) in [(j, i), (i, j)] {
            let c = (v, d as u32);
            if self.best[q].is_none_or(|x| before(c, x, Ties::LowerIndex)) {
                self.best[q] = Some(c);
            }
            if has_true[q] {
                self.top[q].offer(c, kmax, Ties::HigherIndex);
            }
        }
        if truth {
            return;
        }
        if at.is_some_and(|t| v >= t) {
            self.neg_at += 1;
        }
        self.falses.push(v);
    }

    /// Bins the false values of the tile pair just visited (in one batch: see
    /// [`FalseBins::add_all`]).
    fn flush(&mut self, groups: &TrueIndex) {
        self.bins
            .add_all(&groups.index, &groups.truth.u, &self.falses);
        self.falses.clear();
    }

    /// Its size, which sums of one evaluation share: frames, bins.
    pub fn shape(&self) -> [usize; 3] {
        [self.best.len(), self.top.len(), self.bins.len()]
    }

    /// The sums of `self` and `o` (`k` best kept of each query): exact, in any order.
    pub fn merge(mut self, o: Acc, k: usize) -> Acc {
        self.bins.merge(&o.bins);
        self.neg_at += o.neg_at;
        self.max = self.max.max(o.max);
        self.min = self.min.min(o.min);
        for (q, b) in o.best.into_iter().enumerate() {
            if let Some(b) = b
                && self.best[q].is_none_or(|a| before(b, a, Ties::LowerIndex))
            {
                self.best[q] = Some(b);
            }
        }
        for (q, t) in o.top.iter().enumerate() {
            for &c in t.items() {
                self.top[q].offer(c, k, Ties::HigherIndex);
            }
        }
        self
    }
}

/// Evaluates a sequence against itself. Frame `f` has time `times[f]` (ascending), pose
/// `poses[f]` and descriptor row `rows[f]`; `options` says which decisions count and
/// what is reported ([`VprEvalOptions::validate`] is checked first).
pub fn evaluate_sequence(
    times: &[Nanos],
    poses: &[Pose],
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    options: &VprEvalOptions,
    progress: &dyn Progress,
) -> Result<VprResult> {
    let frames = (times, poses, descriptors, rows);
    let r = evaluate_sequence_planned(frames, options, &mut Plan::Whole, progress)?;
    Ok(r.expect("a whole evaluation"))
}

/// The frames of a sequence: times, poses, descriptors and each frame's descriptor row.
pub type Frames<'a> = (&'a [Nanos], &'a [Pose], &'a DescriptorMatrix, &'a [usize]);

/// [`evaluate_sequence`] by `plan`: whole; one shard of the tile pairs (its sums go to the
/// plan: `None`); or with the merged sums of every shard.
pub fn evaluate_sequence_planned(
    (times, poses, descriptors, rows): Frames,
    options: &VprEvalOptions,
    plan: &mut Plan<Acc>,
    progress: &dyn Progress,
) -> Result<Option<VprResult>> {
    options.validate()?;
    let sequence = Sequence {
        times,
        poses,
        rows,
        window: exclusion_window(options)?,
    };
    match descriptors {
        DescriptorMatrix::Dense(d) => {
            let scores = DenseScores::new(d, options.metric);
            evaluate_scored(&scores, &sequence, options, (plan, progress))
        }
        // Bags of words (ORB-BOW) are compared by DBoW2's L1 score, tile by tile through an
        // inverted index of the tile's columns.
        DescriptorMatrix::Bow(b) => evaluate_scored(b, &sequence, options, (plan, progress)),
    }
}

/// The frames of the sequence: times, poses, descriptor rows, and the exclusion window.
struct Sequence<'a> {
    times: &'a [Nanos],
    poses: &'a [Pose],
    rows: &'a [usize],
    window: Nanos,
}

impl Sequence<'_> {
    /// Whether frames `i` and `j` are at least the window apart in time.
    fn far(&self, i: usize, j: usize) -> bool {
        self.times[j].abs_diff(self.times[i]) >= self.window
    }
}

/// [`evaluate_sequence`] with the similarities of the tiles given by `scores`.
fn evaluate_scored<S: TileScores>(
    scores: &S,
    sequence: &Sequence,
    options: &VprEvalOptions,
    (plan, progress): (&mut Plan<Acc>, &dyn Progress),
) -> Result<Option<VprResult>> {
    // 1. the true pairs
    let truth = TruePairs::find(sequence, &options.adjacency);
    let positives = truth.positives(options.mode);
    if positives == 0 {
        return Err(Error::Mismatch(format!(
            "no two frames at least {} s apart show the same place: recall is undefined",
            sequence.window
        )));
    }
    let pass = Pass::new(scores, sequence, &truth);
    // 2. the similarities of the true pairs, from the tiles that hold them
    let groups = TrueIndex::new(pass.true_values());
    // 3. every pair: bins of the false ones, each query's best and K best
    let kmax = options.k.iter().copied().max().unwrap_or(1);
    let all = 0..pass.tile_pairs.len();
    let acc = match plan {
        Plan::Whole => pass.accumulate(all, &groups, kmax, options.at, progress),
        Plan::Shard(shard, parts) => {
            let mine = shard.part(pass.tile_pairs.len());
            parts.push(pass.accumulate(mine, &groups, kmax, options.at, progress));
            return check_cancelled(progress).map(|()| None);
        }
        Plan::Merged(_) => {
            let acc: Acc = plan.next_merged()?;
            let empty = Acc::new(groups.truth.u.len(), &truth.has, kmax);
            check_shape(acc.shape() == empty.shape())?;
            acc
        }
    };
    check_cancelled(progress)?;
    let recall_at_k = recall_at_k(&acc, &truth, &options.k);
    let (curve, at_threshold) = match options.mode {
        Mode::Single => single_curve(&acc, &truth, positives, options),
        Mode::Multi => multi_curve(&pass, &groups, &acc, positives, options),
    };
    Ok(Some(VprResult {
        auc: auc(&curve),
        r_at_100p: r_at_100p(&curve),
        recall_at_k,
        curve,
        at_threshold,
        benchmark: None,
    }))
}

/// The true pairs of the sequence: for each frame, the later and earlier frames at least the
/// window apart in time that show the same place, ascending.
struct TruePairs {
    of: Vec<Vec<usize>>,
    /// Whether each frame has a true match.
    has: Vec<bool>,
}

impl TruePairs {
    /// The true pairs, from the k-d tree search of [`PlaceIndex`].
    fn find(sequence: &Sequence, adjacency: &AdjacencyParams) -> Self {
        let index = PlaceIndex::new(sequence.poses, adjacency.place());
        let of: Vec<Vec<usize>> = (0..sequence.poses.len())
            .into_par_iter()
            .map(|a| {
                let mut v = index.neighbours_of(a);
                v.retain(|&b| sequence.far(a, b));
                v.sort_unstable();
                v
            })
            .collect();
        let has = of.iter().map(|v| !v.is_empty()).collect();
        TruePairs { of, has }
    }

    /// Whether frames `i` and `j` are a true pair.
    fn is_true(&self, i: usize, j: usize) -> bool {
        self.of[i].binary_search(&j).is_ok()
    }

    /// The positives of `mode`: true pairs, or queries with a true match.
    fn positives(&self, mode: Mode) -> usize {
        match mode {
            Mode::Multi => self.of.iter().map(|v| v.len()).sum::<usize>() / 2,
            Mode::Single => self.queries(),
        }
    }

    /// The number of frames with a true match.
    fn queries(&self) -> usize {
        self.has.iter().filter(|&&x| x).count()
    }

    /// Which entries of the tile of frames `ra` x `rb` are true pairs, row-major.
    fn mask(&self, ra: &Range<usize>, rb: &Range<usize>, mask: &mut Vec<bool>) {
        let mb = rb.len();
        mask.clear();
        mask.resize(ra.len() * mb, false);
        for i in ra.clone() {
            let t = &self.of[i];
            let from = t.partition_point(|&j| j < rb.start);
            for &j in t[from..].iter().take_while(|&&j| j < rb.end) {
                mask[(i - ra.start) * mb + (j - rb.start)] = true;
            }
        }
    }

    /// The tile pairs `(a, b)`, `a <= b`, that hold a true pair, ascending.
    fn tiles(&self) -> Vec<(usize, usize)> {
        let mut with_true: Vec<(usize, usize)> = self
            .of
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
        with_true
    }

    /// The true pairs `i < j` with `i` in `ra` and `j` in `rb`.
    fn in_tile(&self, ra: Range<usize>, rb: &Range<usize>) -> usize {
        let later = |i: usize, j: &usize| *j > i && rb.contains(j);
        ra.map(|i| self.of[i].iter().filter(|j| later(i, j)).count())
            .sum()
    }
}

/// The buffers of one worker's tile pair: its similarities and which entries are true
/// pairs; kept from tile to tile (see [`crate::scratch`]).
#[derive(Default)]
struct TileBuffers<B> {
    scores: B,
    mask: Vec<bool>,
}

/// The passes over the tiles of the upper triangle (see the module documentation).
struct Pass<'a, S: TileScores> {
    scores: &'a S,
    sequence: &'a Sequence<'a>,
    truth: &'a TruePairs,
    /// The tile pairs that hold a pair of frames far enough apart in time.
    tile_pairs: Vec<(usize, usize)>,
    /// Tile pairs per piece of parallel work.
    chunk: usize,
    workers: PerWorker<TileBuffers<S::Buffers>>,
}

impl<'a, S: TileScores> Pass<'a, S> {
    fn new(scores: &'a S, sequence: &'a Sequence<'a>, truth: &'a TruePairs) -> Self {
        let n = sequence.times.len();
        let tiles = n.div_ceil(TILE);
        let mut tile_pairs = Vec::new();
        for a in 0..tiles {
            for b in a..tiles {
                let (ra, rb) = (tile_range(a, n), tile_range(b, n));
                if sequence.times[rb.end - 1] - sequence.times[ra.start] >= sequence.window {
                    tile_pairs.push((a, b));
                }
            }
        }
        let chunks = (rayon::current_num_threads() * 2).max(1);
        Pass {
            scores,
            sequence,
            truth,
            chunk: tile_pairs.len().div_ceil(chunks).max(1),
            tile_pairs,
            workers: PerWorker::new(),
        }
    }

    /// Runs `f` with the frames of tile pair `(a, b)` and their similarities (row-major), in
    /// the calling worker's buffers.
    fn with_tile<R>(
        &self,
        (a, b): (usize, usize),
        f: impl FnOnce(Range<usize>, Range<usize>, &[f64], &mut Vec<bool>) -> R,
    ) -> R {
        let n = self.sequence.times.len();
        let (ra, rb) = (tile_range(a, n), tile_range(b, n));
        let rows = self.sequence.rows;
        self.workers.with(TileBuffers::default, |buf| {
            let (left, right) = (&rows[ra.clone()], &rows[rb.clone()]);
            let s = self.scores.similarities(left, right, &mut buf.scores);
            f(ra, rb, s, &mut buf.mask)
        })
    }

    /// Every decision of tile pair `(a, b)`: frames `i < j` far enough apart, their
    /// similarity (rounded by [`snap`]), and whether they are a true pair.
    fn decisions_of(&self, ab: (usize, usize), visit: &mut dyn FnMut(usize, usize, f64, bool)) {
        self.with_tile(ab, |ra, rb, s, mask| {
            let mb = rb.len();
            self.truth.mask(&ra, &rb, mask);
            for i in ra.clone() {
                for j in rb.clone() {
                    if j <= i || !self.sequence.far(i, j) {
                        continue;
                    }
                    let e = (i - ra.start) * mb + (j - rb.start);
                    visit(i, j, snap(s[e]), mask[e]);
                }
            }
        })
    }

    /// The similarities of the true pairs, from the tiles that hold them (in a few chunks,
    /// each with room for its values from the start).
    fn true_values(&self) -> Vec<f64> {
        let n = self.sequence.times.len();
        let with_true = self.truth.tiles();
        let true_in =
            |&(a, b): &(usize, usize)| self.truth.in_tile(tile_range(a, n), &tile_range(b, n));
        let true_chunk = with_true.len().div_ceil(rayon::current_num_threads() * 2);
        let parts: Vec<Vec<f64>> = with_true
            .par_chunks(true_chunk.max(1))
            .map(|pairs| {
                let mut out = Vec::with_capacity(pairs.iter().map(true_in).sum());
                for &ab in pairs {
                    self.with_tile(ab, |ra, rb, s, _| {
                        let mb = rb.len();
                        for i in ra.clone() {
                            for &j in &self.truth.of[i] {
                                if j > i && rb.contains(&j) {
                                    out.push(snap(s[(i - ra.start) * mb + (j - rb.start)]));
                                }
                            }
                        }
                    });
                }
                out
            })
            .collect();
        parts.concat()
    }

    /// The pass over the tile pairs `range` (all, or a shard's): bins of the false pairs
    /// against the true values, each query's best and `kmax` best, the false pairs at or
    /// above `at`.
    fn accumulate(
        &self,
        range: Range<usize>,
        groups: &TrueIndex,
        kmax: usize,
        at: Option<f64>,
        progress: &dyn Progress,
    ) -> Acc {
        let has_true = &self.truth.has;
        progress.start("pairs", range.len() as u64);
        let accs: Vec<Acc> = self.tile_pairs[range]
            .par_chunks(self.chunk)
            .map(|pairs| {
                let mut acc = Acc::new(groups.truth.u.len(), has_true, kmax);
                for &ab in pairs {
                    if progress.cancelled() {
                        break;
                    }
                    self.decisions_of(ab, &mut |i, j, v, truth| {
                        acc.add((i, j, v, truth), has_true, kmax, at);
                    });
                    acc.flush(groups);
                    progress.advance(1);
                }
                acc
            })
            .collect();
        progress.finish();
        accs.into_iter()
            .reduce(|x, y| x.merge(y, kmax))
            .unwrap_or_else(|| Acc::new(groups.truth.u.len(), has_true, kmax))
    }

    /// The false pairs binned at descending thresholds `ts`: entry `k` counts those below
    /// `ts[k - 1]` and at or above `ts[k]` (the last, those below every threshold).
    fn false_bins(&self, ts: &[f64]) -> Vec<u64> {
        self.tile_pairs
            .par_chunks(self.chunk)
            .map(|pairs| {
                let mut h = vec![0u64; ts.len() + 1];
                for &ab in pairs {
                    self.decisions_of(ab, &mut |_, _, v, truth| {
                        if !truth {
                            h[linear_bin(ts, v)] += 1;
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
            )
    }
}

/// Fails unless merged sums have the shape of this evaluation's (`fits`).
pub fn check_shape(fits: bool) -> Result<()> {
    match fits {
        true => Ok(()),
        false => Err(Error::Mismatch(
            "the partials hold sums of another size than this run's: another input or option"
                .into(),
        )),
    }
}

/// The distinct similarities of the true pairs, with the index that places other values
/// among them.
struct TrueIndex {
    truth: Truth,
    index: CellIndex,
}

impl TrueIndex {
    fn new(true_values: Vec<f64>) -> Self {
        let truth = Truth::new(true_values);
        let index = CellIndex::new(&truth.u);
        TrueIndex { truth, index }
    }
}

/// Recall@K for each K of `ks` over the queries with a true match.
fn recall_at_k(acc: &Acc, truth: &TruePairs, ks: &[usize]) -> Vec<(usize, Option<f64>)> {
    let queries = truth.queries();
    ks.iter()
        .map(|&k| {
            let hit = |q: usize| {
                let top = acc.top[q].items().iter().take(k);
                top.into_iter().any(|&(_, d)| truth.is_true(q, d as usize))
            };
            let hits = (0..truth.has.len())
                .filter(|&q| truth.has[q] && hit(q))
                .count();
            (k, (queries > 0).then(|| hits as f64 / queries as f64))
        })
        .collect()
}

/// The single-mode curve (each query's best match) and its point at `options.at`.
fn single_curve(
    acc: &Acc,
    truth: &TruePairs,
    positives: usize,
    options: &VprEvalOptions,
) -> (Vec<PrPoint>, Option<PrPoint>) {
    let items: Vec<(f64, bool)> = acc
        .best
        .iter()
        .enumerate()
        .filter_map(|(q, b)| b.map(|(v, d)| (v, truth.is_true(q, d as usize))))
        .collect();
    let dec = Decisions::from_items(items, positives);
    let curve = match options.thresholds {
        Thresholds::Exact => dec.exact_curve(),
        Thresholds::Linear(k) => dec.linear_curve(k),
    };
    (curve, options.at.map(|t| dec.at(t)))
}

/// The multi-mode curve (every pair) and its point at `options.at`.
fn multi_curve<S: TileScores>(
    pass: &Pass<S>,
    groups: &TrueIndex,
    acc: &Acc,
    positives: usize,
    options: &VprEvalOptions,
) -> (Vec<PrPoint>, Option<PrPoint>) {
    let curve = match options.thresholds {
        Thresholds::Exact => acc.bins.exact_curve(&groups.truth, positives as u64),
        Thresholds::Linear(count) => {
            let ts = linspace(acc.max, acc.min, count);
            let bins = pass.false_bins(&ts);
            linear_curve(&ts, &bins, &groups.truth, positives as u64)
        }
    };
    let at = |t: f64| pr_point(t, groups.truth.at_least(t), acc.neg_at, positives as u64);
    (curve, options.at.map(at))
}

/// The dense similarity matrix `s[db, query]` of two sets of descriptor rows: the cosine
/// similarity, or minus the Euclidean distance, rounded by [`snap`].
pub fn similarity_matrix(
    db: (&DescriptorMatrix, &[usize]),
    queries: (&DescriptorMatrix, &[usize]),
    metric: Metric,
) -> Result<ndarray::Array2<f64>> {
    let ((dm, dr), (qm, qr)) = (db, queries);
    match (dm, qm) {
        (DescriptorMatrix::Bow(d), DescriptorMatrix::Bow(q)) => {
            // DBoW2's L1 score of each query against each database image, whatever the
            // metric.
            let by_query = bow_tile(&pick(q, qr), &pick(d, dr));
            Ok(db_by_query(&by_query, qr.len(), dr.len()))
        }
        (DescriptorMatrix::Dense(d), DescriptorMatrix::Dense(q)) => {
            dense_similarity_matrix((d, dr), (q, qr), metric)
        }
        _ => Err(Error::Mismatch(
            "one side has ORB-BOW descriptors and the other dense ones: they cannot be compared"
                .into(),
        )),
    }
}

/// The bags of words of `rows`.
fn pick<'a>(m: &'a BowMatrix, rows: &[usize]) -> Vec<&'a BowVector> {
    rows.iter().map(|&r| &m.vectors()[r]).collect()
}

/// The `db x query` matrix of `by_query` (row-major, `queries x db`).
fn db_by_query(by_query: &[f64], queries: usize, db: usize) -> ndarray::Array2<f64> {
    let m = ndarray::ArrayView2::from_shape((queries, db), by_query).expect("queries x db scores");
    m.reversed_axes().as_standard_layout().into_owned()
}

/// [`similarity_matrix`] of dense rows: the rows divided by their norms for the cosine metric
/// ([`TileLoader::load_divided_f64`]), one product of the whole matrices.
fn dense_similarity_matrix(
    (dm, dr): (&DenseMatrix, &[usize]),
    (qm, qr): (&DenseMatrix, &[usize]),
    metric: Metric,
) -> Result<ndarray::Array2<f64>> {
    if dm.dim() != qm.dim() {
        return Err(Error::Mismatch(format!(
            "the database descriptors have {} dimensions, the queries {}",
            dm.dim(),
            qm.dim()
        )));
    }
    let gather = |m: &DenseMatrix, rows: &[usize]| -> ndarray::Array2<f64> {
        let mut out = Vec::new();
        TileLoader::new(m).load_divided_f64(rows, metric == Metric::Cosine, &mut out);
        ndarray::Array2::from_shape_vec((rows.len(), m.dim()), out).expect("rows x dim")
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
    let index = PlaceIndex::new(dp, adjacency.place());
    for (q, p) in qp.iter().enumerate() {
        for d in index.same_place_as(p) {
            gt[[d, q]] = true;
        }
    }
    Ok((s, gt))
}
