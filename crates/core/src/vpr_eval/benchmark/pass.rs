//! The one pass over the database: blocks of [`BLOCK`] database rows, read from the file
//! (memory-mapped) as they are needed, against every query, in tiles of [`CHUNK`] queries.
//! Each tile of products is turned into similarities and visited at once: every value is
//! offered to its query's rankings, counted against the query's best positive (the rank of
//! the first positive), and, unless it is a positive itself, sent to the sink of the false
//! values (the bins of the exact curve, the bins of N linear thresholds, or nothing in
//! single mode). Nothing of size database x queries is ever held: a worker keeps its
//! buffers (a block of rows, its packed panels, one tile) and its sums from block to block,
//! and the sums of all workers are merged exactly at the end.

use std::ops::Range;

use rayon::prelude::*;

use crate::descriptors::metric::squared_norm;
use crate::descriptors::tiles::unit_scale;
use crate::descriptors::{DenseMatrix, Metric};
use crate::distances::fixed_order::{MR, NR, Packed, tile_products};
use crate::progress::Progress;
use crate::scratch::PerWorker;
use crate::vpr_eval::binned::{CellIndex, FalseBins, TrueValues, linear_bin};
use crate::vpr_eval::ranking::{Candidate, Rankings};

/// Database rows per task.
pub const BLOCK: usize = 128;
/// Queries per tile of products.
pub const CHUNK: usize = 16 * MR;

/// Row-major rows of one side, loaded for the products (see [`load_row`]), with the
/// squared norms of the loaded rows.
#[derive(Debug, Clone, Default)]
pub struct Loaded {
    /// The rows, one after the other.
    pub rows: Vec<f32>,
    /// The squared Euclidean norm of each loaded row, in double precision.
    pub norms: Vec<f64>,
    /// Rows of the last load whose norm is 0.
    pub zero_rows: usize,
    /// The largest squared norm of the rows loaded so far.
    pub max_norm: f64,
    buf: Vec<f64>,
}

impl Loaded {
    /// Loads `rows` of `m` under `metric`, replacing what was loaded.
    pub fn load(&mut self, m: &DenseMatrix, metric: Metric, rows: Range<usize>) {
        let dim = m.dim();
        self.rows.clear();
        self.rows.resize(rows.len() * dim, 0.0);
        self.norms.clear();
        self.zero_rows = 0;
        self.buf.resize(dim, 0.0);
        for (k, r) in rows.enumerate() {
            let out = &mut self.rows[k * dim..(k + 1) * dim];
            let (norm, zero) = load_row(m, metric, r, &mut self.buf, out);
            self.norms.push(norm);
            self.zero_rows += usize::from(zero);
            self.max_norm = self.max_norm.max(norm);
        }
    }
}

/// Loads row `r` of `m` into `out` as the products read it: scaled for the metric by
/// [`DenseMatrix::row_into_f32`] (each value converted to double precision, times `1 / |x|`
/// under the cosine metric, 0 for an all-zero row, or 1 under the Euclidean one, rounded
/// once to single precision), as the tile loader of `S_vpr` loads rows. Returns the squared
/// norm of the loaded row (in double precision, in `metric::squared_norm`'s order) and
/// whether the row is all zeros; `buf` holds `dim` values.
pub fn load_row(
    m: &DenseMatrix,
    metric: Metric,
    r: usize,
    buf: &mut [f64],
    out: &mut [f32],
) -> (f64, bool) {
    m.row_into(r, buf);
    let norm = squared_norm(buf).sqrt();
    m.row_into_f32(r, unit_scale(metric, norm), out);
    for (b, &o) in buf.iter_mut().zip(out.iter()) {
        *b = f64::from(o);
    }
    (squared_norm(buf), norm == 0.0)
}

