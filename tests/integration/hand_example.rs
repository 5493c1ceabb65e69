//! A 4-submap run worked out by hand: every matrix, every curve point and every AUC.
//!
//! Submaps (SLAM ids in brackets), frames as (t, x, y, yaw, descriptor):
//! - A [5]: (0, 0,0, 0, 0), (1, 1,0, 0, 0.125), (2, 2,0, 0, 0.25)           w = 3
//! - B [2]: (5, 2,10, 0, 1.0), (6, 58,0, 90deg, 1.125)                      w = 2
//! - C [9]: (7, 5,0, 0, 0.375), (8, 50,0, 0, 2.0), (9, 51,0, 0, 2.125),
//!   (10, 52,0, 0, 2.25)                                                    w = 4
//! - D [7]: (30, 55,0, 0, 1.25)                                             w = 1
//!
//! S_time: A-B 3, A-C 5, A-D 28, B-C 1, B-D 24, C-D 20.
//! S_vpr (euclidean, 1-D): A-B 0.75, A-C 0.125, A-D 1.0, B-C 0.625, B-D 0.125, C-D 0.75.
//! A_gt: A-C (2 m apart) and C-D (3 m). B is alone: its frame at (2, 10) is exactly 10 m
//! from A's (2, 0) (strict <), and its frame at (58, 0) is near C and D but turned 90 deg.
//! R_gt classes {A, C, D}, {B}.
//! sum(W) = 10^2 - (9 + 4 + 16 + 1) = 70; the pairs weigh (2 w_i w_j)
//! A-B 12, A-C 24, A-D 6, B-C 16, B-D 4, C-D 8; correct when all joined: 24 + 6 + 8 = 38.

use nalgebra::{UnitQuaternion, Vector3};
use submerge_core::descriptors::Metric;
use submerge_core::evaluate::{EvaluateOptions, evaluate_run};
use submerge_core::geometry::Pose;
use submerge_core::progress::NoProgress;
use submerge_core::rules::Rule;
use submerge_core::timestamp::Nanos;

use crate::literal::Case;
use crate::util::TestDir;

/// (t, x, y, yaw in degrees, descriptor, SLAM submap id)
const FRAMES: [(f64, f64, f64, f64, f64, i64); 10] = [
    (0.0, 0.0, 0.0, 0.0, 0.0, 5),
    (1.0, 1.0, 0.0, 0.0, 0.125, 5),
    (2.0, 2.0, 0.0, 0.0, 0.25, 5),
    (5.0, 2.0, 10.0, 0.0, 1.0, 2),
    (6.0, 58.0, 0.0, 90.0, 1.125, 2),
    (7.0, 5.0, 0.0, 0.0, 0.375, 9),
    (8.0, 50.0, 0.0, 0.0, 2.0, 9),
    (9.0, 51.0, 0.0, 0.0, 2.125, 9),
    (10.0, 52.0, 0.0, 0.0, 2.25, 9),
    (30.0, 55.0, 0.0, 0.0, 1.25, 7),
];

fn case() -> Case {
    Case {
        times: FRAMES
            .iter()
            .map(|f| Nanos::from_seconds_f64(f.0).unwrap())
            .collect(),
        labels: FRAMES.iter().map(|f| f.5).collect(),
        poses: FRAMES
            .iter()
            .map(|f| Pose {
                translation: Vector3::new(f.1, f.2, 0.0),
                rotation: UnitQuaternion::from_euler_angles(0.0, 0.0, f.3.to_radians()),
            })
            .collect(),
        descriptors: FRAMES.iter().map(|f| vec![f.4]).collect(),
    }
}

/// A curve point as (threshold, coverage, precision); `None` is `-inf`.
type Point = (Option<f64>, f64, f64);

