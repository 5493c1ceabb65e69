//! `join` on runs made with known transforms: every submap of a two-lap drive is the ground
//! truth seen through its own Sim(3), so the transforms joining must recover are known.

use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use submerge_core::descriptors::{DescriptorMatrix, Metric};
use submerge_core::geometry::Pose;
use submerge_core::join::{
    EdgeKind, JoinContext, JoinOptions, Joining, RelativePose, Sim3, join_at,
};
use submerge_core::progress::NoProgress;
use submerge_core::rules::Rule;
use submerge_core::run::LoadedRun;

use crate::util::{Cli, RunOnDisk, TestDir, python_imports, s, stderr};

/// A run with known submap transforms: `slam[f] = truth[j]^-1 (gt[f])` for frame `f` of
/// submap `j`.
struct Scenario {
    times: Vec<submerge_core::timestamp::Nanos>,
    labels: Vec<i64>,
    gt: Vec<Pose>,
    slam: Vec<Pose>,
    truth: Vec<Sim3>,
    descriptors: Vec<Vec<f64>>,
}

/// Two laps of a wavy closed loop at constant speed (about 590 m, 520 frames a lap, 2 Hz,
/// a little climb and descent), the second lap half a frame and 0.3 m to the side of the first; submaps of
/// `chunk` frames with 3 frames lost between them; place descriptors (random Fourier
/// features of position and heading, 4 m length scale).
fn scenario(seed: u64, chunk: usize) -> Scenario {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let per_lap = 520;
    let at = |theta: f64, side: f64| {
        let p = Vector3::new(
            100.0 * theta.cos() + 15.0 * (3.0 * theta).cos(),
            60.0 * theta.sin(),
            2.0 * (2.0 * theta).sin(),
        );
        let d = Vector3::new(
            -100.0 * theta.sin() - 45.0 * (3.0 * theta).sin(),
            60.0 * theta.cos(),
            4.0 * (2.0 * theta).cos(),
        );
        let yaw = d.y.atan2(d.x);
        let pitch = -(d.z / d.xy().norm()).atan();
        let normal = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
        Pose {
            translation: p + normal * side,
            rotation: UnitQuaternion::from_euler_angles(0.0, pitch, yaw),
        }
    };
    // Constant speed: the loop resampled to equal arc length (a dense table of theta).
    let dense = 20_000;
    let mut arc = vec![0.0];
    for i in 1..=dense {
        let (t0, t1) = ((i - 1) as f64, i as f64);
        let step = std::f64::consts::TAU / dense as f64;
        let d = (at(t1 * step, 0.0).translation - at(t0 * step, 0.0).translation).norm();
        arc.push(arc[i - 1] + d);
    }
    let length = arc[dense];
    let theta_at = |s: f64| {
        let i = arc.partition_point(|&a| a < s).clamp(1, dense);
        let f = (s - arc[i - 1]) / (arc[i] - arc[i - 1]);
        (i as f64 - 1.0 + f) * std::f64::consts::TAU / dense as f64
    };
    let mut gt = Vec::new();
    for lap in 0..2 {
        for k in 0..per_lap {
            let s = (k as f64 + 0.5 * lap as f64) * length / per_lap as f64;
            gt.push(at(theta_at(s), 0.3 * lap as f64));
        }
    }
    let dim = 256;
    let w: Vec<[f64; 4]> = (0..dim)
        .map(|_| std::array::from_fn(|_| rng.sample(StandardNormal)))
        .collect();
    let b: Vec<f64> = (0..dim)
        .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
        .collect();
    let (mut times, mut labels, mut gt_kept, mut slam, mut descriptors) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut truth = Vec::new();
    let mut k = 0;
    while k < gt.len() {
        let t = Sim3 {
            scale: rng.gen_range(-1.0f64..1.0).exp(),
            rotation: UnitQuaternion::from_euler_angles(
                rng.gen_range(-0.3..0.3),
                rng.gen_range(-0.3..0.3),
                rng.gen_range(-3.0..3.0),
            ),
            translation: Vector3::new(
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-5.0..5.0),
            ),
        };
        let inv = t.inverse();
        for (f, &g) in gt.iter().enumerate().take(k + chunk).skip(k) {
            times.push(submerge_core::timestamp::Nanos::from_millis(f as i64 * 500));
            labels.push(truth.len() as i64);
            gt_kept.push(g);
            slam.push(inv.apply_pose(&g));
            let (yaw, p) = (g.rotation.euler_angles().2, g.translation);
            let feature = [p.x / 4.0, p.y / 4.0, 2.0 * yaw.cos(), 2.0 * yaw.sin()];
            descriptors.push(
                (0..dim)
                    .map(|d| {
                        (w[d].iter().zip(&feature).map(|(a, x)| a * x).sum::<f64>() + b[d]).cos()
                    })
                    .collect(),
            );
        }
        truth.push(t);
        k += chunk + 3;
    }
    Scenario {
        times,
        labels,
        gt: gt_kept,
        slam,
        truth,
        descriptors,
    }
}

