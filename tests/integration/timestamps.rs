//! Timestamps are exact (SPEC, Inputs: "Timestamps are exact"): the same run written with
//! any clock offset, in seconds or as ORB-SLAM3's nanoseconds, gives byte-identical
//! results, equal to the literal implementation in exact time; a real estimate's repeated
//! stamps are skipped with one warning; image lists and clocks that do not fit the
//! trajectory are named with both ranges.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use submerge_core::descriptors::Metric;
use submerge_core::geometry::Pose;
use submerge_core::input::ground_truth::read_ground_truth;
use submerge_core::input::trajectory::read_multimap;
use submerge_core::rules::Rule;
use submerge_core::sweep::CurvePoint;
use submerge_core::timestamp::Nanos;

use crate::literal::{Case, assert_equals_literal, literal_curve};
use crate::util::{Cli, RunOnDisk, TestDir, shared_data, write, write_npy_f64};

/// Frame `k` of a grid run is at `k / 10` s after the clock's offset.
const STEP: Nanos = Nanos(100_000_000);

/// The rules compared: the paper's, and one whose `tau_time` (0.3 s) and
/// `f_time * tau_time` (0.6 s) lie on the 10 Hz grid.
const RULES: &str = "time,vpr,comb1,comb2,comb:0.3,2,2";

/// A run on a 10 Hz grid: the ground-truth pose of every step, the tracked steps with
/// their submap id, and a descriptor per tracked step.
struct GridRun {
    poses: Vec<Pose>,
    tracked: Vec<(usize, i64)>,
    descriptors: Vec<Vec<f64>>,
}

/// Laps of a 200 x 100 m rectangle at 1 m per step, facing the way of travel.
fn loop_poses(steps: usize) -> Vec<Pose> {
    let corners: [(f64, f64); 4] = [(0.0, 0.0), (200.0, 0.0), (200.0, 100.0), (0.0, 100.0)];
    let mut out = Vec::with_capacity(steps);
    let (mut side, mut along) = (0, 0.0);
    while out.len() < steps {
        let (a, b) = (corners[side], corners[(side + 1) % 4]);
        let length = (b.0 - a.0).hypot(b.1 - a.1);
        if along >= length {
            along -= length;
            side = (side + 1) % 4;
            continue;
        }
        let f = along / length;
        let yaw = (b.1 - a.1).atan2(b.0 - a.0);
        out.push(Pose {
            translation: Vector3::new(a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1), 0.0),
            rotation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        });
        along += 1.0;
    }
    out
}

/// `submaps` submaps over the steps of `poses`, cut by losses of 1 to 5 steps (gaps of 0.2
/// to 0.6 s, around comb2's 0.5 s), 19 steps (2 s: comb1's `tau_time`) or 49 (5 s: comb2's
/// `f_time * tau_time`); submap ids not in time order.
fn grid_run(poses: Vec<Pose>, submaps: usize, seed: u64) -> GridRun {
    let mut rng = StdRng::seed_from_u64(seed);
    let lost = [1, 2, 3, 4, 4, 5, 19, 49];
    let per = poses.len() / submaps;
    let (mut tracked, mut descriptors) = (Vec::new(), Vec::new());
    let mut k = 0;
    for j in 0..submaps {
        let id = ((j * 11) % submaps) as i64 * 3 - 20;
        let end = if j + 1 == submaps {
            poses.len()
        } else {
            (j + 1) * per
        };
        while k < end {
            let p = &poses[k];
            let heading = p.rotation * Vector3::x();
            descriptors.push(vec![
                p.translation.x / 40.0 + rng.gen_range(-0.05..0.05),
                p.translation.y / 40.0 + rng.gen_range(-0.05..0.05),
                heading.x,
                heading.y,
                1.0 + rng.gen_range(-0.1..0.1),
            ]);
            tracked.push((k, id));
            k += 1;
        }
        k += lost[rng.gen_range(0..lost.len())].min(per / 2);
    }
    GridRun {
        poses,
        tracked,
        descriptors,
    }
}

impl GridRun {
    fn case(&self) -> Case {
        Case {
            times: self.tracked.iter().map(|&(k, _)| time_of(k, 0)).collect(),
            labels: self.tracked.iter().map(|&(_, id)| id).collect(),
            poses: self.tracked.iter().map(|&(k, _)| self.poses[k]).collect(),
            descriptors: self.descriptors.clone(),
        }
    }
}

fn time_of(k: usize, offset_s: i64) -> Nanos {
    Nanos::from_seconds(offset_s) + Nanos(k as i64 * STEP.0)
}

