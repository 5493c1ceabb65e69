//! The benchmark form (database and queries with positions) against a literal dense
//! evaluation: every similarity computed by the definition, the positives by the
//! scikit-learn rule over all pairs, the curve by `evaluate_matrix` over the dense matrix,
//! R@N, the predictions and the rank of the first positive by sorting every query's row.

use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use submerge_core::descriptors::metric::squared_norm;
use submerge_core::descriptors::{DenseMatrix, Metric, Storage};
use submerge_core::input::positions::Positions;
use submerge_core::progress::NoProgress;
use submerge_core::vpr_eval::benchmark::{Positives, evaluate_benchmark};
use submerge_core::vpr_eval::{Mode, Thresholds, VprEvalOptions, VprResult, evaluate_matrix};

/// A random benchmark: descriptors (f32 rows), integer positions on a small grid (many
/// positives exactly at the radius).
struct Case {
    db: Vec<Vec<f32>>,
    queries: Vec<Vec<f32>>,
    db_pos: Vec<[f64; 3]>,
    q_pos: Vec<[f64; 3]>,
    radius: f64,
}

fn random_case(rng: &mut ChaCha8Rng, n_db: usize, n_q: usize, dim: usize, coarse: bool) -> Case {
    let value = |rng: &mut ChaCha8Rng| -> f32 {
        if coarse {
            // few distinct values: equal similarities everywhere, zero rows now and then
            f32::from(rng.gen_range(-1i8..=1))
        } else {
            rng.gen_range(-1.0..1.0)
        }
    };
    let rows = |rng: &mut ChaCha8Rng, n: usize| -> Vec<Vec<f32>> {
        (0..n)
            .map(|_| (0..dim).map(|_| value(rng)).collect())
            .collect()
    };
    let point = |rng: &mut ChaCha8Rng| {
        [
            f64::from(rng.gen_range(0..30u8)),
            f64::from(rng.gen_range(0..30u8)),
            0.0,
        ]
    };
    let db_pos: Vec<[f64; 3]> = (0..n_db).map(|_| point(rng)).collect();
    let mut q_pos: Vec<[f64; 3]> = (0..n_q).map(|_| point(rng)).collect();
    q_pos[0] = db_pos[0];
    Case {
        db: rows(rng, n_db),
        queries: rows(rng, n_q),
        db_pos,
        q_pos,
        radius: 5.0,
    }
}

fn matrix(rows: &[Vec<f32>]) -> DenseMatrix {
    let dim = rows[0].len();
    let flat: Vec<f32> = rows.concat();
    DenseMatrix::new(rows.len(), dim, Storage::F32(flat.into())).unwrap()
}

fn positions(points: &[[f64; 3]]) -> Positions {
    let rows: Vec<Vec<f64>> = points.iter().map(|p| p[..2].to_vec()).collect();
    Positions::from_rows(&rows, "test").unwrap()
}

/// A row as the products read it: times `1 / |x|` (cosine) in double precision, rounded
/// once to single precision; and the squared norm of the result.
fn literal_row(row: &[f32], metric: Metric) -> (Vec<f32>, f64) {
    let wide: Vec<f64> = row.iter().map(|&x| f64::from(x)).collect();
    let norm = squared_norm(&wide).sqrt();
    let scale = match metric {
        Metric::Cosine if norm > 0.0 => 1.0 / norm,
        Metric::Cosine => 0.0,
        Metric::Euclidean => 1.0,
    };
    let out: Vec<f32> = wide.iter().map(|x| (x * scale) as f32).collect();
    let back: Vec<f64> = out.iter().map(|&x| f64::from(x)).collect();
    (out, squared_norm(&back))
}

/// The product by its definition: one fused chain per 256 dimensions, summed in f64.
fn literal_product(x: &[f32], y: &[f32]) -> f64 {
    let mut total = 0.0;
    for start in (0..x.len()).step_by(256) {
        let end = (start + 256).min(x.len());
        let mut chain = 0.0f32;
        for k in start..end {
            chain = x[k].mul_add(y[k], chain);
        }
        total += f64::from(chain);
    }
    total
}

