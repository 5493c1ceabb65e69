//! Similarity matrices: the published numbers of the real Corridor matrices, a brute-force
//! implementation on random matrices, and hand-computed values.

use ndarray::Array2;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use submerge_core::vpr_eval::ground_truth::read_vpr_ground_truth;
use submerge_core::vpr_eval::{Layout, Mode, Thresholds, evaluate_matrix};

use crate::util::shared_data;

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
