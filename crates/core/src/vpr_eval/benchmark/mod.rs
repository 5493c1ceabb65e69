//! The VPR benchmark protocol: a database and queries with positions (Pitts30k/250k, Tokyo
//! 24/7, MSLS, Nordland, SF-XL), evaluated as VPR-methods-evaluation and the CosPlace,
//! EigenPlaces, MixVPR and SALAD papers evaluate them, at any size, in one pass.
//!
//! - A database image is a **positive** of a query when their positions are at most the
//!   radius apart (25 m; Nordland 10), decided as scikit-learn's `radius_neighbors` decides
//!   it ([`RadiusIndex`]).
//! - The **predictions** of a query are its database images by descending similarity, the
//!   lower index first on equal similarity (faiss' `IndexFlatL2`, NumPy's argmax). Under
//!   the Euclidean metric the similarity is minus the L2 distance, so this is
//!   `IndexFlatL2`'s order; under the cosine metric (the default) it is the order of the
//!   L2 distances of the L2-normalised descriptors.
//! - **R@N** is the share of *all* queries with a positive among their first N predictions
//!   (a query without any positive is a miss), for N = 1, 5, 10, 20 by default.
//!
//! Beside them, from the same pass, the exact precision-recall curve: over every database
//! x query pair (multi mode; the true pairs are the positives) or over each query's best
//! match (single mode), its AUC and R@100P, by the binning of [`crate::vpr_eval::binned`];
//! the tutorial's Recall@K over the queries that have a positive; and per query its first K
//! predictions, its number of positives and the rank of its first positive.
//!
//! Similarities are single-precision dot products in one fixed order
//! ([`crate::distances::fixed_order`]), the same bits on every CPU and thread count, as
//! faiss computes them in single precision. The database is read block by block from its
//! (memory-mapped) file ([`pass`]); no database x query matrix is ever held.

pub mod pass;

use rayon::prelude::*;

use self::pass::{Pass, Queries, Sink, Sums, load_row, similarity};
use super::binned::{CellIndex, FalseBins, TrueValues, linear_curve, pr_point};
use super::pr::{Decisions, PrPoint, auc, linspace, r_at_100p};
use super::ranking::{Candidate, Ties, before};
use super::{Mode, Thresholds, VprEvalOptions, VprResult};
use crate::descriptors::{DenseMatrix, Metric};
use crate::distances::fixed_order::pair_products8;
use crate::error::{Error, Result};
use crate::geometry::RadiusIndex;
use crate::input::positions::Positions;
use crate::progress::{Progress, check_cancelled, timed};

/// The positives of every query: the database images within the radius of its position.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Positives {
    /// Per query, the database indices of its positives, ascending.
    pub of: Vec<Vec<u32>>,
    /// The radius.
    pub radius: f64,
    /// The number of database images.
    pub database: usize,
}

/// More positives than this in all are refused (about 33 million, a hundred times those of
/// Nordland, the benchmark with the most): they are held in memory, and positions in
/// degrees with a radius in metres make every database image a positive of every query.
pub const MAX_POSITIVES: usize = 1 << 25;

impl Positives {
    /// The positives of `queries` among `database` within `radius` (k-d tree search).
    pub fn search(database: &Positions, queries: &Positions, radius: f64) -> Result<Positives> {
        Positives::search_at_most(database, queries, radius, MAX_POSITIVES)
    }

