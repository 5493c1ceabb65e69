//! Frame-level VPR metrics: the published numbers of the real Corridor matrices, a
//! brute-force implementation on random matrices, and the command line.

use ndarray::Array2;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use submerge_core::vpr_eval::ground_truth::read_vpr_ground_truth;
use submerge_core::vpr_eval::{Layout, Mode, Thresholds, evaluate_matrix};

use crate::util::{run_err, run_ok, s, shared_data, stderr, write, write_npy_f64};

/// What the VPR tutorial's own code gives on Corridor (database x query = the stored matrix
/// transposed): per method, multi (AUC, R@100P) at 100 thresholds, multi exact, single at
/// 100 thresholds, single exact, then Recall@1/5/10.
const CORRIDOR: [(&str, [f64; 11]); 10] = [
    (
        "AMOSNet",
        [
            0.339710620182,
            0.007285974499,
            0.339695890197,
            0.007285974499,
            0.808093692748,
            0.288288288288,
            0.807594759339,
            0.288288288288,
            0.846846846847,
            0.990990990991,
            1.000000000000,
        ],
    ),
    (
        "AlexNet_VPR",
        [
            0.359040517375,
            0.005464480874,
            0.358671507034,
            0.005464480874,
            0.553198476778,
            0.027027027027,
            0.552097305749,
            0.027027027027,
            0.684684684685,
            0.900900900901,
            0.945945945946,
        ],
    ),
    (
        "CALC",
        [
            0.215330834441,
            0.025500910747,
            0.213520564479,
            0.027322404372,
            0.254128473171,
            0.063063063063,
            0.255423786430,
            0.072072072072,
            0.324324324324,
            0.486486486486,
            0.603603603604,
        ],
    ),
    (
        "CoHOG",
        [
            0.185421739757,
            0.005464480874,
            0.184741853374,
            0.007285974499,
            0.426426544962,
            0.018018018018,
            0.427329963659,
            0.027027027027,
            0.621621621622,
            0.891891891892,
            0.936936936937,
        ],
    ),
    (
        "HOG",
        [
            0.242632012937,
            0.005464480874,
            0.242210684137,
            0.005464480874,
            0.333254977609,
            0.018018018018,
            0.332832546967,
            0.018018018018,
            0.477477477477,
            0.720720720721,
            0.828828828829,
        ],
    ),
    (
        "HybridNet",
        [
            0.284456111536,
            0.007285974499,
            0.283939325245,
            0.009107468124,
            0.844149807244,
            0.252252252252,
            0.844073279440,
            0.252252252252,
            0.900900900901,
            0.990990990991,
            1.000000000000,
        ],
    ),
    (
        "NetVLAD",
        [
            0.335817399753,
            0.018214936248,
            0.335205138133,
            0.018214936248,
            0.556098745237,
            0.072072072072,
            0.555329602413,
            0.072072072072,
            0.675675675676,
            0.936936936937,
            0.990990990991,
        ],
    ),
    (
        "RegionVLAD",
        [
            0.228437016324,
            0.000000000000,
            0.228447007085,
            0.000000000000,
            0.296177925250,
            0.000000000000,
            0.296521906781,
            0.000000000000,
            0.432432432432,
            0.711711711712,
            0.819819819820,
        ],
    ),
    (
        "ap-gem-r101",
        [
            0.367784592224,
            0.009107468124,
            0.368271373545,
            0.009107468124,
            0.454286673140,
            0.036036036036,
            0.454285820727,
            0.036036036036,
            0.531531531532,
            0.810810810811,
            0.855855855856,
        ],
    ),
    (
        "denseVLAD",
        [
            0.514451863514,
            0.014571948998,
            0.514816973058,
            0.016393442623,
            0.626803392319,
            0.243243243243,
            0.626560860171,
            0.243243243243,
            0.702702702703,
            0.954954954955,
            0.981981981982,
        ],
    ),
];

