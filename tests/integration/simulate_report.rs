//! The simulator's outputs read back through `evaluate`, and the report's numbers against
//! `evaluate --json` on the same data.

use std::path::Path;

use submerge_core::evaluate::{EvaluateOptions, evaluate_files};
use submerge_core::input::trajectory::read_multimap;
use submerge_core::progress::NoProgress;
use submerge_core::run::RunFiles;
use submerge_core::simulate::write::write_dataset;
use submerge_core::simulate::{SimulationConfig, simulate_campus};
use submerge_report::experiments::read_experiments;

use crate::util::{
    Cli, TestDir, run_err, run_ok, run_ok_with_stderr, s, shared_data, stderr, write,
};

fn small_config(seed: u64) -> SimulationConfig {
    let mut config = SimulationConfig::default();
    config.sessions = 2;
    config.seed = seed;
    config.fps = 2.0;
    config.minutes = (15.0, 20.0);
    config
}

#[test]
fn simulated_sessions_read_back_with_what_was_generated() {
    let dir = TestDir::new();
    let sessions = simulate_campus(&small_config(3));
    let truths = write_dataset(dir.path(), &sessions).unwrap();
    assert_eq!(truths.len(), 2);
    let experiments = read_experiments(&dir.path().join("experiments.toml")).unwrap();
    assert_eq!(experiments.datasets.len(), 2);
    for (d, truth) in experiments.datasets.iter().zip(&truths) {
        assert_eq!(d.name, truth.name);
        assert_eq!(d.files.descriptors.len(), 3);
        let fe = evaluate_files(&d.files, &experiments.options, &NoProgress).unwrap();
        assert_eq!(fe.evaluation.submaps.len(), truth.submaps, "{}", d.name);
        assert_eq!(fe.run.frames_total, truth.tracked_frames);
        assert_eq!(fe.run.frames_without_gt, 0);
        assert_eq!(fe.run.tracked_fraction, Some(truth.tracked_fraction));
        assert!(
            truth.submaps >= 2,
            "tracking losses split the run: {}",
            truth.submaps
        );
        assert!(truth.tracked_fraction > 0.5 && truth.tracked_fraction < 1.0);
        assert_eq!(fe.evaluation.results.len(), 1 + 3 * 3);
        // each submap starts at the origin of its own frame (as ORB-SLAM3 starts a map)
        let traj = read_multimap(&d.files.slam, None).unwrap();
        let mut seen = std::collections::BTreeSet::new();
        for f in &traj.frames {
            if seen.insert(f.submap) {
                assert!(f.pose.translation.norm() < 1e-6);
                assert!(f.pose.rotation.angle() < 1e-6);
            }
        }
    }
}

#[test]
fn simulation_is_deterministic_and_seeded() {
    let a = TestDir::new();
    let b = TestDir::new();
    let c = TestDir::new();
    write_dataset(a.path(), &simulate_campus(&small_config(9))).unwrap();
    write_dataset(b.path(), &simulate_campus(&small_config(9))).unwrap();
    write_dataset(c.path(), &simulate_campus(&small_config(10))).unwrap();
    for rel in [
        "experiments.toml",
        "session-1/slam.txt",
        "session-2/gt.txt",
        "session-2/descriptors/sim-weak.npy",
    ] {
        let read = |p: &Path| std::fs::read(p.join(rel)).unwrap();
        assert_eq!(read(a.path()), read(b.path()), "{rel}");
        if rel != "experiments.toml" {
            assert_ne!(read(a.path()), read(c.path()), "{rel}");
        }
    }
}