/// How a variant writes its timestamps.
#[derive(Debug, Clone, Copy)]
enum Clock {
    /// A `tum-submap` file and TUM ground truth in seconds (`1300000000.1`).
    Seconds(i64),
    /// A folder of per-submap files in nanoseconds, with ORB-SLAM3's six decimals or
    /// without, and EuRoC ground truth; an absolute clock (offset above 0) starts
    /// [`EUROC_FRACTION`] after the offset's whole second, as a real one does.
    Nanoseconds(i64, bool),
}

/// The nanoseconds of frame `k` on a nanosecond clock with this offset (see [`Clock`]).
fn ns_time_of(k: usize, offset: i64) -> Nanos {
    let fraction = if offset > 0 {
        EUROC_FRACTION
    } else {
        Nanos::ZERO
    };
    time_of(k, offset) + fraction
}

/// The nanoseconds of V1_02's stamp `1.403715572212143183e+09` past its second.
const EUROC_FRACTION: Nanos = Nanos(212_143_183);

fn pose_text(p: &Pose) -> String {
    let (t, q) = (p.translation, p.rotation.quaternion());
    format!("{} {} {} {} {} {} {}", t.x, t.y, t.z, q.i, q.j, q.k, q.w)
}

fn seconds_text(k: usize, offset: i64) -> String {
    format!("{}.{}", offset + k as i64 / 10, k % 10)
}

/// Writes the run with `clock` into `dir`: (trajectory, ground truth).
fn write_run(dir: &Path, run: &GridRun, clock: Clock) -> (PathBuf, PathBuf) {
    match clock {
        Clock::Seconds(offset) => {
            let mut slam = String::new();
            for &(k, id) in &run.tracked {
                let pose = pose_text(&run.poses[k]);
                slam.push_str(&format!("{} {pose} {id}\n", seconds_text(k, offset)));
            }
            let gt: String = (0..run.poses.len())
                .map(|k| format!("{} {}\n", seconds_text(k, offset), pose_text(&run.poses[k])))
                .collect();
            (write(dir, "slam.txt", &slam), write(dir, "gt.txt", &gt))
        }
        Clock::Nanoseconds(offset, decimals) => {
            let ns = |k: usize| {
                let t = ns_time_of(k, offset).0;
                if decimals {
                    format!("{t}.000000")
                } else {
                    t.to_string()
                }
            };
            let mut files: BTreeMap<i64, String> = BTreeMap::new();
            for &(k, id) in &run.tracked {
                let line = format!("{} {}\n", ns(k), pose_text(&run.poses[k]));
                files.entry(id).or_default().push_str(&line);
            }
            for (id, text) in &files {
                write(&dir.join("maps"), &format!("f_map_{id}.txt"), text);
            }
            let mut gt = String::from("#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z\n");
            for (k, p) in run.poses.iter().enumerate() {
                let (t, q) = (p.translation, p.rotation.quaternion());
                gt.push_str(&format!(
                    "{},{},{},{},{},{},{},{}\n",
                    ns_time_of(k, offset).0,
                    t.x,
                    t.y,
                    t.z,
                    q.w,
                    q.i,
                    q.j,
                    q.k
                ));
            }
            (dir.join("maps"), write(dir, "gt.csv", &gt))
        }
    }
}

