//! Sequences: one against itself (the streaming pass against all pairs, literally), and
//! a database sequence against a query sequence.

use nalgebra::{UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use submerge_core::descriptors::{DescriptorMatrix, Metric};
use submerge_core::geometry::Pose;
use submerge_core::ground_truth::AdjacencyParams;
use submerge_core::progress::NoProgress;
use submerge_core::vpr_eval::VprEvalOptions;
use submerge_core::vpr_eval::sequence::evaluate_sequence;
use submerge_core::vpr_eval::{Mode, Thresholds, evaluate_matrix};

use crate::util::{Cli, TestDir};

struct Seq {
    times: Vec<submerge_core::timestamp::Nanos>,
    poses: Vec<Pose>,
    desc: Vec<Vec<f64>>,
}

fn random_sequence(seed: u64, n: usize) -> Seq {
    let mut rng = StdRng::seed_from_u64(seed);
    let pool: Vec<Vec<f64>> = (0..6)
        .map(|_| (0..4).map(|_| rng.gen_range(1..5) as f64).collect())
        .collect();
    let tied = seed.is_multiple_of(2);
    let mut pos = Vector3::zeros();
    let mut yaw: f64 = 0.0;
    let (mut times, mut poses, mut desc) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        if rng.gen_bool(0.05) {
            pos = Vector3::new(rng.gen_range(0.0..30.0), rng.gen_range(0.0..30.0), 0.0);
            yaw = [0.0, 0.3, 3.0][rng.gen_range(0..3)];
        } else {
            pos += Vector3::new(yaw.cos(), yaw.sin(), 0.0) * rng.gen_range(0.0..2.0);
        }
        times.push(submerge_core::timestamp::Nanos::from_seconds(k as i64 * 2));
        poses.push(Pose {
            translation: pos,
            rotation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        });
        desc.push(if tied {
            pool[rng.gen_range(0..pool.len())].clone()
        } else {
            vec![
                pos.x / 10.0 + rng.gen_range(-0.3..0.3),
                pos.y / 10.0,
                yaw.cos(),
                yaw.sin() + 2.0,
            ]
        });
    }
    Seq { times, poses, desc }
}

/// The cosine similarity, rounded as the library rounds computed similarities.
fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    submerge_core::vpr_eval::snap(dot / (na * nb))
}

/// (AUC, R@100P, all points (threshold, precision, recall)) over every pair, literally,
/// with cosine similarities.
/// `evaluate_sequence` of the whole sequence (multi mode, exact thresholds, a 20 s
/// window, cosine), with its parameters.
fn streamed(
    s: &Seq,
    matrix: &DescriptorMatrix,
    ks: &[usize],
    at: Option<f64>,
) -> (submerge_core::vpr_eval::VprResult, VprEvalOptions) {
    let mut params = VprEvalOptions::default();
    params.mode = Mode::Multi;
    params.thresholds = Thresholds::Exact;
    params.k = ks.to_vec();
    params.at = at;
    params.exclude_window = 20.0;
    params.adjacency = AdjacencyParams::default();
    params.metric = Metric::Cosine;
    let rows: Vec<usize> = (0..s.times.len()).collect();
    let r = evaluate_sequence(&s.times, &s.poses, matrix, &rows, &params, &NoProgress).unwrap();
    (r, params)
}

/// The streamed result equals the brute-force one: AUC, R@100P, and every kept point
/// is a point of the full curve.
fn assert_matches_brute(
    r: &submerge_core::vpr_eval::VprResult,
    (auc, r100, curve): (f64, f64, &[(f64, f64, f64)]),
    seed: u64,
) {
    assert!(
        (r.auc - auc).abs() < 1e-12,
        "seed {seed}: {} vs {auc}",
        r.auc
    );
    assert_eq!(r.r_at_100p, r100, "seed {seed}");
    for p in &r.curve {
        assert!(
            curve.iter().any(|c| (c.0 - p.threshold).abs() < 1e-12
                && c.1 == p.precision
                && c.2 == p.recall),
            "seed {seed}: {p:?}"
        );
    }
}

