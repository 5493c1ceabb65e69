//! What the SLAM system itself merged and logged (`--slam-merges`, `--slam-log`): the
//! README's ORB-SLAM3 example as documented, the report's Table 1 and figures, and bad
//! files.

use std::path::Path;

use serde_json::Value;

use crate::util::{Cli, TestDir, run_ok, s, simulated};

/// The fenced blocks of the README that follow a `<!-- file: NAME -->` marker.
fn readme_files() -> Vec<(String, String)> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let mut files = Vec::new();
    for part in readme.split("<!-- file: ").skip(1) {
        let (name, rest) = part.split_once(" -->").unwrap();
        let body = rest.split_once("```text\n").unwrap().1;
        let body = body.split_once("```").unwrap().0;
        files.push((name.to_string(), body.to_string()));
    }
    files
}

#[test]
fn the_readme_orb_slam3_example_gives_what_it_says() {
    let dir = TestDir::new();
    let files = readme_files();
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "run/f_map_0.txt",
            "run/f_map_1.txt",
            "run/f_map_2.txt",
            "merges.txt",
            "orbslam3.log"
        ]
    );
    std::fs::create_dir_all(dir.path().join("run")).unwrap();
    for (name, body) in &files {
        std::fs::write(dir.path().join(name), body).unwrap();
    }
    // The ground truth: submaps 0 and 2 at one place, submap 1 a kilometre away.
    let mut gt = String::new();
    for (k, x0) in [(0, 0.0), (1, 1000.0), (2, 0.0)] {
        let body = &files[k].1;
        for line in body.lines() {
            let ns: &str = line.split('.').next().unwrap();
            let (sec, frac) = ns.split_at(ns.len() - 9);
            let x: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
            gt.push_str(&format!("{sec}.{frac} {} 0 0 0 0 0 1\n", x0 + x));
        }
    }
    let gt = dir.write("gt.txt", &gt);
    let json = dir.path().join("out.json");
    let printed = Cli::run("evaluate", &dir.path().join("run"), &gt)
        .path("--slam-merges", &dir.path().join("merges.txt"))
        .path("--slam-log", &dir.path().join("orbslam3.log"))
        .json(&json)
        .ok();
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let documented: Vec<&str> = readme
        .lines()
        .filter_map(|l| l.strip_prefix("# SLAM"))
        .collect();
    assert_eq!(documented.len(), 2, "the README shows the two SLAM lines");
    for rest in documented {
        let line = format!("SLAM{rest}");
        assert!(printed.contains(&line), "{line:?} not in\n{printed}");
    }
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    assert_eq!(
        doc["slam_merging"],
        serde_json::json!({"coverage": 1.0 / 3.0, "precision": 1.0, "maps": 2})
    );
    let log = &doc["slam_log"];
    assert_eq!(
        [
            &log["maps_created"],
            &log["merges"],
            &log["loops"],
            &log["local_map_failures"]
        ],
        [3, 1, 0, 3]
    );
}

#[test]
fn the_report_shows_the_slam_systems_counts_and_marker() {
    let dir = TestDir::new();
    simulated(dir.path(), 2, 4, 1.0, (20.0, 25.0));
    let out = dir.path().join("report");
    run_ok(&[
        "report",
        "--config",
        s(&dir.path().join("experiments.toml")),
        "--out",
        s(&out),
        "-q",
    ]);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for (k, name) in ["session-1", "session-2"].iter().enumerate() {
        let run = &summary["runs"][k];
        let log = std::fs::read_to_string(dir.path().join(name).join("orbslam3.log")).unwrap();
        let count = |text: &str| log.lines().filter(|l| l.contains(text)).count();
        assert_eq!(
            run["slam_log"]["maps_created"],
            count("Creation of new map with id")
        );
        assert_eq!(run["slam_log"]["merges"], count("*Merge detected"));
        assert_eq!(run["slam_log"]["loops"], count("*Loop detected"));
        let result: Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("results/{name}.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(run["slam_merging"], result["slam_merging"]);
        assert!(result["slam_merging"]["precision"].as_f64().is_some());
        let svg = std::fs::read_to_string(out.join(format!("figures/curves_{name}.svg"))).unwrap();
        assert!(svg.contains("SLAM&apos;s own merging") || svg.contains("SLAM's own merging"));
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| maps created | merges | loops | SLAM merging (coverage, precision) |"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<th>maps created</th>"));
}

#[test]
fn bad_merges_and_logs_get_one_line() {
    let run = TestDir::new().into_run(
        "0 0 0 0 0 0 0 1 3\n1 0 0 0 0 0 0 1 3\n5 0 0 0 0 0 0 1 8\n6 0 0 0 0 0 0 1 8\n",
        "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n5 0 0 0 0 0 0 1\n6 0 0 0 0 0 0 1\n",
    );
    let out = run.join("out.json");
    let evaluate = |flag: &str, name: &str, text: &str| {
        let p = run.write(name, text);
        run.command("evaluate").path(flag, &p).json(&out)
    };
    evaluate("--slam-merges", "twice.txt", "3 8\n8 8\n3 3\n").fails_with(
        "twice.txt:3: submap 3 is listed twice (first on line 1)",
        &out,
    );
    evaluate("--slam-merges", "unknown.txt", "3 8\n9 8\n").fails_with(
        "unknown.txt:2: submap 9 is not in the trajectory, which has 2 submaps (3, 8)",
        &out,
    );
    evaluate("--slam-merges", "float.txt", "3 8.0\n").fails_with(
        "float.txt:1: column 2 (map): expected an integer id, found \"8.0\"",
        &out,
    );
    evaluate("--slam-merges", "three.txt", "3 8 1\n")
        .fails_with("three.txt:1: expected SUBMAP MAP", &out);
    evaluate("--slam-log", "gt-as-log.txt", "0 0 0 0 0 0 0 1\n")
        .fails_with("expected ORB-SLAM3's console output", &out);
    run.command("evaluate")
        .path("--slam-log", &run.join("missing.log"))
        .json(&out)
        .fails_with("missing.log", &out);
    // A merges file that lists only the submap that moved is enough.
    let p = run.write("moved.txt", "3 8\n");
    let printed = run.command("evaluate").path("--slam-merges", &p).ok();
    assert!(
        printed.contains(
            "SLAM's own merging: coverage 1.0000, precision 1.0000 (1 map from 2 submaps)"
        ),
        "{printed}"
    );
}