/// The dense similarity matrix `s[db, query]` and ground truth of a case.
fn dense(case: &Case, metric: Metric) -> (Array2<f64>, Array2<bool>) {
    let db: Vec<(Vec<f32>, f64)> = case.db.iter().map(|r| literal_row(r, metric)).collect();
    let q: Vec<(Vec<f32>, f64)> = case
        .queries
        .iter()
        .map(|r| literal_row(r, metric))
        .collect();
    let s = Array2::from_shape_fn((db.len(), q.len()), |(d, j)| {
        let p = literal_product(&db[d].0, &q[j].0);
        match metric {
            Metric::Cosine => p,
            Metric::Euclidean => -((db[d].1 + q[j].1) - 2.0 * p).max(0.0).sqrt(),
        }
    });
    let r2 = case.radius * case.radius;
    let gt = Array2::from_shape_fn((db.len(), q.len()), |(d, j)| {
        let (a, b) = (case.q_pos[j], case.db_pos[d]);
        let mut dist = 0.0;
        for k in 0..2 {
            let t = a[k] - b[k];
            dist += t * t;
        }
        dist <= r2
    });
    (s, gt)
}

/// Query `q`'s database images by descending similarity, the lower index first.
fn ranking(s: &Array2<f64>, q: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..s.nrows()).collect();
    order.sort_by(|&a, &b| s[[b, q]].total_cmp(&s[[a, q]]).then(a.cmp(&b)));
    order
}

fn options(mode: Mode, thresholds: Thresholds, metric: Metric) -> VprEvalOptions {
    let mut o = VprEvalOptions::default();
    o.mode = mode;
    o.thresholds = thresholds;
    o.metric = metric;
    o.k = vec![1, 3, 10];
    o.recall_values = vec![1, 5, 10, 20];
    o.at = Some(0.1);
    o
}

/// The streamed result equals the dense one: AUC and R@100P to the bit, every kept point
/// a point of the dense curve, the same last point, Recall@K and the point at `at`.
fn assert_same_curve(r: &VprResult, d: &VprResult, what: &str) {
    assert_eq!(
        r.auc.to_bits(),
        d.auc.to_bits(),
        "{what}: AUC {} vs {}",
        r.auc,
        d.auc
    );
    assert_eq!(r.r_at_100p, d.r_at_100p, "{what}");
    for p in &r.curve {
        assert!(
            d.curve.contains(p),
            "{what}: {p:?} is no point of the dense curve"
        );
    }
    assert_eq!(r.curve.last(), d.curve.last(), "{what}");
    assert_eq!(r.recall_at_k, d.recall_at_k, "{what}");
    assert_eq!(r.at_threshold, d.at_threshold, "{what}");
}

/// R@N, the predictions and the ranks of a result against the sorted rows of `s`.
fn assert_same_ranking(
    r: &VprResult,
    s: &Array2<f64>,
    gt: &Array2<bool>,
    metric: Metric,
    what: &str,
) {
    let b = r.benchmark.as_ref().expect("the benchmark's results");
    let p = &b.predictions;
    let n_q = s.ncols();
    let mut hits = vec![0usize; b.recall_at_n.len()];
    for q in 0..n_q {
        let order = ranking(s, q);
        let first = order.iter().position(|&d| gt[[d, q]]);
        for (h, &(n, _)) in hits.iter_mut().zip(&b.recall_at_n) {
            *h += usize::from(first.is_some_and(|f| f < n));
        }
        let rank = first.map_or(0, |f| f as i64 + 1);
        assert_eq!(p.first_positive_rank[q], rank, "{what}: query {q}");
        assert_eq!(
            p.positives[q],
            gt.column(q).iter().filter(|&&g| g).count() as i64
        );
        for i in 0..p.k {
            let got = (p.indices[q * p.k + i], p.distances[q * p.k + i]);
            let want = match order.get(i) {
                Some(&d) => {
                    let v = s[[d, q]];
                    let distance = if metric == Metric::Cosine {
                        1.0 - v
                    } else {
                        -v
                    };
                    (d as i64, distance)
                }
                None => (-1, f64::INFINITY),
            };
            assert_eq!(got, want, "{what}: query {q}, prediction {i}");
        }
    }
    for (h, &(n, v)) in hits.iter().zip(&b.recall_at_n) {
        assert_eq!(v, *h as f64 / n_q as f64, "{what}: R@{n}");
    }
    assert_eq!(
        b.queries_without_positive,
        (0..n_q)
            .filter(|&q| !gt.column(q).iter().any(|&g| g))
            .count()
    );
}