fn brute_multi(s: &Seq, p: &VprEvalOptions) -> (f64, f64, Vec<(f64, f64, f64)>) {
    brute_multi_with(s, p, |i, j| cosine(&s.desc[i], &s.desc[j]))
}

/// The same with any similarity of frames `i` and `j`.
fn brute_multi_with(
    s: &Seq,
    p: &VprEvalOptions,
    similarity: impl Fn(usize, usize) -> f64,
) -> (f64, f64, Vec<(f64, f64, f64)>) {
    let n = s.times.len();
    let mut items = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            if (s.times[j] - s.times[i]).seconds() < p.exclude_window {
                continue;
            }
            let t = p.adjacency.same_place(&s.poses[i], &s.poses[j]);
            items.push((similarity(i, j), t));
        }
    }
    let positives = items.iter().filter(|x| x.1).count();
    // every distinct value, with the counts of the pairs at or above it
    items.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut curve = Vec::new();
    let (mut tp, mut fp) = (0usize, 0usize);
    for (k, &(v, t)) in items.iter().enumerate() {
        if t {
            tp += 1;
        } else {
            fp += 1;
        }
        if items.get(k + 1).is_none_or(|next| next.0 != v) {
            curve.push((
                v,
                tp as f64 / (tp + fp) as f64,
                tp as f64 / positives as f64,
            ));
        }
    }
    let mut auc = 0.0;
    let (mut r0, mut p0, mut r100) = (0.0, 1.0, 0.0f64);
    for &(_, pr, r) in &curve {
        auc += (r - r0) * (pr + p0) / 2.0;
        (r0, p0) = (r, pr);
        if pr == 1.0 {
            r100 = r100.max(r);
        }
    }
    (auc, r100, curve)
}

#[test]
fn all_zero_rows_have_similarity_zero_streaming_equals_all_pairs() {
    // Blank frames (all-zero descriptors) across tiles: cosine similarity 0 to every
    // frame, literally; uniform descriptors so that similarities below 0 occur too.
    for seed in [1u64, 3, 5] {
        let n = 420;
        let mut s = random_sequence(seed, n);
        let mut rng = StdRng::seed_from_u64(seed + 40);
        for d in &mut s.desc {
            *d = (0..4).map(|_| rng.gen_range(-1.0..1.0)).collect();
            if rng.gen_bool(0.15) {
                d.iter_mut().for_each(|x| *x = 0.0);
            }
        }
        let zero = |v: &[f64]| v.iter().all(|&x| x == 0.0);
        let similarity = |i: usize, j: usize| {
            if zero(&s.desc[i]) || zero(&s.desc[j]) {
                0.0
            } else {
                cosine(&s.desc[i], &s.desc[j])
            }
        };
        let matrix = DescriptorMatrix::from_rows_f64(&s.desc).unwrap();
        assert!(matrix.zero_rows() > 0);
        let (r, params) = streamed(&s, &matrix, &[1], None);
        let (auc, r100, curve) = brute_multi_with(&s, &params, similarity);
        assert_matches_brute(&r, (auc, r100, &curve), seed);
        // Two sequences (the dense similarity matrix): the same rule.
        let rows: Vec<usize> = (0..n).collect();
        let (db, q) = (&rows[..200], &rows[200..]);
        let dense = submerge_core::vpr_eval::sequence::similarity_matrix(
            (&matrix, db),
            (&matrix, q),
            Metric::Cosine,
        )
        .unwrap();
        for (a, &i) in db.iter().enumerate() {
            for (b, &j) in q.iter().enumerate() {
                let want = similarity(i, j);
                assert!((dense[[a, b]] - want).abs() < 1e-12, "{i} {j}");
                if zero(&s.desc[i]) || zero(&s.desc[j]) {
                    assert_eq!(dense[[a, b]], 0.0);
                }
            }
        }
    }
}