/// The similarity of two loaded rows from their product `p` (their squared norms `na`,
/// `nb`): `p` itself under the cosine metric; minus the distance under the Euclidean one,
/// `-sqrt(max(0, (na + nb) - 2 p))`.
#[inline]
pub fn similarity(metric: Metric, p: f64, na: f64, nb: f64) -> f64 {
    match metric {
        Metric::Cosine => p,
        Metric::Euclidean => -((na + nb) - 2.0 * p).max(0.0).sqrt(),
    }
}

/// The queries, loaded once and packed in tiles of [`CHUNK`].
pub struct Queries {
    /// The loaded rows (row-major) and their norms.
    pub loaded: Loaded,
    /// The packed tiles, [`CHUNK`] queries each (the last one fewer).
    pub tiles: Vec<Packed>,
    /// The number of queries.
    pub count: usize,
    /// Values per row.
    pub dim: usize,
}

impl Queries {
    /// The rows of `m`, loaded under `metric` and packed.
    pub fn new(m: &DenseMatrix, metric: Metric) -> Self {
        let (count, dim) = (m.rows(), m.dim());
        let mut loaded = Loaded::default();
        loaded.load(m, metric, 0..count);
        let tiles = (0..count)
            .step_by(CHUNK)
            .map(|start| {
                let n = CHUNK.min(count - start);
                let mut p = Packed::default();
                p.pack(&loaded.rows[start * dim..], n, dim, MR);
                p
            })
            .collect();
        Queries {
            loaded,
            tiles,
            count,
            dim,
        }
    }

    /// Row `q` as loaded.
    pub fn row(&self, q: usize) -> &[f32] {
        &self.loaded.rows[q * self.dim..(q + 1) * self.dim]
    }
}

/// Offers the similarities `values` of query `q` with the database rows from `start` to its
/// rankings: eight at a time, only those at or above the bar one by one (after the first
/// blocks, few are).
fn offer_all(rankings: &mut Rankings, q: usize, start: usize, values: &[f64]) {
    let mut bar = rankings.bar(q);
    for (c, chunk) in values.chunks(8).enumerate() {
        let top = chunk
            .iter()
            .fold(f64::NEG_INFINITY, |m, &s| if s > m { s } else { m });
        if top < bar {
            continue;
        }
        for (j, &s) in chunk.iter().enumerate() {
            if s >= bar {
                rankings.offer(q, s, (start + c * 8 + j) as u32);
                bar = rankings.bar(q);
            }
        }
    }
}

/// How many of the database rows from `start`, of similarities `values`, rank before the
/// candidate `best` (a higher similarity, or an equal one and a lower index).
fn ranked_before(best: Candidate, start: usize, values: &[f64]) -> u64 {
    let (vb, db) = best;
    let mut n = 0u64;
    for (d, &s) in (start as u64..).zip(values) {
        n += u64::from(s > vb) + u64::from(s == vb && d < u64::from(db));
    }
    n
}

/// Where the false values go.
#[derive(Clone, Copy)]
pub enum Sink<'a> {
    /// Nowhere (single mode: only each query's best match counts).
    Nothing,
    /// Only the smallest false value and the count at `at` (multi mode's first pass, before
    /// N linear thresholds are known).
    Extremes,
    /// The bins of the exact curve against the true values.
    Exact(&'a TrueValues, &'a CellIndex),
    /// The bins of the descending thresholds `ts`: entry `k` counts the values below
    /// `ts[k - 1]` and at or above `ts[k]` (the last, those below every threshold).
    Linear(&'a [f64]),
}

/// The sums of one worker's share of the database (and, merged, of all of it; the partial
/// result of a shard of the database).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Sums {
    /// Each query's best database images.
    pub rankings: Rankings,
    /// Per query: the database images that rank before its best positive.
    pub above: Vec<u64>,
    /// The false values against the true values ([`Sink::Exact`]).
    pub bins: Option<FalseBins>,
    /// The false values against linear thresholds ([`Sink::Linear`]).
    pub linear: Vec<u64>,
    /// False values at or above the threshold `at`.
    pub at: u64,
    /// The smallest false value.
    pub false_min: f64,
    /// Database rows whose norm is 0.
    pub zero_rows: usize,
    /// The largest squared norm of the database rows as loaded.
    pub max_norm: f64,
}