#[test]
fn streamed_benchmark_equals_the_dense_literal_evaluation() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    // sizes across the blocks of 128 database rows, the tiles of 96 queries and the chains
    // of 256 dimensions
    let shapes = [
        (1, 1, 1),
        (7, 3, 5),
        (130, 97, 37),
        (300, 40, 257),
        (257, 193, 12),
        (60, 5, 600),
    ];
    for (round, &(n_db, n_q, dim)) in shapes.iter().enumerate() {
        for coarse in [false, true] {
            let case = random_case(&mut rng, n_db, n_q, dim, coarse);
            let (db, q) = (matrix(&case.db), matrix(&case.queries));
            let positives = Positives::search(
                &positions(&case.db_pos),
                &positions(&case.q_pos),
                case.radius,
            )
            .unwrap();
            for metric in [Metric::Cosine, Metric::Euclidean] {
                let (s, gt) = dense(&case, metric);
                for mode in [Mode::Multi, Mode::Single] {
                    for thresholds in [Thresholds::Exact, Thresholds::Linear(7)] {
                        let o = options(mode, thresholds, metric);
                        let what =
                            format!("round {round} coarse {coarse} {metric} {mode} {thresholds:?}");
                        let r = evaluate_benchmark(&db, &q, &positives, &o, &NoProgress).unwrap();
                        let d =
                            evaluate_matrix(&s, &gt, None, mode, thresholds, &o.k, o.at).unwrap();
                        assert_same_curve(&r, &d, &what);
                        assert_same_ranking(&r, &s, &gt, metric, &what);
                    }
                }
            }
        }
    }
}

#[test]
fn relabelling_the_database_changes_only_the_indices() {
    // Reversing the database (descriptors and positions together) keeps every curve, and
    // R@N when no two similarities are equal.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let case = random_case(&mut rng, 200, 30, 16, false);
    let mut reversed = Case {
        db: case.db.clone(),
        queries: case.queries.clone(),
        db_pos: case.db_pos.clone(),
        q_pos: case.q_pos.clone(),
        radius: case.radius,
    };
    reversed.db.reverse();
    reversed.db_pos.reverse();
    let run = |c: &Case| {
        let positives =
            Positives::search(&positions(&c.db_pos), &positions(&c.q_pos), c.radius).unwrap();
        let o = options(Mode::Multi, Thresholds::Exact, Metric::Cosine);
        evaluate_benchmark(
            &matrix(&c.db),
            &matrix(&c.queries),
            &positives,
            &o,
            &NoProgress,
        )
        .unwrap()
    };
    let (a, b) = (run(&case), run(&reversed));
    assert_eq!(a.auc, b.auc);
    assert_eq!(a.curve, b.curve);
    let (ba, bb) = (a.benchmark.unwrap(), b.benchmark.unwrap());
    assert_eq!(ba.recall_at_n, bb.recall_at_n);
    assert_eq!(
        ba.predictions.first_positive_rank,
        bb.predictions.first_positive_rank
    );
    let n = case.db.len() as i64;
    let flipped: Vec<i64> = bb.predictions.indices.iter().map(|&d| n - 1 - d).collect();
    assert_eq!(ba.predictions.indices, flipped);
}