fn context(
    sc: &Scenario,
    matrix: &DescriptorMatrix,
    rule: &str,
    relative_pose: RelativePose,
) -> JoinContext {
    let rows = (0..sc.times.len()).collect();
    let input = LoadedRun::new(sc.times.clone(), sc.labels.clone(), sc.slam.clone())
        .with_gt(sc.gt.clone())
        .with_descriptors("d", std::sync::Arc::new(matrix.clone()), rows);
    let mut options = JoinOptions::new(Rule::parse_list(rule).unwrap()[0]);
    options.metric = Metric::Cosine;
    options.relative_pose = relative_pose;
    JoinContext::new(input, options, &NoProgress).unwrap()
}

/// The true transform from submap `b`'s frame into submap `a`'s.
fn true_relative(sc: &Scenario, a: usize, b: usize) -> Sim3 {
    sc.truth[a].inverse().compose(&sc.truth[b])
}

/// Scale ratio, rotation angle (rad), and translation error relative to the route's size.
fn errors(est: &Sim3, truth: &Sim3, size: f64) -> (f64, f64, f64) {
    (
        (est.scale / truth.scale - 1.0).abs(),
        est.rotation.angle_to(&truth.rotation),
        (est.translation - truth.translation).norm() / size,
    )
}

fn largest_ate(j: &Joining) -> f64 {
    j.components[0].ate.unwrap().rmse
}

#[test]
fn ground_truth_relative_poses_recover_the_true_transforms() {
    let sc = scenario(1, 120);
    let matrix = DescriptorMatrix::from_rows_f64(&sc.descriptors).unwrap();
    for (rule, tau) in [("vpr", 0.1), ("time", 5.0), ("comb1", 0.1)] {
        let ctx = context(&sc, &matrix, rule, RelativePose::GroundTruth);
        let j = join_at(&ctx, tau);
        assert!(!j.edges.is_empty(), "{rule}");
        if rule != "time" {
            assert!(
                j.components.len() < sc.truth.len() / 2,
                "{rule}: {}",
                j.components.len()
            );
        }
        for e in &j.edges {
            let truth = true_relative(&sc, e.edge.a, e.edge.b);
            let (ds, dr, dt) = errors(&e.transform, &truth, 1.0 + truth.translation.norm());
            assert!(
                ds < 1e-9 && dr < 1e-9 && dt < 1e-9,
                "{rule} {e:?}: {ds} {dr} {dt}"
            );
            assert_eq!(e.relative_pose, RelativePose::GroundTruth);
            assert_eq!(e.gt_adjacent, Some(true));
        }
        for c in &j.components {
            let root = c.submaps[0];
            for (&s_j, t) in c.submaps.iter().zip(&c.transforms) {
                let truth = true_relative(&sc, root, s_j);
                let (ds, dr, dt) = errors(t, &truth, 1.0 + truth.translation.norm());
                assert!(ds < 1e-9 && dr < 1e-9 && dt < 1e-9, "{rule} submap {s_j}");
            }
            if let Some(ate) = c.ate.map(|a| a.rmse) {
                assert!(ate < 1e-6, "{rule}: ATE {ate}");
            }
        }
        assert!(j.unjoined_ate_rmse.unwrap() < 1e-6);
        assert!(j.joined_ate_rmse.unwrap() < 1e-6);
    }
}