/// `evaluate --json` of the run written with `clock`: the JSON document.
fn evaluate_with(root: &Path, run: &GridRun, clock: Clock) -> serde_json::Value {
    let dir = root.join(format!("{clock:?}").replace(['(', ')', ',', ' '], "_"));
    let (slam, gt) = write_run(&dir, run, clock);
    let desc = write_npy_f64(&dir, "d.npy", &run.descriptors);
    let json = dir.join("e.json");
    Cli::run("evaluate", &slam, &gt)
        .method("d", &desc)
        .flag("--rules", RULES)
        .json(&json)
        .quiet()
        .ok();
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

/// The points of a JSON curve.
fn curve_points(result: &serde_json::Value) -> Vec<CurvePoint> {
    result["curve"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| CurvePoint {
            threshold: p["threshold"].as_f64().unwrap_or(f64::NEG_INFINITY),
            coverage: p["coverage"].as_f64().unwrap(),
            precision: p["precision"].as_f64().unwrap(),
        })
        .collect()
}

/// The run in every way of writing its clock gives byte-identical `results`, equal to the
/// literal implementation; every distinct gap is one threshold of the time rule.
fn same_results_whatever_the_clock(run: &GridRun, label: &str) {
    let root = TestDir::new();
    let clocks = [
        Clock::Seconds(0),
        Clock::Seconds(1000),
        Clock::Seconds(1_000_000),
        Clock::Seconds(1_300_000_000),
        Clock::Nanoseconds(0, false),
        Clock::Nanoseconds(1_300_000_000, false),
        Clock::Nanoseconds(1_403_715_572, true),
    ];
    let docs: Vec<serde_json::Value> = clocks
        .iter()
        .map(|&c| evaluate_with(root.path(), run, c))
        .collect();
    let first = docs[0]["results"].to_string();
    for (c, d) in clocks.iter().zip(&docs) {
        assert_eq!(d["frames"], run.tracked.len(), "{label} {c:?}");
        assert_eq!(d["results"].to_string(), first, "{label}: {c:?} differs");
    }
    let case = run.case();
    let rules = Rule::parse_list(RULES).unwrap();
    for (rule, result) in rules.iter().zip(docs[0]["results"].as_array().unwrap()) {
        let literal = literal_curve(&case, rule, Metric::Cosine, 10.0, 20.0);
        let points = curve_points(result);
        let auc = result["auc"].as_f64().unwrap();
        assert_equals_literal(&points, auc, &literal, &format!("{label} {rule}"));
        if *rule == Rule::Time {
            eprintln!(
                "{label}: time-rule AUC {auc:.4} over {} points",
                points.len()
            );
        }
    }
    let mut gaps: Vec<i128> = Vec::new();
    let m = crate::literal::literal_matrices(&case, Metric::Cosine, 10.0, 20.0);
    for (i, row) in m.s_time.iter().enumerate() {
        gaps.extend(
            row.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, g)| *g),
        );
    }
    gaps.sort_unstable();
    gaps.dedup();
    let time_points = docs[0]["results"][0]["curve"].as_array().unwrap().len();
    assert_eq!(
        time_points,
        gaps.len(),
        "{label}: one time threshold per distinct gap"
    );
}

#[test]
fn equal_gaps_are_equal_whatever_the_clock_offset_and_unit() {
    let run = grid_run(loop_poses(1500), 25, 3);
    same_results_whatever_the_clock(&run, "loop");
}

#[test]
fn kitti_00_on_a_10_hz_grid_is_exact_whatever_the_clock() {
    let Some(poses) = shared_data("kitti-00/poses.txt") else {
        return;
    };
    let (gt, _) = read_ground_truth(&poses, None, None).unwrap();
    let run = grid_run(gt.poses[..2400].to_vec(), 25, 15);
    same_results_whatever_the_clock(&run, "KITTI 00");
}

/// V1_02's estimate (807 lines, 4 repeating a timestamp) split into two submap files as
/// written, and the EuRoC ground truth: `None` without the shared data.
fn v102_folder(dir: &Path) -> Option<(PathBuf, PathBuf)> {
    let est = shared_data("euroc/V102_estimate_tum.txt")?;
    let gt = shared_data("euroc/V102_state_groundtruth.csv")?;
    let text = std::fs::read_to_string(est).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let (a, b) = lines.split_at(lines.len() / 2);
    let maps = dir.join("maps");
    write(&maps, "map_0.txt", &(a.join("\n") + "\n"));
    write(&maps, "map_1.txt", &(b.join("\n") + "\n"));
    Some((maps, gt))
}

#[test]
fn repeated_stamps_of_a_real_estimate_are_skipped_with_one_warning() {
    let dir = TestDir::new();
    let Some((maps, gt)) = v102_folder(dir.path()) else {
        return;
    };
    let t = read_multimap(&maps, None).unwrap();
    assert_eq!(t.frames.len(), 803);
    let r = t.repeated.as_ref().unwrap();
    assert_eq!((r.count, r.line), (4, 433 - 403));
    assert!(
        r.text
            .starts_with("1.403715572212143183e+09 1.170060000000000100e+00")
    );
    // The first row of the repeated stamp (line 432) is kept, read exactly.
    let kept = t
        .frames
        .iter()
        .find(|f| f.timestamp == Nanos(1_403_715_572_212_143_183))
        .unwrap();
    assert_eq!(kept.pose.translation.x, 1.16564);
    let warning = "4 rows repeat the timestamp of an earlier row and were skipped";
    let once = |stderr: &str| {
        assert_eq!(stderr.matches(warning).count(), 1, "{stderr}");
        assert!(stderr.contains("map_1.txt:30:"), "{stderr}");
    };
    let json = dir.join("e.json");
    let (_, e) = Cli::run("evaluate", &maps, &gt)
        .flag("--rules", "time")
        .json(&json)
        .quiet()
        .ok_with_stderr();
    once(&e);
    let out = dir.join("joined");
    let (_, e) = Cli::run("join", &maps, &gt)
        .flag("--rule", "time")
        .flag("--threshold", 1)
        .out(&out)
        .quiet()
        .ok_with_stderr();
    once(&e);
    let desc = dir.npy("d.npy", &vec![vec![1.0, 0.5]; 803]);
    let (_, e) = Cli::run("vpr-eval", &maps, &gt)
        .method("d", &desc)
        .ok_with_stderr();
    once(&e);
}