#[test]
fn method_quality_orders_the_vpr_rule() {
    // the strong method must beat the weak one on average over sessions
    let dir = TestDir::new();
    crate::util::simulated(dir.path(), 3, 4, 1.0, (30.0, 40.0));
    let experiments = read_experiments(&dir.path().join("experiments.toml")).unwrap();
    let (mut strong, mut weak) = (0.0, 0.0);
    for d in &experiments.datasets {
        let fe = evaluate_files(&d.files, &experiments.options, &NoProgress).unwrap();
        for r in &fe.evaluation.results {
            if r.rule.to_string() == "vpr" {
                match r.descriptor.as_deref() {
                    Some("sim-strong") => strong += r.auc,
                    Some("sim-weak") => weak += r.auc,
                    _ => {}
                }
            }
        }
    }
    assert!(strong > weak, "strong {strong} vs weak {weak}");
}

#[test]
fn report_numbers_equal_evaluate_json() {
    let dir = TestDir::new();
    let data = dir.path().join("data");
    write_dataset(&data, &simulate_campus(&small_config(5))).unwrap();
    let out = dir.path().join("report");
    let stdout = run_ok(&[
        "report",
        "--config",
        s(&data.join("experiments.toml")),
        "--out",
        s(&out),
    ]);
    assert!(
        stdout.contains("| rule | descriptor | session-1 | session-2 | mean | worst |"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["datasets"],
        serde_json::json!(["session-1", "session-2"])
    );
    let table = summary["table"].as_array().unwrap();
    assert_eq!(table.len(), 10);
    for name in ["session-1", "session-2"] {
        let session = data.join(name);
        let json = dir.path().join(format!("{name}.json"));
        // in the order of experiments.toml, as the report keeps it
        let specs = ["sim-strong", "sim-medium", "sim-weak"]
            .map(|m| format!("{m}={}", s(&session.join(format!("descriptors/{m}.npy")))));
        Cli::session("evaluate", &session)
            .json(&json)
            .descriptors(specs)
            .ok();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        for r in v["results"].as_array().unwrap() {
            let row = table
                .iter()
                .find(|t| t["rule"] == r["rule"] && t["descriptor"] == r["descriptor"])
                .unwrap();
            assert_eq!(row["auc"][name], r["auc"], "{name} {}", r["rule"]);
        }
        // the per-dataset results equal evaluate's (which had no --frame-times)
        let mut rep: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("results/{name}.json"))).unwrap(),
        )
        .unwrap();
        assert!(rep["tracked_fraction"].as_f64().unwrap() > 0.5);
        rep["tracked_fraction"] = serde_json::Value::Null;
        assert_eq!(rep["results"], v["results"]);
    }
    for row in table {
        let values: Vec<f64> = row["auc"]
            .as_object()
            .unwrap()
            .values()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        assert!((row["mean"].as_f64().unwrap() - mean).abs() < 1e-15);
        let worst = values.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(row["worst"].as_f64().unwrap(), worst);
    }
    // the same table in Markdown and CSV, the figures, one self-contained page
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("**"), "best values marked");
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "measure,rule,descriptor,session-1,session-2,mean,worst"
    );
    // AUC, C@100P, and the transfer's coverage and precision of ten rows each
    assert_eq!(csv.lines().count(), 1 + 4 * 10);
    for row in table {
        let (rule, descriptor) = (row["rule"].as_str().unwrap(), row["descriptor"].as_str());
        let line = format!("auc,{rule},{},", descriptor.unwrap_or(""));
        let auc = csv.lines().find(|l| l.starts_with(&line)).unwrap();
        let last: f64 = auc.rsplit(',').next().unwrap().parse().unwrap();
        assert_eq!(last, row["worst"].as_f64().unwrap(), "{auc}");
    }
    for f in [
        "curves_session-1",
        "trajectory_session-2",
        "matrices_session-1",
        "runs",
    ] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("figures/{f}.{ext}"));
            assert!(
                std::fs::metadata(&p).unwrap().len() > 1000,
                "{}",
                p.display()
            );
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("id=\"curves_session-2\""));
    let without_ns = html.replace("http://www.w3.org/2000/svg", "");
    assert!(
        !without_ns.contains("http://") && !without_ns.contains("https://"),
        "no external requests"
    );
    assert!(!html.contains("src=\""), "nothing loaded from elsewhere");
    // a second report of the same data gives the same summary bytes
    let again = dir.path().join("again");
    run_ok(&[
        "report",
        "--config",
        s(&data.join("experiments.toml")),
        "--out",
        s(&again),
    ]);
    assert_eq!(
        std::fs::read(out.join("summary.json")).unwrap(),
        std::fs::read(again.join("summary.json")).unwrap()
    );
}