/// Expected points and AUC per rule.
fn expected() -> Vec<(&'static str, Vec<Point>, f64)> {
    let all = (1.0, 19.0 / 35.0);
    vec![
        (
            "time",
            vec![
                (Some(1.0), 16.0 / 70.0, 0.0),
                (Some(3.0), 52.0 / 70.0, 24.0 / 52.0),
                (Some(5.0), 52.0 / 70.0, 24.0 / 52.0),
                (Some(20.0), all.0, all.1),
                (Some(24.0), all.0, all.1),
                (Some(28.0), all.0, all.1),
            ],
            11533.0 / 31850.0,
        ),
        (
            "vpr",
            vec![
                (Some(0.125), 28.0 / 70.0, 24.0 / 28.0),
                (Some(0.625), all.0, all.1),
                (Some(0.75), all.0, all.1),
                (Some(1.0), all.0, all.1),
            ],
            277.0 / 350.0,
        ),
        (
            // B-C always (S_time 1 < 2); A-C at 0.125/2, A-B at 0.75/2 (S_time < 20);
            // C-D (S_time exactly 20) and the rest at plain S_vpr.
            "comb1",
            vec![
                (None, 16.0 / 70.0, 0.0),
                (Some(0.0625), 52.0 / 70.0, 24.0 / 52.0),
                (Some(0.125), all.0, all.1),
                (Some(0.375), all.0, all.1),
                (Some(0.75), all.0, all.1),
                (Some(1.0), all.0, all.1),
            ],
            11533.0 / 31850.0,
        ),
        (
            // nothing always on (no S_time < 0.5); B-C at 0.625/4, A-B at 0.75/4 (S_time < 5);
            // A-C has S_time exactly 5: plain 0.125.
            "comb2",
            vec![
                (Some(0.125), 28.0 / 70.0, 24.0 / 28.0),
                (Some(0.15625), all.0, all.1),
                (Some(0.1875), all.0, all.1),
                (Some(0.75), all.0, all.1),
                (Some(1.0), all.0, all.1),
            ],
            277.0 / 350.0,
        ),
    ]
}

/// Asserts that a curve and its AUC are the expected ones, to rounding.
fn check(rule: &str, got: &[Point], got_auc: f64, points: &[Point], auc: f64) {
    assert_eq!(got.len(), points.len(), "{rule}: {got:?}");
    for (g, e) in got.iter().zip(points) {
        assert_eq!(g.0, e.0, "{rule}");
        assert!(
            (g.1 - e.1).abs() < 1e-15 && (g.2 - e.2).abs() < 1e-15,
            "{rule}: {g:?} vs {e:?}"
        );
    }
    assert!((got_auc - auc).abs() < 1e-15, "{rule}: {got_auc} vs {auc}");
}

#[test]
fn matrices_points_and_auc_by_hand() {
    let case = case();
    let matrix = case.matrix();
    let run =
        case.run()
            .with_descriptors("d", std::sync::Arc::new(matrix.clone()), (0..10).collect());
    let options = {
        let mut o = EvaluateOptions::default();
        o.metric = Metric::Euclidean;
        o
    };
    let eval = evaluate_run(&run, &options, &NoProgress).unwrap();
    let ids = &eval.submaps.ids;
    assert_eq!(ids, &vec![2, 5, 7, 9]);
    let ix = |name: char| match name {
        'A' => 1,
        'B' => 0,
        'C' => 3,
        'D' => 2,
        _ => unreachable!(),
    };
    assert_eq!(eval.submaps.weights, vec![2, 3, 1, 4]);
    let pairs = [
        ('A', 'B', 3.0, 0.75, false),
        ('A', 'C', 5.0, 0.125, true),
        ('A', 'D', 28.0, 1.0, false),
        ('B', 'C', 1.0, 0.625, false),
        ('B', 'D', 24.0, 0.125, false),
        ('C', 'D', 20.0, 0.75, true),
    ];
    let s_vpr = &eval.s_vpr[0].1.distances;
    for (a, b, t, v, gt) in pairs {
        let (i, j) = (ix(a), ix(b));
        assert_eq!(eval.s_time[[i, j]].seconds(), t, "S_time {a}{b}");
        assert_eq!(eval.s_time[[j, i]].seconds(), t, "S_time {b}{a}");
        assert_eq!(s_vpr[[i, j]], v, "S_vpr {a}{b}");
        assert_eq!(s_vpr[[j, i]], v, "S_vpr {b}{a}");
        assert_eq!(eval.a_gt[[i, j]], gt, "A_gt {a}{b}");
    }
    // the frames behind S_vpr(A, C): A's t=2 and C's t=7
    assert_eq!(
        eval.s_vpr[0].1.pairs[[ix('A'), ix('C')]],
        Some((2, 5).into())
    );
    assert_eq!(
        eval.gt_class[ix('A')],
        eval.gt_class[ix('D')],
        "A and D reach each other through C"
    );
    assert_ne!(eval.gt_class[ix('A')], eval.gt_class[ix('B')]);
    for ((rule, points, auc), result) in expected().iter().zip(&eval.results) {
        assert_eq!(result.rule.to_string(), *rule);
        let got: Vec<Point> = result
            .curve
            .points
            .iter()
            .map(|p| {
                (
                    p.threshold.is_finite().then_some(p.threshold),
                    p.coverage,
                    p.precision,
                )
            })
            .collect();
        check(rule, &got, result.auc, points, *auc);
    }
}