#[test]
fn repeated_stamps_in_a_folder_keep_the_smaller_submap_id() {
    let dir = TestDir::new();
    let maps = dir.path().join("maps");
    write(
        &maps,
        "f_map_5.txt",
        "1.0 5 0 0 0 0 0 1\n2.0 5 0 0 0 0 0 1\n",
    );
    write(&maps, "f_map_2.txt", "1.000000000 2 0 0 0 0 0 1\n");
    let t = read_multimap(&maps, None).unwrap();
    assert_eq!(t.frames.len(), 2);
    assert_eq!(
        (t.frames[0].submap, t.frames[0].pose.translation.x),
        (2, 2.0)
    );
    let r = t.repeated.unwrap();
    assert_eq!((r.count, r.text.as_str()), (1, "1.0 5 0 0 0 0 0 1"));
    assert!(r.path.ends_with("f_map_5.txt") && r.line == 1);
    assert!(
        r.warning()
            .contains("1 row repeats the timestamp of an earlier row and was skipped")
    );
}

/// A small grid run in seconds at 1.3e9 s, in a folder of its own, its descriptors `d`.
fn small_run() -> RunOnDisk {
    let dir = TestDir::new();
    let run = grid_run(loop_poses(600), 6, 1);
    let (slam, gt) = write_run(dir.path(), &run, Clock::Seconds(1_300_000_000));
    let desc = dir.npy("d.npy", &run.descriptors);
    RunOnDisk::of_files(dir.path(), slam, gt)
        .with_descriptor_file("d", desc)
        .keeping(dir)
}

#[test]
fn image_lists_of_another_clock_are_refused_and_partial_ones_warned_about() {
    let run = small_run();
    let json = run.join("never.json");
    let list = |name: &str, times: Vec<String>| run.write(name, &times.concat());
    let refused = |times: &Path, expected: &str| {
        run.command("evaluate")
            .path("--frame-times", times)
            .json(&json)
            .fails_with(expected, &json);
    };
    // KITTI-style times from 0: another clock.
    let kitti = list(
        "kitti_times.txt",
        (0..600).map(|k| seconds_text(k, 0) + "\n").collect(),
    );
    refused(
        &kitti,
        "kitti_times.txt: expected the timestamps of the run's images, found none within the \
         trajectory's time span (images 0 .. 59.9 s, trajectory 1300000000 .. ",
    );
    // Milliseconds: read as nanoseconds, 1300 s: refused as well.
    let ms = (0..600).map(|k| format!("{}\n", 1_300_000_000_000i64 + 100 * k as i64));
    refused(
        &list("ms.txt", ms.collect()),
        "images 1300 .. 1300.0000599 s",
    );
    // Only the first 100 images: a warning with both ranges, and the fraction of those.
    let part = (0..100).map(|k| seconds_text(k, 1_300_000_000) + "\n");
    let part = list("part.txt", part.collect());
    let (out, e) = run
        .command("evaluate")
        .path("--frame-times", &part)
        .ok_with_stderr();
    assert!(
        e.contains("part.txt: no image timestamp within 1 ms in this list for ")
            && e.contains("(images 1300000000 .. 1300000009.9 s, trajectory 1300000000 .. "),
        "{e}"
    );
    assert!(out.contains("tracked"), "{out}");
}

/// A grid run of `steps` steps in two submaps on a relative nanosecond clock, with ground
/// truth in seconds, in a folder of its own, its descriptors `d`.
fn relative_ns_run(steps: usize) -> RunOnDisk {
    let dir = TestDir::new();
    let run = grid_run(loop_poses(steps), 2, 2);
    let (maps, _) = write_run(dir.path(), &run, Clock::Nanoseconds(0, false));
    let (_, gt) = write_run(&dir.join("s"), &run, Clock::Seconds(0));
    let desc = dir.npy("d.npy", &run.descriptors);
    RunOnDisk::of_files(dir.path(), maps, gt)
        .with_descriptor_file("d", desc)
        .keeping(dir)
}