#[test]
fn experiments_file_errors() {
    let dir = TestDir::new();
    let p = dir.write("e.toml", "rules = [\"time\"]\nbogus = 3\n");
    let out = run_err(&[
        "report",
        "--config",
        s(&p),
        "--out",
        s(&dir.path().join("o")),
    ]);
    let e = stderr(&out);
    assert!(e.contains("e.toml:2:") && e.contains("bogus"), "{e}");
    let p = dir.write("f.toml", "rules = [\"time\"]\n");
    let e = stderr(&run_err(&["report", "--config", s(&p)]));
    assert!(e.contains("expected at least one [[dataset]]"), "{e}");
    let p = write(
        dir.path(),
        "g.toml",
        "rules = [\"sometimes\"]\n[[dataset]]\nname = \"a\"\nslam = \"s\"\ngt = \"g\"\n",
    );
    let e = stderr(&run_err(&["report", "--config", s(&p)]));
    assert!(e.contains("unknown rule \"sometimes\""), "{e}");
    let p = write(
        dir.path(),
        "h.toml",
        "[[dataset]]\nname = \"a\"\nslam = \"missing.txt\"\ngt = \"g\"\n",
    );
    let e = stderr(&run_err(&[
        "report",
        "--config",
        s(&p),
        "--out",
        s(&dir.path().join("h")),
    ]));
    assert!(
        e.contains("dataset \"a\"") && e.contains("missing.txt"),
        "{e}"
    );
    assert!(!dir.path().join("h/summary.json").exists());
}

#[test]
fn simulate_from_kitti_ground_truth() {
    let Some(poses) = shared_data("kitti-00/poses.txt") else {
        return;
    };
    let dir = TestDir::new();
    let stdout = run_ok(&[
        "simulate",
        "--from-gt",
        s(&poses),
        "--fps",
        "5",
        "--out",
        s(dir.path()),
    ]);
    assert!(stdout.contains("kitti-00-poses"), "{stdout}");
    let experiments = read_experiments(&dir.path().join("experiments.toml")).unwrap();
    let d = &experiments.datasets[0];
    let fe = evaluate_files(&d.files, &EvaluateOptions::default(), &NoProgress).unwrap();
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("kitti-00-poses/truth.json")).unwrap(),
    )
    .unwrap();
    // 4541 poses at 10 Hz taken at 5 Hz
    assert_eq!(truth["images"], 2271);
    assert_eq!(
        fe.evaluation.submaps.len() as u64,
        truth["submaps"].as_u64().unwrap()
    );
    assert!(fe.evaluation.submaps.len() >= 2);
    // KITTI 00 revisits its streets: some submaps share a place
    let joined = fe.evaluation.a_gt.iter().filter(|&&x| x).count() - fe.evaluation.submaps.len();
    assert!(joined > 0);
    let _ = RunFiles::default();
}

#[test]
fn demo_writes_the_report() {
    let dir = TestDir::new();
    let out = dir.path().join("demo");
    let (stdout, stderr) =
        run_ok_with_stderr(&["demo", "--sessions", "1", "--out", s(&out), "--quiet"]);
    assert!(stdout.contains("session-1"), "{stdout}");
    for f in [
        "summary.json",
        "summary.md",
        "summary.csv",
        "report.html",
        "data/experiments.toml",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("SIMULATED"));
    // one session has no other to take a threshold from: no join, and it says why
    assert!(!out.join("join").exists());
    assert!(stderr.contains("session-1 is not joined"), "{stderr}");
    assert!(html.contains("Threshold transfer needs two or more datasets"));
}