fn load_corridor(name: &str) -> Option<(Array2<f64>, Array2<bool>)> {
    let path = shared_data(&format!("vpr-corridor/scores/{name}.npy"))?;
    let stored: Array2<f64> = ndarray_npy::read_npy(&path).unwrap();
    let s = stored.t().to_owned();
    let gt_path = shared_data("vpr-corridor/ground_truth.csv")?;
    let gt = read_vpr_ground_truth(&gt_path, Layout::QueryByDb, s.nrows(), s.ncols()).unwrap();
    Some((s, gt))
}

#[test]
fn corridor_matrices_give_the_published_numbers() {
    for (name, want) in CORRIDOR {
        let Some((s, gt)) = load_corridor(name) else {
            return;
        };
        let mut k = 0;
        for mode in [Mode::Multi, Mode::Single] {
            for th in [Thresholds::Linear(100), Thresholds::Exact] {
                let r = evaluate_matrix(&s, &gt, None, mode, th, &[1, 5, 10], None).unwrap();
                assert!(
                    (r.auc - want[k]).abs() < 1e-9,
                    "{name} {mode} {th:?}: AUC {}",
                    r.auc
                );
                assert!(
                    (r.r_at_100p - want[k + 1]).abs() < 1e-9,
                    "{name} {mode} {th:?}: R@100P"
                );
                k += 2;
                for (j, (kk, v)) in r.recall_at_k.iter().enumerate() {
                    assert!((v.unwrap() - want[8 + j]).abs() < 1e-9, "{name}: R@{kk}");
                }
            }
        }
    }
}

/// The definitions, literally: masked matrix, every threshold, counts by scanning.
fn brute(
    s: &Array2<f64>,
    gt: &Array2<bool>,
    soft: Option<&Array2<bool>>,
    mode: Mode,
    thresholds: Option<usize>,
) -> (f64, f64, Vec<(f64, f64, f64)>) {
    let min = s.iter().copied().fold(f64::INFINITY, f64::min);
    let mut m = s.clone();
    if let Some(soft) = soft {
        for ((i, j), v) in m.indexed_iter_mut() {
            if soft[[i, j]] && !gt[[i, j]] {
                *v = min;
            }
        }
    }
    let (values, labels, positives): (Vec<f64>, Vec<bool>, usize) = match mode {
        Mode::Multi => (
            m.iter().copied().collect(),
            gt.iter().copied().collect(),
            gt.iter().filter(|&&g| g).count(),
        ),
        Mode::Single => {
            let mut v = Vec::new();
            let mut l = Vec::new();
            for q in 0..m.ncols() {
                let mut best = 0;
                for d in 0..m.nrows() {
                    if m[[d, q]] > m[[best, q]] {
                        best = d;
                    }
                }
                v.push(m[[best, q]]);
                l.push(gt[[best, q]]);
            }
            let p = (0..gt.ncols())
                .filter(|&q| (0..gt.nrows()).any(|d| gt[[d, q]]))
                .count();
            (v, l, p)
        }
    };
    let mut ts: Vec<f64> = values.clone();
    ts.sort_by(|a, b| b.total_cmp(a));
    ts.dedup();
    if let Some(n) = thresholds {
        let (hi, lo) = (ts[0], *ts.last().unwrap());
        ts = (0..n)
            .map(|i| {
                if i + 1 == n {
                    lo
                } else {
                    hi + i as f64 * ((lo - hi) / (n - 1) as f64)
                }
            })
            .collect();
    }
    let mut curve = Vec::new();
    for t in ts {
        let tp = values
            .iter()
            .zip(&labels)
            .filter(|(v, l)| **v >= t && **l)
            .count();
        let fp = values
            .iter()
            .zip(&labels)
            .filter(|(v, l)| **v >= t && !**l)
            .count();
        curve.push((
            t,
            tp as f64 / (tp + fp) as f64,
            tp as f64 / positives as f64,
        ));
    }
    let mut auc = 0.0;
    let (mut r0, mut p0) = (0.0, 1.0);
    let mut r100: f64 = 0.0;
    for &(_, p, r) in &curve {
        auc += (r - r0) * (p + p0) / 2.0;
        r0 = r;
        p0 = p;
        if p == 1.0 {
            r100 = r100.max(r);
        }
    }
    (auc, r100, curve)
}