impl Sums {
    /// Its size, which sums of one evaluation share: the rankings', the queries', the bins'.
    pub fn shape(&self) -> [usize; 7] {
        let [b, t, kb, kt] = self.rankings.shape();
        let bins = self.bins.as_ref().map_or(0, |x| x.len() + 1);
        [b, t, kb, kt, self.above.len(), bins, self.linear.len()]
    }

    /// Empty sums of `pass`.
    pub fn new(pass: &Pass) -> Self {
        let bins = match pass.sink {
            Sink::Exact(truth, _) => Some(truth.u.len()),
            _ => None,
        };
        let mut sums = Sums::empty(pass.queries.count, pass.k_benchmark, pass.k_tutorial, bins);
        if let Sink::Linear(ts) = pass.sink {
            sums.linear = vec![0; ts.len() + 1];
        }
        sums
    }

    /// Empty sums of a pass over `queries` queries that keeps `k_benchmark` and `k_tutorial`
    /// candidates of each, with the bins of `bins` true values (the exact sink).
    pub fn empty(
        queries: usize,
        k_benchmark: usize,
        k_tutorial: usize,
        bins: Option<usize>,
    ) -> Self {
        Sums {
            rankings: Rankings::new(queries, k_benchmark, k_tutorial),
            above: vec![0; queries],
            bins: bins.map(FalseBins::new),
            linear: Vec::new(),
            at: 0,
            false_min: f64::INFINITY,
            zero_rows: 0,
            max_norm: 0.0,
        }
    }

    /// The sums of `self` and `o`: exact, in any order.
    pub fn merge(mut self, o: &Sums) -> Sums {
        self.rankings.merge(&o.rankings);
        self.above
            .iter_mut()
            .zip(&o.above)
            .for_each(|(a, b)| *a += b);
        if let (Some(a), Some(b)) = (&mut self.bins, &o.bins) {
            a.merge(b);
        }
        self.linear
            .iter_mut()
            .zip(&o.linear)
            .for_each(|(a, b)| *a += b);
        self.at += o.at;
        self.false_min = self.false_min.min(o.false_min);
        self.zero_rows += o.zero_rows;
        self.max_norm = self.max_norm.max(o.max_norm);
        self
    }
}

/// What one worker keeps from block to block.
struct Worker {
    block: Loaded,
    packed: Packed,
    tile: Vec<f64>,
    /// The false values of one tile.
    falses: Vec<f64>,
    sums: Sums,
}

/// The pass over the database (see the module documentation).
pub struct Pass<'a> {
    /// The database descriptors.
    pub db: &'a DenseMatrix,
    /// The metric.
    pub metric: Metric,
    /// The queries, loaded.
    pub queries: &'a Queries,
    /// Each query's positives, ascending.
    pub positives: &'a [Vec<u32>],
    /// Each query's best positive (benchmark order), if it has one.
    pub best_positive: &'a [Option<Candidate>],
    /// Candidates kept per query in the benchmark's order.
    pub k_benchmark: usize,
    /// Candidates kept per query in the tutorial's order.
    pub k_tutorial: usize,
    /// Count the false values at or above this threshold.
    pub at: Option<f64>,
    /// Rank the database images of each query (the first pass; a second one only bins).
    pub rank: bool,
    /// Where the false values go.
    pub sink: Sink<'a>,
}