    /// [`Positives::search`], refusing more than `limit` positives in all.
    fn search_at_most(
        database: &Positions,
        queries: &Positions,
        radius: f64,
        limit: usize,
    ) -> Result<Positives> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::parameter(
                "radius",
                format!("expected a positive distance, found {radius}"),
            ));
        }
        if database.dims != queries.dims {
            return Err(Error::Mismatch(format!(
                "the database positions ({}) have {} coordinates, the query positions ({}) {}",
                database.source, database.dims, queries.source, queries.dims
            )));
        }
        let index = RadiusIndex::new(&database.points, database.dims);
        let found = std::sync::atomic::AtomicUsize::new(0);
        let of: Vec<Vec<u32>> = queries
            .points
            .par_iter()
            .map(|q| {
                if found.load(std::sync::atomic::Ordering::Relaxed) > limit {
                    return Vec::new();
                }
                let p = index.within(q, radius);
                found.fetch_add(p.len(), std::sync::atomic::Ordering::Relaxed);
                p
            })
            .collect();
        let total = found.into_inner();
        if total > limit {
            return Err(Error::Mismatch(format!(
                "more than {limit} (query, database image) pairs lie within {radius} of each other: expected positions in metres (UTM east, north) and a radius in metres; positions in degrees make every image a positive"
            )));
        }
        Ok(Positives {
            of,
            radius,
            database: database.len(),
        })
    }

    /// The number of queries without any positive.
    pub fn queries_without(&self) -> usize {
        self.of.iter().filter(|p| p.is_empty()).count()
    }

    /// The number of (query, positive) pairs.
    pub fn count(&self) -> usize {
        self.of.iter().map(Vec::len).sum()
    }

    /// Whether database image `d` is a positive of query `q`.
    pub fn holds(&self, q: usize, d: u32) -> bool {
        self.of[q].binary_search(&d).is_ok()
    }
}

/// What the benchmark form adds to the curve: R@N over all queries and the predictions.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchmarkRecall {
    /// `(N, R@N)`: the share of all queries with a positive among their first N predictions.
    pub recall_at_n: Vec<(usize, f64)>,
    /// The number of queries.
    pub queries: usize,
    /// Queries without any positive (misses in R@N).
    pub queries_without_positive: usize,
    /// The radius of a positive.
    pub radius: f64,
    /// Each query's first predictions, positives and first positive's rank.
    pub predictions: Predictions,
    /// All-zero descriptor rows of the database and of the queries.
    pub zero_rows: (usize, usize),
}

/// Each query's first `k` predictions (row-major, `queries x k`), as VPR-methods-evaluation
/// keeps them to look at failures.
#[derive(Debug, Clone, PartialEq)]
pub struct Predictions {
    /// Predictions per query.
    pub k: usize,
    /// Database indices, best first (-1 past the end of a database of fewer than `k`).
    pub indices: Vec<i64>,
    /// Their distances: the L2 distance (Euclidean metric; not squared, as faiss' `D` is)
    /// or the cosine distance `1 - similarity` (cosine metric); infinite past the end.
    pub distances: Vec<f64>,
    /// Each query's number of positives.
    pub positives: Vec<i64>,
    /// The rank (from 1) of each query's best-ranked positive among all database images;
    /// 0 for a query without positives.
    pub first_positive_rank: Vec<i64>,
}

/// Evaluates database descriptors `db` against query descriptors `queries` (rows in the
/// order of the positions) with their `positives`, by the benchmark protocol (see the
/// module documentation) and the options' curve mode, thresholds, Recall@K, R@N and
/// metric; `options` is validated first.
pub fn evaluate_benchmark(
    db: &DenseMatrix,
    queries: &DenseMatrix,
    positives: &Positives,
    options: &VprEvalOptions,
    progress: &dyn Progress,
) -> Result<VprResult> {
    let prepared = Prepared::new(db, queries, positives, options, progress)?;
    let sums = prepared.sums(0..db.rows(), progress)?;
    prepared.finish(sums, progress)
}

/// What every part of a benchmark evaluation needs beside the pass: the positives, their
/// similarities, and what loading the queries found. A merge takes it from the first
/// shard's partial ([`Prepared::from_truth`]), so it reads no descriptors.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Truth {
    /// The positives of every query.
    pub positives: Positives,
    /// Per query, the similarity of each of its positives, in their order.
    pub values: Vec<Vec<f64>>,
    /// All-zero query rows.
    pub query_zero_rows: usize,
    /// The largest squared norm of the query rows as loaded.
    pub query_max_norm: f64,
}

