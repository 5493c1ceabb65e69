//! Readers and the whole pipeline on the real files of `../shared/data` (skipped with a note
//! when the folder is absent, as in a user's clone; failed under `SUBMERGE_REQUIRE_ORACLES`,
//! as in CI: `util::oracle`).

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use submerge_core::descriptors::Metric;
use submerge_core::evaluate::{EvaluateOptions, evaluate_run};
use submerge_core::ground_truth::{AssociationParams, associate};
use submerge_core::input::ground_truth::{GtFormat, read_ground_truth};
use submerge_core::progress::NoProgress;
use submerge_core::rules::Rule;
use submerge_core::timestamp::Nanos;

use crate::literal::{Case, assert_equals_literal, literal_curve_from, literal_matrices};
use crate::util::{Cli, TestDir, s, shared_data, write};

#[test]
fn kitti_00_poses_and_times() {
    let Some(poses) = shared_data("kitti-00/poses.txt") else {
        return;
    };
    // times.txt beside the poses is found without --gt-times
    let (gt, format) = read_ground_truth(&poses, None, None).unwrap();
    assert_eq!(format, GtFormat::Kitti);
    assert_eq!(gt.len(), 4541);
    assert!(
        (gt.path_length() - 3724.187).abs() < 1e-3,
        "{}",
        gt.path_length()
    );
    assert_eq!(gt.timestamps[0], Nanos(0));
    assert_eq!(*gt.timestamps.last().unwrap(), Nanos(470_581_600_000));
    let last = gt.poses.last().unwrap().translation;
    assert!((last - Vector3::new(-5.583931, -3.562758, 96.96153)).norm() < 1e-9);
}

#[test]
fn euroc_ground_truth_both_layouts() {
    let Some(state) = shared_data("euroc/V102_state_groundtruth.csv") else {
        return;
    };
    let (gt, format) = read_ground_truth(&state, None, None).unwrap();
    assert_eq!(format, GtFormat::Euroc);
    assert_eq!(gt.len(), 16702);
    assert_eq!(gt.timestamps[0], Nanos(1_403_715_524_907_143_168));
    assert_eq!(
        gt.poses[0].translation,
        Vector3::new(0.515356, 1.996773, 0.971104)
    );
    let q = gt.poses[0].rotation.quaternion();
    let norm =
        (0.161996f64.powi(2) + 0.789985f64.powi(2) + 0.205376f64.powi(2) + 0.554528f64.powi(2))
            .sqrt();
    assert!((q.w - 0.161996 / norm).abs() < 1e-12 && (q.k - 0.554528 / norm).abs() < 1e-12);
    let last = gt.poses.last().unwrap().translation;
    assert_eq!(last, Vector3::new(0.524978, 1.98719, 0.971496));
    assert_eq!(
        gt.timestamps.last(),
        Some(&Nanos(1_403_715_608_412_143_104))
    );

    let Some(left) = shared_data("euroc/MH01_left_cam_GT.csv") else {
        return;
    };
    let (gt, format) = read_ground_truth(&left, None, None).unwrap();
    assert_eq!(format, GtFormat::Euroc);
    assert_eq!(gt.len(), 3638);
    assert_eq!(
        gt.poses[0].translation,
        Vector3::new(4.6650211767, -1.8472146877, 0.7812067206)
    );
    assert_eq!(
        gt.poses.last().unwrap().translation,
        Vector3::new(4.5716951912, -2.0065929182, 0.6104925102)
    );
    for name in ["MH03", "V101", "V201"] {
        let p = shared_data(&format!("euroc/{name}_left_cam_GT.csv")).unwrap();
        let (gt, _) = read_ground_truth(&p, Some(GtFormat::Euroc), None).unwrap();
        assert!(gt.len() > 2000, "{name}");
    }
}

#[test]
fn tum_ground_truth_and_estimate_association() {
    let Some(p) = shared_data("tum-fr2-desk/groundtruth.txt") else {
        return;
    };
    let (gt, format) = read_ground_truth(&p, None, None).unwrap();
    assert_eq!(format, GtFormat::Tum);
    // one timestamp appears twice (lines 10862 and 10863): the first is kept
    assert_eq!(gt.len(), 20956);
    assert_eq!(gt.duplicate_rows, vec![10863]);
    assert_eq!(
        gt.poses[0].translation,
        Vector3::new(-0.1357, -1.4217, 1.4764)
    );
    assert_eq!(
        gt.poses.last().unwrap().translation,
        Vector3::new(0.6311, -2.2596, 1.6017)
    );
    // the EuRoC VIO estimate (TUM, seconds) against the 200 Hz EuRoC ground truth (ns)
    let est = shared_data("euroc/V102_estimate_tum.txt").unwrap();
    let (est, _) = read_ground_truth(&est, Some(GtFormat::Tum), None).unwrap();
    let state = shared_data("euroc/V102_state_groundtruth.csv").unwrap();
    let (gt, _) = read_ground_truth(&state, None, None).unwrap();
    let poses = associate(&gt, &est.timestamps, &AssociationParams::default());
    // 807 lines, 4 of them repeating a timestamp
    assert_eq!(est.len(), 803);
    assert_eq!(est.duplicate_rows.len(), 4);
    // every frame inside the ground truth's span is interpolated; the last 9 lie up to
    // 0.9 s past its end
    let end = *gt.timestamps.last().unwrap() + Nanos::from_millis(20);
    assert_eq!(est.timestamps.iter().filter(|&&t| t > end).count(), 9);
    assert_eq!(poses.iter().filter(|p| p.is_some()).count(), 803 - 9);
}