impl Pass<'_> {
    /// Runs the pass over the blocks of database `rows` (all of them, or a shard's), in
    /// parallel; stops early (with partial sums) when `progress` is cancelled.
    pub fn run(&self, rows: Range<usize>, progress: &dyn Progress) -> Sums {
        let (first, n) = (rows.start, rows.end);
        let blocks = rows.len().div_ceil(BLOCK);
        let workers: PerWorker<Worker> = PerWorker::new();
        progress.start("database images", rows.len() as u64);
        (0..blocks).into_par_iter().for_each(|b| {
            if progress.cancelled() {
                return;
            }
            let rows = first + b * BLOCK..(first + (b + 1) * BLOCK).min(n);
            let len = rows.len() as u64;
            workers.with(|| self.worker(), |w| self.block(rows, w));
            progress.advance(len);
        });
        progress.finish();
        let mut all = workers.into_values().into_iter().map(|w| w.sums);
        let first = all.next().unwrap_or_else(|| Sums::new(self));
        all.fold(first, |a, b| a.merge(&b))
    }

    fn worker(&self) -> Worker {
        Worker {
            block: Loaded::default(),
            packed: Packed::default(),
            tile: vec![0.0; CHUNK * BLOCK],
            falses: Vec::with_capacity(CHUNK * BLOCK),
            sums: Sums::new(self),
        }
    }

    /// The products of database `rows` with every query, visited tile by tile.
    fn block(&self, rows: Range<usize>, w: &mut Worker) {
        w.block.load(self.db, self.metric, rows.clone());
        w.sums.zero_rows += w.block.zero_rows;
        w.sums.max_norm = w.sums.max_norm.max(w.block.max_norm);
        w.packed.pack(&w.block.rows, rows.len(), self.db.dim(), NR);
        for (t, tile) in self.queries.tiles.iter().enumerate() {
            tile_products(tile, &w.packed, &mut w.tile, BLOCK);
            w.falses.clear();
            for i in 0..tile.rows() {
                let q = t * CHUNK + i;
                let values = &mut w.tile[i * BLOCK..i * BLOCK + rows.len()];
                self.visit(
                    q,
                    rows.start,
                    values,
                    &w.block.norms,
                    &mut w.sums,
                    &mut w.falses,
                );
            }
            self.falses(&w.falses, &mut w.sums);
        }
    }

    /// Visits the products `values` of query `q` with the database rows from `start`: the
    /// rankings and the rank of the first positive in `sums`, the false values appended to
    /// `falses`.
    fn visit(
        &self,
        q: usize,
        start: usize,
        values: &mut [f64],
        norms: &[f64],
        sums: &mut Sums,
        falses: &mut Vec<f64>,
    ) {
        if self.metric == Metric::Euclidean {
            let nq = self.queries.loaded.norms[q];
            for (v, &nd) in values.iter_mut().zip(norms) {
                *v = similarity(Metric::Euclidean, *v, nq, nd);
            }
        }
        if self.rank {
            offer_all(&mut sums.rankings, q, start, values);
            if let Some(best) = self.best_positive[q] {
                sums.above[q] += ranked_before(best, start, values);
            }
        }
        if matches!(self.sink, Sink::Nothing) {
            return;
        }
        // the false values: the runs between this block's positives of q
        let p = &self.positives[q];
        let end = start + values.len();
        let lo = p.partition_point(|&d| (d as usize) < start);
        let hi = lo + p[lo..].partition_point(|&d| (d as usize) < end);
        let mut from = 0;
        for &d in &p[lo..hi] {
            let j = d as usize - start;
            falses.extend_from_slice(&values[from..j]);
            from = j + 1;
        }
        falses.extend_from_slice(&values[from..]);
    }

    /// Sends false values to the sink.
    fn falses(&self, values: &[f64], sums: &mut Sums) {
        sums.false_min = values.iter().fold(sums.false_min, |m, &s| m.min(s));
        if let Some(t) = self.at {
            sums.at += values.iter().filter(|&&s| s >= t).count() as u64;
        }
        match self.sink {
            Sink::Nothing | Sink::Extremes => {}
            Sink::Exact(truth, index) => {
                let bins = sums.bins.as_mut().expect("bins of the exact sink");
                bins.add_all(index, &truth.u, values);
            }
            Sink::Linear(ts) => {
                for &s in values {
                    sums.linear[linear_bin(ts, s)] += 1;
                }
            }
        }
    }
}