impl Truth {
    /// The XXH3-128 hash of everything it holds: equal in every shard of one run, unless an
    /// input changed between their runs.
    pub fn digest(&self) -> u128 {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        for (p, v) in self.positives.of.iter().zip(&self.values) {
            h.update(&(p.len() as u64).to_le_bytes());
            p.iter().for_each(|d| h.update(&d.to_le_bytes()));
            v.iter().for_each(|x| h.update(&x.to_bits().to_le_bytes()));
        }
        let p = &self.positives;
        h.update(&p.radius.to_bits().to_le_bytes());
        h.update(&(p.database as u64).to_le_bytes());
        h.update(&(self.query_zero_rows as u64).to_le_bytes());
        h.update(&self.query_max_norm.to_bits().to_le_bytes());
        h.digest128()
    }
}

/// A benchmark evaluation before its pass over the database: the queries loaded, the
/// similarities of the positives and their bins. [`Prepared::sums`] of the shards of the
/// database rows, merged ([`Sums::merge`]), give [`Prepared::finish`] the result of the
/// whole pass.
pub struct Prepared<'a> {
    /// The database and the loaded queries (`None` when prepared from a [`Truth`]).
    rows: Option<(&'a DenseMatrix, Queries)>,
    options: &'a VprEvalOptions,
    truth: Truth,
    best_positive: Vec<Option<Candidate>>,
    true_values: TrueValues,
    index: CellIndex,
}

impl<'a> Prepared<'a> {
    /// Checks the inputs and computes what every part of the pass needs.
    pub fn new(
        db: &'a DenseMatrix,
        queries: &DenseMatrix,
        positives: &Positives,
        options: &'a VprEvalOptions,
        progress: &dyn Progress,
    ) -> Result<Self> {
        options.validate()?;
        check_sizes(db, queries, positives)?;
        let loaded = Queries::new(queries, options.metric);
        let values = timed(progress, "similarities of the positives", || {
            positive_values(db, options.metric, &loaded, positives)
        });
        let truth = Truth {
            positives: positives.clone(),
            values,
            query_zero_rows: loaded.loaded.zero_rows,
            query_max_norm: loaded.loaded.max_norm,
        };
        Ok(Prepared::with(truth, Some((db, loaded)), options))
    }

    /// The evaluation of a [`Truth`] computed before, without its descriptors: it can
    /// [`Prepared::finish`] merged sums unless the options need a second pass (multi mode
    /// with linear thresholds, see [`Prepared::needs_rows`]).
    pub fn from_truth(truth: Truth, options: &'a VprEvalOptions) -> Result<Self> {
        options.validate()?;
        Ok(Prepared::with(truth, None, options))
    }

    fn with(
        truth: Truth,
        rows: Option<(&'a DenseMatrix, Queries)>,
        options: &'a VprEvalOptions,
    ) -> Self {
        let best_positive = truth
            .values
            .iter()
            .zip(&truth.positives.of)
            .map(|(v, p)| best_of(v, p))
            .collect();
        let true_values = TrueValues::new(truth.values.concat());
        let index = CellIndex::new(&true_values.u);
        Prepared {
            rows,
            options,
            truth,
            best_positive,
            true_values,
            index,
        }
    }

    /// Whether [`Prepared::finish`] passes over the database again under `options` (multi
    /// mode with linear thresholds: the false values are binned at them).
    pub fn needs_rows(options: &VprEvalOptions) -> bool {
        matches!(
            (options.mode, options.thresholds),
            (Mode::Multi, Thresholds::Linear(_))
        )
    }

    /// What every part needs beside the pass.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The pass, as the options ask for it (`None` without the descriptors).
    fn pass(&self) -> Option<Pass<'_>> {
        let options = self.options;
        let (db, queries) = self.rows.as_ref()?;
        Some(Pass {
            db,
            metric: options.metric,
            queries,
            positives: &self.truth.positives.of,
            best_positive: &self.best_positive,
            k_benchmark: options.recall_values.iter().copied().max().unwrap_or(1),
            k_tutorial: options.k.iter().copied().max().unwrap_or(1),
            at: options.at.filter(|_| options.mode == Mode::Multi),
            rank: true,
            sink: match (options.mode, options.thresholds) {
                (Mode::Multi, Thresholds::Exact) => Sink::Exact(&self.true_values, &self.index),
                (Mode::Multi, Thresholds::Linear(_)) => Sink::Extremes,
                (Mode::Single, _) => Sink::Nothing,
            },
        })
    }