#[test]
fn nanoseconds_below_1e10_read_as_seconds_name_both_clocks() {
    // A relative nanosecond clock over less than 10 s stays below 1e10 and is read as
    // seconds. Under 4 s, one frame meets the ground truth: the message names both clocks
    // and the flag; from 4 s on, the stamps are beyond any clock in seconds.
    let run = relative_ns_run(38);
    let json = run.join("e.json");
    let evaluate = run.command("evaluate").json(&json);
    evaluate.fails_with(
        "maps: the run has 1 submap with ground truth: at least two",
        &json,
    );
    let e = evaluate.err_text();
    assert!(
        e.contains(
            "(1 of 36 frames have ground truth: trajectory 0 .. 3700000000 s, ground truth 0 .. 3.7 s"
        ) && e.contains("--slam-time-unit"),
        "{e}"
    );
    evaluate.clone().flag("--slam-time-unit", "ns").quiet().ok();
    // vpr-eval --slam takes the same flag; its time window must be a number of seconds.
    let vpr = run.command("vpr-eval").flag("--slam-time-unit", "ns");
    vpr.clone().flag("--exclude-window", 1).ok();
    let e = vpr.flag("--exclude-window", "NaN").err_text();
    assert!(
        e.contains("exclude window: expected a non-negative number of seconds, found NaN"),
        "{e}"
    );
    let run = relative_ns_run(98);
    let json = run.join("e.json");
    run.command("evaluate").json(&json).fails_with(
        "s is out of range (timestamps are limited to 4e9 s from 0); no timestamp exceeds 1e10, \
         so they are read as seconds: nanoseconds need --slam-time-unit ns",
        &json,
    );
}

#[test]
fn join_without_ground_truth_says_false_edges_are_unknown_and_writes_exact_stamps() {
    // ORB-SLAM3's nanosecond files, 1403715572.212143183 s and on: 19 digits, more than a
    // double holds, so only the integers give the stamps back exactly.
    let dir = TestDir::new();
    let run = grid_run(loop_poses(600), 6, 1);
    let (maps, _) = write_run(dir.path(), &run, Clock::Nanoseconds(1_403_715_572, true));
    let desc = dir.npy("d.npy", &run.descriptors);
    let out = dir.join("joined");
    let printed = Cli::new("join")
        .slam(&maps)
        .method("d", &desc)
        .flag("--rule", "comb1")
        .flag("--threshold", "0.05")
        .out(&out)
        .quiet()
        .ok();
    assert!(!printed.contains("false"), "{printed}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("join.json")).unwrap()).unwrap();
    for p in doc["tradeoff"].as_array().unwrap() {
        assert!(p["false_edges"].is_null(), "{p}");
    }
    let csv = std::fs::read_to_string(out.join("tradeoff.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.ends_with(',')), "{csv}");
    let svg = std::fs::read_to_string(out.join("joined_map.svg")).unwrap();
    assert!(svg.contains("no ground truth to check them"));
    // Every joined timestamp is a frame's nanoseconds in seconds, digit for digit.
    let expected: std::collections::HashSet<String> = run
        .tracked
        .iter()
        .map(|&(k, _)| {
            let ns = ns_time_of(k, 1_403_715_572).0;
            let frac = format!("{:09}", ns % 1_000_000_000);
            format!("{}.{}", ns / 1_000_000_000, frac.trim_end_matches('0'))
        })
        .collect();
    let mut stamps = 0;
    for k in 0..doc["components"].as_array().unwrap().len() {
        let text = std::fs::read_to_string(out.join(format!("joined_{k}.tum"))).unwrap();
        for line in text.lines().filter(|l| !l.starts_with('#')) {
            let t = line.split_whitespace().next().unwrap();
            assert!(expected.contains(t), "{t}");
            stamps += 1;
        }
    }
    assert_eq!(stamps, run.tracked.len());
}

#[test]
fn a_missing_file_is_named_once() {
    let dir = TestDir::new();
    let json = dir.join("e.json");
    let missing = dir.join("missing.txt");
    let evaluate = Cli::run("evaluate", &missing, &missing)
        .descriptors(["d=x.npy"])
        .json(&json);
    evaluate.fails_with("missing.txt: cannot read: No such file", &json);
    let e = evaluate.err_text();
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
}