#[test]
fn orb_bow_streaming_equals_all_pairs() {
    use submerge_core::descriptors::bow::{BowVector, l1_score};
    for seed in 0..8u64 {
        let n = if seed < 2 {
            300 + 150 * seed as usize
        } else {
            60 + 9 * seed as usize
        };
        let s = random_sequence(seed, n);
        // Words from the quantised descriptor values: similar frames share words.
        let bow: Vec<BowVector> = s
            .desc
            .iter()
            .map(|d| {
                let mut v: Vec<(u32, f64)> = d
                    .iter()
                    .enumerate()
                    .map(|(k, x)| {
                        (
                            k as u32 * 100 + (x * 3.0 + 50.0).floor() as u32,
                            x.abs() + 0.1,
                        )
                    })
                    .collect();
                v.sort_by_key(|w| w.0);
                let total: f64 = v.iter().map(|w| w.1).sum();
                v.iter().map(|&(w, x)| (w, x / total)).collect()
            })
            .collect();
        let matrix = DescriptorMatrix::from_bow(bow.clone());
        let (r, params) = streamed(&s, &matrix, &[1], None);
        let (auc, r100, _) = brute_multi_with(&s, &params, |i, j| {
            submerge_core::vpr_eval::snap(l1_score(&bow[i], &bow[j]))
        });
        assert!(
            (r.auc - auc).abs() < 1e-12,
            "seed {seed}: {} vs {auc}",
            r.auc
        );
        assert_eq!(r.r_at_100p, r100, "seed {seed}");
    }
}

#[test]
fn streaming_equals_all_pairs() {
    for seed in (0..24u64).rev() {
        let n = if seed < 4 {
            300 + 100 * seed as usize
        } else {
            40 + 5 * seed as usize
        };
        let s = random_sequence(seed, n);
        let matrix = DescriptorMatrix::from_rows_f64(&s.desc).unwrap();
        let (r, params) = streamed(&s, &matrix, &[1, 3], Some(0.9));
        let rows: Vec<usize> = (0..n).collect();
        let (auc, r100, curve) = brute_multi(&s, &params);
        if std::env::var("DEBUG_SEQ").is_ok() {
            eprintln!(
                "fast {:?}",
                r.curve
                    .iter()
                    .map(|p| (p.threshold, p.precision, p.recall))
                    .collect::<Vec<_>>()
            );
            eprintln!("full {curve:?}");
        }
        assert_matches_brute(&r, (auc, r100, &curve), seed);
        assert_eq!(r.curve.last().unwrap().recall, 1.0);
        // single mode and Recall@K, literally
        let mut single = Vec::new();
        let mut hits = [0usize; 2];
        let mut queries = 0;
        for q in 0..n {
            let mut cands: Vec<(f64, usize)> = (0..n)
                .filter(|&d| {
                    d != q && s.times[d].abs_diff(s.times[q]).seconds() >= params.exclude_window
                })
                .map(|d| (cosine(&s.desc[d], &s.desc[q]), d))
                .collect();
            if cands.is_empty() {
                continue;
            }
            let truth = |d: usize| params.adjacency.same_place(&s.poses[q], &s.poses[d]);
            let has = cands.iter().any(|&(_, d)| truth(d));
            let best = cands
                .iter()
                .copied()
                .fold(None, |b: Option<(f64, usize)>, c| match b {
                    Some(b) if b.0 >= c.0 => Some(b),
                    _ => Some(c),
                })
                .unwrap();
            single.push((best.0, truth(best.1)));
            if has {
                queries += 1;
                cands.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.cmp(&a.1)));
                for (h, k) in hits.iter_mut().zip([1, 3]) {
                    if cands.iter().take(k).any(|&(_, d)| truth(d)) {
                        *h += 1;
                    }
                }
            }
        }
        for (h, (k, v)) in hits.iter().zip(&r.recall_at_k) {
            assert_eq!(*v, Some(*h as f64 / queries as f64), "seed {seed} R@{k}");
        }
        let mut single_options = params.clone();
        single_options.mode = Mode::Single;
        single_options.k = vec![1];
        single_options.at = None;
        let rs = evaluate_sequence(
            &s.times,
            &s.poses,
            &matrix,
            &rows,
            &single_options,
            &NoProgress,
        )
        .unwrap();
        let dec = submerge_core::vpr_eval::Decisions::from_items(single, queries);
        let want = submerge_core::vpr_eval::pr::auc(&dec.exact_curve());
        assert!((rs.auc - want).abs() < 1e-12, "seed {seed} single");
        // N thresholds: the same as the full curve's counts at those thresholds
        let mut linear_options = params.clone();
        linear_options.thresholds = Thresholds::Linear(9);
        linear_options.k = vec![1];
        linear_options.at = None;
        let rl = evaluate_sequence(
            &s.times,
            &s.poses,
            &matrix,
            &rows,
            &linear_options,
            &NoProgress,
        )
        .unwrap();
        assert_eq!(rl.curve.len(), 9);
        let (hi, lo) = (curve[0].0, curve.last().unwrap().0);
        assert!(
            (rl.curve[0].threshold - hi).abs() < 1e-12
                && (rl.curve[8].threshold - lo).abs() < 1e-12
        );
        for p in &rl.curve {
            // the state at p.threshold is that of the lowest full-curve threshold >= it
            let c = curve
                .iter()
                .rev()
                .find(|c| c.0 >= p.threshold - 1e-12)
                .unwrap();
            assert_eq!((p.precision, p.recall), (c.1, c.2), "seed {seed}");
        }
    }
}