/// Recall@K, literally: a stable ascending sort of each column, its last K entries.
fn brute_recall_at_k(s: &Array2<f64>, gt: &Array2<bool>, k: usize) -> Option<f64> {
    let (mut n, mut hit) = (0, 0);
    for q in 0..s.ncols() {
        if !(0..s.nrows()).any(|d| gt[[d, q]]) {
            continue;
        }
        n += 1;
        let mut idx: Vec<usize> = (0..s.nrows()).collect();
        idx.sort_by(|&a, &b| s[[a, q]].partial_cmp(&s[[b, q]]).unwrap());
        if idx.iter().rev().take(k).any(|&d| gt[[d, q]]) {
            hit += 1;
        }
    }
    (n > 0).then(|| hit as f64 / n as f64)
}

#[test]
fn exact_and_linear_curves_equal_brute_force_on_random_matrices() {
    for seed in 0..150u64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let (nd, nq) = (rng.gen_range(1..12), rng.gen_range(1..12));
        let levels = rng.gen_range(2..6);
        let s = Array2::from_shape_fn((nd, nq), |_| {
            if seed % 2 == 0 {
                rng.gen_range(0..levels) as f64 / 4.0 // many ties
            } else {
                rng.gen_range(-1.0..1.0)
            }
        });
        let mut gt = Array2::from_shape_fn((nd, nq), |_| rng.gen_bool(0.25));
        gt[[rng.gen_range(0..nd), rng.gen_range(0..nq)]] = true;
        let soft = (seed % 3 == 0)
            .then(|| Array2::from_shape_fn((nd, nq), |(i, j)| gt[[i, j]] || rng.gen_bool(0.3)));
        for mode in [Mode::Multi, Mode::Single] {
            for th in [Thresholds::Exact, Thresholds::Linear(7)] {
                let n = match th {
                    Thresholds::Exact => None,
                    Thresholds::Linear(n) => Some(n),
                };
                let r =
                    evaluate_matrix(&s, &gt, soft.as_ref(), mode, th, &[1, 2, 5], None).unwrap();
                let (auc, r100, curve) = brute(&s, &gt, soft.as_ref(), mode, n);
                assert!((r.auc - auc).abs() < 1e-12, "seed {seed} {mode} {th:?}");
                assert_eq!(r.r_at_100p, r100, "seed {seed} {mode} {th:?}");
                assert_eq!(r.curve.len(), curve.len());
                for (a, b) in r.curve.iter().zip(&curve) {
                    assert!((a.threshold - b.0).abs() < 1e-12);
                    assert_eq!((a.precision, a.recall), (b.1, b.2), "seed {seed}");
                }
            }
        }
        let min = s.iter().copied().fold(f64::INFINITY, f64::min);
        let mut masked = s.clone();
        if let Some(soft) = &soft {
            for ((i, j), v) in masked.indexed_iter_mut() {
                if soft[[i, j]] && !gt[[i, j]] {
                    *v = min;
                }
            }
        }
        let r = evaluate_matrix(
            &s,
            &gt,
            soft.as_ref(),
            Mode::Multi,
            Thresholds::Exact,
            &[1, 2, 5],
            Some(0.25),
        )
        .unwrap();
        for (k, v) in r.recall_at_k {
            assert_eq!(v, brute_recall_at_k(&masked, &gt, k), "seed {seed} R@{k}");
        }
        let at = r.at_threshold.unwrap();
        let tp = masked
            .iter()
            .zip(gt.iter())
            .filter(|(v, g)| **v >= 0.25 && **g)
            .count();
        let taken = masked.iter().filter(|v| **v >= 0.25).count();
        assert_eq!(
            at.recall,
            tp as f64 / gt.iter().filter(|&&g| g).count() as f64
        );
        assert_eq!(
            at.precision,
            if taken == 0 {
                1.0
            } else {
                tp as f64 / taken as f64
            }
        );
    }
}