#[test]
fn a_submap_too_small_to_align_falls_back_to_the_same_place_assumption() {
    let mut sc = scenario(9, 120);
    // The last two frames of submap 0 become a submap of their own, which no Sim(3) can
    // align to the ground truth.
    let tiny = sc.labels.iter().rposition(|&l| l == 0).unwrap();
    sc.labels[tiny - 1] = 100;
    sc.labels[tiny] = 100;
    let matrix = DescriptorMatrix::from_rows_f64(&sc.descriptors).unwrap();
    let ctx = context(&sc, &matrix, "time", RelativePose::GroundTruth);
    let j = join_at(&ctx, 1.0);
    let m = ctx.submaps.len() - 1;
    assert_eq!(ctx.submaps.ids[m], 100);
    assert!(ctx.alignments[m].is_none() && ctx.alignments[0].is_some());
    assert_eq!(
        j.edges.len(),
        1,
        "only submap 0 and its tail are 0.5 s apart"
    );
    let e = &j.edges[0];
    assert_eq!((e.edge.a, e.edge.b), (0, m));
    assert_eq!(e.relative_pose, RelativePose::SamePlace);
    assert_eq!(e.method.name(), "constant-velocity");
    // Both parts share one frame, so the bridge over one frame (1 m) is nearly the identity
    // (the loop's curvature changes, so not exactly).
    let (ds, dr, dt) = errors(&e.transform, &Sim3::identity(), 1.0);
    assert!(ds < 0.02 && dr < 0.02 && dt < 0.2, "{e:?}");
}

#[test]
fn relabelling_submaps_changes_nothing() {
    let sc = scenario(10, 100);
    let matrix = DescriptorMatrix::from_rows_f64(&sc.descriptors).unwrap();
    let mut relabelled = scenario(10, 100);
    // Ids reversed and spread out: the submaps' order (and so every component's reference
    // submap) changes, the joined map must not.
    relabelled.labels = sc.labels.iter().map(|&l| 1000 - 7 * l).collect();
    for rule in ["vpr", "comb1", "time"] {
        let tau = if rule == "time" { 5.0 } else { 0.1 };
        let a = join_at(&context(&sc, &matrix, rule, RelativePose::SamePlace), tau);
        let b = join_at(
            &context(&relabelled, &matrix, rule, RelativePose::SamePlace),
            tau,
        );
        assert_eq!(a.components.len(), b.components.len(), "{rule}");
        assert_eq!(a.edges.len(), b.edges.len(), "{rule}");
        for (x, y) in a.components.iter().zip(&b.components) {
            assert_eq!(x.frames, y.frames, "{rule}");
            match (x.ate.map(|a| a.rmse), y.ate.map(|a| a.rmse)) {
                (Some(p), Some(q)) => {
                    assert!((p - q).abs() < 1e-9 * (1.0 + p), "{rule}: {p} {q}")
                }
                (p, q) => assert_eq!(p.is_none(), q.is_none()),
            }
        }
        let (p, q) = (a.joined_ate_rmse.unwrap(), b.joined_ate_rmse.unwrap());
        assert!((p - q).abs() < 1e-9 * (1.0 + p), "{rule}: {p} {q}");
    }
}

#[test]
fn the_same_place_assumption_comes_close() {
    let sc = scenario(2, 120);
    let matrix = DescriptorMatrix::from_rows_f64(&sc.descriptors).unwrap();
    // VPR edges from matched frames half a metre apart; time edges bridged over 2 s.
    for (rule, tau, max_ate) in [("vpr", 0.1, 3.0), ("time", 5.0, 3.0), ("comb1", 0.1, 3.0)] {
        let ctx = context(&sc, &matrix, rule, RelativePose::SamePlace);
        let j = join_at(&ctx, tau);
        for e in &j.edges {
            let truth = true_relative(&sc, e.edge.a, e.edge.b);
            let (ds, dr, _) = errors(&e.transform, &truth, 1.0);
            assert!(
                ds < 0.05 && dr < 0.05,
                "{rule} {e:?}: scale {ds}, rotation {dr}"
            );
            match e.edge.kind {
                EdgeKind::Vpr => assert!(e.pairs > 3 && e.inliers > 3, "{e:?}"),
                EdgeKind::Time => assert_eq!(e.method.name(), "constant-velocity"),
            }
        }
        let ate = largest_ate(&j);
        assert!(ate < max_ate, "{rule}: ATE {ate}");
        assert!(j.components[0].submaps.len() > 2, "{rule}");
        eprintln!(
            "{rule} same place: {} edges, largest ATE {ate:.3} m, unjoined {:.2e}",
            j.edges.len(),
            j.unjoined_ate_rmse.unwrap()
        );
    }
}