    /// The shape of the sums of this evaluation's pass ([`Sums::shape`]).
    fn shape(&self) -> [usize; 7] {
        let options = self.options;
        let bins = match (options.mode, options.thresholds) {
            (Mode::Multi, Thresholds::Exact) => Some(self.true_values.u.len()),
            _ => None,
        };
        Sums::empty(
            self.truth.positives.of.len(),
            options.recall_values.iter().copied().max().unwrap_or(1),
            options.k.iter().copied().max().unwrap_or(1),
            bins,
        )
        .shape()
    }

    /// The sums of the pass over database `rows`.
    pub fn sums(&self, rows: std::ops::Range<usize>, progress: &dyn Progress) -> Result<Sums> {
        let pass = self.pass().ok_or_else(without_rows)?;
        let sums = timed(progress, "database x queries", || pass.run(rows, progress));
        check_cancelled(progress)?;
        Ok(sums)
    }

    /// The result from the sums of the pass over every database row (with N linear
    /// thresholds in multi mode, after a second pass that bins the false values at them).
    pub fn finish(&self, sums: Sums, progress: &dyn Progress) -> Result<VprResult> {
        let (positives, options) = (&self.truth.positives, self.options);
        crate::vpr_eval::sequence::check_shape(sums.shape() == self.shape())?;
        check_magnitudes(sums.max_norm, self.truth.query_max_norm)?;
        let (curve, at_threshold) = match options.mode {
            Mode::Single => single_curve(&sums, positives, options),
            Mode::Multi => {
                let pass = self.pass();
                let truth = &self.true_values;
                multi_curve(pass.as_ref(), &sums, truth, options, progress)?
            }
        };
        Ok(VprResult {
            auc: auc(&curve),
            r_at_100p: r_at_100p(&curve),
            recall_at_k: recall_at_k(&sums, positives, &options.k),
            curve,
            at_threshold,
            benchmark: Some(benchmark_recall(
                &sums,
                positives,
                options,
                options.metric,
                self.truth.query_zero_rows,
            )),
        })
    }
}

/// A pass asked of an evaluation prepared without its descriptors.
fn without_rows() -> Error {
    Error::Internal(
        "a pass over the database of an evaluation prepared without its descriptors".into(),
    )
}

/// Fails unless the descriptors and the positives fit together.
fn check_sizes(db: &DenseMatrix, queries: &DenseMatrix, positives: &Positives) -> Result<()> {
    if db.dim() != queries.dim() {
        return Err(Error::Mismatch(format!(
            "the database descriptors have {} dimensions, the queries {}",
            db.dim(),
            queries.dim()
        )));
    }
    if db.rows() == 0 || queries.rows() == 0 || db.dim() == 0 {
        return Err(Error::Mismatch(format!(
            "expected database and query descriptors, found {} x {} and {} x {}",
            db.rows(),
            db.dim(),
            queries.rows(),
            queries.dim()
        )));
    }
    if db.rows() != positives.database || queries.rows() != positives.of.len() {
        return Err(Error::Mismatch(format!(
            "{} database and {} query descriptors, but positions of {} database images and {} queries",
            db.rows(),
            queries.rows(),
            positives.database,
            positives.of.len()
        )));
    }
    if db.rows() > u32::MAX as usize {
        return Err(Error::Invalid(format!(
            "{} database images: at most {} are supported",
            db.rows(),
            u32::MAX
        )));
    }
    if positives.count() == 0 {
        return Err(Error::Mismatch(format!(
            "no query has a database image within {} of its position: recall is undefined (expected positions in metres, UTM east and north, and --radius in metres)",
            positives.radius
        )));
    }
    Ok(())
}