#[test]
fn queries_without_a_match_and_hand_computed_values() {
    // 3 database x 2 queries; query 1 has no true match
    let s = Array2::from_shape_vec((3, 2), vec![0.9, 0.8, 0.5, 0.7, 0.1, 0.6]).unwrap();
    let gt = Array2::from_shape_vec((3, 2), vec![false, false, true, false, false, false]).unwrap();
    let r = evaluate_matrix(&s, &gt, None, Mode::Multi, Thresholds::Exact, &[1, 2], None).unwrap();
    // descending: 0.9 F, 0.8 F, 0.7 F, 0.6 F, 0.5 T, 0.1 F
    let p: Vec<(f64, f64)> = r.curve.iter().map(|p| (p.precision, p.recall)).collect();
    assert_eq!(
        p,
        vec![
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.2, 1.0),
            (1.0 / 6.0, 1.0)
        ]
    );
    // AUC: (0,1) -> (0,0) adds 0, ..., (0,0) -> (1, 0.2) adds 1 * 0.1
    assert!((r.auc - 0.1).abs() < 1e-15);
    assert_eq!(r.r_at_100p, 0.0);
    // only query 0 counts; its ranking 0.9 (F), 0.5 (T), 0.1
    assert_eq!(r.recall_at_k, vec![(1, Some(0.0)), (2, Some(1.0))]);
    let none = Array2::from_elem((3, 2), false);
    let e =
        evaluate_matrix(&s, &none, None, Mode::Multi, Thresholds::Exact, &[1], None).unwrap_err();
    assert!(e.to_string().contains("no true match"));
}