#[test]
fn a_planted_false_edge_shows_in_the_ate() {
    let mut sc = scenario(3, 120);
    // Submap 0 (lap one, near theta = 0.6) gets the descriptor of a frame of a second-lap
    // submap across the loop: the most confident edge, and a false one.
    let far = sc.labels.iter().position(|&l| l == 6).unwrap() + 60;
    assert!((sc.gt[far].translation - sc.gt[60].translation).norm() > 100.0);
    sc.descriptors[60] = sc.descriptors[far].clone();
    let clean = scenario(3, 120);
    let planted = DescriptorMatrix::from_rows_f64(&sc.descriptors).unwrap();
    let honest = DescriptorMatrix::from_rows_f64(&clean.descriptors).unwrap();
    let with = join_at(&context(&sc, &planted, "vpr", RelativePose::SamePlace), 0.1);
    let without = join_at(
        &context(&clean, &honest, "vpr", RelativePose::SamePlace),
        0.1,
    );
    let first = &with.edges[0];
    assert_eq!(
        (first.edge.a, first.edge.b, first.frame_a, first.frame_b),
        (0, 6, 60, far)
    );
    assert_eq!(first.gt_adjacent, Some(false));
    assert!(without.edges.iter().all(|e| e.gt_adjacent == Some(true)));
    let (bad, good) = (
        with.joined_ate_rmse.unwrap(),
        without.joined_ate_rmse.unwrap(),
    );
    assert!(
        bad > 10.0 * good && bad > 5.0,
        "ATE {bad} with the false edge, {good} without"
    );
    // The ground-truth relative pose of the planted pair is still the truth: an upper bound
    // that no false edge can spoil.
    let gt = join_at(
        &context(&sc, &planted, "vpr", RelativePose::GroundTruth),
        0.1,
    );
    assert!(gt.joined_ate_rmse.unwrap() < 1e-6);
}

/// The scenario written to a temporary folder of its own: `slam.txt`, `gt.txt` and its
/// descriptors as `place` (`desc.npy`).
fn write_scenario(sc: &Scenario) -> RunOnDisk {
    let line = |t: submerge_core::timestamp::Nanos, p: &Pose| {
        let q = p.rotation.quaternion();
        let v = p.translation;
        format!(
            "{t} {} {} {} {} {} {} {}",
            v.x, v.y, v.z, q.i, q.j, q.k, q.w
        )
    };
    let mut slam = String::new();
    let mut gt = String::new();
    for f in 0..sc.times.len() {
        slam.push_str(&format!(
            "{} {}\n",
            line(sc.times[f], &sc.slam[f]),
            sc.labels[f]
        ));
        gt.push_str(&format!("{}\n", line(sc.times[f], &sc.gt[f])));
    }
    let run = TestDir::new().into_run(&slam, &gt);
    let d = run.npy("desc.npy", &sc.descriptors);
    run.with_descriptor_file("place", d)
}