/// The largest `|x| |y|` for which no single-precision chain can overflow: every partial
/// sum of a chain is at most `sum |x_i y_i| <= |x| |y|` (Cauchy-Schwarz), and single
/// precision reaches about 2^128.
const LARGEST_PRODUCT: f64 = 8.5e37;

/// Fails when rows are so large (the Euclidean metric on raw values beyond about 1e19) that
/// their single-precision products could overflow; `db` and `queries` are the largest
/// squared norms. (Under the cosine metric rows are unit vectors.)
fn check_magnitudes(db: f64, queries: f64) -> Result<()> {
    let largest = (db * queries).sqrt();
    match largest <= LARGEST_PRODUCT {
        true => Ok(()),
        false => Err(Error::Invalid(format!(
            "descriptor values too large for single-precision products: norms up to {:.3e} (database) and {:.3e} (queries), whose product must stay below {LARGEST_PRODUCT:e}: scale the descriptors, or use the cosine metric",
            db.sqrt(),
            queries.sqrt()
        ))),
    }
}

/// The similarity of every query with each of its positives, in the order of the positives
/// (eight chains at a time, the same bits as the tiles).
fn positive_values(
    db: &DenseMatrix,
    metric: Metric,
    queries: &Queries,
    positives: &Positives,
) -> Vec<Vec<f64>> {
    let dim = db.dim();
    positives
        .of
        .par_iter()
        .enumerate()
        .map_init(
            || (vec![0.0f64; dim], vec![0.0f32; 8 * dim]),
            |(buf, rows), (q, p)| {
                let mut out = Vec::with_capacity(p.len());
                for group in p.chunks(8) {
                    let mut norms = [0.0; 8];
                    for (k, norm) in norms.iter_mut().enumerate() {
                        let d = group[k.min(group.len() - 1)] as usize;
                        let row = &mut rows[k * dim..(k + 1) * dim];
                        *norm = load_row(db, metric, d, buf, row).0;
                    }
                    let ys: [&[f32]; 8] = std::array::from_fn(|k| &rows[k * dim..(k + 1) * dim]);
                    let products = pair_products8(queries.row(q), ys);
                    let nq = queries.loaded.norms[q];
                    for k in 0..group.len() {
                        out.push(similarity(metric, products[k], nq, norms[k]));
                    }
                }
                out
            },
        )
        .collect()
}

/// The best of the candidates `(values[i], p[i])` in the benchmark's order.
fn best_of(values: &[f64], p: &[u32]) -> Option<Candidate> {
    values
        .iter()
        .copied()
        .zip(p.iter().copied())
        .reduce(|a, b| if before(b, a, Ties::LowerIndex) { b } else { a })
}

/// The single-mode curve (each query's best match) and its point at `options.at`.
fn single_curve(
    sums: &Sums,
    positives: &Positives,
    options: &VprEvalOptions,
) -> (Vec<PrPoint>, Option<PrPoint>) {
    let items: Vec<(f64, bool)> = (0..positives.of.len())
        .filter_map(|q| {
            let &(s, d) = sums.rankings.benchmark(q).first()?;
            Some((s, positives.holds(q, d)))
        })
        .collect();
    let with_positive = positives.of.len() - positives.queries_without();
    let decisions = Decisions::from_items(items, with_positive);
    let curve = match options.thresholds {
        Thresholds::Exact => decisions.exact_curve(),
        Thresholds::Linear(n) => decisions.linear_curve(n),
    };
    (curve, options.at.map(|t| decisions.at(t)))
}