#[test]
fn two_sequences_database_and_queries() {
    use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
    use submerge_core::progress::NoProgress;
    use submerge_core::run::{LoadedRun, RunFiles};
    use submerge_core::vpr_eval::sequence::two_sequences;
    let dir = TestDir::new();
    crate::util::simulated(dir.path(), 2, 6, 0.25, (80.0, 80.0));
    let load = |name: &str| {
        let sd = dir.path().join(name);
        let mut files = RunFiles::new(sd.join("slam.txt"), Some(sd.join("gt.txt")));
        files.descriptors = vec![("m".into(), sd.join("descriptors/sim-medium.npy"))];
        LoadedRun::read(&files, &AssociationParams::default(), &NoProgress).unwrap()
    };
    let (dbp, qp) = (load("session-1"), load("session-2"));
    let (dbf, qf) = (&dbp.descriptors[0], &qp.descriptors[0]);
    let (dbg, qg) = (
        dbp.gt_poses.as_ref().unwrap(),
        qp.gt_poses.as_ref().unwrap(),
    );
    let adj = AdjacencyParams::default();
    let (s_mat, gt) = two_sequences(
        (dbg, &dbf.matrix, &dbf.rows),
        (qg, &qf.matrix, &qf.rows),
        &adj,
        submerge_core::descriptors::Metric::Cosine,
    )
    .unwrap();
    // the ground truth and similarities, pair by pair
    for d in (0..s_mat.nrows()).step_by(7) {
        for q in (0..s_mat.ncols()).step_by(5) {
            let want = adj.same_place(&dbg[d], &qg[q]);
            assert_eq!(gt[[d, q]], want);
            let a = dbf.matrix.as_dense().unwrap().row_f64(dbf.rows[d]);
            let b = qf.matrix.as_dense().unwrap().row_f64(qf.rows[q]);
            let cos = 1.0 - submerge_core::descriptors::Metric::Cosine.distance(&a, &b);
            assert!((s_mat[[d, q]] - cos).abs() < 1e-9);
        }
    }
    assert!(gt.iter().any(|&g| g), "the sessions share places");
    let r = evaluate_matrix(
        &s_mat,
        &gt,
        None,
        Mode::Multi,
        Thresholds::Exact,
        &[1, 5, 10],
        None,
    )
    .unwrap();
    let json = dir.path().join("two.json");
    let s1 = dir.path().join("session-1");
    let s2 = dir.path().join("session-2");
    Cli::session("vpr-eval", &s1)
        .method("m", &s1.join("descriptors/sim-medium.npy"))
        .path("--query-slam", &s2.join("slam.txt"))
        .path("--query-gt", &s2.join("gt.txt"))
        .path(
            "--query-descriptors",
            &s2.join("descriptors/sim-medium.npy"),
        )
        .json(&json)
        .ok();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["auc"].as_f64().unwrap(), r.auc);
    assert_eq!(v["recall_at_k"]["5"].as_f64(), r.recall_at_k[1].1);
}