/// KITTI 00 cut into submaps with lost gaps, and descriptors made from place and heading
/// with noise: the fast pipeline equals the literal one on a real trajectory with revisits.
fn kitti_case(step: usize, seed: u64) -> Option<Case> {
    let poses = shared_data("kitti-00/poses.txt")?;
    let (gt, _) = read_ground_truth(&poses, None, None).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut case = Case {
        times: Vec::new(),
        labels: Vec::new(),
        poses: Vec::new(),
        descriptors: Vec::new(),
    };
    let mut label = 100;
    let mut k = 0;
    while k < gt.len() {
        if rng.gen_bool(0.01) {
            label += rng.gen_range(1..5);
            k += 10 * step; // lost for ten frames
            continue;
        }
        let p = gt.poses[k];
        let forward = p.rotation * Vector3::new(0.0, 0.0, 1.0);
        case.times.push(gt.timestamps[k]);
        case.labels.push(label);
        case.poses.push(p);
        case.descriptors.push(vec![
            p.translation.x / 40.0 + rng.gen_range(-0.05..0.05),
            p.translation.z / 40.0 + rng.gen_range(-0.05..0.05),
            forward.x,
            forward.z,
            1.0 + rng.gen_range(-0.1..0.1),
        ]);
        k += step;
    }
    Some(case)
}

#[test]
fn kitti_00_fast_equals_literal() {
    let Some(case) = kitti_case(4, 3) else {
        return;
    };
    let matrix = case.matrix();
    let run = case.run().with_descriptors(
        "place",
        std::sync::Arc::new(matrix.clone()),
        (0..case.times.len()).collect(),
    );
    let options = {
        let mut o = EvaluateOptions::default();
        o.rules = Rule::parse_list("time,vpr,comb1,comb2").unwrap();
        o
    };
    let eval = evaluate_run(&run, &options, &NoProgress).unwrap();
    assert!(eval.submaps.len() >= 8, "{} submaps", eval.submaps.len());
    let joined_by_gt = eval.a_gt.iter().filter(|&&x| x).count() - eval.submaps.len();
    assert!(joined_by_gt > 0, "KITTI 00 revisits places across submaps");
    let matrices = literal_matrices(&case, Metric::Cosine, 10.0, 20.0);
    for (rule, r) in options.rules.iter().zip(&eval.results) {
        let literal = literal_curve_from(&matrices, rule);
        assert_equals_literal(&r.curve.points, r.auc, &literal, &rule.to_string());
    }
}

#[test]
fn kitti_00_through_the_command_line_with_per_submap_files() {
    let Some(case) = kitti_case(2, 11) else {
        return;
    };
    let poses = shared_data("kitti-00/poses.txt").unwrap();
    let dir = TestDir::new();
    // one TUM file per submap, as ORB-SLAM3's per-map writer would give
    let mut files: std::collections::BTreeMap<i64, String> = Default::default();
    for (k, &l) in case.labels.iter().enumerate() {
        files
            .entry(l)
            .or_default()
            .push_str(&format!("{} 0 0 0 0 0 0 1\n", case.times[k]));
    }
    for (l, text) in &files {
        write(
            &dir.path().join("maps"),
            &format!("KeyFrameTrajectory_{l}.txt"),
            text,
        );
    }
    let desc = dir.npy("place.npy", &case.descriptors);
    let maps = dir.path().join("maps");
    let evaluate = |json: &std::path::Path, more: &[&str]| {
        Cli::run("evaluate", &maps, &poses)
            .flag("--gt-format", "kitti")
            .method("place", &desc)
            .json(json)
            .args_from(more)
            .ok();
    };
    let json = dir.path().join("kitti.json");
    evaluate(&json, &[]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["frames"], case.times.len());
    assert_eq!(v["frames_without_gt"], 0);
    // Every screening gives the same bytes, and the timings say which kernel ran.
    let bytes = std::fs::read(&json).unwrap();
    for (screening, kernel) in [
        ("bf16", "bf16"),
        ("int8", "int8"),
        ("int16", "int16"),
        ("f32", "f32"),
        ("f64", "f64"),
    ] {
        let (other, timings) = (dir.path().join("other.json"), dir.path().join("t.json"));
        evaluate(
            &other,
            &["--screening", screening, "--timings", s(&timings)],
        );
        assert!(
            std::fs::read(&other).unwrap() == bytes,
            "--screening {screening}"
        );
        let t: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&timings).unwrap()).unwrap();
        let ran = t["screening"].as_str().unwrap();
        assert!(ran.starts_with(kernel), "{screening}: {t}");
        assert_eq!(t["screenings"][0]["kernel"], ran, "{t}");
        assert!(
            t["screenings"][0]["candidates"].as_u64().unwrap() >= 1,
            "{t}"
        );
    }
    let matrix = case.matrix();
    let run = case.run().with_descriptors(
        "place",
        std::sync::Arc::new(matrix.clone()),
        (0..case.times.len()).collect(),
    );
    let eval = evaluate_run(&run, &EvaluateOptions::default(), &NoProgress).unwrap();
    for (j, r) in v["results"].as_array().unwrap().iter().zip(&eval.results) {
        assert_eq!(j["rule"], r.rule.to_string());
        assert!((j["auc"].as_f64().unwrap() - r.auc).abs() < 1e-12);
    }
}