#[test]
fn command_line_layouts_distances_json_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 4 queries x 3 references, VPR-Bench layout
    let s_qd = Array2::from_shape_vec(
        (4, 3),
        vec![0.9, 0.2, 0.1, 0.3, 0.8, 0.4, 0.2, 0.7, 0.75, 0.6, 0.5, 0.4],
    )
    .unwrap();
    ndarray_npy::write_npy(d.join("s.npy"), &s_qd).unwrap();
    ndarray_npy::write_npy(d.join("st.npy"), &s_qd.t().to_owned()).unwrap();
    ndarray_npy::write_npy(d.join("dist.npy"), &s_qd.mapv(|v| 1.0 - v)).unwrap();
    let gt = write(
        d,
        "gt.csv",
        "query,matching_references\n0,0\n1,1 2\n2,2\n3,\n",
    );
    let run = |extra: &[&str]| -> serde_json::Value {
        let json = d.join("out.json");
        let mut args = vec!["vpr-eval", "--gt", s(&gt), "--json", s(&json)];
        args.extend(extra);
        run_ok(&args);
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
    };
    let a = run(&["--similarity", &format!("m={}", s(&d.join("s.npy")))]);
    let b = run(&[
        "--similarity",
        &format!("m={}", s(&d.join("st.npy"))),
        "--layout",
        "db-by-query",
    ]);
    let c = run(&[
        "--similarity",
        &format!("m={}", s(&d.join("dist.npy"))),
        "--distance",
    ]);
    assert_eq!(a["auc"], b["auc"]);
    assert_eq!(a["recall_at_k"], b["recall_at_k"]);
    assert!((a["auc"].as_f64().unwrap() - c["auc"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(a["recall_at_k"]["1"], 1.0);
    for key in ["auc", "r_at_100p", "recall_at_k", "curve"] {
        assert!(!a[key].is_null(), "{key}");
    }
    assert_eq!(a["curve"][0]["threshold"], 0.9);
    assert_eq!(a["curve"][0]["precision"], 1.0);
    // two methods: the first at the top level, all under "methods"; a plot of both
    let png = d.join("pr.png");
    let two = run(&[
        "--similarity",
        &format!("a={}", s(&d.join("s.npy"))),
        &format!("b={}", s(&d.join("dist.npy"))),
        "--thresholds",
        "100",
        "--mode",
        "single",
        "--plot",
        s(&png),
    ]);
    assert_eq!(two["methods"].as_array().unwrap().len(), 2);
    assert_eq!(two["methods"][0]["name"], "a");
    assert_eq!(two["curve"].as_array().unwrap().len(), 100);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    // errors: a ground truth of the wrong size, bad indices, a bad plot name
    let bad = write(d, "bad.csv", "query,matching_references\n0,7\n");
    let out = run_err(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("s.npy"))),
        "--gt",
        s(&bad),
    ]);
    assert!(
        stderr(&out).contains("bad.csv:2: reference 7 is out of range"),
        "{}",
        stderr(&out)
    );
    let out = run_err(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("s.npy"))),
        "--gt",
        s(&gt),
        "--plot",
        s(&d.join("x.gif")),
    ]);
    assert!(
        stderr(&out).contains("expected a .png or .svg"),
        "{}",
        stderr(&out)
    );
    let gt_npy = d.join("gt.npy");
    ndarray_npy::write_npy(&gt_npy, &Array2::from_elem((2, 2), true)).unwrap();
    let out = run_err(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("s.npy"))),
        "--gt",
        s(&gt_npy),
    ]);
    assert!(
        stderr(&out).contains("expected a 4 x 3 ground truth"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn descriptors_give_cosine_similarities() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let db = Array2::from_shape_vec((3, 2), vec![1.0f32, 0.0, 0.0, 1.0, 1.0, 1.0]).unwrap();
    let q = Array2::from_shape_vec((2, 2), vec![2.0f32, 0.1, 0.1, 3.0]).unwrap();
    ndarray_npy::write_npy(d.join("db.npy"), &db).unwrap();
    ndarray_npy::write_npy(d.join("q.npy"), &q).unwrap();
    // the same similarities as a matrix file (query x db)
    let unit = |v: [f64; 2]| {
        let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
        [v[0] / n, v[1] / n]
    };
    let dbv = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]].map(unit);
    let qv =
        [[2.0, 0.1], [0.1, 3.0]].map(|v| unit([f64::from(v[0] as f32), f64::from(v[1] as f32)]));
    let sim = Array2::from_shape_fn((2, 3), |(i, j)| qv[i][0] * dbv[j][0] + qv[i][1] * dbv[j][1]);
    ndarray_npy::write_npy(d.join("sim.npy"), &sim).unwrap();
    let gt = write(d, "gt.csv", "query,matching_references\n0,0\n1,2\n");
    let json = d.join("o.json");
    run_ok(&[
        "vpr-eval",
        "--database",
        &format!("m={}", s(&d.join("db.npy"))),
        "--queries",
        s(&d.join("q.npy")),
        "--gt",
        s(&gt),
        "--json",
        s(&json),
    ]);
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    run_ok(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("sim.npy"))),
        "--gt",
        s(&gt),
        "--json",
        s(&json),
    ]);
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!((a["auc"].as_f64().unwrap() - b["auc"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(a["recall_at_k"], b["recall_at_k"]);
    // query 1 ([0.1, 3]) is closest to db 1 ([0, 1]), not to its match db 2
    assert_eq!(a["recall_at_k"]["1"], 0.5);
}

mod sequence {
    //! One sequence against itself: the streaming pass against all pairs, literally.

    use nalgebra::{UnitQuaternion, Vector3};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use submerge_core::descriptors::{DescriptorMatrix, Metric};
    use submerge_core::geometry::Pose;
    use submerge_core::ground_truth::AdjacencyParams;
    use submerge_core::progress::NoProgress;
    use submerge_core::vpr_eval::VprEvalOptions;
    use submerge_core::vpr_eval::sequence::evaluate_sequence;
    use submerge_core::vpr_eval::{Mode, Thresholds};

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
}

#[test]
fn one_sequence_against_itself_through_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    crate::util::simulated(dir.path(), 1, 2, 1.0, (70.0, 70.0));
    let sd = dir.path().join("session-1");
    let json = dir.path().join("seq.json");
    let png = dir.path().join("seq.svg");
    let strong = format!("strong={}", s(&sd.join("descriptors/sim-strong.npy")));
    let weak = format!("weak={}", s(&sd.join("descriptors/sim-weak.npy")));
    let stdout = run_ok(&[
        "vpr-eval",
        "--slam",
        s(&sd.join("slam.txt")),
        "--gt",
        s(&sd.join("gt.txt")),
        "--descriptors",
        &strong,
        &weak,
        "--exclude-window",
        "30",
        "--json",
        s(&json),
        "--plot",
        s(&png),
    ]);
    assert!(
        stdout.contains("strong") && stdout.contains("weak"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (a, b) = (
        v["methods"][0]["auc"].as_f64().unwrap(),
        v["methods"][1]["auc"].as_f64().unwrap(),
    );
    assert!(a > b, "the strong method beats the weak one: {a} vs {b}");
    assert!(v["r_at_100p"].as_f64().unwrap() <= 1.0);
    assert!(std::fs::read_to_string(&png).unwrap().contains("<svg"));
    // a window longer than the run leaves no decision
    let out = run_err(&[
        "vpr-eval",
        "--slam",
        s(&sd.join("slam.txt")),
        "--gt",
        s(&sd.join("gt.txt")),
        "--descriptors",
        &strong,
        "--exclude-window",
        "100000",
    ]);
    assert!(
        stderr(&out).contains("recall is undefined"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn two_sequences_database_and_queries() {
    use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
    use submerge_core::progress::NoProgress;
    use submerge_core::run::{LoadedRun, RunFiles};
    use submerge_core::vpr_eval::sequence::two_sequences;
    let dir = tempfile::tempdir().unwrap();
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
    run_ok(&[
        "vpr-eval",
        "--slam",
        s(&s1.join("slam.txt")),
        "--gt",
        s(&s1.join("gt.txt")),
        "--descriptors",
        &format!("m={}", s(&s1.join("descriptors/sim-medium.npy"))),
        "--query-slam",
        s(&s2.join("slam.txt")),
        "--query-gt",
        s(&s2.join("gt.txt")),
        "--query-descriptors",
        s(&s2.join("descriptors/sim-medium.npy")),
        "--json",
        s(&json),
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["auc"].as_f64().unwrap(), r.auc);
    assert_eq!(v["recall_at_k"]["5"].as_f64(), r.recall_at_k[1].1);
}

#[test]
fn precision_and_recall_at_a_threshold_are_printed_too() {
    // Queries x references, GT query i -> reference i; at S >= 0.3 three decisions, two
    // true: precision 2/3, recall 1.
    let dir = tempfile::tempdir().unwrap();
    let sim = write_npy_f64(dir.path(), "s.npy", &[vec![0.9, 0.2], vec![0.4, 0.6]]);
    let gt = write(
        dir.path(),
        "gt.csv",
        "query,matching_references\n0,0\n1,1\n",
    );
    let json = dir.path().join("pr.json");
    let spec = format!("m={}", s(&sim));
    let printed = run_ok(&[
        "vpr-eval",
        "--similarity",
        &spec,
        "--gt",
        s(&gt),
        "--at",
        "0.3",
        "--json",
        s(&json),
    ]);
    let header = printed.lines().next().unwrap();
    assert!(
        header.contains("P@0.3") && header.contains("R@0.3"),
        "{printed}"
    );
    let row = printed.lines().nth(1).unwrap();
    assert!(row.ends_with("    0.6667     1.0000"), "{printed}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["at_threshold"]["precision"].as_f64(), Some(2.0 / 3.0));
    assert_eq!(doc["at_threshold"]["recall"].as_f64(), Some(1.0));
}