#[test]
fn the_command_writes_what_the_spec_names_and_agrees_with_evo() {
    let sc = scenario(4, 150);
    let run = write_scenario(&sc);
    let out = run.join("joined");
    let stdout = run
        .command("join")
        .flag("--rule", "comb1")
        .flag("--threshold", "0.1")
        .out(&out)
        .json(&run.join("j.json"))
        .quiet()
        .ok();
    assert!(stdout.contains("largest component"), "{stdout}");
    let text = std::fs::read_to_string(out.join("join.json")).unwrap();
    assert_eq!(text, std::fs::read_to_string(run.join("j.json")).unwrap());
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["rule"], "comb1");
    assert_eq!(doc["threshold"], 0.1);
    let components = doc["components"].as_array().unwrap();
    let frames: u64 = components
        .iter()
        .map(|c| c["frames"].as_u64().unwrap())
        .sum();
    assert_eq!(frames as usize, sc.times.len());
    assert!(doc["largest_component_fraction"].as_f64().unwrap() > 0.5);
    assert!(doc["unjoined_ate_rmse"].as_f64().unwrap() < 1e-6);
    for e in doc["edges"].as_array().unwrap() {
        for key in ["a", "b", "kind", "frame_a", "frame_b", "gt_adjacent"] {
            assert!(e.get(key).is_some(), "{key} missing in {e}");
        }
    }
    for f in [
        "joined_map.svg",
        "joined_map.png",
        "tradeoff.svg",
        "tradeoff.png",
        "tradeoff.csv",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    for (k, c) in components.iter().enumerate() {
        let name = c["trajectory"].as_str().unwrap();
        assert_eq!(name, format!("joined_{k}.tum"));
        let lines = std::fs::read_to_string(out.join(name)).unwrap();
        assert_eq!(
            lines.lines().filter(|l| !l.starts_with('#')).count() as u64,
            c["frames"].as_u64().unwrap()
        );
    }
    // evo's ATE of the largest component (`oracle`: a skip without evo, a failure under
    // SUBMERGE_REQUIRE_ORACLES).
    let largest = out.join("joined_0.tum");
    let args = ["tum", s(&run.gt), s(&largest), "-as"];
    // The console script, else its entry point (pip may put scripts off the PATH); 127 is
    // a wrapper's "not found" (a pyenv shim of a version without evo).
    let evo = match std::process::Command::new("evo_ape").args(args).output() {
        Ok(o) if o.status.code() != Some(127) => Some(o),
        _ => python_imports(
            "evo.cli.entry_points",
            "and evo_ape is not on the PATH: pip install evo",
        )
        .then(|| {
            std::process::Command::new("python3")
                .args([
                    "-c",
                    "import sys; from evo.cli.entry_points import ape; \
                     sys.argv = ['evo_ape'] + sys.argv[1:]; ape()",
                ])
                .args(args)
                .output()
                .unwrap()
        }),
    };
    let Some(o) = evo else {
        return;
    };
    assert!(o.status.success(), "evo_ape failed: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let rmse: f64 = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("rmse"))
        .expect("evo prints the rmse")
        .trim()
        .parse()
        .unwrap();
    let ours = components[0]["ate_rmse"].as_f64().unwrap();
    assert!(
        // (evo prints six decimals.)
        (rmse - ours).abs() <= 1e-6,
        "evo {rmse}, submerge {ours}"
    );
}

#[test]
fn components_equal_the_reachability_of_evaluate() {
    let sc = scenario(5, 90);
    let run = write_scenario(&sc);
    let json = run.join("e.json");
    run.command("evaluate")
        .flag("--rules", "time,vpr,comb1,comb2")
        .json(&json)
        .quiet()
        .ok();
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let weights: Vec<f64> = eval["submap_frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    let ids: Vec<i64> = eval["submap_ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_i64().unwrap())
        .collect();
    let n: f64 = weights.iter().sum();
    let within: f64 = weights.iter().map(|w| w * w).sum();
    for result in eval["results"].as_array().unwrap() {
        let rule = result["rule"].as_str().unwrap();
        let curve = result["curve"].as_array().unwrap();
        for point in curve.iter().step_by(3) {
            let Some(t) = point["threshold"].as_f64() else {
                continue;
            };
            // Just above the point's threshold the rule's state is that point's (serde_json
            // parses floats exactly with its float_roundtrip feature; a time threshold is
            // taken to the nanosecond, so just above is one more nanosecond).
            let tau = Rule::parse_list(rule).unwrap()[0].just_above(t);
            let out = run.join(format!("j-{rule}-{t}"));
            run.command("join")
                .flag("--rule", rule)
                .flag("--threshold", tau)
                .flag("--tradeoff-points", 0)
                .out(&out)
                .quiet()
                .ok();
            let doc: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("join.json")).unwrap())
                    .unwrap();
            let mut covered = 0.0;
            for c in doc["components"].as_array().unwrap() {
                let w: Vec<f64> = c["submaps"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|id| weights[ids.iter().position(|x| *x == id.as_i64().unwrap()).unwrap()])
                    .collect();
                let total: f64 = w.iter().sum();
                covered += total * total - w.iter().map(|x| x * x).sum::<f64>();
            }
            let coverage = covered / (n * n - within);
            let expected = point["coverage"].as_f64().unwrap();
            assert!(
                (coverage - expected).abs() < 1e-12,
                "{rule} at {t}: {coverage} vs {expected}"
            );
        }
    }
}