#[test]
fn the_same_through_the_command_line() {
    // trajectory lines in scrambled order: the reader sorts by time
    let mut slam = String::from("# t tx ty tz qx qy qz qw submap\n");
    for k in [7usize, 0, 9, 3, 1, 8, 2, 6, 4, 5] {
        let f = FRAMES[k];
        slam.push_str(&format!("{} 0 0 0 0 0 0 1 {}\n", f.0, f.5));
    }
    let mut gt = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for f in FRAMES {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, f.3.to_radians());
        let q = q.quaternion();
        gt.push_str(&format!(
            "{} {} {} 0 {} {} {} {}\n",
            f.0, f.1, f.2, q.i, q.j, q.k, q.w
        ));
    }
    let run = TestDir::new().into_run(&slam, &gt);
    let desc: Vec<Vec<f64>> = FRAMES.iter().map(|f| vec![f.4]).collect();
    let desc = run.npy("d.npy", &desc);
    let run = run.with_descriptor_file("hand", desc);
    let json = run.join("out.json");
    let out_dir = run.join("out");
    let stdout = run
        .command("evaluate")
        .flag("--metric", "euclidean")
        .json(&json)
        .out(&out_dir)
        .ok();
    assert!(stdout.contains("submaps: 4"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["frames"], 10);
    assert_eq!(v["submaps"], 4);
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    for ((rule, points, auc), r) in expected().iter().zip(results) {
        assert_eq!(r["rule"], *rule);
        if *rule == "time" {
            assert!(r["descriptor"].is_null());
        } else {
            assert_eq!(r["descriptor"], "hand");
        }
        let got: Vec<Point> = r["curve"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["threshold"].as_f64(),
                    c["coverage"].as_f64().unwrap(),
                    c["precision"].as_f64().unwrap(),
                )
            })
            .collect();
        check(rule, &got, r["auc"].as_f64().unwrap(), points, *auc);
    }
    // --out holds the same JSON and one CSV per curve
    assert_eq!(
        std::fs::read_to_string(out_dir.join("results.json")).unwrap(),
        std::fs::read_to_string(&json).unwrap()
    );
    let csv = std::fs::read_to_string(out_dir.join("curve_comb1_hand.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "threshold,coverage,precision");
    assert_eq!(lines[1], format!("-inf,{},0", 16.0 / 70.0));
    assert_eq!(lines.len(), 7);
    assert!(out_dir.join("curve_time.csv").exists());
    // the rules can be chosen, including a custom combined rule
    let stdout = run
        .command("evaluate")
        .flag("--metric", "euclidean")
        .flag("--rules", "comb:2,10,2,vpr")
        .json(&json)
        .ok();
    assert!(stdout.contains("comb:2,10,2"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rules: Vec<&str> = v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["rule"].as_str().unwrap())
        .collect();
    assert_eq!(rules, vec!["comb:2,10,2", "vpr"]);
    // the same parameters as comb1, so the same AUC
    let comb1 = Rule::Combined(submerge_core::rules::COMB1);
    assert_eq!(comb1.to_string(), "comb1");
    assert!((v["results"][0]["auc"].as_f64().unwrap() - 11533.0 / 31850.0).abs() < 1e-15);
}

#[test]
fn a_blank_frame_is_at_cosine_distance_one_from_every_frame() {
    use submerge_core::descriptors::DescriptorMatrix;
    use submerge_core::distances::{Screening, vpr_distances_with};
    use submerge_core::submaps::Submaps;
    // Frames in time order: f0 blank (submap 0, its only frame); f1 [1, 0] and f2 blank
    // (submap 1); f3 [0, 1] (submap 2); f4 [-1, 0] (submap 3).
    let rows = vec![
        vec![0.0, 0.0],
        vec![1.0, 0.0],
        vec![0.0, 0.0],
        vec![0.0, 1.0],
        vec![-1.0, 0.0],
    ];
    let times: Vec<Nanos> = (0..5).map(Nanos::from_seconds).collect();
    let submaps = Submaps::new(&times, &[0, 1, 1, 2, 3]);
    let matrix = DescriptorMatrix::from_rows_f64(&rows).unwrap();
    let order: Vec<usize> = (0..5).collect();
    // (i, j, S_vpr, frame pair): a blank submap is at 1 from every other, through its
    // earliest pair; f1-f3 and f3-f4 are orthogonal (exactly 1 as well: the earlier pair
    // wins the tie); f1-f4 are opposite (2), so submaps 1-3 meet at 1 through the blank
    // f2, and a blank frame never gives less than 1.
    let want = [
        (0, 1, 1.0, (0, 1)),
        (0, 2, 1.0, (0, 3)),
        (0, 3, 1.0, (0, 4)),
        (1, 2, 1.0, (1, 3)),
        (1, 3, 1.0, (2, 4)),
        (2, 3, 1.0, (3, 4)),
    ];
    for screening in [
        Screening::Auto,
        Screening::Bf16,
        Screening::F32,
        Screening::F64,
        Screening::Int8,
        Screening::Int16,
    ] {
        let d = vpr_distances_with(
            &matrix,
            &order,
            &submaps,
            Metric::Cosine,
            screening,
            &NoProgress,
        )
        .unwrap();
        for &(i, j, v, pair) in &want {
            assert_eq!(d.distances[[i, j]], v, "{screening:?} {i} {j}");
            assert_eq!(d.pairs[[i, j]], Some(pair.into()), "{screening:?} {i} {j}");
        }
    }
    // With a closer pair the blank frame is not the minimum: f1 moved next to f4.
    let mut near = rows.clone();
    near[1] = vec![-1.0, 0.1];
    let matrix = DescriptorMatrix::from_rows_f64(&near).unwrap();
    let d = vpr_distances_with(
        &matrix,
        &order,
        &submaps,
        Metric::Cosine,
        Screening::F32,
        &NoProgress,
    )
    .unwrap();
    assert!(d.distances[[1, 3]] < 0.01, "{}", d.distances[[1, 3]]);
    assert_eq!(d.pairs[[1, 3]], Some((1, 4).into()));
    // The Euclidean distance needs nothing special: the two blank frames coincide.
    let d = vpr_distances_with(
        &DescriptorMatrix::from_rows_f64(&rows).unwrap(),
        &order,
        &submaps,
        Metric::Euclidean,
        Screening::F32,
        &NoProgress,
    )
    .unwrap();
    assert_eq!(d.distances[[0, 1]], 0.0);
    assert_eq!(d.pairs[[0, 1]], Some((0, 2).into()));
}