/// The multi-mode curve (every database x query pair) and its point at `options.at`: from
/// the exact bins, or with N linear thresholds from a second pass that bins the false
/// values at them.
fn multi_curve(
    pass: Option<&Pass>,
    sums: &Sums,
    truth: &TrueValues,
    options: &VprEvalOptions,
    progress: &dyn Progress,
) -> Result<(Vec<PrPoint>, Option<PrPoint>)> {
    let positives = truth.count();
    let at = options
        .at
        .map(|t| pr_point(t, truth.at_least(t), sums.at, positives));
    let curve = match options.thresholds {
        Thresholds::Exact => {
            let bins: &FalseBins = sums.bins.as_ref().expect("the exact sink's bins");
            bins.exact_curve(truth, positives)
        }
        Thresholds::Linear(n) => {
            let pass = pass.ok_or_else(without_rows)?;
            let max = (0..sums.above.len())
                .filter_map(|q| sums.rankings.benchmark(q).first().map(|c| c.0))
                .fold(f64::NEG_INFINITY, f64::max);
            let min = sums
                .false_min
                .min(*truth.u.last().expect("positives exist"));
            let ts = linspace(max, min, n);
            let second = Pass {
                sink: Sink::Linear(&ts),
                at: None,
                rank: false,
                ..*pass
            };
            let counts = second.run(0..pass.db.rows(), progress).linear;
            check_cancelled(progress)?;
            linear_curve(&ts, &counts, truth, positives)
        }
    };
    Ok((curve, at))
}

/// The tutorial's Recall@K for each K of `ks`: over the queries with a positive, the share
/// with one among their K best (the later index first on equal similarity).
fn recall_at_k(sums: &Sums, positives: &Positives, ks: &[usize]) -> Vec<(usize, Option<f64>)> {
    let with = positives.of.len() - positives.queries_without();
    ks.iter()
        .map(|&k| {
            let hits = (0..positives.of.len())
                .filter(|&q| {
                    let best = sums.rankings.tutorial(q);
                    best.iter().take(k).any(|&(_, d)| positives.holds(q, d))
                })
                .count();
            (k, (with > 0).then(|| hits as f64 / with as f64))
        })
        .collect()
}

/// R@N over all queries, each query's predictions, and the all-zero rows counted.
fn benchmark_recall(
    sums: &Sums,
    positives: &Positives,
    options: &VprEvalOptions,
    metric: Metric,
    zero_query_rows: usize,
) -> BenchmarkRecall {
    let queries = positives.of.len();
    let rank = |q: usize| match positives.of[q].is_empty() {
        true => 0,
        false => sums.above[q] as i64 + 1,
    };
    let ranks: Vec<i64> = (0..queries).map(rank).collect();
    let recall_at_n = options
        .recall_values
        .iter()
        .map(|&n| {
            let hits = ranks.iter().filter(|&&r| r >= 1 && r <= n as i64).count();
            (n, hits as f64 / queries as f64)
        })
        .collect();
    let k = options.recall_values.iter().copied().max().unwrap_or(1);
    let mut indices = Vec::with_capacity(queries * k);
    let mut distances = Vec::with_capacity(queries * k);
    for q in 0..queries {
        let best = sums.rankings.benchmark(q);
        for i in 0..k {
            match best.get(i) {
                Some(&(s, d)) => {
                    indices.push(i64::from(d));
                    distances.push(match metric {
                        Metric::Cosine => 1.0 - s,
                        Metric::Euclidean => -s,
                    });
                }
                None => {
                    indices.push(-1);
                    distances.push(f64::INFINITY);
                }
            }
        }
    }
    BenchmarkRecall {
        recall_at_n,
        queries,
        queries_without_positive: positives.queries_without(),
        radius: positives.radius,
        predictions: Predictions {
            k,
            indices,
            distances,
            positives: positives.of.iter().map(|p| p.len() as i64).collect(),
            first_positive_rank: ranks,
        },
        zero_rows: (sums.zero_rows, zero_query_rows),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_positives_are_refused_with_a_hint() {
        // latitude and longitude with a radius of 25 "metres": everything is a positive
        let rows: Vec<Vec<f64>> = (0..40)
            .map(|i| vec![37.7 + 1e-4 * f64::from(i), -122.4])
            .collect();
        let p = Positions::from_rows(&rows, "degrees").unwrap();
        let e = Positives::search_at_most(&p, &p, 25.0, 1000)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("more than 1000 (query, database image) pairs") && e.contains("degrees"),
            "{e}"
        );
        let ok = Positives::search_at_most(&p, &p, 25.0, 1600).unwrap();
        assert_eq!(ok.count(), 1600);
        assert_eq!(ok.queries_without(), 0);
    }
}