#[test]
fn bad_join_input_gets_one_line_and_no_output() {
    let sc = scenario(6, 150);
    let run = write_scenario(&sc);
    let desc = run.specs().remove(0);
    let out = run.join("out");
    let mut bad = sc.descriptors.clone();
    bad[77][3] = f64::NAN;
    let nan = format!("nan={}", s(&run.npy("nan.npy", &bad)));
    let rows = &sc.descriptors[..sc.descriptors.len() - 1];
    let short = format!("short={}", s(&run.npy("short.npy", rows)));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "--rule",
                "nope",
                "--threshold",
                "0.1",
                "--descriptors",
                &desc,
            ],
            "nope",
        ),
        (
            vec![
                "--rule",
                "vpr,time",
                "--threshold",
                "0.1",
                "--descriptors",
                &desc,
            ],
            "one rule",
        ),
        (
            vec!["--rule", "vpr", "--threshold", "0.1"],
            "needs descriptors",
        ),
        (
            vec![
                "--rule",
                "vpr",
                "--threshold",
                "NaN",
                "--descriptors",
                &desc,
            ],
            "finite",
        ),
        (
            vec![
                "--rule",
                "vpr",
                "--threshold",
                "0.1",
                "--descriptors",
                "x=/nonexistent.npy",
            ],
            "nonexistent",
        ),
        (
            vec!["--rule", "vpr", "--threshold", "0.1", "--descriptors", &nan],
            "row 77, column 3: expected finite",
        ),
        (
            vec![
                "--rule",
                "vpr",
                "--threshold",
                "0.1",
                "--descriptors",
                &short,
            ],
            "rows",
        ),
    ];
    for (extra, expected) in cases {
        Cli::run("join", &run.slam, &run.gt)
            .out(&out)
            .quiet()
            .args_from(extra)
            .fails_with(expected, &out);
    }
    let e = Cli::new("join")
        .slam(&run.slam)
        .descriptors(run.specs())
        .flag("--rule", "vpr")
        .flag("--threshold", "0.1")
        .flag("--relative-pose", "gt")
        .out(&out)
        .quiet()
        .err_text();
    assert!(e.contains("needs the ground truth"), "{e}");
    assert!(!out.exists());
}

#[test]
fn without_ground_truth_and_with_one_submap() {
    let sc = scenario(7, 2000);
    let run = write_scenario(&sc);
    let out = run.join("one");
    Cli::new("join")
        .slam(&run.slam)
        .descriptors(run.specs())
        .flag("--rule", "vpr")
        .flag("--threshold", "0.1")
        .out(&out)
        .quiet()
        .ok();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("join.json")).unwrap()).unwrap();
    assert_eq!(doc["components"].as_array().unwrap().len(), 1);
    assert_eq!(doc["largest_component_fraction"], 1.0);
    assert!(doc["edges"].as_array().unwrap().is_empty());
    assert!(doc["unjoined_ate_rmse"].is_null());
    assert!(doc["components"][0]["ate_rmse"].is_null());
    // The joined trajectory of one submap is that submap.
    let joined = std::fs::read_to_string(out.join("joined_0.tum")).unwrap();
    let first = joined.lines().find(|l| !l.starts_with('#')).unwrap();
    let slam_text = std::fs::read_to_string(&run.slam).unwrap();
    let slam_first = slam_text.lines().next().unwrap();
    let numbers =
        |l: &str| -> Vec<f64> { l.split_whitespace().map(|x| x.parse().unwrap()).collect() };
    let (got, want) = (numbers(first), numbers(slam_first));
    for k in 0..8 {
        // (The quaternion is normalised on reading.)
        assert!((got[k] - want[k]).abs() < 1e-12, "{first} vs {slam_first}");
    }
}