#[test]
fn recall_grows_with_n_and_the_radius() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let case = random_case(&mut rng, 400, 60, 8, false);
    let mut last = None::<Vec<f64>>;
    for radius in [2.0, 5.0, 9.0] {
        let positives =
            Positives::search(&positions(&case.db_pos), &positions(&case.q_pos), radius).unwrap();
        let o = options(Mode::Multi, Thresholds::Exact, Metric::Cosine);
        let r = evaluate_benchmark(
            &matrix(&case.db),
            &matrix(&case.queries),
            &positives,
            &o,
            &NoProgress,
        )
        .unwrap();
        let rn: Vec<f64> = r
            .benchmark
            .unwrap()
            .recall_at_n
            .iter()
            .map(|x| x.1)
            .collect();
        assert!(rn.windows(2).all(|w| w[0] <= w[1]), "{rn:?}");
        if let Some(prev) = &last {
            assert!(prev.iter().zip(&rn).all(|(a, b)| a <= b), "{prev:?} {rn:?}");
        }
        last = Some(rn);
    }
}

#[test]
fn bad_sizes_and_no_positives_are_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let case = random_case(&mut rng, 20, 5, 4, false);
    let positives =
        Positives::search(&positions(&case.db_pos), &positions(&case.q_pos), 5.0).unwrap();
    let o = options(Mode::Multi, Thresholds::Exact, Metric::Cosine);
    let (db, q) = (matrix(&case.db), matrix(&case.queries));
    let short = matrix(&case.db[..19]);
    let e = evaluate_benchmark(&short, &q, &positives, &o, &NoProgress).unwrap_err();
    assert!(
        e.to_string().contains("19 database") && e.to_string().contains("20 database images"),
        "{e}"
    );
    let wide = matrix(
        &case
            .queries
            .iter()
            .map(|r| [r.as_slice(), &[1.0]].concat())
            .collect::<Vec<_>>(),
    );
    let e = evaluate_benchmark(&db, &wide, &positives, &o, &NoProgress).unwrap_err();
    assert!(e.to_string().contains("4 dimensions, the queries 5"), "{e}");
    let far: Vec<[f64; 3]> = case
        .q_pos
        .iter()
        .map(|p| [p[0] + 1000.0, p[1], 0.0])
        .collect();
    let none = Positives::search(&positions(&case.db_pos), &positions(&far), 5.0).unwrap();
    let e = evaluate_benchmark(&db, &q, &none, &o, &NoProgress).unwrap_err();
    assert!(
        e.to_string()
            .contains("no query has a database image within 5"),
        "{e}"
    );
    for r in [0.0, -1.0, f64::NAN] {
        let e =
            Positives::search(&positions(&case.db_pos), &positions(&case.q_pos), r).unwrap_err();
        assert!(e.to_string().contains("`radius`"), "{e}");
    }
    // raw values too large for single-precision products under the Euclidean metric
    let times = |rows: &[Vec<f32>], f: f32| -> DenseMatrix {
        matrix(
            &rows
                .iter()
                .map(|r| r.iter().map(|x| x * f).collect())
                .collect::<Vec<_>>(),
        )
    };
    let (huge_db, huge_q) = (times(&case.db, 1e20), times(&case.queries, 1e20));
    let mut euclidean = o.clone();
    euclidean.metric = Metric::Euclidean;
    let e = evaluate_benchmark(&huge_db, &huge_q, &positives, &euclidean, &NoProgress).unwrap_err();
    assert!(
        e.to_string()
            .contains("too large for single-precision products"),
        "{e}"
    );
    // one side large is no overflow; the cosine metric normalises both
    assert!(evaluate_benchmark(&huge_db, &q, &positives, &euclidean, &NoProgress).is_ok());
    assert!(evaluate_benchmark(&huge_db, &huge_q, &positives, &o, &NoProgress).is_ok());
}