#[test]
fn join_outputs_are_byte_identical_across_threads_and_stale_files_go() {
    let sc = scenario(8, 80);
    let on_disk = write_scenario(&sc);
    let run = |threads: &str, out: &Path, tau: &str| {
        on_disk
            .fill(Cli::new("--threads").arg(threads).arg("join"))
            .flag("--rule", "comb2")
            .flag("--threshold", tau)
            .out(out)
            .quiet()
            .ok();
    };
    let (a, b) = (on_disk.join("a"), on_disk.join("b"));
    run("1", &a, "0.001");
    run("2", &b, "0.001");
    let names: Vec<_> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(names.len() > 5);
    for name in names {
        assert_eq!(
            std::fs::read(a.join(&name)).unwrap(),
            std::fs::read(b.join(&name)).unwrap(),
            "{name:?}"
        );
    }
    // A later run with fewer components removes the extra trajectories.
    let before = std::fs::read_dir(&a).unwrap().count();
    run("2", &a, "0.9");
    let after = std::fs::read_dir(&a).unwrap().count();
    assert!(after < before, "{before} -> {after}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("join.json")).unwrap()).unwrap();
    let k = doc["components"].as_array().unwrap().len();
    assert!(!a.join(format!("joined_{k}.tum")).exists());
}

#[test]
fn matched_pairs_with_blank_frames_equal_the_dense_rule() {
    use submerge_core::distances::Screening;
    use submerge_core::join::{best_partners, matched_pairs};
    use submerge_core::submaps::Submaps;
    // Two submaps across tiles with blank frames (all-zero descriptors): their cosine
    // distance to every frame is 1, so they match exactly when the threshold exceeds 1.
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (wi, wj) = (300, 280);
    let n = wi + wj;
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            if rng.gen_bool(0.1) {
                vec![0.0; 24]
            } else {
                (0..24).map(|_| rng.gen_range(-1.0..1.0)).collect()
            }
        })
        .collect();
    let zero = |v: &[f64]| v.iter().all(|&x| x == 0.0);
    let dense = |a: &[f64], b: &[f64]| {
        if zero(a) || zero(b) {
            1.0
        } else {
            Metric::Cosine.distance(a, b)
        }
    };
    let times: Vec<submerge_core::timestamp::Nanos> = (0..n)
        .map(|k| submerge_core::timestamp::Nanos::from_seconds(k as i64))
        .collect();
    let labels: Vec<i64> = (0..n).map(|k| i64::from(k >= wi)).collect();
    let submaps = Submaps::new(&times, &labels);
    let matrix = DescriptorMatrix::from_rows_f64(&rows).unwrap();
    let order: Vec<usize> = (0..n).collect();
    let screenings = [
        Screening::Auto,
        Screening::Bf16,
        Screening::F32,
        Screening::F64,
        Screening::Int8,
        Screening::Int16,
    ];
    let cases = screenings
        .iter()
        .flat_map(|&s| [0.8, 1.0, 1.0 + 1e-9, 1.3].map(|t| (s, t)));
    for (screening, threshold) in cases {
        let how = (Metric::Cosine, screening);
        let fast = matched_pairs(&matrix, &order, &submaps, (0, 1), how, threshold);
        let mut slow: Vec<(usize, usize, f64)> = Vec::new();
        for &a in submaps.frames_of(0) {
            for &b in submaps.frames_of(1) {
                let d = dense(&rows[a], &rows[b]);
                if d < threshold {
                    slow.push((a, b, d));
                }
            }
        }
        slow.sort_by(|x, y| x.2.total_cmp(&y.2).then(x.0.cmp(&y.0)).then(x.1.cmp(&y.1)));
        assert_eq!(fast.len(), slow.len(), "{threshold}");
        for (f, l) in fast.iter().zip(&slow) {
            assert_eq!((f.0, f.1), (l.0, l.1), "{threshold}");
            assert!((f.2 - l.2).abs() < 1e-12, "{threshold}");
        }
        let blank_matches = fast.iter().filter(|m| zero(&rows[m.0]) || zero(&rows[m.1]));
        assert_eq!(blank_matches.count() > 0, threshold > 1.0, "{threshold}");
        let best = best_partners(&matrix, &order, &submaps, (0, 1), how, threshold);
        assert!(best.iter().all(|m| m.2.is_finite() && m.2 < threshold));
    }
}
